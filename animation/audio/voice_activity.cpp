#include "animation/audio/voice_activity.h"

#include <algorithm>
#include <cmath>

#include "animation/audio/loudness.h"
#include "animation/audio/speech_frames.h"

namespace prosody::audio {
namespace {

float ramp(double x, double low, double full) { return float(std::clamp((x - low) / (full - low), 0.0, 1.0)); }

size_t hops(double seconds) { return size_t(std::lround(seconds / SpeechAnalysis::kHopSeconds)); }

}  // namespace

VoiceActivity detectVoiceActivity(const SpeechAnalysis& s, const VoiceActivitySettings& settings) {
  const size_t n = s.frames.size();
  VoiceActivity out;
  out.probability.assign(n, 0.0f);
  out.speech.assign(n, 0);
  if (n == 0) return out;
  const float threshold = activityThresholdDb(s);

  std::vector<uint8_t> voiced(n);
  std::vector<double> energy(n);
  for (size_t k = 0; k < n; ++k) {
    const SpeechFrame& f = s.frames[k];
    voiced[k] = f.clarity >= settings.voicedClarity && f.pitchHz > settings.minPitchHz && f.pitchHz < settings.maxPitchHz && f.db > threshold;
    energy[k] = std::pow(10.0, double(f.db) / 10.0);
  }
  // The pitch step into each voiced frame from a voiced frame before it, in semitones.
  std::vector<float> glide(n, 0.0f);
  for (size_t k = 1; k < n; ++k)
    if (voiced[k] && voiced[k - 1]) glide[k] = std::abs(12.0f * std::log2(s.frames[k].pitchHz / s.frames[k - 1].pitchHz));

  const size_t context = hops(settings.contextSeconds), rhythm = hops(settings.rhythmSeconds);
  std::vector<float> evidence(n, 0.0f), steps;
  for (size_t k = 0; k < n; ++k) {
    if (!voiced[k]) continue;
    const size_t lo = k >= context ? k - context : 0, hi = std::min(n, k + context + 1);
    size_t voicedCount = 0;
    steps.clear();
    for (size_t j = lo; j < hi; ++j) {
      voicedCount += voiced[j];
      if (j > lo && voiced[j] && voiced[j - 1]) steps.push_back(glide[j]);
    }
    const double share = double(voicedCount) / double(hi - lo);
    // Too few steps to judge the intonation (a lone voiced syllable): voicing and rhythm decide.
    const double medianGlide = steps.size() >= 5 ? quantile(steps, 0.5) : settings.glideFull;
    const size_t rlo = k >= rhythm ? k - rhythm : 0, rhi = std::min(n, k + rhythm + 1);
    double mean = 0.0;
    for (size_t j = rlo; j < rhi; ++j) mean += energy[j];
    mean /= double(rhi - rlo);
    size_t lowCount = 0;
    for (size_t j = rlo; j < rhi; ++j) lowCount += energy[j] < 0.5 * mean;
    const double lowShare = double(lowCount) / double(rhi - rlo);
    evidence[k] = std::min(1.0f, float(share / settings.voicedShareFull)) * ramp(medianGlide, settings.glideLow, settings.glideFull) *
                  ramp(lowShare, settings.lowShareLow, settings.lowShareFull);
  }

  // Loud enough to be speech; a short quiet run between loud frames is a stop closure, not a pause.
  std::vector<uint8_t> loud(n);
  for (size_t k = 0; k < n; ++k) loud[k] = s.frames[k].db > threshold;
  const size_t stop = hops(settings.stopSeconds);
  for (size_t k = 0; k < n;) {
    size_t end = k;
    while (end < n && loud[end] == loud[k]) ++end;
    if (!loud[k] && k > 0 && end < n && end - k < stop) std::fill(loud.begin() + long(k), loud.begin() + long(end), uint8_t(1));
    k = end;
  }
  const size_t onset = hops(settings.onsetSeconds), hangover = hops(settings.hangoverSeconds);
  for (size_t k = 0; k < n; ++k) {
    if (!loud[k]) continue;
    const size_t lo = k >= hangover ? k - hangover : 0, hi = std::min(n, k + onset + 1);
    out.probability[k] = *std::max_element(evidence.begin() + long(lo), evidence.begin() + long(hi));
    out.speech[k] = out.probability[k] >= settings.decision;
  }
  return out;
}

}  // namespace prosody::audio
