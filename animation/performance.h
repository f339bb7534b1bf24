// The performance: per-frame joint transforms and morph weights from the audio features, a pure
// function of the features, the parameters, the seed and the frame index. Every event (nods, tilt
// changes, gestures) is decided before the first frame from the whole line, so any frame can be
// evaluated alone and the same inputs give bit-identical poses.
//
// Layers, in the method's order, each adding a delta rotation to the pose the previous left, from
// the character's base pose (base_pose.h: arms hanging, whatever pose the rig was authored in):
//   1. breathing (chest Y scale), hip sway and the weight shifts of the pauses
//   2. nod, tilt and carriage (head)   3. gestures (arms, torso)   3b. brows (face morphs or brow joints)
//   4. gaze (eyes on the target with saccades; the head's base turn)    5. lip sync (morphs, jaw)
// On the head, gaze is the base rotation and nod and tilt are applied on top of it. The brows sit
// after the head and the gestures and before the gaze: the method has pitch drive "head tilt and
// eyebrow movement" together, speech-driven at the head's medium rate, and the brows write morphs
// that only the eye layers (blinks, VRM look expressions) and the lip sync write after them, so a
// map that binds a brow shape into a viseme or a blink still has the last word, as the mouth and
// eyes must.
//
// Every pause releases the head, the gestures and the brows by min(its start + 1 s, its end): a
// return whose time depended on the pause's length (a blend) left a short pause's tilt standing.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "animation/audio/features.h"
#include "animation/face_map.h"
#include "animation/lipsync.h"
#include "animation/params.h"
#include "animation/rig.h"
#include "animation/skeleton.h"

namespace prosody::anim {

struct PerformanceContext {
  double fps = 30.0;
  uint64_t seed = 1;
  glm::vec3 gazeTarget{0.0f, 1.6f, 3.0f};  // model space, metres: where the eyes look (the camera)
  // From character space (x its left, y up, z its forward) to model space: every layer's deltas are
  // authored facing +Z and turned with the character (VRM 0.x faces -Z, for one).
  glm::quat facing = glm::identity<glm::quat>();
  // The pose every layer starts from (computeBasePose), one transform per joint; empty: the rest pose.
  std::vector<Transform> basePose;
  // A listener's backchannel nods (a dialogue scene: in the speaker's pauses and at phrase ends),
  // seconds at which each begins. They are small (the nod range's lower third), and not released
  // by the listener's own silence, which is where they happen.
  std::vector<double> backchannelNods;
  // A speaker's gaze aversions (a dialogue scene: at the start of its turns), seconds [start, end):
  // the gaze turns away from gazeTarget, aside and down, and back by the end.
  std::vector<std::pair<double, double>> gazeAversions;
};

struct PerformanceEvent {
  std::string kind;   // "nod", "tilt", "gesture", "brow", "weightShift", "pause", "phraseBreak"
  std::string name;   // gesture name; tilt: "left" / "right" / "neutral"; brow: "raise"; weightShift: the leg it goes to
  double start = 0.0, peak = 0.0, end = 0.0;  // seconds
  double degrees = 0.0;                       // nod depth, tilt target, the weight shift's hip drop
  double weight = 0.0;                        // brow: the raise's weight at its apex, 0..1
  // The feature values at the trigger frame.
  float loudness = 0.0f, average = 0.0f, broadband = 0.0f, semitones = 0.0f;
};

class Performance {
 public:
  // `visemes` is the lip-sync track (lipSyncFromAudio / lipSyncFromPhones); empty keeps the mouth shut.
  Performance(const Skeleton& skeleton, const HumanoidRig& rig, FaceMap face, size_t morphChannelCount,
              const audio::FeatureTrack& features, VisemeTrack visemes, const PerformanceParams& params,
              const PerformanceContext& context);

  uint32_t frameCount() const { return static_cast<uint32_t>(visemes_.frames.size()); }

  // Pose of one frame. local.size() == skeleton size, weights.size() == morphChannelCount.
  // Frames past the end hold the last frame's state.
  void evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights) const;
  // The model-space matrices the gaze layers need, kept by a caller that evaluates frame after
  // frame so that no frame allocates (the render loop). Its contents between calls mean nothing.
  using Scratch = std::vector<glm::mat4>;
  void evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights, Scratch& scratch) const;

  const std::vector<PerformanceEvent>& events() const { return events_; }
  std::span<const Transform> basePose() const { return base_; }  // what every frame starts from
  const HumanoidRig& rig() const { return rig_; }  // the roles it plays on, bone-map overrides included
  const std::vector<std::string>& warnings() const { return warnings_; }  // layers skipped for missing bones

  // Tracks, for tests, plots and the motion report.
  std::span<const float> mouthOpen() const { return visemes_.aperture; }  // the lip-sync aperture, 0..1
  const VisemeTrack& visemes() const { return visemes_; }
  // Where the gaze is aimed at time t from `from` (model space): the context's target, or during a
  // gaze aversion that target turned aside and down about `from`.
  glm::vec3 gazeTargetAt(double t, const glm::vec3& from) const;
  // How far into its aversion the gaze is at time t, 0..1 (0 outside every aversion).
  float aversionAt(double t) const;
  const FaceMap& face() const { return face_; }
  std::span<const float> breathAmplitude() const { return breathAmplitude_; }
  std::span<const float> nodDegrees() const { return nodDegrees_; }
  std::span<const float> tiltDegrees() const { return tiltDegrees_; }
  std::span<const float> browWeight() const { return browWeight_; }
  std::span<const glm::vec3> carriageDegrees() const { return carriage_; }  // pitch, yaw, roll of the head's carriage   // 0..1, whether or not the face can show it
  std::span<const float> weightShift() const { return weightShift_; } // -1 (right leg) .. 1 (left leg)
  // 1 outside pauses; in a pause it falls to 0 by min(start + 1 s, end): what the head, the gestures
  // and the brows are multiplied by.
  std::span<const float> pauseRelease() const { return release_; }
  float blinkClosure(uint32_t frame) const;
  float gestureWeight(uint32_t frame) const;  // 0..1 envelope of the active gesture
  // How far nod, tilt and gesture turn the head from its gaze-neutral pose (degrees).
  float headOffsetDegrees(uint32_t frame) const;

 private:
  struct ActiveGesture {
    size_t pool;
    double start, easeIn, hold, easeOut;
  };
  void planNods(const audio::FeatureTrack& f);
  void settleNodEvents(size_t firstNod);
  void planTilts(const audio::FeatureTrack& f);
  void planTiltsAt(const audio::FeatureTrack& f, double semitonesToTilt);
  void planGestures(const audio::FeatureTrack& f, uint64_t seed);
  void planGaze(uint64_t seed);
  void planPauseRelease(const audio::FeatureTrack& f);
  void planBrows(const audio::FeatureTrack& f);
  void planCarriage(const audio::FeatureTrack& f, uint64_t seed);
  void planWeightShifts(const audio::FeatureTrack& f, uint64_t seed);
  // Seconds from frame i to the start of the next pause, or to its deadline (min(start + 1 s, end)),
  // negative inside one; 1e9 when no pause follows.
  double secondsToPause(size_t i) const;
  double secondsToPauseDeadline(size_t i) const;
  void planHeadSteadying();
  // The layers of evaluate(), in the order it applies them.
  void poseBreathSwayAndWeight(uint32_t i, double t, std::span<Transform> local) const;
  glm::quat headGazeBase(double t, std::span<Transform> local, Scratch& model) const;
  void poseGestures(uint32_t frame, double t, std::span<Transform> local) const;
  void poseBrows(uint32_t i, std::span<Transform> local, std::span<float> weights) const;
  void poseEyes(double t, std::span<Transform> local, Scratch& model) const;
  void poseLookExpressions(double t, std::span<Transform> local, std::span<float> weights, Scratch& model) const;
  void addRotation(std::span<Transform> local, int32_t joint, const glm::quat& characterSpace) const;

  const Skeleton* skeleton_;
  HumanoidRig rig_;
  FaceMap face_;
  VisemeTrack visemes_;
  size_t morphChannelCount_;
  PerformanceParams params_;
  PerformanceContext context_;
  std::vector<Transform> base_;        // the base pose every frame starts from
  std::vector<glm::quat> parentRest_;  // model-space rotation of each joint's parent in the base pose
  std::vector<float> breathAmplitude_, nodDegrees_, tiltDegrees_, browWeight_, weightShift_, release_;
  std::vector<glm::vec3> carriage_;
  std::vector<std::pair<size_t, size_t>> pauses_;  // frame ranges [start, end) of the pauses
  glm::vec3 hipsLeft_{0.0f};                 // one metre to the character's left in the hips' parent frame
  double legLength_ = 0.9;                   // hip to ankle in the base pose, metres
  std::vector<glm::vec3> browUp_;            // per face_.browJoints: a millimetre up, in the joint's parent frame
  std::vector<ActiveGesture> gestures_;
  std::vector<glm::quat> headSteady_;  // per frame, character space: what keeps the head steady over a gesturing torso
  std::vector<double> blinkStarts_;
  std::vector<std::pair<double, glm::vec2>> saccades_;  // time, (yaw, pitch) offset in degrees
  std::vector<PerformanceEvent> events_;
  std::vector<std::string> warnings_;
};

}  // namespace prosody::anim
