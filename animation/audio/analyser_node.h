// An offline Web Audio AnalyserNode (Web Audio API 1.0, "AnalyserNode"), for the faithful mode:
// byte time-domain data, Blackman-windowed FFT magnitudes smoothed over calls, decibels and bytes.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "animation/audio/fft.h"

namespace prosody::audio {

struct AnalyserOptions {
  size_t fftSize = 2048;
  double minDecibels = -100.0;
  double maxDecibels = -30.0;
  double smoothingTimeConstant = 0.8;  // per call
};

class AnalyserNode {
 public:
  explicit AnalyserNode(const AnalyserOptions& options = {});

  size_t fftSize() const { return options_.fftSize; }
  size_t frequencyBinCount() const { return options_.fftSize / 2; }

  // b[n] = clamp(floor(128 (1 + x[n])), 0, 255) for the fftSize samples of `window`.
  static void byteTimeDomainData(std::span<const float> window, std::span<uint8_t> out);

  // One analysis call on the most recent fftSize samples: Blackman window, |X[k]| / N, smoothing
  // S = tau S_prev + (1 - tau) |X|, then 20 log10 S. Writes frequencyBinCount() bytes,
  // clamp(floor(255 (dB - minDb) / (maxDb - minDb)), 0, 255), and keeps S for the next call.
  void byteFrequencyData(std::span<const float> window, std::span<uint8_t> out);

  // The smoothed linear magnitudes of the last call (frequencyBinCount() values).
  std::span<const float> smoothedMagnitudes() const { return smoothed_; }

 private:
  AnalyserOptions options_;
  RealFft fft_;
  std::vector<float> window_;   // periodic Blackman, alpha 0.16
  std::vector<float> smoothed_;
  std::vector<float> scratch_;
  std::vector<std::complex<float>> bins_;
};

}  // namespace prosody::audio
