#include "jobs/output.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <regex>

#include "jobs/error.h"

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

OutputTarget parseOutput(const std::string& out) {
  if (out.empty()) throw Error(Exit::Usage, "--out: expected a .mp4 file or a frame pattern such as frames/%05d.exr");
  std::error_code ec;
  const std::filesystem::path p(out);
  if (out.back() == '/' || std::filesystem::is_directory(p, ec)) return {OutputKind::Exr, p / "%05d.exr"};
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".mp4" || ext == ".m4v" || ext == ".mov") {
    if (out.find('%') != std::string::npos) throw Error(Exit::Usage, "--out " + out + ": a video path cannot hold a frame pattern");
    return {ext == ".mov" ? OutputKind::Mov : OutputKind::Mp4, p};
  }
  if (ext == ".glb") return {OutputKind::Glb, p};
  if (ext == ".exr" || ext == ".png") {
    // Exactly one frame-number field in the file name: %d or %0Nd.
    static const std::regex field(R"(%0?[0-9]*d)");
    const std::string name = p.filename().string();
    const auto fields = std::distance(std::sregex_iterator(name.begin(), name.end(), field), std::sregex_iterator());
    const auto percents = std::count(name.begin(), name.end(), '%');
    if (fields != 1 || percents != 1 || p.parent_path().string().find('%') != std::string::npos)
      throw Error(Exit::Usage, "--out " + out + ": a sequence needs one frame-number field in the file name, e.g. frames/%05d" + ext);
    return {ext == ".exr" ? OutputKind::Exr : OutputKind::Png, p};
  }
  throw Error(Exit::Usage, "--out " + out + ": unknown output kind; use .mp4, .mov (ProRes), .glb, a frames/%05d.exr or frames/%05d.png pattern, or a folder");
}

}  // namespace prosody::jobs
