#include "jobs/base/files.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include "jobs/base/error.h"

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

}  // namespace prosody::jobs
