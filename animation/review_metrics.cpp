#include "animation/review_metrics.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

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

std::vector<uint32_t> findNods(std::span<const float> pitch, double fps, float minDegrees, double windowSeconds) {
  std::vector<uint32_t> out;
  const long w = std::max(1L, long(std::lround(windowSeconds * fps))), gap = std::max(1L, long(std::lround(0.3 * fps)));
  const long n = long(pitch.size());
  for (long i = 1; i + 1 < n; ++i) {
    if (!(pitch[size_t(i)] >= pitch[size_t(i - 1)] && pitch[size_t(i)] > pitch[size_t(i + 1)])) continue;
    float before = pitch[size_t(i)], after = pitch[size_t(i)];
    for (long j = std::max(0L, i - w); j < i; ++j) before = std::min(before, pitch[size_t(j)]);
    for (long j = i + 1; j <= std::min(n - 1, i + w); ++j) after = std::min(after, pitch[size_t(j)]);
    if (pitch[size_t(i)] - before < minDegrees || pitch[size_t(i)] - after < minDegrees) continue;
    if (!out.empty() && i - long(out.back()) < gap) {
      if (pitch[size_t(i)] > pitch[out.back()]) out.back() = uint32_t(i);
      continue;
    }
    out.push_back(uint32_t(i));
  }
  return out;
}

std::vector<uint32_t> pitchAccents(std::span<const float> st, std::span<const uint8_t> voiced, double fps, float minSemitones,
                                   double windowSeconds, std::vector<float>* rises) {
  std::vector<uint32_t> out;
  std::vector<float> rise;
  const long n = long(std::min(st.size(), voiced.size()));
  const long near = std::max(1L, long(std::lround(0.1 * fps))), w = std::max(1L, long(std::lround(windowSeconds * fps)));
  const long bridge = long(std::lround(0.15 * fps)), gap = std::max(1L, long(std::lround(0.3 * fps)));
  for (long i = 0; i < n; ++i) {
    if (!voiced[size_t(i)]) continue;
    bool high = true;
    for (long j = std::max(0L, i - near); j <= std::min(n - 1, i + near) && high; ++j) high = !voiced[size_t(j)] || st[size_t(j)] <= st[size_t(i)];
    if (!high) continue;
    float low = st[size_t(i)];
    long unvoiced = 0;
    for (long j = i - 1; j >= std::max(0L, i - w) && unvoiced <= bridge; --j) {
      if (!voiced[size_t(j)]) {
        ++unvoiced;
        continue;
      }
      unvoiced = 0;
      low = std::min(low, st[size_t(j)]);
    }
    if (st[size_t(i)] - low < minSemitones) continue;
    if (!out.empty() && i - long(out.back()) < gap) {
      if (st[size_t(i)] > st[out.back()]) out.back() = uint32_t(i), rise.back() = st[size_t(i)] - low;
      continue;
    }
    out.push_back(uint32_t(i));
    rise.push_back(st[size_t(i)] - low);
  }
  if (rises) *rises = std::move(rise);
  return out;
}

double standardDeviation(std::span<const float> x) {
  if (x.size() < 2) return 0.0;
  double mean = 0.0, sq = 0.0;
  for (float v : x) mean += v;
  mean /= double(x.size());
  for (float v : x) sq += (v - mean) * (v - mean);
  return std::sqrt(sq / double(x.size()));
}

double powerShareAbove(std::span<const std::span<const float>> curves, double fps, double hz) {
  const size_t n = curves.empty() ? 0 : curves.front().size();
  if (n < 8) return 0.0;
  double high = 0.0, total = 0.0;
  for (size_t k = 1; k <= n / 2; ++k) {
    double power = 0.0;
    for (const std::span<const float> v : curves) {
      std::complex<double> x = 0.0;
      for (size_t i = 0; i < n && i < v.size(); ++i) x += double(v[i]) * std::polar(1.0, -2.0 * std::numbers::pi * double(k) * double(i) / double(n));
      power += std::norm(x);
    }
    total += power;
    if (double(k) * fps / double(n) > hz) high += power;
  }
  return total > 0.0 ? high / total : 0.0;
}

std::vector<float> differences(std::span<const float> x) {
  std::vector<float> d(x.size(), 0.0f);
  for (size_t i = 1; i < x.size(); ++i) d[i] = x[i] - x[i - 1];
  return d;
}

std::vector<float> fillGaps(std::span<const float> values, std::span<const uint8_t> present) {
  std::vector<float> out(values.begin(), values.end());
  const long n = long(values.size());
  long prev = -1;
  for (long i = 0; i <= n; ++i) {
    if (i < n && !present[size_t(i)]) continue;
    // frames prev+1 .. i-1 are missing
    for (long j = prev + 1; j < i; ++j) {
      if (prev < 0 && i >= n) out[size_t(j)] = 0.0f;
      else if (prev < 0) out[size_t(j)] = values[size_t(i)];
      else if (i >= n) out[size_t(j)] = values[size_t(prev)];
      else out[size_t(j)] = values[size_t(prev)] + (values[size_t(i)] - values[size_t(prev)]) * float(j - prev) / float(i - prev);
    }
    prev = i;
  }
  return out;
}

}  // namespace prosody::anim
