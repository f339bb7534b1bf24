// Short-time speech analysis for lip sync: every 10 ms, the level, the voicing, the first two
// formants and where the spectrum's energy sits. Mouth shapes change faster than the method's
// per-video-frame features resolve (a plosive closure lasts 30-100 ms), so the lip-sync layer reads
// these 100 Hz frames and resamples its result to the video rate.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace prosody::audio {

struct SpeechFrame {
  float db = -120.0f;      // RMS level of the 25 ms window, dBFS
  float clarity = 0.0f;    // McLeod periodicity 0..1 (60-500 Hz): above ~0.6 the frame is voiced
  float f1 = 0.0f;         // first formant, Hz (LPC envelope peak in 200-1100 Hz), 0 when none
  float f2 = 0.0f;         // second formant, Hz (next peak, 600-3000 Hz), 0 when none
  float highShare = 0.0f;  // share of 0-8 kHz power above 4 kHz (fricatives /s/ /sh/ are high)
  float centroidHz = 0.0f; // power-weighted mean frequency of 0-8 kHz
  float pitchHz = 0.0f;    // the period McLeod found (60-500 Hz), 0 when none
};

struct SpeechAnalysis {
  static constexpr double kHopSeconds = 0.01;  // frame k is centred on t = k * kHopSeconds
  std::vector<SpeechFrame> frames;
  float speechDb = -120.0f;  // the clip's loud speech: 95th percentile of frame levels
  float noiseDb = -120.0f;   // its floor: 10th percentile
  std::vector<float> speechProbability;  // per frame, 0..1: voice activity (voice_activity.h)
  std::vector<uint8_t> speech;           // per frame: someone is speaking
};

// The level under which a frame is not speech: within 35 dB of loud speech and 10 dB over the floor;
// on a clip of even level (floor and speech alike) 6 dB under it; never below -70 dBFS, so digital
// silence is never speech.
float activityThresholdDb(const SpeechAnalysis& s);

// Analyses a mono signal (-1..1) at `sampleRate` Hz (8 kHz or more), voice activity included. Cost: about 0.6% of real time on
// one core (animation/README.md, "Lip sync"). Deterministic: a pure function of the samples.
SpeechAnalysis analyzeSpeech(std::span<const float> samples, double sampleRate);

// Formants of one pre-emphasised window by linear prediction (autocorrelation method, Levinson-Durbin,
// `order` poles): peaks of the all-pole envelope 1/|A(e^jw)|. Exposed for tests.
void lpcFormants(std::span<const float> window, double sampleRate, int order, float& f1, float& f2);

}  // namespace prosody::audio
