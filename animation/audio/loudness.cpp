#include "animation/audio/loudness.h"

#include <algorithm>
#include <cmath>

namespace prosody::audio {

uint32_t frameCountFor(size_t sampleCount, double sampleRate, double fps) {
  const double seconds = static_cast<double>(sampleCount) / sampleRate;
  // A tolerance of a microsecond keeps exact durations (11.000 s at 30 fps = 330) from rounding up.
  const double frames = std::ceil(seconds * fps - 1e-6);
  return static_cast<uint32_t>(std::max(1.0, frames));
}

std::vector<float> attackRelease(std::span<const float> track, double fps, double attackSeconds,
                                 double releaseSeconds) {
  std::vector<float> out(track.size());
  const double attack = 1.0 - std::exp(-1.0 / (std::max(attackSeconds, 1e-6) * fps));
  const double release = 1.0 - std::exp(-1.0 / (std::max(releaseSeconds, 1e-6) * fps));
  double y = 0.0;
  for (size_t i = 0; i < track.size(); ++i) {
    const double x = track[i];
    y += (x > y ? attack : release) * (x - y);
    out[i] = static_cast<float>(y);
  }
  return out;
}

float quantile(std::span<const float> values, double q) {
  if (values.empty()) return 0.0f;
  std::vector<float> copy(values.begin(), values.end());
  const auto k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(copy.size() - 1));
  std::nth_element(copy.begin(), copy.begin() + static_cast<std::ptrdiff_t>(k), copy.end());
  return copy[k];
}

}  // namespace prosody::audio
