#include "jobs/media/audio_decode.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <fstream>
#include <cstring>
#include <cmath>

extern "C" {
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
}

#include "jobs/base/files.h"
#include "jobs/base/inputs.h"
#include "jobs/base/stop.h"
#include "jobs/media/av_util.h"

namespace prosody::jobs {
namespace {

// Converts decoded frames to one output format; created from the first frame, because a decoder
// only knows its real sample format and layout once it has decoded something.
struct Converter {
  av::SwrPtr swr;
  AVChannelLayout outLayout{};
  AVChannelLayout inLayout{};
  int inFormat = -1, inRate = 0;
  int outRate = 0;
  std::vector<float>* out = nullptr;

  ~Converter() {
    av_channel_layout_uninit(&inLayout);
    av_channel_layout_uninit(&outLayout);
  }

  // Chained Ogg, HE-AAC and some streams change format mid-file: flush and start again.
  bool changed(const AVFrame* f) const {
    return f->format != inFormat || f->sample_rate != inRate || av_channel_layout_compare(&f->ch_layout, &inLayout) != 0;
  }

  void init(const AVFrame* frame, const std::string& file) {
    av_channel_layout_uninit(&inLayout);
    av_channel_layout_copy(&inLayout, &frame->ch_layout);
    inFormat = frame->format;
    inRate = frame->sample_rate;
    AVChannelLayout layout{};
    if (frame->ch_layout.order == AV_CHANNEL_ORDER_UNSPEC || av_channel_layout_check(&frame->ch_layout) == 0)
      av_channel_layout_default(&layout, std::max(frame->ch_layout.nb_channels, 1));
    else
      av_channel_layout_copy(&layout, &frame->ch_layout);
    SwrContext* raw = nullptr;
    const int err = swr_alloc_set_opts2(&raw, &outLayout, AV_SAMPLE_FMT_FLT, outRate, &layout,
                                        static_cast<AVSampleFormat>(frame->format), frame->sample_rate, 0, nullptr);
    av_channel_layout_uninit(&layout);
    swr.reset(raw);
    av::check(err, "swr_alloc_set_opts2", file, Exit::DataErr);
    // Downmix to mono as Web Audio does, 0.5 (L + R), not libswresample's float default of
    // 0.707 (L + R), which is 3 dB hotter and can exceed full scale.
    av_opt_set_double(swr.get(), "rematrix_maxval", 1.0, 0);
    av::check(swr_init(swr.get()), "swr_init", file, Exit::DataErr);
  }

  void convert(const AVFrame* frame, const std::string& file) {
    if (frame && swr && changed(frame)) convert(nullptr, file);
    if (frame && (!swr || changed(frame))) init(frame, file);
    const int channels = outLayout.nb_channels;
    const int capacity = swr_get_out_samples(swr.get(), frame ? frame->nb_samples : 0);
    if (capacity <= 0) return;
    const size_t start = out->size();
    out->resize(start + size_t(capacity) * size_t(channels));
    auto* dst = reinterpret_cast<uint8_t*>(out->data() + start);
    const int got = swr_convert(swr.get(), &dst, capacity, frame ? const_cast<const uint8_t**>(frame->extended_data) : nullptr,
                                frame ? frame->nb_samples : 0);
    av::check(got, "swr_convert", file, Exit::DataErr);
    out->resize(start + size_t(got) * size_t(channels));
  }
};

// The length a RIFF/WAVE file's header promises: its data chunk's size over the fmt chunk's byte
// rate. libav reads a cut-short WAV to its end and reports the length it found, so a copy that lost
// its tail would otherwise render short without a word. nullopt for other files, streamed WAVs
// (size 0 or 0xFFFFFFFF) and RF64.
std::optional<double> wavDeclaredSeconds(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[12];
  if (!in.read(reinterpret_cast<char*>(header), 12) || std::memcmp(header, "RIFF", 4) != 0 || std::memcmp(header + 8, "WAVE", 4) != 0)
    return std::nullopt;
  auto u32 = [](const unsigned char* b) { return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24; };
  uint32_t byteRate = 0;
  for (int chunks = 0; chunks < 64; ++chunks) {
    unsigned char chunk[8];
    if (!in.read(reinterpret_cast<char*>(chunk), 8)) return std::nullopt;
    const uint32_t size = u32(chunk + 4);
    if (std::memcmp(chunk, "fmt ", 4) == 0 && size >= 16) {
      unsigned char fmt[16];
      if (!in.read(reinterpret_cast<char*>(fmt), 16)) return std::nullopt;
      byteRate = u32(fmt + 8);
      in.seekg(std::streamoff(size - 16 + (size & 1)), std::ios::cur);
    } else if (std::memcmp(chunk, "data", 4) == 0) {
      if (byteRate == 0 || size == 0 || size == 0xFFFFFFFFu) return std::nullopt;
      return double(size) / double(byteRate);
    } else {
      in.seekg(std::streamoff(size + (size & 1)), std::ios::cur);
    }
  }
  return std::nullopt;
}

// The file opened by libavformat with its streams probed; NoInput or DataErr naming the file.
av::InputPtr openMedia(const std::string& file) {
  AVFormatContext* rawInput = nullptr;
  const int openErr = avformat_open_input(&rawInput, file.c_str(), nullptr, nullptr);
  if (openErr == AVERROR(ENOENT) || openErr == AVERROR(EACCES)) throw Error(Exit::NoInput, file + ": " + av::errorText(openErr));
  if (openErr < 0) throw Error(Exit::DataErr, file + ": not a media file ffmpeg can read (" + av::errorText(openErr) + ")");
  av::InputPtr input(rawInput);
  av::check(avformat_find_stream_info(input.get(), nullptr), "avformat_find_stream_info", file, Exit::DataErr);
  return input;
}

}  // namespace

int audioChannelsOf(const std::filesystem::path& path) {
  const std::string file = path.string();
  requireRegularFile(path, "media file");
  const av::InputPtr input = openMedia(file);
  const int stream = av_find_best_stream(input.get(), AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
  return stream < 0 ? 0 : input->streams[stream]->codecpar->ch_layout.nb_channels;
}

DecodedAudio decodeAudio(const std::filesystem::path& path, int analysisRate, double maxSeconds) {
  const std::string file = path.string();
  std::error_code ec;
  requireRegularFile(path, "audio file");  // a FIFO with no writer would block avformat_open_input forever
  if (std::filesystem::file_size(path, ec) == 0) throw Error(Exit::DataErr, file + ": the file is empty, expected audio");

  const av::InputPtr input = openMedia(file);

  const AVCodec* codec = nullptr;
  const int stream = av_find_best_stream(input.get(), AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
  if (stream < 0 || !codec) throw Error(Exit::DataErr, file + ": has no audio stream ffmpeg can decode");
  av::CodecPtr decoder(avcodec_alloc_context3(codec));
  av::check(avcodec_parameters_to_context(decoder.get(), input->streams[stream]->codecpar), "avcodec_parameters_to_context", file, Exit::DataErr);
  decoder->pkt_timebase = input->streams[stream]->time_base;
  av::check(avcodec_open2(decoder.get(), codec, nullptr), "avcodec_open2", file, Exit::DataErr);

  // A header can claim any rate; resampling from a corrupt one (a gigahertz, one hertz) takes
  // minutes or means nothing. Real recordings lie between telephone narrowband and 768 kHz.
  if (decoder->sample_rate < 1000 || decoder->sample_rate > 768000)
    throw Error(Exit::DataErr, file + ": audio sample rate " + std::to_string(decoder->sample_rate) + " Hz: expected 1000..768000");
  DecodedAudio result;
  result.createdUnix = sourceDateEpoch(path);
  result.sampleRate = analysisRate;
  result.sourceChannels = decoder->ch_layout.nb_channels;
  result.sourceRate = decoder->sample_rate;
  result.muxChannels = std::clamp(decoder->ch_layout.nb_channels, 1, 2);
  result.pcm16Mono = decoder->codec_id == AV_CODEC_ID_PCM_S16LE && decoder->ch_layout.nb_channels == 1 && decoder->sample_rate == analysisRate;

  Converter mono, mux;
  av_channel_layout_default(&mono.outLayout, 1);
  mono.outRate = analysisRate;
  mono.out = &result.mono;
  av_channel_layout_default(&mux.outLayout, result.muxChannels);
  mux.outRate = result.muxRate;
  mux.out = &result.mux;

  av::PacketPtr packet(av_packet_alloc());
  av::FramePtr frame(av_frame_alloc());
  int badPackets = 0, goodFrames = 0;
  auto drain = [&]() {
    while (true) {
      const int err = avcodec_receive_frame(decoder.get(), frame.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      if (err < 0) {  // a corrupt frame: skip it, as ffmpeg does, and keep the rest of the line
        ++badPackets;
        return;
      }
      ++goodFrames;
      mono.convert(frame.get(), file);
      mux.convert(frame.get(), file);
      av_frame_unref(frame.get());
    }
  };
  const size_t limit = maxSeconds > 0 ? static_cast<size_t>(maxSeconds * analysisRate) : SIZE_MAX;
  while (result.mono.size() < limit) {
    throwIfStopped(file);  // SIGINT/SIGTERM: a 2-hour file stops within a packet
    const int err = av_read_frame(input.get(), packet.get());
    if (err == AVERROR_EOF) break;
    if (err < 0) {
      if (goodFrames == 0) throw Error(Exit::DataErr, file + ": unreadable audio data (" + av::errorText(err) + ")");
      break;  // a truncated file: keep what decoded
    }
    if (packet->stream_index == stream) {
      int sent = avcodec_send_packet(decoder.get(), packet.get());
      if (sent == AVERROR(EAGAIN)) {  // the decoder is full: take frames out, then resend
        drain();
        sent = avcodec_send_packet(decoder.get(), packet.get());
      }
      if (sent < 0) ++badPackets;  // corrupt packet: skip it, as ffmpeg does
      drain();
    }
    av_packet_unref(packet.get());
  }
  avcodec_send_packet(decoder.get(), nullptr);
  drain();
  if (mono.swr) mono.convert(nullptr, file);
  if (mux.swr) mux.convert(nullptr, file);

  if (result.mono.empty())
    throw Error(Exit::DataErr, file + ": no decodable audio samples" +
                                   (badPackets ? " (" + std::to_string(badPackets) + " corrupt packets)" : std::string()));
  // Float sources (pcm_f32/f64, some decoders' output) can hold overs past full scale and, when
  // corrupt, NaN or infinity, which would poison every feature after them: a non-finite sample is
  // silence, like a corrupt frame, and both signals are clipped to full scale as a DAC would.
  for (std::vector<float>* signal : {&result.mono, &result.mux})
    for (float& x : *signal) x = std::isfinite(x) ? std::clamp(x, -1.0f, 1.0f) : 0.0f;
  if (maxSeconds <= 0.0)
    if (const std::optional<double> declared = wavDeclaredSeconds(path); declared && *declared - result.seconds() > std::max(0.1, 0.02 * *declared)) {
      char note[256];
      std::snprintf(note, sizeof note, "%s: its header says %.2f s of audio, the file holds %.2f s (cut short?); the line is %.2f s long",
                    file.c_str(), *declared, result.seconds(), result.seconds());
      result.warnings.push_back(note);
    }
  if (result.mono.size() > limit) {
    result.mono.resize(limit);
    result.mux.resize(std::min(result.mux.size(), static_cast<size_t>(maxSeconds * result.muxRate) * size_t(result.muxChannels)));
  }
  return result;
}

void toWebAudioPcm16(DecodedAudio& audio) {
  if (!audio.pcm16Mono) return;
  const float positive = 1.0f / 32767.0f;
  for (float& x : audio.mono)
    if (x > 0.0f) x = static_cast<float>(std::lround(double(x) * 32768.0)) * positive;
}

}  // namespace prosody::jobs
