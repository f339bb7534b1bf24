#include "animation/audio/speech_frames.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

#include "animation/audio/fft.h"
#include "animation/audio/loudness.h"
#include "animation/audio/pitch.h"
#include "animation/audio/voice_activity.h"

namespace prosody::audio {
namespace {

constexpr double kWindowSeconds = 0.025;  // the usual 25 ms speech frame
constexpr double kPitchSeconds = 0.040;   // two periods of a 50 Hz voice
constexpr double kLpcRate = 11000.0;      // formants below 3.5 kHz need no more (fs/2 > F3)

// Low-pass (Hamming-windowed sinc at 0.9 of the new Nyquist) and keep every `factor`-th sample.
std::vector<float> decimate(std::span<const float> x, int factor) {
  if (factor <= 1) return {x.begin(), x.end()};
  const int half = 8 * factor;
  const double cutoff = 0.45 / factor;  // cycles per input sample
  std::vector<double> taps(size_t(2 * half + 1));
  double sum = 0.0;
  for (int i = -half; i <= half; ++i) {
    const double sinc = i == 0 ? 2.0 * cutoff : std::sin(2.0 * std::numbers::pi * cutoff * i) / (std::numbers::pi * i);
    const double w = 0.54 + 0.46 * std::cos(std::numbers::pi * i / half);
    sum += taps[size_t(i + half)] = sinc * w;
  }
  for (double& t : taps) t /= sum;
  std::vector<float> y(x.size() / size_t(factor));
  const auto n = static_cast<int64_t>(x.size());
  for (size_t k = 0; k < y.size(); ++k) {
    const int64_t c = int64_t(k) * factor;
    double acc = 0.0;
    for (int i = -half; i <= half; ++i)
      if (c + i >= 0 && c + i < n) acc += taps[size_t(i + half)] * x[size_t(c + i)];
    y[k] = static_cast<float>(acc);
  }
  return y;
}

// Samples centred on `centre`, zero outside the signal.
void centredWindow(std::span<const float> x, int64_t centre, std::span<float> out) {
  const int64_t begin = centre - int64_t(out.size() / 2);
  for (size_t i = 0; i < out.size(); ++i) {
    const int64_t s = begin + int64_t(i);
    out[i] = s >= 0 && s < int64_t(x.size()) ? x[size_t(s)] : 0.0f;
  }
}

}  // namespace

float activityThresholdDb(const SpeechAnalysis& s) {
  return std::max(std::min(std::max(s.noiseDb + 10.0f, s.speechDb - 35.0f), s.speechDb - 6.0f), -70.0f);
}

void lpcFormants(std::span<const float> window, double sampleRate, int order, float& f1, float& f2) {
  f1 = f2 = 0.0f;
  const size_t n = window.size();
  if (n < size_t(order) + 2) return;
  // Pre-emphasis (0.97, flattens the -6 dB/octave glottal tilt) and a Hamming window.
  std::vector<double> s(n);
  for (size_t i = 0; i < n; ++i) {
    const double pre = window[i] - (i > 0 ? 0.97 * window[i - 1] : 0.0);
    s[i] = pre * (0.54 - 0.46 * std::cos(2.0 * std::numbers::pi * double(i) / double(n - 1)));
  }
  std::vector<double> r(size_t(order) + 1, 0.0);
  for (int lag = 0; lag <= order; ++lag)
    for (size_t i = size_t(lag); i < n; ++i) r[size_t(lag)] += s[i] * s[i - size_t(lag)];
  if (r[0] <= 1e-12) return;
  r[0] *= 1.0 + 1e-4;  // a -40 dB noise floor keeps the recursion stable on pure tones

  // Levinson-Durbin: a[0] = 1, A(z) = sum a_k z^-k.
  std::vector<double> a(size_t(order) + 1, 0.0), prev;
  a[0] = 1.0;
  double err = r[0];
  for (int i = 1; i <= order; ++i) {
    double acc = r[size_t(i)];
    for (int j = 1; j < i; ++j) acc += a[size_t(j)] * r[size_t(i - j)];
    const double k = -acc / err;
    prev = a;
    for (int j = 1; j < i; ++j) a[size_t(j)] = prev[size_t(j)] + k * prev[size_t(i - j)];
    a[size_t(i)] = k;
    err *= 1.0 - k * k;
    if (err <= 0.0) return;
  }

  // The envelope's log power on a 10 Hz grid up to 3.5 kHz; formants are its peaks.
  constexpr double kStep = 10.0;
  const size_t bins = size_t(std::min(3500.0, sampleRate / 2.0) / kStep);
  std::vector<double> env(bins);
  for (size_t b = 0; b < bins; ++b) {
    const double w = 2.0 * std::numbers::pi * double(b) * kStep / sampleRate;
    // Horner in z^-1 = e^{-jw}: one complex exponential per bin.
    const std::complex<double> zInv = std::polar(1.0, -w);
    std::complex<double> A = a[size_t(order)];
    for (int k = order - 1; k >= 0; --k) A = A * zInv + a[size_t(k)];
    env[b] = -std::log(std::norm(A) + 1e-30);
  }
  // Peaks with their prominence (height over the higher of the two valleys beside them): an
  // over-fitted all-pole model also puts small bumps on single harmonics, which are not formants.
  struct Peak {
    double hz, height;
    size_t bin;
  };
  std::vector<Peak> peaks;
  for (size_t b = 1; b + 1 < bins; ++b)
    if (env[b] > env[b - 1] && env[b] >= env[b + 1]) {
      const double d = env[b - 1] - 2.0 * env[b] + env[b + 1];
      const double delta = d != 0.0 ? 0.5 * (env[b - 1] - env[b + 1]) / d : 0.0;
      peaks.push_back({(double(b) + delta) * kStep, env[b], b});
    }
  auto prominent = [&](size_t i) {
    double left = peaks[i].height, right = peaks[i].height;
    for (size_t b = i > 0 ? peaks[i - 1].bin : 0; b < peaks[i].bin; ++b) left = std::min(left, env[b]);
    for (size_t b = peaks[i].bin; b < (i + 1 < peaks.size() ? peaks[i + 1].bin : bins); ++b) right = std::min(right, env[b]);
    return peaks[i].height - std::max(left, right) > 0.7;  // 3 dB in natural-log power
  };
  for (size_t i = 0; i < peaks.size(); ++i)
    if (peaks[i].hz >= 200.0 && peaks[i].hz <= 1100.0 && prominent(i)) {
      f1 = float(peaks[i].hz);
      break;
    }
  if (f1 <= 0.0f) return;
  for (size_t i = 0; i < peaks.size(); ++i)
    if (peaks[i].hz >= std::max(600.0, f1 + 150.0) && peaks[i].hz <= 3000.0 && prominent(i)) {
      f2 = float(peaks[i].hz);
      break;
    }
}

SpeechAnalysis analyzeSpeech(std::span<const float> samples, double sampleRate) {
  SpeechAnalysis out;
  const double duration = double(samples.size()) / sampleRate;
  const size_t count = size_t(std::ceil(duration / SpeechAnalysis::kHopSeconds));
  out.frames.resize(count);
  if (count == 0) return out;

  const int factor = std::max(1, int(sampleRate / kLpcRate));
  const std::vector<float> low = decimate(samples, factor);
  const double lowRate = sampleRate / factor;
  const int order = int(std::lround(lowRate / 1000.0)) + 2;  // two poles per kHz, plus two for the tilt

  const size_t nativeWindow = size_t(kWindowSeconds * sampleRate);
  size_t fftSize = 2;
  while (fftSize < nativeWindow) fftSize *= 2;
  RealFft fft(fftSize);
  std::vector<float> frame(nativeWindow), padded(fftSize, 0.0f);
  std::vector<std::complex<float>> bins(fftSize / 2 + 1);
  std::vector<float> hann(nativeWindow);
  for (size_t i = 0; i < nativeWindow; ++i) hann[i] = float(0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * double(i) / double(nativeWindow)));

  const size_t pitchWindow = size_t(kPitchSeconds * lowRate) & ~size_t(1);
  McLeodPitch mpm(pitchWindow, 60.0, 500.0);
  std::vector<float> pitchFrame(pitchWindow), lpcFrame(size_t(kWindowSeconds * lowRate));

  for (size_t k = 0; k < count; ++k) {
    SpeechFrame& f = out.frames[k];
    const double t = double(k) * SpeechAnalysis::kHopSeconds;
    centredWindow(samples, int64_t(std::llround(t * sampleRate)), frame);
    double energy = 0.0;
    for (float v : frame) energy += double(v) * v;
    f.db = float(10.0 * std::log10(energy / double(frame.size()) + 1e-12));
    if (f.db < -90.0f) continue;  // digital silence: nothing else to see

    for (size_t i = 0; i < nativeWindow; ++i) padded[i] = frame[i] * hann[i];
    fft.forward(padded, bins);
    double total = 0.0, high = 0.0, moment = 0.0;
    const double binHz = sampleRate / double(fftSize);
    for (size_t b = 1; b < bins.size(); ++b) {
      const double hz = double(b) * binHz;
      if (hz > 8000.0) break;
      const double p = std::norm(bins[b]);
      total += p;
      moment += p * hz;
      if (hz >= 4000.0) high += p;
    }
    if (total > 0.0) {
      f.highShare = float(high / total);
      f.centroidHz = float(moment / total);
    }

    const auto lowCentre = int64_t(std::llround(t * lowRate));
    centredWindow(low, lowCentre, pitchFrame);
    const PitchEstimate pitch = mpm.estimate(pitchFrame, lowRate);
    f.clarity = pitch.confidence;
    f.pitchHz = pitch.hz;
    centredWindow(low, lowCentre, lpcFrame);
    lpcFormants(lpcFrame, lowRate, order, f.f1, f.f2);
  }

  std::vector<float> levels(count);
  for (size_t k = 0; k < count; ++k) levels[k] = out.frames[k].db;
  out.speechDb = quantile(levels, 0.95);
  out.noiseDb = quantile(levels, 0.10);
  VoiceActivity voice = detectVoiceActivity(out);
  out.speechProbability = std::move(voice.probability);
  out.speech = std::move(voice.speech);
  return out;
}

}  // namespace prosody::audio
