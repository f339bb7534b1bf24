// The performance: per-frame joint transforms and morph weights, a pure function of the inputs and
// the frame index. This is the animation hand-off: renderer-facing code turns the result into a
// joint-matrix palette and a morph weight array, and never sees audio.
//
// Layers now: breathing (method: "Implement Idle Breathing"), eye blinks, and a mouth driven by
// loudness. Nods, tilts, gestures, gaze and real visemes are later layers; they slot in at
// evaluate() in the method's order (breathing/sway, nod/tilt, gestures, gaze, lip sync).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "animation/rig.h"
#include "animation/skeleton.h"

namespace prosody::anim {

struct PerformanceSettings {
  double fps = 30.0;
  uint64_t seed = 1;                 // blink timing; the same seed gives the same performance
  float speechThreshold = 0.05f;     // RMS (0..1 full scale) above which the speaker is talking
  double phraseBreakSeconds = 0.2;   // below threshold this long = phrase break (full breathing)
  double breathCycleSeconds = 4.0;   // 15 breaths per minute
  double inhaleSeconds = 1.5;        // of the cycle; the rest is exhale
  float breathScale = 0.02f;         // chest Y scale 1.0 .. 1.02 at full amplitude
  float jawMaxDegrees = 14.0f;       // jaw bone opening at full loudness, if no jawOpen morph
};

// Morph channels the performance writes, resolved once by name from the character's channel list.
struct FaceChannels {
  int32_t jawOpen = -1, visemeSil = -1, visemeAa = -1, visemeO = -1, blinkLeft = -1, blinkRight = -1;
  static FaceChannels resolve(std::span<const std::string> channelNames);
};

class Performance {
 public:
  // rms: one value per video frame (see audio::frameRms). morphChannelCount: weights per frame.
  Performance(const Skeleton& skeleton, const HumanoidRig& rig, FaceChannels face, size_t morphChannelCount,
              std::span<const float> rms, const PerformanceSettings& settings);

  uint32_t frameCount() const { return static_cast<uint32_t>(mouthOpen_.size()); }

  // Pose of one frame. local.size() == skeleton size, weights.size() == morphChannelCount.
  // Frames past the end hold the last frame's state.
  void evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights) const;

  // Tracks, exposed for tests and plots: 0..1 mouth opening, breathing amplitude, blink closure.
  std::span<const float> mouthOpen() const { return mouthOpen_; }
  std::span<const float> breathAmplitude() const { return breathAmplitude_; }
  float blinkClosure(uint32_t frame) const;

 private:
  const Skeleton* skeleton_;
  HumanoidRig rig_;
  FaceChannels face_;
  size_t morphChannelCount_;
  PerformanceSettings settings_;
  std::vector<float> mouthOpen_;
  std::vector<float> breathAmplitude_;
  std::vector<double> blinkStarts_;  // seconds
};

}  // namespace prosody::anim
