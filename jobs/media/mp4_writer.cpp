// MP4 muxing after FFmpeg's doc/examples/mux.c: time base 1/fps with pts = frame index, packets
// rescaled to the stream time base, audio written ahead of each video frame so the muxer can
// interleave, both encoders flushed, then the trailer (+faststart moves the index to the front).
#include <algorithm>
#include <cmath>
#include <cstring>

extern "C" {
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libavutil/pixdesc.h>
}

#include "jobs/base/files.h"
#include "jobs/media/av_util.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/output.h"
#include "jobs/media/video_encoder.h"

namespace prosody::jobs {
namespace {

// The encoder's picture: H.264 takes 4:2:0, ProRes 422 its 4:2:2, ProRes 4444 (with alpha) full chroma.
AVPixelFormat pixelFormatFor(const VideoSettings& video) {
  return video.alpha ? AV_PIX_FMT_YUVA444P10LE : video.prores ? AV_PIX_FMT_YUV422P10LE : AV_PIX_FMT_YUV420P;
}

}  // namespace

std::string frameSizeProblem(const VideoSettings& video) {
  const AVPixelFormat format = pixelFormatFor(video);
  const AVPixFmtDescriptor* d = av_pix_fmt_desc_get(format);
  const uint32_t across = 1u << d->log2_chroma_w, down = 1u << d->log2_chroma_h;
  if (video.width % across == 0 && video.height % down == 0) return {};
  const char* codec = video.alpha ? "ProRes 4444" : video.prores ? "ProRes 422" : "H.264";
  return std::string(codec) + " " + av_get_pix_fmt_name(format) + " needs " + (down > 1 ? "an even width and height" : "an even width") +
         ", got " + std::to_string(video.width) + "x" + std::to_string(video.height);
}

namespace {

class Mp4Sink final : public FrameSink {
 public:
  Mp4Sink(const std::filesystem::path& path, const VideoSettings& video, const DecodedAudio& audio)
      : final_(path), temp_(temporaryBeside(path)), video_(video), audio_(audio) {
    file_ = path.string();
    if (const std::string problem = frameSizeProblem(video); !problem.empty()) throw Error(Exit::Usage, file_ + ": " + problem);
    std::error_code ec;
    if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path(), ec);
    AVFormatContext* raw = nullptr;
    av::check(avformat_alloc_output_context2(&raw, nullptr, video.prores ? "mov" : "mp4", temp_.c_str()), "avformat_alloc_output_context2",
              file_, Exit::Software);
    out_.reset(raw);
    openVideo();
    openAudio();
    if (const int err = avio_open(&out_->pb, temp_.c_str(), AVIO_FLAG_WRITE); err < 0)
      throw Error(Exit::IoErr, file_ + ": cannot create its temporary beside it (" + av::errorText(err) + ")");
    opened_ = true;
    try {
      AVDictionary* opts = nullptr;
      av_dict_set(&opts, "movflags", "+faststart", 0);
      const int err = avformat_write_header(out_.get(), &opts);
      const bool leftover = av_dict_count(opts) > 0;  // an option the muxer did not take
      av_dict_free(&opts);
      av::check(err, "avformat_write_header", file_, Exit::IoErr);
      if (leftover) throw Error(Exit::Software, file_ + ": the mp4 muxer did not accept movflags=+faststart");
    } catch (...) {  // no destructor runs for a constructor that throws: a full disk left a 0-byte temporary
      out_.reset();
      std::filesystem::remove(temp_, ec);
      throw;
    }
  }

  ~Mp4Sink() override {
    if (!finished_) {
      out_.reset();
      std::error_code ec;
      if (opened_) std::filesystem::remove(temp_, ec);
    }
  }

  void write(uint32_t frame, std::span<const std::byte> pixels) override {
    // Audio up to the end of this video frame first, so packets arrive roughly interleaved.
    writeAudioUntil((frame + 1) / video_.fps);
    if (video_.alpha) {  // ProRes 4444's alpha is read as premultiplied in the encoded values
      premultiplied_.resize(pixels.size());
      convertCoverage(pixels, premultiplied_, AlphaConvention::PremultipliedEncoded);
      pixels = premultiplied_;
    }
    encodeVideo(encoder_->convert(pixels, frame));
    frames_ = frame + 1;
  }

  bool takesPlanes() const override { return !video_.prores; }
  void writePlanes(uint32_t frame, const Yuv420Frame& planes) override {
    writeAudioUntil((frame + 1) / video_.fps);
    encodeVideo(encoder_->fromPlanes(planes, frame));
    frames_ = frame + 1;
  }

  void finish() override {
    writeAudioUntil(1e30);
    if (audioCodec_) encodeAudio(nullptr);
    encodeVideo(nullptr);
    finishIntoPlace(out_.get(), temp_, final_, file_);
    finished_ = true;
  }

 private:
  void openVideo() {
    encoder_ = std::make_unique<VideoEncoder>(video_, file_, out_->oformat->flags & AVFMT_GLOBALHEADER);
    videoStream_ = avformat_new_stream(out_.get(), nullptr);
    AVCodecContext* c = encoder_->codec();
    av::check(avcodec_parameters_from_context(videoStream_->codecpar, c), "avcodec_parameters_from_context", file_, Exit::Software);
    videoStream_->time_base = c->time_base;
    videoStream_->avg_frame_rate = c->framerate;
    // The first frame's timecode: the mov/mp4 muxer writes it as a tmcd track, which NLEs conform to.
    av_dict_set(&videoStream_->metadata, "timecode", video_.start.text().c_str(), 0);
  }

  void openAudio() {
    if (audio_.mux.empty()) return;
    // AAC in MP4; 16-bit PCM beside ProRes, as editorial masters carry it.
    const AVCodec* codec = avcodec_find_encoder(video_.prores ? AV_CODEC_ID_PCM_S16LE : AV_CODEC_ID_AAC);
    if (!codec) throw Error(Exit::Unavailable, "no audio encoder for this container in this FFmpeg build");
    audioStream_ = avformat_new_stream(out_.get(), nullptr);
    audioCodec_.reset(avcodec_alloc_context3(codec));
    AVCodecContext* c = audioCodec_.get();
    c->sample_fmt = video_.prores ? AV_SAMPLE_FMT_S16 : AV_SAMPLE_FMT_FLTP;
    c->sample_rate = audio_.muxRate;
    av_channel_layout_default(&c->ch_layout, audio_.muxChannels);
    c->bit_rate = 96000 * audio_.muxChannels;
    c->time_base = AVRational{1, audio_.muxRate};
    if (out_->oformat->flags & AVFMT_GLOBALHEADER) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    av::check(avcodec_open2(c, codec, nullptr), "avcodec_open2(audio)", file_, Exit::Software);
    av::check(avcodec_parameters_from_context(audioStream_->codecpar, c), "avcodec_parameters_from_context", file_, Exit::Software);
    audioStream_->time_base = c->time_base;
    samples_.reset(av_frame_alloc());
    samples_->format = c->sample_fmt;
    samples_->sample_rate = c->sample_rate;
    av_channel_layout_copy(&samples_->ch_layout, &c->ch_layout);
    samples_->nb_samples = c->frame_size > 0 ? c->frame_size : 1024;
    av::check(av_frame_get_buffer(samples_.get(), 0), "av_frame_get_buffer", file_, Exit::Software);
  }

  void writeAudioUntil(double seconds) {
    if (!audioCodec_) return;
    const size_t channels = size_t(audio_.muxChannels);
    const size_t total = audio_.mux.size() / channels;
    const size_t until = std::min(total, static_cast<size_t>(std::max(0.0, seconds) * audio_.muxRate));
    while (audioPos_ < until || (seconds > 1e29 && audioPos_ < total)) {
      const size_t n = std::min<size_t>(size_t(samples_->nb_samples), total - audioPos_);
      av::check(av_frame_make_writable(samples_.get()), "av_frame_make_writable", file_, Exit::Software);
      if (samples_->format == AV_SAMPLE_FMT_S16) {  // interleaved
        auto* dst = reinterpret_cast<int16_t*>(samples_->data[0]);
        for (size_t i = 0; i < n * channels; ++i)
          dst[i] = int16_t(std::lround(std::clamp(audio_.mux[audioPos_ * channels + i], -1.0f, 1.0f) * 32767.0f));
      } else {
        for (size_t ch = 0; ch < channels; ++ch) {
          auto* dst = reinterpret_cast<float*>(samples_->data[ch]);
          for (size_t i = 0; i < n; ++i) dst[i] = audio_.mux[(audioPos_ + i) * channels + ch];
        }
      }
      samples_->nb_samples = static_cast<int>(n);
      samples_->pts = static_cast<int64_t>(audioPos_);
      encodeAudio(samples_.get());
      audioPos_ += n;
    }
  }

  void encodeAudio(const AVFrame* frame) {
    encodeFrame(audioCodec_.get(), packet_.get(), frame, file_, [&](AVPacket* p) { writePacket(p, audioCodec_.get(), audioStream_); });
  }
  void encodeVideo(const AVFrame* picture) {
    encoder_->encode(picture, [&](AVPacket* p) { writePacket(p, encoder_->codec(), videoStream_); });
  }

  void writePacket(AVPacket* packet, AVCodecContext* codec, AVStream* stream) {
    av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
    packet->stream_index = stream->index;
    av::check(av_interleaved_write_frame(out_.get(), packet), "av_interleaved_write_frame", file_, Exit::IoErr);
  }

  std::filesystem::path final_, temp_;
  std::string file_;
  VideoSettings video_;
  const DecodedAudio& audio_;
  av::OutputPtr out_;
  AVStream* videoStream_ = nullptr;
  AVStream* audioStream_ = nullptr;
  std::unique_ptr<VideoEncoder> encoder_;
  av::CodecPtr audioCodec_;
  av::FramePtr samples_;
  av::PacketPtr packet_{av_packet_alloc()};
  std::vector<std::byte> premultiplied_;
  size_t audioPos_ = 0;
  uint32_t frames_ = 0;
  bool opened_ = false;
  bool finished_ = false;
};

}  // namespace

VideoEncoder::VideoEncoder(const VideoSettings& video, const std::string& file, bool globalHeader) : video_(video), file_(file) {
  const char* encoder = video_.prores ? "prores_ks" : "libx264";
  const AVCodec* codec = avcodec_find_encoder_by_name(encoder);
  if (!codec) throw Error(Exit::Unavailable, std::string(encoder) + " is not available in this FFmpeg build");
  if (video_.alpha && !video_.prores) throw Error(Exit::Usage, file + ": MP4 (H.264) cannot carry alpha; use .mov (ProRes 4444), an EXR or a PNG sequence");
  const AVPixelFormat format = pixelFormatFor(video_);
  codec_.reset(avcodec_alloc_context3(codec));
  AVCodecContext* c = codec_.get();
  const FrameRate exact = frameRateOf(video_.fps);  // 29.97 is 30000/1001, as editorial conforms it
  const AVRational rate{int(exact.num), int(exact.den)};
  c->width = static_cast<int>(video_.width);
  c->height = static_cast<int>(video_.height);
  c->framerate = rate;
  c->time_base = av_inv_q(rate);
  c->pix_fmt = format;
  c->gop_size = static_cast<int>(std::lround(video_.fps * 2));  // a keyframe every 2 s for scrubbing in review
  c->color_primaries = AVCOL_PRI_BT709;
  c->color_trc = AVCOL_TRC_BT709;
  c->colorspace = AVCOL_SPC_BT709;
  c->color_range = AVCOL_RANGE_MPEG;
  if (globalHeader) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  if (video_.prores) {
    // ProRes 422, what editorial expects; 4444 with its alpha channel for compositing.
    av_opt_set(c->priv_data, "profile", video_.alpha ? "4444" : "standard", 0);
    av_opt_set(c->priv_data, "vendor", "apl0", 0);       // the vendor tag players and NLEs know
    // Slices are coded independently, so slice threads give the same bytes on any core count.
    c->thread_type = FF_THREAD_SLICE;
    c->thread_count = 0;
  } else {
    av_opt_set(c->priv_data, "preset", video_.preset.c_str(), 0);
    av_opt_set_int(c->priv_data, "crf", video_.crf, 0);
    // x264's bitstream depends on its frame-thread count, and libavcodec's libx264 defaults to
    // "auto" (1.5 x the cores this process may run on): the same job gave other bytes on another
    // machine, under `taskset`, or in a CPU-limited container. A fixed count gives the same bytes
    // everywhere (x264 is deterministic for a given count, and its SIMD paths are bit-exact).
    c->thread_count = kX264Threads;
    // x264's macroblock-tree rate control reads memory it did not write: the same frames encoded
    // after other encodes in one process came out in other bytes, at small sizes (96x54, 160x90,
    // 192x108; a scene's cameras baked together against each alone). mbtree off (rc-lookahead and
    // frame threads kept) gives the same bytes whatever the process encoded before, at the same
    // speed; at CRF 18 the files are about twice the size (the JFK line at 720p: 0.70 -> 1.51 MB),
    // the frames no longer starved of bits where nothing references them.
    av_opt_set(c->priv_data, "x264-params", "mbtree=0", 0);
  }
  av::check(avcodec_open2(c, codec, nullptr), (std::string("avcodec_open2(") + encoder + ")").c_str(), file_, Exit::Software);
  picture_.reset(av_frame_alloc());
  picture_->format = c->pix_fmt;
  picture_->width = c->width;
  picture_->height = c->height;
  av::check(av_frame_get_buffer(picture_.get(), 0), "av_frame_get_buffer", file_, Exit::Software);
  // prores_ks writes each frame header's colour from the frame, not from the codec context (2/2/2,
  // unspecified, otherwise): every picture says BT.709 limited range, as the container does.
  picture_->color_primaries = c->color_primaries;
  picture_->color_trc = c->color_trc;
  picture_->colorspace = c->colorspace;
  picture_->color_range = c->color_range;
  // The renderer's pixels are full-range sRGB; BT.709 limited-range Y'CbCr is what players expect.
  sws_.reset(sws_getContext(c->width, c->height, AV_PIX_FMT_RGBA, c->width, c->height, format, SWS_BILINEAR | SWS_ACCURATE_RND,
                            nullptr, nullptr, nullptr));
  if (!sws_) throw Error(Exit::Software, "sws_getContext failed");
  sws_setColorspaceDetails(sws_.get(), sws_getCoefficients(SWS_CS_ITU709), 1, sws_getCoefficients(SWS_CS_ITU709), 0, 0, 1 << 16,
                           1 << 16);
}

const AVFrame* VideoEncoder::convert(std::span<const std::byte> rgba, int64_t frame) {
  av::check(av_frame_make_writable(picture_.get()), "av_frame_make_writable", file_, Exit::Software);
  const uint8_t* src[1] = {reinterpret_cast<const uint8_t*>(rgba.data())};
  const int srcStride[1] = {static_cast<int>(video_.width * 4)};
  sws_scale(sws_.get(), src, srcStride, 0, static_cast<int>(video_.height), picture_->data, picture_->linesize);
  picture_->pts = frame;
  return picture_.get();
}

const AVFrame* VideoEncoder::fromPlanes(const Yuv420Frame& planes, int64_t frame) {
  if (video_.prores) throw std::logic_error("ProRes takes RGBA frames, not 4:2:0 planes");
  av::check(av_frame_make_writable(picture_.get()), "av_frame_make_writable", file_, Exit::Software);
  const uint32_t cw = (video_.width + 1) / 2, ch = (video_.height + 1) / 2;
  auto copy = [&](int plane, const std::byte* src, uint32_t stride, uint32_t across, uint32_t down) {
    for (uint32_t y = 0; y < down; ++y)
      std::memcpy(picture_->data[plane] + size_t(y) * size_t(picture_->linesize[plane]), src + size_t(y) * stride, across);
  };
  copy(0, planes.y, planes.yStride, video_.width, video_.height);
  copy(1, planes.cb, planes.cStride, cw, ch);
  copy(2, planes.cr, planes.cStride, cw, ch);
  picture_->pts = frame;
  return picture_.get();
}

void finishIntoPlace(AVFormatContext* out, const std::filesystem::path& temp, const std::filesystem::path& path, const std::string& file) {
  av::check(av_write_trailer(out), "av_write_trailer", file, Exit::IoErr);
  av::check(avio_closep(&out->pb), "avio_closep", file, Exit::IoErr);
  syncPath(temp);
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) throw Error(Exit::IoErr, file + ": cannot move the finished file into place (" + ec.message() + ")");
  syncPath(path.parent_path());
}

void encodeFrame(AVCodecContext* codec, AVPacket* scratch, const AVFrame* frame, const std::string& file,
                 const std::function<void(AVPacket*)>& packet) {
  av::check(avcodec_send_frame(codec, frame), "avcodec_send_frame", file, Exit::Software);
  while (true) {
    const int err = avcodec_receive_packet(codec, scratch);
    if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
    av::check(err, "avcodec_receive_packet", file, Exit::Software);
    packet(scratch);
  }
}

std::vector<uint8_t> encodePng(const uint8_t* rgba, uint32_t width, uint32_t height, const std::string& what) {
  const AVCodec* codec = avcodec_find_encoder(AV_CODEC_ID_PNG);
  if (!codec) throw Error(Exit::Unavailable, "no PNG encoder in this FFmpeg build");
  const size_t pixels = size_t(width) * height;
  bool opaque = true;
  for (size_t i = 0; i < pixels && opaque; ++i) opaque = rgba[i * 4 + 3] == 255;
  av::CodecPtr context(avcodec_alloc_context3(codec));
  AVCodecContext* c = context.get();
  c->width = int(width);
  c->height = int(height);
  c->pix_fmt = opaque ? AV_PIX_FMT_RGB24 : AV_PIX_FMT_RGBA;
  c->time_base = AVRational{1, 1};
  c->flags |= AV_CODEC_FLAG_BITEXACT;
  av::check(avcodec_open2(c, codec, nullptr), "avcodec_open2(png)", what, Exit::Software);
  av::FramePtr frame(av_frame_alloc());
  frame->format = c->pix_fmt;
  frame->width = c->width;
  frame->height = c->height;
  av::check(av_frame_get_buffer(frame.get(), 0), "av_frame_get_buffer", what, Exit::Software);
  const size_t channels = opaque ? 3 : 4;
  for (uint32_t y = 0; y < height; ++y) {
    uint8_t* row = frame->data[0] + size_t(y) * size_t(frame->linesize[0]);
    const uint8_t* src = rgba + size_t(y) * width * 4;
    for (uint32_t x = 0; x < width; ++x)
      for (size_t ch = 0; ch < channels; ++ch) row[x * channels + ch] = src[x * 4 + ch];
  }
  frame->pts = 0;
  std::vector<uint8_t> png;
  av::PacketPtr packet(av_packet_alloc());
  const auto take = [&](AVPacket* p) { png.insert(png.end(), p->data, p->data + p->size); };
  encodeFrame(c, packet.get(), frame.get(), what, take);
  encodeFrame(c, packet.get(), nullptr, what, take);
  if (png.empty()) throw Error(Exit::Software, what + ": the PNG encoder gave no picture");
  return png;
}

void VideoEncoder::encode(const AVFrame* picture, const std::function<void(AVPacket*)>& packet) {
  encodeFrame(codec_.get(), packet_.get(), picture, file_, packet);
}

std::unique_ptr<FrameSink> openMp4(const std::filesystem::path& path, const VideoSettings& video, const DecodedAudio& audio) {
  return std::make_unique<Mp4Sink>(path, video, audio);
}

}  // namespace prosody::jobs
