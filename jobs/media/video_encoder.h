// The video half of the MP4/MOV writer, on its own so `prosody bench` can time its stages alone:
// RGBA8 full-range sRGB frames -> BT.709 limited-range Y'CbCr (swscale) -> x264 or ProRes packets;
// or, for x264, the renderer's own Y'CbCr planes, copied in.
// x264 runs a fixed number of frame threads and ProRes slice threads, so the bytes do not depend on
// the machine's core count; llvmpipe's threads, which follow the cores, change only how fast pixels
// arrive, never which.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>

#include "jobs/media/av_util.h"
#include "jobs/media/output.h"

namespace prosody::jobs {

// x264's frame threads. Its bitstream depends on the count, so it is fixed rather than libavcodec's
// "auto" (1.5 x the cores): the same bytes on any machine. 4 is about as fast as x264 gets at 720p
// on a few cores (1 thread takes 1.8x as long).
inline constexpr int kX264Threads = 4;

// Sends `frame` (nullptr: flush) to an encoder and hands every packet that comes out to `packet`.
void encodeFrame(AVCodecContext* codec, AVPacket* scratch, const AVFrame* frame, const std::string& file,
                 const std::function<void(AVPacket*)>& packet);

// Finishes a libav output written to `temp`: the trailer, close, fsync, rename to `path`, fsync of
// its folder. Throws Error(IoErr) naming `file`; `temp` is left for the caller to remove.
void finishIntoPlace(AVFormatContext* out, const std::filesystem::path& temp, const std::filesystem::path& path, const std::string& file);

class VideoEncoder {
 public:
  // file: for messages. globalHeader: the container wants codec headers out of band (MP4, MOV).
  VideoEncoder(const VideoSettings& video, const std::string& file, bool globalHeader);

  AVCodecContext* codec() { return codec_.get(); }

  // Colour-converts one frame into the encoder's picture (pts = frame index) and returns it.
  const AVFrame* convert(std::span<const std::byte> rgba, int64_t frame);
  // The same from a frame already in the encoder's Y'CbCr 4:2:0 (H.264 only): copied, not converted.
  const AVFrame* fromPlanes(const Yuv420Frame& planes, int64_t frame);

  // Sends a picture (nullptr: flush) and hands every packet that comes out to `packet`.
  void encode(const AVFrame* picture, const std::function<void(AVPacket*)>& packet);

 private:
  VideoSettings video_;
  std::string file_;
  av::CodecPtr codec_;
  av::FramePtr picture_;
  av::PacketPtr packet_{av_packet_alloc()};
  av::SwsPtr sws_;
};

}  // namespace prosody::jobs
