// Ctrl-C and a scheduler's SIGTERM: prosody's handlers set one flag, which the long loops (frames,
// audio packets, video frames) poll and the commands check before they write, so any command stops
// with 75 (retry) and leaves each output path as it was.
#pragma once

#include <atomic>
#include <string>

namespace prosody::jobs {

void requestStop();  // async-signal-safe: the SIGINT/SIGTERM handler
bool stopRequested();
const std::atomic<bool>& stopFlag();

// Error(TempFail) "<what>: interrupted; nothing written" once a stop has been requested.
void throwIfStopped(const std::string& what);

}  // namespace prosody::jobs
