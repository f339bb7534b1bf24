// Decodes any audio ffmpeg reads (wav, mp3, flac, ogg/opus, m4a, webm, multichannel) into mono float
// for analysis and a stereo-or-mono float copy at 48 kHz for muxing.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace prosody::jobs {

struct DecodedAudio {
  std::vector<float> mono;  // analysis signal, -1..1
  int sampleRate = 48000;   // of `mono`
  std::vector<float> mux;   // interleaved, muxChannels channels at muxRate, for the MP4's AAC track
  int muxChannels = 1;
  int muxRate = 48000;
  int sourceChannels = 0;
  int sourceRate = 0;
  bool pcm16Mono = false;   // 16-bit PCM, one channel, at the analysis rate: `mono` is the samples / 32768
  std::vector<std::string> warnings;  // e.g. a file shorter than its header says (truncated in a copy)
  int64_t createdUnix = 0;  // sourceDateEpoch of the file: what outputs made from it give as their date
  double seconds() const { return sampleRate > 0 ? static_cast<double>(mono.size()) / sampleRate : 0.0; }
};

// Throws Error: NoInput if the file is missing, DataErr if it is empty, not media, has no audio
// stream or no decodable samples. Decoding stops at `maxSeconds` (0 = whole file).
DecodedAudio decodeAudio(const std::filesystem::path& path, int analysisRate = 48000, double maxSeconds = 0.0);

// The channels of the file's best audio stream (0: it has none). Throws Error like decodeAudio.
int audioChannelsOf(const std::filesystem::path& path);

// Web Audio's decodeAudioData maps 16-bit PCM asymmetrically (Chromium, measured on every sample of
// ../shared/data/oracle): s / 32768 below zero, float(s * float(1 / 32767)) above. The faithful mode
// remaps a pcm16Mono signal so; anything else is left as it is.
void toWebAudioPcm16(DecodedAudio& audio);

}  // namespace prosody::jobs
