// The method's four per-frame features (amplitude, pitch, spectral bands, pauses), in two modes.
//
// Frame i describes time t_i = i / fps. In `faithful` mode the analysis window (2048 samples)
// ends at t_i, as a browser's AnalyserNode read at that instant sees it; in `robust` mode it is
// centred on t_i. Every value is computed before the first video frame, so any frame can be read
// alone. See animation/audio/README.md for each definition and unit.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace prosody::audio {

enum class AnalysisMode {
  Faithful,  // Web Audio AnalyserNode semantics: bytes, Blackman FFT, smoothing, the method's autocorrelation
  Robust,    // float samples, centred windows, per-clip normalisation, McLeod pitch with tracking
};
std::string_view modeName(AnalysisMode mode);

struct FeatureSettings {
  AnalysisMode mode = AnalysisMode::Robust;
  double fps = 30.0;
  size_t fftSize = 2048;            // analysis window (samples)
  int movingAverageFrames = 15;     // method: 10..20 frames
  float peakRatio = 1.3f;           // method: RMS more than 30% above the moving average
  float emphasisRatio = 1.5f;       // method: RMS above 150% of the moving average...
  float onsetRise = 0.4f;           // ...and broadband energy up more than 40% on the previous frame
  float pauseRms = 0.05f;           // method: RMS below 0.05...
  double pauseSeconds = 0.3;        // ...for more than 300 ms
  float speechThreshold = 0.05f;    // phrase break: below this...
  double phraseBreakSeconds = 0.2;  // ...for more than 200 ms
  // faithful
  double browserFrameRate = 60.0;   // the rate a page polls the analyser (requestAnimationFrame); smoothing runs per poll
  int renderQuantum = 128;          // a poll sees the context at the next multiple of this many samples
  double smoothingTimeConstant = 0.8;
  int pitchEveryFrames = 4;         // method: every 3..5 frames, held between updates
  // robust
  double minPitchHz = 60.0, maxPitchHz = 500.0;
  float voicingClarity = 0.7f;      // McLeod clarity needed for a voiced frame
  float speechLowEnergyShare = 0.15f;  // and at least this share of "low-energy" frames within +-0.75 s
  float loudnessTarget = 0.25f;     // the clip's 95th-percentile speech RMS is scaled to this
  bool voiceActivity = true;        // peaks, emphasis, voicing, pauses and phrase breaks follow the voice activity detector
};

struct FeatureFrame {
  float rms = 0.0f;          // 0..1 full scale (faithful: the method's byte RMS / 128; robust: float RMS)
  float loudness = 0.0f;     // what the thresholds see: faithful = rms; robust = rms x the clip's gain, <= 1
  float rmsAverage = 0.0f;   // mean loudness of the previous movingAverageFrames frames
  float envelope = 0.0f;     // robust: attack 30 ms / release 200 ms follower of loudness; faithful: = rmsAverage
  bool peak = false;         // loudness > peakRatio x rmsAverage
  bool emphasis = false;     // loudness > emphasisRatio x rmsAverage and broadband > (1 + onsetRise) x previous
  float pitchHz = 0.0f;      // F0, 0 when unvoiced
  bool voiced = false;
  float pitchConfidence = 0.0f;  // 0..1
  float semitones = 0.0f;        // 12 log2(pitchHz / baseline) when voiced, else 0
  float low = 0.0f, mid = 0.0f, high = 0.0f;  // band energies (animation/audio/README.md gives the units per mode)
  float broadband = 0.0f;
  std::array<uint32_t, 3> bandBytes{};  // faithful: sums of getByteFrequencyData over the low, mid, high bins
  bool pause = false;        // loudness < pauseRms for more than pauseSeconds
  bool phraseBreak = false;  // loudness < speechThreshold for more than phraseBreakSeconds
  float speechProbability = 0.0f;  // voice activity at t_i, 0..1 (both modes; only robust is gated by it)
  bool speech = false;             // someone is speaking at t_i
};

struct FeatureTrack {
  FeatureSettings settings;
  double sampleRate = 0.0;
  float pitchBaselineHz = 0.0f;  // median F0 of the voiced frames, 0 if none
  float loudnessGain = 1.0f;     // robust: the per-clip gain from rms to loudness
  double windowEndOffsetSeconds = 0.0;  // where the window ends relative to t_i (faithful 0, robust +N/2/fs)
  std::vector<FeatureFrame> frames;
};

struct SpeechAnalysis;

// Analyses `frameCount` frames of a mono signal (-1..1) at `sampleRate`. Voice activity comes from
// `speech` (analyzeSpeech of the same samples) when given, else from analysing them here. In robust
// mode with settings.voiceActivity, every speech cue is gated by it: peaks, emphasis and voicing
// happen only in speech, and pauses and phrase breaks are runs without speech or under the level
// thresholds. Faithful mode reports the detector and keeps the method's plain RMS rules.
FeatureTrack analyzeFeatures(std::span<const float> samples, double sampleRate, uint32_t frameCount,
                             const FeatureSettings& settings, const SpeechAnalysis* speech = nullptr);

}  // namespace prosody::audio
