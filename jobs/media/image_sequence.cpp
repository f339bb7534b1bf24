// EXR and PNG sequences, encoded by OpenImageIO in the image module (jobs/media/imaging.h). Frames go
// to a hidden staging folder beside the destination folder; finish() moves them in, so the
// destination never holds a partial sequence. The sidecar WAV is staged with them and moves in last.
#include <algorithm>
#include <array>
#include <cstdio>
#include <vector>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/imaging.h"
#include "jobs/media/output.h"

namespace prosody::jobs {
namespace {

// What each EXR colour space is called on the command line and by OpenImageIO (its oiio:ColorSpace
// names, which its readers and tools know), and its primaries and white point, CIE xy, as OpenEXR's
// chromaticities.
struct ColorSpaceInfo {
  ExrColorSpace space;
  const char* name;
  const char* oiioName;
  const char* interopId;  // the Color Interop Forum's identifier (EXR colorInteropID)
  std::array<float, 8> chromaticities;
};
constexpr std::array<float, 8> kRec709{0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f};  // Rec.709 / sRGB, D65
constexpr ColorSpaceInfo kColorSpaces[] = {
    {ExrColorSpace::LinearRec709, "linear-rec709", "Linear", "lin_rec709_scene", kRec709},
    {ExrColorSpace::AcesCg, "acescg", "ACEScg", "lin_ap1_scene", {0.713f, 0.293f, 0.165f, 0.830f, 0.128f, 0.044f, 0.32168f, 0.33767f}},  // AP1, ACES white
    {ExrColorSpace::Srgb, "srgb", "sRGB", "srgb_rec709_scene", kRec709}};

const ColorSpaceInfo& infoOf(ExrColorSpace space) {
  for (const ColorSpaceInfo& c : kColorSpaces)
    if (c.space == space) return c;
  return kColorSpaces[0];
}

class SequenceSink final : public FrameSink {
 public:
  SequenceSink(const OutputTarget& target, uint32_t width, uint32_t height, uint32_t frameCount, const SequenceSettings& settings)
      : target_(target), width_(width), height_(height), frameCount_(frameCount), settings_(settings) {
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
    info_.exr = target.kind == OutputKind::Exr;
    info_.alpha = settings.alpha;
    const FrameRate rate = frameRateOf(settings.fps);
    info_.fpsNum = rate.num;
    info_.fpsDen = rate.den;
    info_.hasTimecode = true;
    info_.owner = "Prosody 0.1.0";
    if (settings.audio && settings.audio->createdUnix > 0) info_.dateTime = utcStamp(settings.audio->createdUnix);  // the sound's date
    info_.comments = (settings.lineId.empty() ? std::string() : "line " + settings.lineId + ", ") + "rendered by Prosody 0.1.0, " +
                     colorSpaceName(info_.exr ? settings.colorSpace : ExrColorSpace::Srgb) + ", " + rate.text() + " fps, starting at " +
                     settings.start.text();
    if (info_.exr) {
      info_.hasChromaticities = true;
      info_.chromaticities = infoOf(settings.colorSpace).chromaticities;
      info_.colorSpace = infoOf(settings.colorSpace).oiioName;
      info_.colorInteropId = infoOf(settings.colorSpace).interopId;
      info_.exrEncoding = settings.colorSpace == ExrColorSpace::AcesCg ? 1 : settings.colorSpace == ExrColorSpace::Srgb ? 2 : 0;
    }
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
    info_.timecode = settings_.start.plus(frame).smpteTimeAndFlags();
    if (!info_.exr && settings_.alpha) {  // PNG's alpha is straight: undo the resolve's premultiplication
      straight_.resize(pixels.size());
      convertCoverage(pixels, straight_, AlphaConvention::Straight);
      pixels = straight_;
    }
    const std::string failed = imaging::api().encodeFrame(info_, width_, height_, pixels.data(), encoded_);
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
    const bool existed = std::filesystem::is_directory(finalDir_, ec);
    std::filesystem::create_directories(finalDir_, ec);
    try {
      moveIntoPlace();
    } catch (...) {  // a full disk at the sound: the folder this made goes too (remove() keeps a non-empty one)
      if (!existed) std::filesystem::remove(finalDir_, ec);
      throw;
    }
    syncPath(finalDir_);
    std::filesystem::remove_all(staging_, ec);
    staging_.clear();
  }

  // The staged frames and the sound into the destination folder (which exists, or is reported).
  void moveIntoPlace() {
    std::error_code ec;
    if (!std::filesystem::is_directory(finalDir_, ec)) throw Error(Exit::IoErr, finalDir_.string() + ": cannot create the output folder");
    const std::filesystem::path sidecar = sidecarWavPath(target_);
    if (settings_.audio) writeSidecarWav(staging_ / sidecar.filename(), *settings_.audio, frameCount_, settings_.fps, settings_.start, settings_.lineId);
    syncPath(staging_);
    for (uint32_t f = 0; f < frameCount_; ++f) {
      std::filesystem::rename(staging_ / frameName(f), finalDir_ / frameName(f), ec);
      if (ec) throw Error(Exit::IoErr, (finalDir_ / frameName(f)).string() + ": cannot move into place (" + ec.message() + ")");
    }
    if (settings_.audio) {
      std::filesystem::rename(staging_ / sidecar.filename(), sidecar, ec);
      if (ec) throw Error(Exit::IoErr, sidecar.string() + ": cannot move into place (" + ec.message() + ")");
    }
  }

 private:
  OutputTarget target_;
  uint32_t width_, height_, frameCount_;
  SequenceSettings settings_;
  imaging::FrameInfo info_;
  uint32_t written_ = 0;
  std::vector<unsigned char> encoded_;  // one frame's file, reused
  std::vector<std::byte> straight_;    // a PNG frame unpremultiplied, reused
  std::filesystem::path finalDir_, staging_;
};

}  // namespace

ExrColorSpace parseColorSpace(const std::string& name) {
  for (const ColorSpaceInfo& c : kColorSpaces)
    if (name == c.name) return c.space;
  throw Error(Exit::Usage, "--colorspace: expected acescg, linear-rec709 or srgb, got \"" + name + "\"");
}

const char* colorSpaceName(ExrColorSpace space) { return infoOf(space).name; }

std::unique_ptr<FrameSink> openSequence(const OutputTarget& target, uint32_t width, uint32_t height, uint32_t frameCount,
                                        const SequenceSettings& settings) {
  return std::make_unique<SequenceSink>(target, width, height, frameCount, settings);
}

}  // namespace prosody::jobs
