// The sound beside an image sequence: a Broadcast WAV (libav's wav muxer with its bext chunk) of
// 48 kHz 24-bit PCM, exactly as long as the frames, whose time reference places it at the
// sequence's start timecode, so Resolve, Premiere and Avid line it up with the frames.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "jobs/base/files.h"
#include "jobs/media/av_util.h"
#include "jobs/media/output.h"
#include "jobs/media/video_encoder.h"

namespace prosody::jobs {

std::filesystem::path sidecarWavPath(const OutputTarget& target) {
  const std::string name = target.path.filename().string();
  std::string stem = name.substr(0, name.find('%'));
  while (!stem.empty() && (stem.back() == '.' || stem.back() == '_' || stem.back() == '-' || stem.back() == ' ')) stem.pop_back();
  const std::filesystem::path dir = target.path.parent_path();
  if (stem.empty()) {
    std::error_code ec;
    const std::filesystem::path folder = std::filesystem::absolute(dir.empty() ? "." : dir, ec).lexically_normal();
    stem = folder.filename().string();
    if (stem.empty() || stem == ".") stem = folder.parent_path().filename().string();  // "." normalises to "<cwd>/", with no file name
    if (stem.empty()) stem = "audio";
  }
  return dir / (stem + ".wav");
}

void writeSidecarWav(const std::filesystem::path& path, const DecodedAudio& audio, uint32_t frames, double fps, const Timecode& start) {
  constexpr int kRate = 48000;
  const std::string file = path.string();
  if (audio.muxRate != kRate) throw Error(Exit::Software, file + ": the sidecar expects 48 kHz audio, got " + std::to_string(audio.muxRate));
  const int channels = std::max(1, audio.muxChannels);
  const size_t length = size_t(std::llround(double(frames) / fps * kRate));  // the sequence's length, to the sample
  const std::filesystem::path temp = temporaryBeside(path);

  AVFormatContext* raw = nullptr;
  av::check(avformat_alloc_output_context2(&raw, nullptr, "wav", temp.c_str()), "avformat_alloc_output_context2", file, Exit::Software);
  av::OutputPtr out(raw);
  out->flags |= AVFMT_FLAG_BITEXACT;  // no encoder-version tag: the same sound gives the same bytes
  const AVCodec* codec = avcodec_find_encoder(AV_CODEC_ID_PCM_S24LE);
  if (!codec) throw Error(Exit::Unavailable, "no 24-bit PCM encoder in this FFmpeg build");
  av::CodecPtr encoder(avcodec_alloc_context3(codec));
  AVCodecContext* c = encoder.get();
  c->sample_fmt = AV_SAMPLE_FMT_S32;  // pcm_s24le takes the top 24 bits of 32
  c->sample_rate = kRate;
  av_channel_layout_default(&c->ch_layout, channels);
  c->time_base = AVRational{1, kRate};
  av::check(avcodec_open2(c, codec, nullptr), "avcodec_open2(pcm_s24le)", file, Exit::Software);
  AVStream* stream = avformat_new_stream(out.get(), nullptr);
  av::check(avcodec_parameters_from_context(stream->codecpar, c), "avcodec_parameters_from_context", file, Exit::Software);
  stream->time_base = c->time_base;
  // Broadcast WAV: the time reference is the first sample's count since midnight.
  const FrameRate rate = start.rate;
  const auto reference = static_cast<long long>(std::llround(double(start.frame) * kRate * double(rate.den) / double(rate.num)));
  av_dict_set(&out->metadata, "time_reference", std::to_string(reference).c_str(), 0);
  av_dict_set(&out->metadata, "description", ("Prosody line audio, starting at " + start.text() + ", " + rate.text() + " fps").c_str(), 0);
  av_dict_set(&out->metadata, "originator", "Prosody 0.1.0", 0);

  if (const int err = avio_open(&out->pb, temp.c_str(), AVIO_FLAG_WRITE); err < 0)
    throw Error(Exit::IoErr, file + ": cannot create its temporary beside it (" + av::errorText(err) + ")");
  struct Cleanup {
    const std::filesystem::path& temp;
    bool keep = false;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) std::filesystem::remove(temp, ec);
    }
  } cleanup{temp};
  AVDictionary* opts = nullptr;
  av_dict_set(&opts, "write_bext", "1", 0);
  const int headerErr = avformat_write_header(out.get(), &opts);
  av_dict_free(&opts);
  av::check(headerErr, "avformat_write_header", file, Exit::IoErr);

  av::FramePtr block(av_frame_alloc());
  block->format = c->sample_fmt;
  block->sample_rate = kRate;
  av_channel_layout_copy(&block->ch_layout, &c->ch_layout);
  block->nb_samples = 4800;
  av::check(av_frame_get_buffer(block.get(), 0), "av_frame_get_buffer", file, Exit::Software);
  av::PacketPtr packet(av_packet_alloc());
  const size_t have = audio.mux.size() / size_t(channels);
  const auto send = [&](const AVFrame* f) {
    encodeFrame(c, packet.get(), f, file, [&](AVPacket* p) {
      av_packet_rescale_ts(p, c->time_base, stream->time_base);
      p->stream_index = stream->index;
      av::check(av_interleaved_write_frame(out.get(), p), "av_interleaved_write_frame", file, Exit::IoErr);
    });
  };
  for (size_t at = 0; at < length;) {
    const size_t n = std::min<size_t>(4800, length - at);
    av::check(av_frame_make_writable(block.get()), "av_frame_make_writable", file, Exit::Software);
    auto* dst = reinterpret_cast<int32_t*>(block->data[0]);  // interleaved
    for (size_t i = 0; i < n; ++i)
      for (int ch = 0; ch < channels; ++ch) {
        const float x = at + i < have ? audio.mux[(at + i) * size_t(channels) + size_t(ch)] : 0.0f;  // silence past the sound
        dst[i * size_t(channels) + size_t(ch)] = int32_t(std::lround(std::clamp(x, -1.0f, 1.0f) * 8388607.0f)) * 256;
      }
    block->nb_samples = int(n);
    block->pts = int64_t(at);
    send(block.get());
    at += n;
  }
  send(nullptr);
  finishIntoPlace(out.get(), temp, path, file);
  cleanup.keep = true;
}

void writeWav(const std::string& path, const std::vector<float>& samples, int sampleRate) {
  std::vector<uint8_t> bytes(44 + samples.size() * 2);
  auto put32 = [&](size_t at, uint32_t v) { for (int i = 0; i < 4; ++i) bytes[at + size_t(i)] = uint8_t(v >> (8 * i)); };
  auto put16 = [&](size_t at, uint16_t v) { bytes[at] = uint8_t(v); bytes[at + 1] = uint8_t(v >> 8); };
  std::memcpy(bytes.data(), "RIFF", 4);
  put32(4, uint32_t(36 + samples.size() * 2));
  std::memcpy(bytes.data() + 8, "WAVEfmt ", 8);
  put32(16, 16);
  put16(20, 1);  // PCM
  put16(22, 1);  // mono
  put32(24, uint32_t(sampleRate));
  put32(28, uint32_t(sampleRate * 2));
  put16(32, 2);
  put16(34, 16);
  std::memcpy(bytes.data() + 36, "data", 4);
  put32(40, uint32_t(samples.size() * 2));
  for (size_t i = 0; i < samples.size(); ++i)
    put16(44 + 2 * i, static_cast<uint16_t>(static_cast<int16_t>(std::lround(std::clamp(samples[i], -1.0f, 1.0f) * 32767.0f))));
  writeFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace prosody::jobs
