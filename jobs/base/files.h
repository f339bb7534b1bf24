// Files that are whole or absent: every output is written under a temporary name beside its
// destination, fsynced and renamed into place, so a failed or interrupted write leaves nothing at
// the final path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace prosody::jobs {

// A unique temporary name beside `path`: "<dir>/.<name>.partial-<pid>-<n><ext>".
std::filesystem::path temporaryBeside(const std::filesystem::path& path);

// Writes bytes to `path` and fsyncs it; throws Error(IoErr) "<path>: cannot write (No space left on
// device)" for a failed write, fsync or close, leaving whatever part was written for the caller.
void writeFileChecked(const std::filesystem::path& path, const void* data, size_t size);

// Writes bytes to a temporary beside `path`, fsyncs, renames; throws Error(IoErr) naming `path` and
// the system's reason, and leaves nothing behind.
void writeFileAtomically(const std::filesystem::path& path, const void* data, size_t size);

// A JSON document (nlohmann json or ordered_json; a braced list makes a json), indented by one space
// and ending in a newline, written atomically: the one form of every JSON file Prosody writes.
template <class Json = nlohmann::json>
void writeJsonAtomically(const std::filesystem::path& path, const Json& doc) {
  const std::string text = doc.dump(1) + "\n";
  writeFileAtomically(path, text.data(), text.size());
}

// fsync a file or folder; throws Error(IoErr).
void syncPath(const std::filesystem::path& path);

// When an output made from `input` was made, as Unix seconds, without the wall clock (the same job
// writes the same bytes): $SOURCE_DATE_EPOCH where set (the reproducible-builds convention), else
// the input's modification time; 0 when neither can be read.
int64_t sourceDateEpoch(const std::filesystem::path& input);
// Unix seconds as UTC "YYYY:MM:DD HH:MM:SS" (TIFF/EXIF DateTime, EXR capDate); `dateSep` and
// `timeSep` replace the ':' separators (BWF's OriginationDate is "YYYY-MM-DD").
std::string utcStamp(int64_t unixSeconds, char dateSep = ':', char timeSep = ':');

// An advisory lock (flock) on `path` for as long as the object lives: created if need be, holding
// "pid <pid> on <host>" while held, and removed on release (a lock file that was removed while a
// waiter opened it is detected and taken again, so two holders never coexist). While another process
// holds it, calls `waiting` once with the holder's words and waits; SIGINT/SIGTERM end the wait with
// Error(TempFail). A process that dies releases it (the kernel drops its locks).
class FileLock {
 public:
  FileLock(const std::filesystem::path& path, const std::function<void(const std::string& holder)>& waiting);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace prosody::jobs
