// Voice activity: where in a recording someone is speaking, as against noise, music or room tone.
//
// The method's features react to any sound (RMS, peaks, band energy): a dishwasher or a music bed
// would be performed as speech. The robust mode gates every speech behaviour on this detector. It
// reads the 100 Hz speech frames and asks, around each voiced frame, three things that speech has
// and the backgrounds a dialogue recording carries do not all have:
//   - voicing: a clear period of 60-450 Hz in enough of the frames within +-0.5 s (noise has none);
//   - intonation: the pitch glides. The median step between consecutive voiced frames is 0.06-0.2
//     semitones per 10 ms in speech; sustained notes hold it near 0.02 (music);
//   - syllable rhythm: within +-0.75 s, a good share of frames fall below half the local mean energy
//     (Scheirer and Slaney's "low-energy frames"; speech dips between syllables, a music bed does not).
// A voiced frame's evidence is the product of the three, each a linear ramp to 1. The probability of
// a frame is the strongest evidence within the onset and hangover reach (an unvoiced /s/ before a
// vowel, a release after it), over frames loud enough to be speech; a quiet run shorter than a stop
// closure stays speech. Measured figures: animation/audio/README.md, "Voice activity".
#pragma once

#include <cstdint>
#include <vector>

namespace prosody::audio {

struct SpeechAnalysis;

struct VoiceActivitySettings {
  float voicedClarity = 0.6f;          // McLeod clarity of a voiced frame
  float minPitchHz = 60.0f, maxPitchHz = 450.0f;
  double contextSeconds = 0.5;         // voicing and intonation are measured within +- this
  float voicedShareFull = 0.15f;       // share of voiced frames there for full voicing evidence
  float glideLow = 0.03f, glideFull = 0.07f;  // median semitones per 10 ms: no evidence .. full
  double rhythmSeconds = 0.75;         // the low-energy share is measured within +- this
  float lowShareLow = 0.15f, lowShareFull = 0.35f;
  double onsetSeconds = 0.25;          // speech starts up to this long before its first voiced frame
  double hangoverSeconds = 0.25;       // and ends up to this long after its last
  double stopSeconds = 0.15;           // quiet runs shorter than this (stop closures) stay speech
  float decision = 0.5f;               // probability at which a frame is speech
};

struct VoiceActivity {
  std::vector<float> probability;  // per 100 Hz speech frame, 0..1
  std::vector<uint8_t> speech;     // probability >= decision
};

VoiceActivity detectVoiceActivity(const SpeechAnalysis& speech, const VoiceActivitySettings& settings = {});

}  // namespace prosody::audio
