// Fundamental frequency estimators for one analysis window.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "animation/audio/fft.h"

namespace prosody::audio {

struct PitchCandidate {
  float hz = 0.0f;
  float clarity = 0.0f;  // 0..1: normalised correlation at the period
};

struct PitchEstimate {
  float hz = 0.0f;  // 0 when no period was found
  float confidence = 0.0f;
  std::vector<PitchCandidate> candidates;  // robust estimator only, best first
};

// The method's estimator on byte time-domain data x[n] = (b[n] - 128) / 128: the lag in 2..N/2 with
// the largest unnormalised autocorrelation, f = fs / lag. Literally that is always lag 2, since the
// autocorrelation of any signal falls away from lag 0; the one change made here, following the
// method's intent ("the lag with the highest correlation corresponds to the period"), is to start
// the search at the first local minimum after lag 0, i.e. past the lobe every signal has there.
// confidence = r(lag) / r(0). hz = 0 when the autocorrelation never turns back up.
class MethodAutocorrelation {
 public:
  explicit MethodAutocorrelation(size_t windowSize);
  PitchEstimate estimate(std::span<const float> window, double sampleRate);

 private:
  size_t n_;
  RealFft fft_;  // 2N, zero-padded, so the circular correlation equals the linear one
  std::vector<float> padded_, acf_;
  std::vector<std::complex<float>> bins_;
};

// McLeod pitch method (McLeod and Wyvill 2005): normalised square difference function
// n(tau) = 2 r(tau) / m(tau), key maxima between zero crossings, the first key maximum within
// `threshold` of the highest, parabolic interpolation. Lags limited to minHz..maxHz.
class McLeodPitch {
 public:
  McLeodPitch(size_t windowSize, double minHz, double maxHz, double threshold = 0.9);
  PitchEstimate estimate(std::span<const float> window, double sampleRate);

 private:
  size_t n_;
  double minHz_, maxHz_, threshold_;
  RealFft fft_;
  std::vector<float> padded_, acf_, nsdf_;
  std::vector<std::complex<float>> bins_;
};

// Chooses one candidate per frame to minimise (1 - clarity) plus octaveJumpCost per octave of change
// between consecutive voiced frames (Viterbi), then median-filters each voiced run over `medianFrames`.
// voiced[i] == 0: frame i is skipped and breaks the path. Returns Hz per frame (0 when unvoiced).
std::vector<float> trackPitch(std::span<const std::vector<PitchCandidate>> candidates, std::span<const uint8_t> voiced,
                              double octaveJumpCost = 0.35, int medianFrames = 5);

}  // namespace prosody::audio
