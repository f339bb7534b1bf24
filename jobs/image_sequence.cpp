// EXR and PNG sequences, encoded by OpenImageIO in the image module (jobs/imaging.h). Frames go
// to a hidden staging folder beside the destination folder; finish() moves them in, so the
// destination never holds a partial sequence.
#include <algorithm>
#include <cstdio>
#include <vector>

#include "jobs/error.h"
#include "jobs/imaging.h"
#include "jobs/output.h"

namespace prosody::jobs {
namespace {

class SequenceSink final : public FrameSink {
 public:
  SequenceSink(const OutputTarget& target, uint32_t width, uint32_t height, uint32_t frameCount)
      : target_(target), width_(width), height_(height), frameCount_(frameCount) {
    imaging::api();  // a missing image module fails here, before any frame is rendered
    finalDir_ = target.path.parent_path();
    if (finalDir_.empty()) finalDir_ = ".";
    std::error_code ec;
    const std::filesystem::path parent = std::filesystem::absolute(finalDir_, ec).parent_path();
    if (!std::filesystem::is_directory(parent, ec) && !std::filesystem::create_directories(parent, ec))
      throw Error(Exit::IoErr, parent.string() + ": cannot create the output folder (" + ec.message() + ")");
    staging_ = temporaryBeside(std::filesystem::absolute(finalDir_, ec).lexically_normal());
    if (!std::filesystem::create_directory(staging_, ec))
      throw Error(Exit::IoErr, staging_.string() + ": cannot create a staging folder (" + ec.message() + ")");
  }

  ~SequenceSink() override {
    std::error_code ec;
    if (!staging_.empty()) std::filesystem::remove_all(staging_, ec);
  }

  std::string frameName(uint32_t frame) const {
    const std::string pattern = target_.path.filename().string();
    std::vector<char> buf(pattern.size() + 32);
    std::snprintf(buf.data(), buf.size(), pattern.c_str(), frame);
    return buf.data();
  }

  void write(uint32_t frame, std::span<const std::byte> pixels) override {
    const std::filesystem::path file = staging_ / frameName(frame);
    // Encoded in memory and written by us: OpenImageIO's PNG writer does not report a failed write,
    // so a full disk left truncated frames and exit 0.
    const std::string failed = imaging::api().encodeFrame(target_.kind == OutputKind::Exr, width_, height_, pixels.data(), encoded_);
    if (!failed.empty()) throw Error(Exit::IoErr, file.string() + ": " + failed);
    try {
      writeFileChecked(file, encoded_.data(), encoded_.size());
    } catch (const Error& e) {  // named by where the frame was going, not the staging folder
      const std::string why = e.what();
      throw Error(e.code(), (finalDir_ / frameName(frame)).string() + why.substr(std::min(why.size(), file.string().size())));
    }
    ++written_;
  }

  void finish() override {
    if (written_ != frameCount_) throw Error(Exit::Software, "image sequence finished with missing frames");
    std::error_code ec;
    std::filesystem::create_directories(finalDir_, ec);
    if (!std::filesystem::is_directory(finalDir_, ec)) throw Error(Exit::IoErr, finalDir_.string() + ": cannot create the output folder");
    syncPath(staging_);
    for (uint32_t f = 0; f < frameCount_; ++f) {
      std::filesystem::rename(staging_ / frameName(f), finalDir_ / frameName(f), ec);
      if (ec) throw Error(Exit::IoErr, (finalDir_ / frameName(f)).string() + ": cannot move into place (" + ec.message() + ")");
    }
    syncPath(finalDir_);
    std::filesystem::remove_all(staging_, ec);
    staging_.clear();
  }

 private:
  OutputTarget target_;
  uint32_t width_, height_, frameCount_;
  uint32_t written_ = 0;
  std::vector<unsigned char> encoded_;  // one frame's file, reused
  std::filesystem::path finalDir_, staging_;
};

}  // namespace

std::unique_ptr<FrameSink> openSequence(const OutputTarget& target, uint32_t width, uint32_t height, uint32_t frameCount) {
  return std::make_unique<SequenceSink>(target, width, height, frameCount);
}

}  // namespace prosody::jobs
