// Lip sync: the 15 Oculus visemes per video frame, from the audio alone or from phone timings of a
// transcript aligned to it. The method's last layer; it writes face morph targets (and, on a
// character without mouth morphs, the jaw) only.
//
// Both paths label the speech every 10 ms (audio::SpeechAnalysis), merge shapes held for less than
// minShapeSeconds into their neighbours (closures may be shorter: lips really do meet for 30 ms),
// then blend the labels with attack/release followers and anticipate the sound by leadSeconds, so
// that shapes crossfade instead of switching. See animation/README.md, "Lip sync", for the rules and numbers.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "animation/audio/speech_frames.h"

namespace prosody::anim {

// Oculus/Meta OVRLipSync order (XrFaceTrackingVisemeMETA). I, O, U are OVR's ih, oh, ou.
enum class Viseme : uint8_t { Sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, I, O, U, Count };
inline constexpr size_t kVisemeCount = static_cast<size_t>(Viseme::Count);
using VisemeWeights = std::array<float, kVisemeCount>;

std::string_view visemeName(Viseme v);  // "sil", "PP", ..., "aa", "E", "I", "O", "U"
bool visemeFromName(std::string_view name, Viseme& v);
// How far each shape opens the jaw, 0..1 (aa = 1); closures 0. Used for the jaw and the aperture.
float visemeAperture(Viseme v);

// One phone of an aligned transcript: ARPAbet without stress digits ("AA", "P") or "SIL".
struct PhoneTiming {
  std::string phone;
  double start = 0.0, end = 0.0;  // seconds
  int32_t word = -1;              // index into the transcript's words, -1 for silence
};

// The viseme (and, for diphthongs, the second half's viseme) of an ARPAbet phone; false if unknown.
// Diphthongs AY AW EY OW OY split 60/40 (as Rhubarb does); HH takes the next vowel's shape.
bool visemesForPhone(std::string_view arpabet, Viseme& first, Viseme& second);

struct LipSyncSettings {
  double minShapeSeconds = 0.08;      // shapes held under ~60 ms read as flicker; Rhubarb uses 70 ms
  double minClosureSeconds = 0.03;    // a closure (PP) may be as short as a real one
  double holdGapSeconds = 0.12;       // quieter gaps shorter than this hold the shape (Rhubarb: 120 ms)
  double attackSeconds = 0.04;        // a shape forms in ~40 ms (research 3.6: 40-80 ms)...
  double closureAttackSeconds = 0.025;  // ...lips meet faster, so closures are not lost in the blend
  double releaseSeconds = 0.035;      // and hands over to the next within two video frames;
  double silenceReleaseSeconds = 0.015;  // at the end of speech the lips close in ~50 ms
  double leadSeconds = 0.02;          // the mouth moves ahead of the sound (sound lagging picture is tolerated to ~125 ms, ITU-R BT.1359)
  float speechRangeDb = 30.0f;        // opening goes 0..1 over the 30 dB below loud speech
  float dipDb = 12.0f;                // a closure: this far below both sides within 120 ms
  float murmurCentroidRatio = 0.6f;   // voiced with the spectral centroid under this share of the clip's voiced median: a murmur (nn)
  bool voiceActivity = true;          // the mouth moves only where the voice activity detector hears speech
};

struct VisemeCue {
  double start = 0.0, end = 0.0;  // seconds, the shape's span after merging
  Viseme viseme = Viseme::Sil;
};

struct VisemeTrack {
  double fps = 30.0;
  std::string source;                 // "audio" or "transcript"
  std::vector<VisemeWeights> frames;  // per video frame; weights[Sil] = 1 - the rest
  std::vector<float> aperture;        // per frame: sum of weight x visemeAperture, 0..1
  std::vector<float> openWeight;      // per frame: total weight of shapes that part the lips
  std::vector<VisemeCue> cues;        // the shape sequence (for cue files and the event log)
};

// From the audio alone: level (opening), LPC formants normalised per clip (vowel shape, Lobanov
// z-scores against formant templates), voiced murmurs with their power low (nn: nasals, voice
// bars), high-band frication (SS, CH, FF), unvoiced bursts (DD), short dips before a burst (PP),
// silence (sil).
VisemeTrack lipSyncFromAudio(const audio::SpeechAnalysis& speech, double fps, uint32_t frameCount,
                             const LipSyncSettings& settings = {});

// From aligned phones: shapes from the phone table, strength from the audio level.
VisemeTrack lipSyncFromPhones(std::span<const PhoneTiming> phones, const audio::SpeechAnalysis& speech, double fps,
                              uint32_t frameCount, const LipSyncSettings& settings = {});

// Rhubarb Lip Sync's mouth shapes A-H and X for 2D pipelines, from the cues: A closed (PP),
// B clenched (most consonants, I), C open (E), D wide (aa), E rounded (O, RR), F puckered (U),
// G F/V (FF), H tongue up (nn), X rest (sil). Neighbours with the same shape are joined.
struct MouthCue {
  double start = 0.0, end = 0.0;
  char shape = 'X';
};
std::vector<MouthCue> rhubarbCues(const VisemeTrack& track);

// Pause frames for the measurements: video frames inside runs without speech longer than `minSeconds`
// (below the level lipSyncFromAudio uses, or not speech to the voice activity detector).
std::vector<uint8_t> pauseFrames(const audio::SpeechAnalysis& speech, double fps, uint32_t frameCount, double minSeconds = 0.2);

// The speech amplitude envelope at the video rate: RMS of the 25 ms window (a low-pass of the
// rectified signal at roughly 20 Hz, the usual definition in speech science) over the loud-speech
// level, clamped to 0..1.
std::vector<float> speechEnvelope(const audio::SpeechAnalysis& speech, double fps, uint32_t frameCount);

struct LipSyncMetrics {
  size_t pauseFrames = 0;            // frames inside pauses: a pause's first and last frames excluded,
                                     // they are the blend from and to speech (no shape may snap)
  double closedInPauses = 0.0;       // share of those with openWeight < 0.05
  double closedInPausesAll = 0.0;    // the same over every pause frame, edges included
  double envelopeCorrelation = 0.0;  // Pearson r of openWeight against the given envelope
  size_t shapeRuns = 0;              // runs of the frame-wise dominant shape
  double flickerShare = 0.0;         // share of those runs shorter than 60 ms
};
LipSyncMetrics measureLipSync(const VisemeTrack& track, std::span<const float> envelope, std::span<const uint8_t> pauses);

}  // namespace prosody::anim
