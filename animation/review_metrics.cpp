#include "animation/review_metrics.h"

#include <algorithm>
#include <cmath>

#include "animation/audio/loudness.h"

namespace prosody::anim {

double pearson(std::span<const float> a, std::span<const float> b) {
  const size_t n = std::min(a.size(), b.size());
  if (n < 2) return 0.0;
  double ma = 0.0, mb = 0.0;
  for (size_t i = 0; i < n; ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= double(n);
  mb /= double(n);
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double x = a[i] - ma, y = b[i] - mb;
    sab += x * y;
    saa += x * x;
    sbb += y * y;
  }
  return saa > 1e-12 && sbb > 1e-12 ? sab / std::sqrt(saa * sbb) : 0.0;
}

LagCorrelation bestLag(std::span<const float> a, std::span<const float> b, int maxLag) {
  LagCorrelation best{-2.0, 0};
  for (int d = 0; d <= maxLag; ++d)
    for (int lag : {d, -d}) {
      if (d == 0 && lag != 0) continue;
      // a[i] with b[i + lag], over the overlap.
      const size_t n = std::min(a.size(), b.size());
      const size_t shift = size_t(std::abs(lag));
      if (shift + 2 > n) continue;
      const std::span<const float> x = lag >= 0 ? a.subspan(0, n - shift) : a.subspan(shift, n - shift);
      const std::span<const float> y = lag >= 0 ? b.subspan(shift, n - shift) : b.subspan(0, n - shift);
      const double r = pearson(x, y);
      if (r > best.r + 1e-12) best = {r, lag};
    }
  if (best.r < -1.5) best.r = 0.0;
  return best;
}

std::vector<uint32_t> peakFrames(std::span<const float> x, float k, uint32_t minSpacing) {
  std::vector<uint32_t> out;
  if (x.size() < 3) return out;
  double mean = 0.0, sq = 0.0;
  for (float v : x) {
    mean += v;
    sq += double(v) * v;
  }
  mean /= double(x.size());
  const double sd = std::sqrt(std::max(sq / double(x.size()) - mean * mean, 0.0));
  const double threshold = mean + k * sd;
  for (size_t i = 1; i + 1 < x.size(); ++i) {
    if (!(x[i] > threshold && x[i] >= x[i - 1] && x[i] > x[i + 1])) continue;
    if (!out.empty() && i - out.back() < minSpacing) {
      if (x[i] > x[out.back()]) out.back() = uint32_t(i);
      continue;
    }
    out.push_back(uint32_t(i));
  }
  return out;
}

std::vector<float> onsetStrength(std::span<const float> loudness) {
  std::vector<float> out(loudness.size(), 0.0f);
  for (size_t i = 1; i < loudness.size(); ++i) out[i] = std::max(0.0f, loudness[i] - loudness[i - 1]);
  return out;
}

double beatAlignment(std::span<const uint32_t> beats, std::span<const uint32_t> onsets, uint32_t tolerance) {
  if (beats.empty()) return 0.0;
  size_t hits = 0;
  for (uint32_t b : beats) {
    const auto it = std::lower_bound(onsets.begin(), onsets.end(), b > tolerance ? b - tolerance : 0u);
    hits += it != onsets.end() && *it <= b + tolerance;
  }
  return double(hits) / double(beats.size());
}

double stillness(std::span<const float> motion) {
  if (motion.empty()) return 0.0;
  const float threshold = 0.25f * audio::quantile(motion, 0.9);
  size_t still = 0;
  for (float m : motion) still += m <= threshold;
  return double(still) / double(motion.size());
}

}  // namespace prosody::anim
