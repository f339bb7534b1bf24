#include "animation/audio/analyser_node.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

namespace prosody::audio {

AnalyserNode::AnalyserNode(const AnalyserOptions& options)
    : options_(options), fft_(options.fftSize), window_(options.fftSize), smoothed_(options.fftSize / 2, 0.0f),
      scratch_(options.fftSize), bins_(options.fftSize / 2 + 1) {
  // The spec's window divides by N, not N - 1 (the periodic form); computed in double as Chromium does.
  const double n = static_cast<double>(options.fftSize);
  for (size_t i = 0; i < options.fftSize; ++i) {
    const double x = 2.0 * std::numbers::pi * static_cast<double>(i) / n;
    window_[i] = static_cast<float>(0.42 - 0.5 * std::cos(x) + 0.08 * std::cos(2.0 * x));
  }
}

void AnalyserNode::byteTimeDomainData(std::span<const float> window, std::span<uint8_t> out) {
  assert(window.size() == out.size());
  // As Chromium computes it: value + 1 in float, times 128, truncated.
  for (size_t i = 0; i < window.size(); ++i) {
    const double scaled = 128 * (window[i] + 1);
    out[i] = static_cast<uint8_t>(std::clamp(scaled, 0.0, 255.0));
  }
}

void AnalyserNode::byteFrequencyData(std::span<const float> window, std::span<uint8_t> out) {
  assert(window.size() == options_.fftSize && out.size() == frequencyBinCount());
  for (size_t i = 0; i < window.size(); ++i) scratch_[i] = window[i] * window_[i];
  fft_.forward(scratch_, bins_);
  const double tau = options_.smoothingTimeConstant;
  const double n = static_cast<double>(options_.fftSize);
  const double rangeScale = 1.0 / (options_.maxDecibels - options_.minDecibels);
  for (size_t k = 0; k < frequencyBinCount(); ++k) {
    // Bin 0 is |DC|: Chromium zeroes the packed Nyquist term that shares its slot.
    const double magnitude = k == 0 ? std::abs(double(bins_[0].real())) / n : std::abs(std::complex<double>(bins_[k])) / n;
    double s = tau * smoothed_[k] + (1.0 - tau) * magnitude;
    if (!std::isfinite(s)) s = 0.0;
    smoothed_[k] = static_cast<float>(s);
    // Chromium's LinearToDecibels is float: 20 log10f(x); -inf for 0, which the clamp maps to 0.
    const double db = 20.0f * std::log10(smoothed_[k]);
    const double byte = std::floor(255.0 * (db - options_.minDecibels) * rangeScale);
    out[k] = static_cast<uint8_t>(std::isfinite(byte) ? std::clamp(byte, 0.0, 255.0) : 0.0);
  }
}

}  // namespace prosody::audio
