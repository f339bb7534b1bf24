#include "animation/audio/features.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "animation/audio/analyser_node.h"
#include "animation/audio/fft.h"
#include "animation/audio/loudness.h"
#include "animation/audio/pitch.h"
#include "animation/audio/speech_frames.h"

namespace prosody::audio {
namespace {

// Samples [begin, begin + n) with silence outside the signal, as an analyser before the start sees.
void copyWindow(std::span<const float> samples, int64_t begin, std::span<float> out) {
  const auto total = static_cast<int64_t>(samples.size());
  for (size_t i = 0; i < out.size(); ++i) {
    const int64_t s = begin + static_cast<int64_t>(i);
    out[i] = s >= 0 && s < total ? samples[static_cast<size_t>(s)] : 0.0f;
  }
}

int64_t frameSample(uint32_t frame, double fps, double sampleRate) {
  return static_cast<int64_t>(std::llround(frame / fps * sampleRate));
}

// Flags runs of frames under `threshold` (or, gated, without speech) longer than `seconds`.
void flagRuns(std::vector<FeatureFrame>& frames, float threshold, bool gated, double seconds, double fps, bool causal,
              bool FeatureFrame::*flag) {
  const double minFrames = seconds * fps;
  const auto quiet = [&](const FeatureFrame& f) { return f.loudness < threshold || (gated && !f.speech); };
  size_t i = 0;
  while (i < frames.size()) {
    if (!quiet(frames[i])) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < frames.size() && quiet(frames[end])) ++end;
    if (causal) {
      // A live analyser knows of a pause only once it has lasted the threshold time.
      for (size_t k = i; k < end; ++k) frames[k].*flag = double(k - i + 1) > minFrames;
    } else if (double(end - i) > minFrames) {
      for (size_t k = i; k < end; ++k) frames[k].*flag = true;
    }
    i = end;
  }
}

// The browser's timing (measured against Chromium, ../shared/data/oracle): a page polls the analyser
// at browserFrameRate; a poll at time t sees the context at the next render-quantum boundary,
// sample_frame = 128 ceil(floor(t rate) / 128), and the window is the fftSize samples before it.
int64_t pollSampleFrame(uint64_t poll, double pollRate, double sampleRate, int quantum) {
  const double t = double(poll) / pollRate;
  const auto sample = static_cast<int64_t>(std::floor(t * sampleRate + 1e-9));
  return (sample + quantum - 1) / quantum * quantum;
}

void faithful(std::span<const float> samples, FeatureTrack& track) {
  const FeatureSettings& s = track.settings;
  const size_t n = s.fftSize;
  // Smoothing runs at every poll, polls between video frames included, as in a page: the
  // byte frequency data of a video frame is that of its poll, after every earlier poll's smoothing.
  AnalyserOptions options;
  options.fftSize = n;
  options.smoothingTimeConstant = s.smoothingTimeConstant;
  AnalyserNode analyser(options);
  MethodAutocorrelation acf(n);
  std::vector<float> window(n), byteSignal(n);
  std::vector<uint8_t> timeBytes(n), freqBytes(n / 2);
  const double binHz = track.sampleRate / double(n);
  PitchEstimate held;
  uint64_t nextPoll = 0;
  for (uint32_t i = 0; i < track.frames.size(); ++i) {
    FeatureFrame& f = track.frames[i];
    // The poll a video frame reads: the last one at or before its time.
    const auto poll = static_cast<uint64_t>(std::floor(double(i) * s.browserFrameRate / s.fps + 1e-9));
    for (; nextPoll <= poll; ++nextPoll) {
      copyWindow(samples, pollSampleFrame(nextPoll, s.browserFrameRate, track.sampleRate, s.renderQuantum) - int64_t(n), window);
      analyser.byteFrequencyData(window, freqBytes);
    }
    AnalyserNode::byteTimeDomainData(window, timeBytes);
    double sum = 0.0;
    for (size_t k = 0; k < n; ++k) {
      const double d = double(timeBytes[k]) - 128.0;
      sum += d * d;
      byteSignal[k] = static_cast<float>(d / 128.0);
    }
    f.rms = static_cast<float>(std::sqrt(sum / double(n)) / 128.0);
    f.loudness = f.rms;

    double bands[4] = {0, 0, 0, 0};
    int counts[4] = {0, 0, 0, 0};
    for (size_t k = 0; k < freqBytes.size(); ++k) {
      const double hz = double(k) * binHz;
      const int band = hz < 500.0 ? 0 : (hz < 2000.0 ? 1 : 2);
      bands[band] += freqBytes[k];
      ++counts[band];
      bands[3] += freqBytes[k];
      ++counts[3];
    }
    auto mean = [&](int b) { return counts[b] ? static_cast<float>(bands[b] / counts[b] / 255.0) : 0.0f; };
    f.low = mean(0);
    f.mid = mean(1);
    f.high = mean(2);
    f.broadband = mean(3);
    f.bandBytes = {static_cast<uint32_t>(bands[0]), static_cast<uint32_t>(bands[1]), static_cast<uint32_t>(bands[2])};

    if (i % uint32_t(std::max(1, s.pitchEveryFrames)) == 0) held = acf.estimate(byteSignal, track.sampleRate);
    f.pitchConfidence = held.confidence;
    f.voiced = held.hz > 0.0f && held.confidence >= 0.3f && f.loudness >= s.speechThreshold;
    f.pitchHz = f.voiced ? held.hz : 0.0f;
  }
  track.windowEndOffsetSeconds = 0.0;
}

void robust(std::span<const float> samples, FeatureTrack& track) {
  const FeatureSettings& s = track.settings;
  const size_t n = s.fftSize;
  const double fps = s.fps;
  std::vector<float> window(n), tapered(n);
  std::vector<std::complex<float>> bins(n / 2 + 1);
  RealFft fft(n);
  McLeodPitch mpm(n, s.minPitchHz, s.maxPitchHz);
  std::vector<float> hann(n);
  for (size_t k = 0; k < n; ++k) hann[k] = static_cast<float>(0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * double(k) / double(n)));
  const double binHz = track.sampleRate / double(n);

  std::vector<float> rawRms(track.frames.size());
  std::vector<std::vector<PitchCandidate>> candidates(track.frames.size());
  std::vector<float> clarity(track.frames.size(), 0.0f);
  for (uint32_t i = 0; i < track.frames.size(); ++i) {
    FeatureFrame& f = track.frames[i];
    copyWindow(samples, frameSample(i, fps, track.sampleRate) - int64_t(n / 2), window);
    double sum = 0.0;
    for (float v : window) sum += double(v) * v;
    rawRms[i] = static_cast<float>(std::sqrt(sum / double(n)));
    // Band power: Hann window, |X|^2 summed in fixed Hz ranges, capped at 8 kHz where speech energy
    // that matters for animation ends (and where 16 kHz recordings stop).
    for (size_t k = 0; k < n; ++k) tapered[k] = window[k] * hann[k];
    fft.forward(tapered, bins);
    double low = 0, mid = 0, high = 0;
    for (size_t k = 1; k < bins.size(); ++k) {
      const double hz = double(k) * binHz, p = std::norm(std::complex<double>(bins[k]));
      if (hz >= 80.0 && hz < 500.0) low += p;
      else if (hz >= 500.0 && hz < 2000.0) mid += p;
      else if (hz >= 2000.0 && hz <= 8000.0) high += p;
    }
    f.low = static_cast<float>(low);
    f.mid = static_cast<float>(mid);
    f.high = static_cast<float>(high);
    f.broadband = static_cast<float>(low + mid + high);
    PitchEstimate e = mpm.estimate(window, track.sampleRate);
    clarity[i] = e.confidence;
    candidates[i] = std::move(e.candidates);
  }

  // Per-clip normalisation: the 95th percentile of frames above the noise floor maps to
  // loudnessTarget, so quiet and loud recordings cross the method's fixed thresholds alike. The gain
  // is capped at 20 dB so that a near-silent file is not blown up into "speech".
  std::vector<float> audible;
  for (float r : rawRms)
    if (r > 1e-4f) audible.push_back(r);
  const float p95 = audible.empty() ? 0.0f : quantile(audible, 0.95);
  track.loudnessGain = p95 > 0.0f ? std::min(s.loudnessTarget / p95, 10.0f) : 1.0f;
  std::vector<float> broad;
  for (const FeatureFrame& f : track.frames) broad.push_back(f.broadband);
  const float bandRef = std::max(quantile(broad, 0.95), 1e-20f);
  for (size_t i = 0; i < track.frames.size(); ++i) {
    FeatureFrame& f = track.frames[i];
    f.rms = rawRms[i];
    f.loudness = std::min(1.0f, rawRms[i] * track.loudnessGain);
    f.low /= bandRef;
    f.mid /= bandRef;
    f.high /= bandRef;
    f.broadband /= bandRef;
  }
  // Voicing: a clear period, enough level, and speech-like rhythm around the frame. Speech dips
  // between syllables, so within +-0.75 s many frames fall below half the local mean loudness
  // ("percentage of low-energy frames", Scheirer and Slaney 1997); sustained music rarely does, and
  // without this its bass notes read as a 70 Hz voice. Measured: 15% keeps 97-100% of the voiced
  // frames of the speech clips in ../shared/data and removes 90% of the music file's.
  const auto reach = static_cast<size_t>(std::lround(0.75 * fps));
  std::vector<uint8_t> voiced(track.frames.size());
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const FeatureFrame& f = track.frames[i];
    if (clarity[i] < s.voicingClarity || f.loudness < 0.5f * s.speechThreshold || candidates[i].empty()) continue;
    const size_t lo = i >= reach ? i - reach : 0, hi = std::min(track.frames.size(), i + reach + 1);
    double mean = 0.0;
    for (size_t j = lo; j < hi; ++j) mean += track.frames[j].loudness;
    mean /= double(hi - lo);
    size_t low = 0;
    for (size_t j = lo; j < hi; ++j) low += track.frames[j].loudness < 0.5 * mean;
    voiced[i] = double(low) / double(hi - lo) >= s.speechLowEnergyShare;
  }
  const std::vector<float> tracked = trackPitch(candidates, voiced);
  for (size_t i = 0; i < track.frames.size(); ++i) {
    track.frames[i].voiced = voiced[i] && tracked[i] > 0.0f;
    track.frames[i].pitchHz = track.frames[i].voiced ? tracked[i] : 0.0f;
    track.frames[i].pitchConfidence = clarity[i];
  }
  std::vector<float> loudness;
  for (const FeatureFrame& f : track.frames) loudness.push_back(f.loudness);
  const std::vector<float> env = attackRelease(loudness, fps, 0.03, 0.2);
  for (size_t i = 0; i < track.frames.size(); ++i) track.frames[i].envelope = env[i];
  track.windowEndOffsetSeconds = double(n / 2) / track.sampleRate;
}

}  // namespace

std::string_view modeName(AnalysisMode mode) { return mode == AnalysisMode::Faithful ? "faithful" : "robust"; }

FeatureTrack analyzeFeatures(std::span<const float> samples, double sampleRate, uint32_t frameCount,
                             const FeatureSettings& settings, const SpeechAnalysis* speech) {
  FeatureTrack track;
  track.settings = settings;
  track.sampleRate = sampleRate;
  track.frames.resize(frameCount);
  SpeechAnalysis own;
  if (!speech) {
    own = analyzeSpeech(samples, sampleRate);
    speech = &own;
  }
  // Frame i reads the 10 ms speech frame nearest t_i (both are centred on their time).
  for (uint32_t i = 0; i < frameCount && !speech->speech.empty(); ++i) {
    const size_t k = std::min(speech->speech.size() - 1, size_t(std::lround(double(i) / settings.fps / SpeechAnalysis::kHopSeconds)));
    track.frames[i].speechProbability = speech->speechProbability[k];
    track.frames[i].speech = speech->speech[k] != 0;
  }
  if (settings.mode == AnalysisMode::Faithful) faithful(samples, track);
  else robust(samples, track);
  const bool gated = settings.mode == AnalysisMode::Robust && settings.voiceActivity;
  if (gated)
    for (FeatureFrame& f : track.frames)
      if (!f.speech) {
        f.voiced = false;
        f.pitchHz = 0.0f;
      }

  // Moving average, peaks and emphasis: the method's rules, the same in both modes. The average is
  // over the previous frames only, so a peak is not diluted by itself.
  const bool gate = settings.mode == AnalysisMode::Robust;  // no peaks in the noise floor
  for (size_t i = 0; i < track.frames.size(); ++i) {
    FeatureFrame& f = track.frames[i];
    const size_t k = std::min<size_t>(i, size_t(std::max(1, settings.movingAverageFrames)));
    double sum = 0.0;
    for (size_t j = i - k; j < i; ++j) sum += track.frames[j].loudness;
    f.rmsAverage = k ? static_cast<float>(sum / double(k)) : f.loudness;
    if (settings.mode == AnalysisMode::Faithful) f.envelope = f.rmsAverage;
    const bool loudEnough = !gate || (f.loudness >= settings.speechThreshold && (!gated || f.speech));
    f.peak = k > 0 && loudEnough && f.loudness > settings.peakRatio * f.rmsAverage;
    const float previous = i > 0 ? track.frames[i - 1].broadband : 0.0f;
    // From silence (previous = 0) any broadband energy is an increase of more than 40%.
    f.emphasis = k > 0 && loudEnough && f.loudness > settings.emphasisRatio * f.rmsAverage &&
                 f.broadband > (1.0f + settings.onsetRise) * previous && f.broadband > 1e-9f;
  }
  const bool causal = settings.mode == AnalysisMode::Faithful;
  flagRuns(track.frames, settings.pauseRms, gated, settings.pauseSeconds, settings.fps, causal, &FeatureFrame::pause);
  flagRuns(track.frames, settings.speechThreshold, gated, settings.phraseBreakSeconds, settings.fps, causal, &FeatureFrame::phraseBreak);

  std::vector<float> f0;
  for (const FeatureFrame& f : track.frames)
    if (f.voiced) f0.push_back(f.pitchHz);
  track.pitchBaselineHz = f0.empty() ? 0.0f : quantile(f0, 0.5);
  for (FeatureFrame& f : track.frames)
    f.semitones = f.voiced && track.pitchBaselineHz > 0.0f ? 12.0f * std::log2(f.pitchHz / track.pitchBaselineHz) : 0.0f;
  return track;
}

}  // namespace prosody::audio
