#include "jobs/base/inputs.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "jobs/base/error.h"

namespace prosody::jobs {

void requireRegularFile(const std::filesystem::path& path, const std::string& what) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) throw Error(Exit::NoInput, path.string() + ": no such " + what);
    throw Error(Exit::NoInput, path.string() + ": cannot read the " + what + " (" + std::strerror(errno) + ")");
  }
  if (S_ISREG(st.st_mode)) return;
  const char* kind = S_ISDIR(st.st_mode)    ? "a folder"
                     : S_ISFIFO(st.st_mode) ? "a FIFO"
                     : S_ISCHR(st.st_mode)  ? "a character device"
                     : S_ISBLK(st.st_mode)  ? "a block device"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                                            : "not a regular file";
  throw Error(Exit::NoInput, path.string() + ": is " + kind + "; the " + what + " must be a regular file");
}

std::string readInputFile(const std::filesystem::path& path, const std::string& what, size_t maxBytes) {
  requireRegularFile(path, what);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);  // never waits, even if swapped for a FIFO
  if (fd < 0) throw Error(Exit::NoInput, path.string() + ": cannot open the " + what + " (" + std::strerror(errno) + ")");
  std::string text;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw Error(Exit::IoErr, path.string() + ": cannot read the " + what + " (" + std::strerror(err) + ")");
    }
    if (n == 0) break;
    if (text.size() + size_t(n) > maxBytes) {
      ::close(fd);
      throw Error(Exit::DataErr, path.string() + ": more than " + std::to_string(maxBytes) + " bytes, the most a " + what + " may hold");
    }
    text.append(buffer, size_t(n));
  }
  ::close(fd);
  return text;
}

size_t jsonNestingBeyond(std::string_view text, int maxDepth) {
  int depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\') ++i;
      else if (c == '"') inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > maxDepth) return i;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return std::string_view::npos;
}

void checkJsonDepth(std::string_view text, const std::string& file, int maxDepth) {
  const size_t at = jsonNestingBeyond(text, maxDepth);
  if (at != std::string_view::npos)
    badData(file, "byte " + std::to_string(at) + ": JSON nested deeper than " + std::to_string(maxDepth) +
                      " levels of arrays and objects, the most Prosody reads");
}

}  // namespace prosody::jobs
