// The base pose: the stance every layer of the performance plays from, computed once per character
// from its humanoid roles. Characters are authored in a T-pose or an A-pose; people stand with their
// arms hanging. The natural base pose swings each upper arm down to hang a little out from the body
// and a little forward, bends the elbow, turns the forearm so the palm faces the thigh (thumb
// forward) and curls every finger joint slightly, all as character-space rotations conjugated into
// each joint's frame, so it holds on any bone axes and any facing. An arm that already hangs
// naturally is left as the rig has it.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "animation/rig.h"
#include "animation/skeleton.h"

namespace prosody::anim {

// How the rest pose holds its arms, from the mean angle between the upper arms and the spine's
// downward direction: T-pose from 65 degrees, A-pose from 30, arms down below.
enum class RestPoseClass : uint8_t { TPose, APose, ArmsDown, NoArms };
std::string_view restPoseClassName(RestPoseClass c);  // "T-pose", "A-pose", "arms down", "no arms"

struct BasePoseSpec {
  enum class Kind : uint8_t { Natural, Rest, Custom };
  Kind kind = Kind::Natural;
  // Custom: rotations in degrees about character-space x (pitch forward), y (turn left) and z (roll),
  // composed like the gestures' (y * x * z), applied to the rest pose parents first.
  std::vector<std::pair<Bone, glm::vec3>> degrees;
};

// The natural stance's targets. Defaults in the middle of the ranges a relaxed standing person shows:
// upper arms 8-15 degrees out from the body and a little forward, elbows bent 10-20 degrees.
struct NaturalPoseTargets {
  float abductionDegrees = 11.0f;  // upper arm out from the vertical, away from the body
  float forwardDegrees = 6.0f;     // upper arm forward of the vertical
  float elbowDegrees = 15.0f;      // forearm bent forward from the upper arm
  float fingerCurlDegrees = 10.0f; // every finger joint, towards the palm
  float thumbCurlDegrees = 6.0f;
};

struct BasePose {
  RestPoseClass restClass = RestPoseClass::NoArms;
  std::vector<Transform> local;    // one per skeleton joint: the pose every frame starts from
  std::vector<std::string> notes;  // what was changed and why ("leftUpperArm: 79 deg down"), for inspect
};

// `centroids`, one per joint or empty: the rest model-space centroid of the vertices each joint
// deforms most (NaN where none). Where a rig has no hand joint, the hand is the mean of the forearm's
// child joints, or without those (CesiumMan, RiggedFigure) the forearm's centroid. `facing` turns character space (x left, y up, z forward) into model space.
BasePose computeBasePose(const Skeleton& skeleton, const HumanoidRig& rig, const glm::quat& facing, std::span<const glm::vec3> centroids,
                         const BasePoseSpec& spec, const NaturalPoseTargets& targets = {});

// One arm of a pose, measured in character space.
struct ArmMeasure {
  bool valid = false;               // the rig has the upper arm, the forearm and a hand (joint or centroid)
  float upperArmToSpineDegrees = 0; // between the upper arm (shoulder joint to elbow) and the spine's downward direction
  float elbowBendDegrees = 0;       // between the upper arm and the forearm (elbow to hand); 0 is straight
  float handDrop = 0;               // (shoulder - hand height) / (shoulder - hips height); 1/3 or more is well below
  float thighClearance = 0;         // least distance of the hand to a thigh segment or the hips joint, in hip widths
};
struct PoseMeasure {
  std::array<ArmMeasure, 2> arms;  // left, right
};
PoseMeasure measurePose(const Skeleton& skeleton, const HumanoidRig& rig, const glm::quat& facing, std::span<const Transform> local,
                        std::span<const glm::vec3> centroids);

// Character-space rotation from degrees about x (pitch forward), y (turn left), z (roll): y * x * z.
glm::quat characterRotation(glm::vec3 degrees);

// How far a joint has turned from `base` to `now` (both model space), in degrees about the
// character's x (pitch forward), y and z (roll): the turn's rotation vector in character space,
// in double (small angles, no Euler order to choose). What the motion report and the head carriage
// measure the head by.
glm::dvec3 turnDegrees(const glm::quat& now, const glm::quat& base, const glm::quat& facing);

}  // namespace prosody::anim
