#include "jobs/media/video_decode.h"

#include <cmath>
#include <cstring>

#include "jobs/base/inputs.h"
#include "jobs/base/stop.h"
#include "jobs/media/av_util.h"

namespace prosody::jobs {

struct VideoReader::Impl {
  std::string file;
  av::InputPtr input;
  av::CodecPtr codec;
  av::FramePtr frame{av_frame_alloc()}, pending{av_frame_alloc()};
  av::PacketPtr packet{av_packet_alloc()};
  av::SwsPtr sws;
  av::FramePtr rgba;  // swscale's destination: libav's alignment and padding
  int stream = -1;
  double timeBase = 0.0, start = 0.0, duration = 0.0, rate = 25.0;
  uint32_t displayWidth = 0, displayHeight = 0;
  bool haveFrame = false, havePending = false, eof = false, ended = false;
  double frameTime = 0.0, pendingTime = 0.0;
  std::vector<uint8_t> scaled;
  uint32_t scaledWidth = 0, scaledHeight = 0;
  bool scaledValid = false;
  uint64_t number = 0;

  double timeOf(const AVFrame* f) const {
    const int64_t pts = f->best_effort_timestamp != AV_NOPTS_VALUE ? f->best_effort_timestamp : f->pts;
    return pts == AV_NOPTS_VALUE ? frameTime + 1.0 / rate : double(pts) * timeBase - start;
  }

  // Decodes the next frame into `pending`; false at the end of the stream (or at a decode error,
  // which ends it: the review keeps the last good picture).
  bool decodeNext() {
    while (true) {
      const int got = avcodec_receive_frame(codec.get(), pending.get());
      if (got == 0) {
        pendingTime = timeOf(pending.get());
        return true;
      }
      if (got == AVERROR_EOF || (got < 0 && got != AVERROR(EAGAIN))) return false;
      if (eof) return false;
      throwIfStopped(file);  // SIGINT/SIGTERM: tracking a long video stops within a packet
      const int read = av_read_frame(input.get(), packet.get());
      if (read < 0) {
        eof = true;
        avcodec_send_packet(codec.get(), nullptr);
        continue;
      }
      if (packet->stream_index == stream && avcodec_send_packet(codec.get(), packet.get()) < 0) {
        av_packet_unref(packet.get());
        return false;
      }
      av_packet_unref(packet.get());
    }
  }
};

VideoReader::VideoReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = path.string();
  requireRegularFile(path, "reference video");
  AVFormatContext* raw = nullptr;
  if (avformat_open_input(&raw, m.file.c_str(), nullptr, nullptr) < 0) throw Error(Exit::DataErr, m.file + ": not a video ffmpeg can read");
  m.input.reset(raw);
  av::check(avformat_find_stream_info(raw, nullptr), "avformat_find_stream_info", m.file, Exit::DataErr);
  const AVCodec* decoder = nullptr;
  m.stream = av_find_best_stream(raw, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (m.stream < 0 || !decoder) throw Error(Exit::DataErr, m.file + ": no video stream (expected the actor's footage)");
  AVStream* st = raw->streams[m.stream];
  m.codec.reset(avcodec_alloc_context3(decoder));
  av::check(avcodec_parameters_to_context(m.codec.get(), st->codecpar), "avcodec_parameters_to_context", m.file, Exit::DataErr);
  av::check(avcodec_open2(m.codec.get(), decoder, nullptr), "avcodec_open2", m.file, Exit::DataErr);
  m.timeBase = av_q2d(st->time_base);
  m.start = st->start_time != AV_NOPTS_VALUE ? double(st->start_time) * m.timeBase : 0.0;
  const AVRational fr = av_guess_frame_rate(raw, st, nullptr);
  if (fr.num > 0 && fr.den > 0) m.rate = av_q2d(fr);
  m.duration = st->duration != AV_NOPTS_VALUE ? double(st->duration) * m.timeBase
                                             : raw->duration != AV_NOPTS_VALUE ? double(raw->duration) / AV_TIME_BASE : 0.0;
  const AVRational sar = st->codecpar->sample_aspect_ratio;
  const double aspect = sar.num > 0 && sar.den > 0 ? av_q2d(sar) : 1.0;
  m.displayWidth = uint32_t(std::lround(st->codecpar->width * aspect));
  m.displayHeight = uint32_t(st->codecpar->height);
  if (m.displayWidth == 0 || m.displayHeight == 0) throw Error(Exit::DataErr, m.file + ": the video stream has no picture size");
  // The first frame, so that frameAt(0) has a picture even for streams that start late.
  if (!m.decodeNext()) throw Error(Exit::DataErr, m.file + ": no video frame could be decoded");
  std::swap(m.frame, m.pending);
  m.frameTime = m.pendingTime;
  m.haveFrame = true;
  m.havePending = m.decodeNext();
  if (m.duration <= 0.0) m.duration = m.frameTime + 1.0 / m.rate;
}

VideoReader::~VideoReader() = default;

uint32_t VideoReader::width() const { return impl_->displayWidth; }
uint32_t VideoReader::height() const { return impl_->displayHeight; }
double VideoReader::seconds() const { return impl_->duration; }
double VideoReader::fps() const { return impl_->rate; }
bool VideoReader::ended() const { return impl_->ended; }
uint64_t VideoReader::frameNumber() const { return impl_->number; }

const std::vector<uint8_t>& VideoReader::frameAt(double t, uint32_t width, uint32_t height) {
  Impl& m = *impl_;
  // Advance while the next frame is due by t (half a millisecond of slack for rounded timestamps).
  while (m.havePending && m.pendingTime <= t + 5e-4) {
    std::swap(m.frame, m.pending);
    m.frameTime = m.pendingTime;
    m.scaledValid = false;
    ++m.number;
    m.havePending = m.decodeNext();
  }
  m.ended = !m.havePending && t >= m.frameTime + 1.0 / m.rate - 1e-9;
  if (!m.scaledValid || width != m.scaledWidth || height != m.scaledHeight) {
    const AVFrame* f = m.frame.get();
    m.sws.reset(sws_getCachedContext(m.sws.release(), f->width, f->height, AVPixelFormat(f->format), int(width), int(height),
                                     AV_PIX_FMT_RGBA, SWS_BICUBIC, nullptr, nullptr, nullptr));
    if (!m.sws) {
      // The size asked for is ours and already checked; what swscale refuses is the frame the file
      // decoded to (a pixel format it cannot read, or a picture size a corrupt header gave).
      const char* format = av_get_pix_fmt_name(AVPixelFormat(f->format));
      throw Error(Exit::DataErr, m.file + ": video frame " + std::to_string(m.number) + " is " + std::to_string(f->width) + "x" +
                                     std::to_string(f->height) + " " + (format ? format : "(no pixel format)") +
                                     ", which swscale cannot convert (expected a picture libav can scale to RGBA)");
    }
    // swscale writes whole SIMD blocks, past the end of a row whose width is not a multiple of
    // them (an unscaled 360-pixel row of yuv420p to RGBA, for one): it gets a frame libav allocated,
    // with aligned rows and padding, and the rows are copied out. Scaling straight into a tight
    // vector corrupted the heap whenever the render's height equalled the reference's.
    if (!m.rgba || m.rgba->width != int(width) || m.rgba->height != int(height)) {
      m.rgba.reset(av_frame_alloc());
      m.rgba->format = AV_PIX_FMT_RGBA;
      m.rgba->width = int(width);
      m.rgba->height = int(height);
      av::check(av_frame_get_buffer(m.rgba.get(), 0), "av_frame_get_buffer", m.file, Exit::Software);
    }
    sws_scale(m.sws.get(), f->data, f->linesize, 0, f->height, m.rgba->data, m.rgba->linesize);
    m.scaled.resize(size_t(width) * height * 4);
    for (uint32_t y = 0; y < height; ++y)
      std::memcpy(m.scaled.data() + size_t(y) * width * 4, m.rgba->data[0] + ptrdiff_t(y) * m.rgba->linesize[0], size_t(width) * 4);
    m.scaledWidth = width;
    m.scaledHeight = height;
    m.scaledValid = true;
  }
  return m.scaled;
}

}  // namespace prosody::jobs
