// The sound beside an image sequence: a Broadcast WAV (EBU Tech 3285: plain PCM and a bext chunk)
// of 48 kHz 24-bit PCM, exactly as long as the frames, whose time reference places it at the
// sequence's start timecode, so Resolve, Premiere and Avid line it up with the frames.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "jobs/base/files.h"
#include "jobs/base/error.h"
#include "jobs/media/output.h"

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

namespace {

// A RIFF/WAVE file of integer PCM as EBU Tech 3285 defines the Broadcast WAV: a plain
// WAVE_FORMAT_PCM fmt chunk (libav's wav muxer writes WAVE_FORMAT_EXTENSIBLE above 16 bits, which
// some BWF readers refuse for mono and stereo), then the bext chunk where there is one, then data.
class WavBuilder {
 public:
  WavBuilder(int channels, int rate, int bits, size_t frames, const std::string& file)
      : channels_(channels), bytesPerSample_(bits / 8), frames_(frames) {
    const uint64_t dataBytes = uint64_t(frames) * uint64_t(channels) * uint64_t(bytesPerSample_);
    if (dataBytes > 0xFFFFFFFFull - 1024)
      throw Error(Exit::DataErr, file + ": " + std::to_string(frames / size_t(rate)) + " s of sound is more than a WAV's 4 GiB can hold");
    dataBytes_ = uint32_t(dataBytes);
    append("RIFF");
    put32(0);  // the RIFF size, once the chunks are known
    append("WAVE");
    append("fmt ");
    put32(16);
    put16(1);  // WAVE_FORMAT_PCM
    put16(uint16_t(channels));
    put32(uint32_t(rate));
    put32(uint32_t(rate * channels * bytesPerSample_));  // byte rate
    put16(uint16_t(channels * bytesPerSample_));         // block align
    put16(uint16_t(bits));
  }

  // EBU Tech 3285 version 1: the fixed fields (text NUL-padded to their widths), no UMID, then the
  // coding history, CR LF ended.
  void bext(const std::string& description, const std::string& originator, const std::string& reference, const std::string& date,
            const std::string& time, uint64_t timeReference, const std::string& codingHistory) {
    const size_t history = codingHistory.size() + (codingHistory.size() & 1);
    append("bext");
    put32(uint32_t(602 + history));
    text(description, 256);
    text(originator, 32);
    text(reference, 32);
    text(date, 10);
    text(time, 8);
    put32(uint32_t(timeReference));
    put32(uint32_t(timeReference >> 32));
    put16(1);                        // version
    bytes_.resize(bytes_.size() + 64 + 190);  // UMID (none) and the reserved bytes, zero
    text(codingHistory, history);
  }

  // The data chunk: `sample` gives each of the constructor's frames' samples, as a signed value of `bits`.
  void data(const std::function<int32_t(size_t frame, int channel)>& sample) {
    append("data");
    put32(dataBytes_);
    const size_t at = bytes_.size();
    bytes_.resize(at + dataBytes_);
    uint8_t* out = bytes_.data() + at;
    for (size_t f = 0; f < frames_; ++f)
      for (int ch = 0; ch < channels_; ++ch) {
        const auto v = uint32_t(sample(f, ch));
        for (int b = 0; b < bytesPerSample_; ++b) *out++ = uint8_t(v >> (8 * b));
      }
    const auto riff = uint32_t(bytes_.size() - 8);
    for (int b = 0; b < 4; ++b) bytes_[4 + size_t(b)] = uint8_t(riff >> (8 * b));
  }

  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  void append(const char* fourcc) { putLittle(uint32_t(uint8_t(fourcc[0]) | uint8_t(fourcc[1]) << 8 | uint8_t(fourcc[2]) << 16 | uint32_t(uint8_t(fourcc[3])) << 24), 4); }
  void put16(uint16_t v) { putLittle(v, 2); }
  void put32(uint32_t v) { putLittle(v, 4); }
  void putLittle(uint32_t v, int n) {
    for (int b = 0; b < n; ++b) bytes_.push_back(uint8_t(v >> (8 * b)));
  }
  void text(const std::string& s, size_t width) {
    const size_t at = bytes_.size();
    bytes_.resize(at + width, 0);
    std::memcpy(bytes_.data() + at, s.data(), std::min(width, s.size()));
  }

  int channels_, bytesPerSample_;
  size_t frames_;
  uint32_t dataBytes_ = 0;
  std::vector<uint8_t> bytes_;
};

int32_t quantise(float x, float fullScale) { return int32_t(std::lround(std::clamp(x, -1.0f, 1.0f) * fullScale)); }

}  // namespace

void writeSidecarWav(const std::filesystem::path& path, const DecodedAudio& audio, uint32_t frames, double fps, const Timecode& start,
                     const std::string& lineId) {
  constexpr int kRate = 48000;
  const std::string file = path.string();
  if (audio.muxRate != kRate) throw Error(Exit::Software, file + ": the sidecar expects 48 kHz audio, got " + std::to_string(audio.muxRate));
  const int channels = std::max(1, audio.muxChannels);
  const size_t length = size_t(std::llround(double(frames) / fps * kRate));  // the sequence's length, to the sample
  const size_t have = audio.mux.size() / size_t(channels);
  // Broadcast WAV: the time reference is the first sample's count since midnight; the origination
  // date and time are the source sound's (sourceDateEpoch), never the wall clock.
  const FrameRate rate = start.rate;
  const auto reference = static_cast<uint64_t>(std::llround(double(start.frame) * kRate * double(rate.den) / double(rate.num)));
  const std::string stamp = utcStamp(audio.createdUnix, '-', ':');  // "YYYY-MM-DD HH:MM:SS"
  const std::string history = std::string("A=PCM,F=48000,W=24,M=") + (channels == 1 ? "mono" : "stereo") + ",T=Prosody 0.1.0\r\n";
  WavBuilder wav(channels, kRate, 24, length, file);
  wav.bext("Prosody line audio, starting at " + start.text() + ", " + rate.text() + " fps", "Prosody 0.1.0",
           lineId.empty() ? std::string("Prosody") : lineId, stamp.substr(0, 10), stamp.substr(11), reference, history);
  wav.data([&](size_t i, int ch) {
    return i < have ? quantise(audio.mux[i * size_t(channels) + size_t(ch)], 8388607.0f) : 0;  // silence past the sound
  });
  writeFileAtomically(path, wav.bytes().data(), wav.bytes().size());
}

void writeWav(const std::string& path, const std::vector<float>& samples, int sampleRate) {
  WavBuilder wav(1, sampleRate, 16, samples.size(), path);
  wav.data([&](size_t i, int) { return quantise(samples[i], 32767.0f); });
  writeFileAtomically(path, wav.bytes().data(), wav.bytes().size());
}

}  // namespace prosody::jobs
