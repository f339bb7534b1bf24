// Where rendered frames go. Every sink writes under a temporary name beside the destination and
// renames on finish(), so a failed or interrupted render leaves nothing at the output path.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <span>
#include <string>
#include <vector>

#include "jobs/base/timecode.h"
#include "jobs/media/audio_decode.h"

namespace prosody::jobs {

enum class OutputKind { Mp4, Mov, Exr, Png, Glb };

struct OutputTarget {
  OutputKind kind = OutputKind::Mp4;
  std::filesystem::path path;  // the .mp4 file, or the printf-style frame pattern (frames/%05d.exr)
};

// From the --out argument: "x.mp4" is a video (H.264), "x.mov" a ProRes 422 video for editorial; "x.glb" the character with the performance baked in; "dir/%05d.exr", "dir/%04d.png" are sequences; an
// existing or slash-terminated folder means "<folder>/%05d.exr". Throws Error(Usage) otherwise.
OutputTarget parseOutput(const std::string& out);

struct VideoSettings {
  uint32_t width = 0, height = 0;
  double fps = 30.0;
  std::string preset = "veryfast";  // x264 preset
  int crf = 18;                     // x264 constant rate factor: 18 is visually lossless for review
  bool prores = false;              // ProRes 422 (prores_ks, yuv422p10le) + PCM in a MOV instead
  bool alpha = false;               // with prores: ProRes 4444 with alpha (yuva444p10le) from premultiplied RGBA
  Timecode start;                   // the first frame's timecode: a tmcd track
};
// Why the codec cannot take video's frame size, or "" when it can: a subsampled chroma plane needs
// a whole number of chroma samples across and down (H.264's 4:2:0 both sides even, ProRes 422's
// 4:2:2 an even width, ProRes 4444 any size). Checked before anything is written.
std::string frameSizeProblem(const VideoSettings& video);

// The pixels' colour space in an EXR: scene-linear with Rec.709 primaries (the renderer's own),
// ACEScg (linear, AP1 primaries, through OpenColorIO), or sRGB-encoded Rec.709.
enum class ExrColorSpace { LinearRec709, AcesCg, Srgb };
ExrColorSpace parseColorSpace(const std::string& name);  // acescg | linear-rec709 | srgb; throws Error(Usage)
const char* colorSpaceName(ExrColorSpace space);

struct SequenceSettings {
  double fps = 30.0;
  Timecode start;                  // of frame 0; each EXR carries its own frame's timeCode
  bool alpha = false;              // the character over transparent black: RGBA PNG (straight alpha); EXR is RGBA anyway
  ExrColorSpace colorSpace = ExrColorSpace::LinearRec709;
  std::string lineId;              // in each EXR's comments
  const DecodedAudio* audio = nullptr;  // the sidecar WAV's sound (48 kHz 24-bit, the sequence's length); null: none
};

// A frame as H.264 takes it, converted by the renderer (render::PlaneLayout): BT.709 Y'CbCr in
// limited range, 4:2:0, rows of yStride (Y') and cStride (Cb, Cr) bytes.
struct Yuv420Frame {
  const std::byte* y = nullptr;
  const std::byte* cb = nullptr;
  const std::byte* cr = nullptr;
  uint32_t yStride = 0, cStride = 0;
};

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // Frames arrive in order 0, 1, 2...; pixels as the renderer returns them.
  virtual void write(uint32_t frame, std::span<const std::byte> pixels) = 0;
  // Whether the sink can take frames as Y'CbCr 4:2:0 planes instead (writePlanes): an H.264 MP4.
  virtual bool takesPlanes() const { return false; }
  virtual void writePlanes(uint32_t /*frame*/, const Yuv420Frame& /*planes*/) {
    throw std::logic_error("this output takes RGBA frames, not Y'CbCr planes");
  }
  // Flushes, closes, fsyncs and renames into place. Without it the destructor removes the temporaries.
  virtual void finish() = 0;
};

// H.264 (libx264, yuv420p, BT.709) + AAC of `audio` in MP4, or ProRes 422 + 16-bit PCM in MOV
// (video.prores), +faststart. Expects Srgb8 pixels, or for H.264 the planes the renderer converted them to.
std::unique_ptr<FrameSink> openMp4(const std::filesystem::path& path, const VideoSettings& video, const DecodedAudio& audio);
// EXR (half RGBA, linear, zip) from LinearHalf pixels, or PNG (8-bit RGB, sRGB) from Srgb8 pixels,
// with the sidecar WAV beside them (sidecarWavPath). Frame rate, timecode, chromaticities, owner
// and comments go into each EXR's header.
std::unique_ptr<FrameSink> openSequence(const OutputTarget& target, uint32_t width, uint32_t height, uint32_t frameCount,
                                        const SequenceSettings& settings = {});
// The sequence's sound: its pattern's stem with the frame number and the separators before it
// dropped ("shot/line.%04d.exr" -> "shot/line.wav"), or the folder's name when nothing is left
// ("frames/%05d.exr" -> "frames/frames.wav").
std::filesystem::path sidecarWavPath(const OutputTarget& target);
// `frames` frames' worth of `audio` at `fps` (padded with silence or cut), 48 kHz 24-bit PCM, as a
// Broadcast WAV whose time reference is `start` in samples since midnight, dated audio.createdUnix,
// `lineId` its originator reference. Atomic; throws Error(IoErr).
void writeSidecarWav(const std::filesystem::path& path, const DecodedAudio& audio, uint32_t frames, double fps, const Timecode& start,
                     const std::string& lineId = "");
// Writes mono 16-bit PCM WAV atomically (the demo line, the benchmark's synthetic line).
void writeWav(const std::string& path, const std::vector<float>& samples, int sampleRate);

// A PNG file's bytes of straight-alpha RGBA8 pixels (rows top to bottom), through libav's PNG
// encoder: RGB when every pixel is opaque, RGBA otherwise. Throws Error(Software) naming `what`.
std::vector<uint8_t> encodePng(const uint8_t* rgba, uint32_t width, uint32_t height, const std::string& what);

}  // namespace prosody::jobs
