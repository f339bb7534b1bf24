#include "jobs/base/stop.h"

#include "jobs/base/error.h"

namespace prosody::jobs {
namespace {

std::atomic<bool> gStop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

}  // namespace

void requestStop() { gStop.store(true); }
bool stopRequested() { return gStop.load(); }
const std::atomic<bool>& stopFlag() { return gStop; }

void throwIfStopped(const std::string& what) {
  if (gStop.load()) throw Error(Exit::TempFail, what + ": interrupted; nothing written");
}

}  // namespace prosody::jobs
