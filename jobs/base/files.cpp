#include "jobs/base/files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <cerrno>
#include <cstring>
#include <string>

#include "jobs/base/error.h"
#include "jobs/base/stop.h"

namespace prosody::jobs {

std::filesystem::path temporaryBeside(const std::filesystem::path& path) {
  static std::atomic<uint32_t> counter{0};
  const std::filesystem::path dir = path.parent_path();
  const std::string name = "." + path.stem().string() + ".partial-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter++) + path.extension().string();
  return dir.empty() ? std::filesystem::path(name) : dir / name;
}

void syncPath(const std::filesystem::path& path) {
  const int fd = ::open(path.empty() ? "." : path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(Exit::IoErr, path.string() + ": cannot open to sync");
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw Error(Exit::IoErr, path.string() + ": fsync failed");
}

int64_t sourceDateEpoch(const std::filesystem::path& input) {
  if (const char* env = std::getenv("SOURCE_DATE_EPOCH"); env && *env) {
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(env, &end, 10);
    if (errno == 0 && *end == '\0' && v >= 0 && v < 253402300800LL) return v;  // before year 10000, as the stamps can write it
  }
  struct stat st {};
  if (input.empty() || ::stat(input.c_str(), &st) != 0 || st.st_mtime < 0) return 0;
  return int64_t(st.st_mtime);
}

std::string utcStamp(int64_t unixSeconds, char dateSep, char timeSep) {
  const std::time_t t = std::time_t(std::clamp<int64_t>(unixSeconds, 0, 253402300799LL));
  std::tm utc{};
  gmtime_r(&t, &utc);
  char buf[80];
  std::snprintf(buf, sizeof buf, "%04d%c%02d%c%02d %02d%c%02d%c%02d", utc.tm_year + 1900, dateSep, utc.tm_mon + 1, dateSep, utc.tm_mday,
                utc.tm_hour, timeSep, utc.tm_min, timeSep, utc.tm_sec);
  return buf;
}

void writeFileChecked(const std::filesystem::path& path, const void* data, size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(Exit::IoErr, path.string() + ": cannot create (" + std::strerror(errno) + ")");
  const auto* bytes = static_cast<const char*>(data);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      throw Error(Exit::IoErr, path.string() + ": cannot write (" + std::strerror(err) + ")");
    }
    done += size_t(n);
  }
  // fsync and close report what a delayed write found (a full disk, a lost NFS server).
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    throw Error(Exit::IoErr, path.string() + ": cannot write (" + std::strerror(err) + ")");
  }
  if (::close(fd) != 0) throw Error(Exit::IoErr, path.string() + ": cannot write (" + std::strerror(errno) + ")");
}

void writeFileAtomically(const std::filesystem::path& path, const void* data, size_t size) {
  std::error_code ec;
  if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path(), ec);
  const std::filesystem::path temp = temporaryBeside(path);
  try {
    writeFileChecked(temp, data, size);
  } catch (const Error& e) {
    std::filesystem::remove(temp, ec);
    throw Error(e.code(), path.string() + std::string(e.what()).substr(temp.string().size()));
  }
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    throw Error(Exit::IoErr, path.string() + ": cannot move into place (" + ec.message() + ")");
  }
}

FileLock::FileLock(const std::filesystem::path& path, const std::function<void(const std::string& holder)>& waiting)
    : path_(path) {
  bool told = false;
  for (;;) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(Exit::IoErr, path.string() + ": cannot create the lock (" + std::strerror(errno) + ")");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK) {
        const int err = errno;
        ::close(fd_);
        throw Error(Exit::IoErr, path.string() + ": cannot lock (" + std::strerror(err) + ")");
      }
      if (!told && waiting) {
        char holder[256] = {};
        const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
        waiting(n > 0 ? std::string(holder, size_t(n)) : std::string("another process"));
        told = true;
      }
      while (::flock(fd_, LOCK_EX) != 0) {
        if (errno != EINTR || stopRequested()) {
          ::close(fd_);
          throw Error(Exit::TempFail, path.string() + ": interrupted while waiting for the lock");
        }
      }
    }
    // The holder before us may have removed the file after we opened it: then ours is an orphan
    // that nobody else will lock, so take the one now at the path instead.
    struct stat held{}, named{};
    if (::fstat(fd_, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_ino == named.st_ino && held.st_dev == named.st_dev) break;
    ::close(fd_);
  }
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  const std::string me = "pid " + std::to_string(::getpid()) + " on " + host;
  // The holder's name is a courtesy to waiters: the lock holds without it.
  if (::ftruncate(fd_, 0) == 0) (void)!::pwrite(fd_, me.data(), me.size(), 0);
}

FileLock::~FileLock() {
  ::unlink(path_.c_str());  // before the release: a waiter that wakes then sees the orphan and retries
  ::close(fd_);
}

}  // namespace prosody::jobs
