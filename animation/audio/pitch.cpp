#include "animation/audio/pitch.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace prosody::audio {
namespace {

// Linear autocorrelation r(0..n-1) of `window` through a 2n FFT: r = IFFT(|FFT(x)|^2) / 2n.
void autocorrelate(const RealFft& fft, std::span<const float> window, std::vector<float>& padded,
                   std::vector<std::complex<float>>& bins, std::vector<float>& acf) {
  std::fill(padded.begin(), padded.end(), 0.0f);
  std::copy(window.begin(), window.end(), padded.begin());
  fft.forward(padded, bins);
  for (auto& b : bins) b = std::complex<float>(std::norm(b), 0.0f);
  fft.inverse(bins, acf);
  const float scale = 1.0f / static_cast<float>(fft.size());
  for (float& v : acf) v *= scale;
}

// Offset of the vertex of the parabola through (-1, a), (0, b), (1, c), in -0.5..0.5.
float parabolicOffset(float a, float b, float c) {
  const float denom = a - 2.0f * b + c;
  return std::abs(denom) < 1e-12f ? 0.0f : std::clamp(0.5f * (a - c) / denom, -0.5f, 0.5f);
}

}  // namespace

MethodAutocorrelation::MethodAutocorrelation(size_t windowSize)
    : n_(windowSize), fft_(2 * windowSize), padded_(2 * windowSize), acf_(2 * windowSize), bins_(windowSize + 1) {}

PitchEstimate MethodAutocorrelation::estimate(std::span<const float> window, double sampleRate) {
  assert(window.size() == n_);
  autocorrelate(fft_, window, padded_, bins_, acf_);
  PitchEstimate out;
  if (acf_[0] <= 0.0f) return out;
  const size_t maxLag = n_ / 2;
  size_t start = 2;
  while (start < maxLag && acf_[start + 1] <= acf_[start]) ++start;  // walk down the lobe at lag 0
  if (start >= maxLag) return out;
  size_t best = start;
  for (size_t lag = start; lag <= maxLag; ++lag)
    if (acf_[lag] > acf_[best]) best = lag;
  out.hz = static_cast<float>(sampleRate / static_cast<double>(best));
  out.confidence = std::clamp(acf_[best] / acf_[0], 0.0f, 1.0f);
  return out;
}

McLeodPitch::McLeodPitch(size_t windowSize, double minHz, double maxHz, double threshold)
    : n_(windowSize), minHz_(minHz), maxHz_(maxHz), threshold_(threshold), fft_(2 * windowSize), padded_(2 * windowSize),
      acf_(2 * windowSize), nsdf_(windowSize), bins_(windowSize + 1) {}

PitchEstimate McLeodPitch::estimate(std::span<const float> window, double sampleRate) {
  assert(window.size() == n_);
  autocorrelate(fft_, window, padded_, bins_, acf_);
  PitchEstimate out;
  // m(tau) = sum over the overlap of x_j^2 + x_{j+tau}^2, by a running update from m(0) = 2 r(0).
  double m = 2.0 * acf_[0];
  if (m <= 1e-12) return out;
  for (size_t tau = 0; tau < n_; ++tau) {
    if (tau > 0) m -= double(window[tau - 1]) * window[tau - 1] + double(window[n_ - tau]) * window[n_ - tau];
    nsdf_[tau] = m > 1e-12 ? static_cast<float>(2.0 * acf_[tau] / m) : 0.0f;
  }
  const size_t minLag = static_cast<size_t>(std::floor(sampleRate / maxHz_));
  const size_t maxLag = std::min(n_ - 2, static_cast<size_t>(std::ceil(sampleRate / minHz_)));

  // Key maxima: the highest point of each positive lobe after the first negative-going crossing.
  struct Peak {
    size_t lag;
    float value;
  };
  std::vector<Peak> peaks;
  size_t tau = 1;
  while (tau < maxLag && nsdf_[tau] > 0.0f) ++tau;
  while (tau < maxLag) {
    while (tau < maxLag && nsdf_[tau] <= 0.0f) ++tau;
    Peak best{tau, -1.0f};
    while (tau < maxLag && nsdf_[tau] > 0.0f) {
      if (nsdf_[tau] > best.value) best = {tau, nsdf_[tau]};
      ++tau;
    }
    if (best.value > 0.0f && best.lag >= std::max<size_t>(minLag, 1)) peaks.push_back(best);
  }
  if (peaks.empty()) return out;
  float highest = 0.0f;
  for (const Peak& p : peaks) highest = std::max(highest, p.value);

  auto refine = [&](const Peak& p) {
    const float d = parabolicOffset(nsdf_[p.lag - 1], nsdf_[p.lag], nsdf_[p.lag + 1]);
    const float value = nsdf_[p.lag] - 0.25f * (nsdf_[p.lag - 1] - nsdf_[p.lag + 1]) * d;
    return PitchCandidate{static_cast<float>(sampleRate / (static_cast<double>(p.lag) + d)), std::clamp(value, 0.0f, 1.0f)};
  };
  for (const Peak& p : peaks) {
    if (p.value >= threshold_ * highest) {
      const PitchCandidate c = refine(p);
      out.hz = c.hz;
      out.confidence = c.clarity;
      break;
    }
  }
  // Candidates for tracking: the chosen one first, then the others by clarity (at most five).
  for (const Peak& p : peaks)
    if (p.value >= 0.5f) out.candidates.push_back(refine(p));
  std::sort(out.candidates.begin(), out.candidates.end(), [&](const PitchCandidate& a, const PitchCandidate& b) {
    if ((a.hz == out.hz) != (b.hz == out.hz)) return a.hz == out.hz;
    return a.clarity > b.clarity;
  });
  if (out.candidates.size() > 5) out.candidates.resize(5);
  return out;
}

std::vector<float> trackPitch(std::span<const std::vector<PitchCandidate>> candidates, std::span<const uint8_t> voiced,
                              double octaveJumpCost, int medianFrames) {
  const size_t n = candidates.size();
  std::vector<float> out(n, 0.0f);
  size_t i = 0;
  while (i < n) {
    if (!voiced[i] || candidates[i].empty()) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < n && voiced[end] && !candidates[end].empty()) ++end;
    // Viterbi over the run [i, end).
    std::vector<std::vector<double>> cost(end - i);
    std::vector<std::vector<int>> from(end - i);
    for (size_t t = i; t < end; ++t) {
      const auto& cs = candidates[t];
      cost[t - i].assign(cs.size(), 0.0);
      from[t - i].assign(cs.size(), -1);
      for (size_t c = 0; c < cs.size(); ++c) {
        const double local = 1.0 - cs[c].clarity;
        if (t == i) {
          cost[0][c] = local;
          continue;
        }
        double best = std::numeric_limits<double>::infinity();
        const auto& prev = candidates[t - 1];
        for (size_t p = 0; p < prev.size(); ++p) {
          const double jump = octaveJumpCost * std::abs(std::log2(double(cs[c].hz) / prev[p].hz));
          const double total = cost[t - i - 1][p] + jump;
          if (total < best) {
            best = total;
            from[t - i][c] = static_cast<int>(p);
          }
        }
        cost[t - i][c] = best + local;
      }
    }
    int state = static_cast<int>(std::min_element(cost.back().begin(), cost.back().end()) - cost.back().begin());
    for (size_t t = end; t-- > i;) {
      out[t] = candidates[t][size_t(state)].hz;
      state = from[t - i][size_t(state)];
    }
    // Median over the run removes single-frame outliers the path could not avoid.
    std::vector<float> run(out.begin() + static_cast<std::ptrdiff_t>(i), out.begin() + static_cast<std::ptrdiff_t>(end));
    const int half = medianFrames / 2;
    for (size_t t = 0; t < run.size(); ++t) {
      const size_t lo = t >= size_t(half) ? t - size_t(half) : 0, hi = std::min(run.size(), t + size_t(half) + 1);
      std::vector<float> w(run.begin() + static_cast<std::ptrdiff_t>(lo), run.begin() + static_cast<std::ptrdiff_t>(hi));
      std::nth_element(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(w.size() / 2), w.end());
      out[i + t] = w[w.size() / 2];
    }
    i = end;
  }
  return out;
}

}  // namespace prosody::audio
