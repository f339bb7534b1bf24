#include "animation/base_pose.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace prosody::anim {
namespace {

constexpr float kTPoseDegrees = 65.0f, kAPoseDegrees = 30.0f;
// An arm already within these is "hanging naturally" and keeps the rig's own pose: the ranges the
// tests demand of every base pose (upper arm 5-25 degrees from the spine, elbow 5-30).
constexpr float kHangingMin = 5.0f, kHangingMax = 25.0f, kElbowMin = 5.0f, kElbowMax = 30.0f;
// Hands hang at least this many hip widths (the distance between the upper-leg joints) from the
// thigh bones: a thigh's radius is about half a hip width, a wrist's a sixth, plus room for the sway.
constexpr float kClearance = 0.75f;

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

float degreesBetween(glm::vec3 a, glm::vec3 b) {
  return glm::degrees(std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0f, 1.0f)));
}

// The shortest rotation taking direction a to direction b (both unit).
glm::quat arc(glm::vec3 a, glm::vec3 b) {
  const float d = glm::dot(a, b);
  if (d < -0.9999f) {
    glm::vec3 axis = glm::cross(a, glm::vec3(1, 0, 0));
    if (glm::length(axis) < 1e-3f) axis = glm::cross(a, glm::vec3(0, 1, 0));
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  const glm::vec3 c = glm::cross(a, b);
  return glm::normalize(glm::quat(1.0f + d, c.x, c.y, c.z));
}

// Finger type of a joint under a hand, from its name: 0 thumb, 1 index .. 4 little, -1 none.
// Named words first (Mixamo "LeftHandIndex1", VRM "IndexFinger1_L", ours "index1.L"), then
// 3ds Max Biped's numbered "Bip01 L Finger0" .. "Finger4" (Rocketbox).
int fingerType(std::string_view joint) {
  const std::string n = normalizeJointName(joint);
  static constexpr std::array<std::pair<std::string_view, int>, 6> kWords = {
      {{"thumb", 0}, {"index", 1}, {"middle", 2}, {"ring", 3}, {"little", 4}, {"pinky", 4}}};
  for (const auto& [word, type] : kWords)
    if (n.find(word) != std::string::npos) return type;
  if (const size_t at = n.find("finger"); at != std::string::npos && at + 6 < n.size() && n[at + 6] >= '0' && n[at + 6] <= '4')
    return n[at + 6] - '0';
  return -1;
}

// A pose being built or measured: local transforms, their model matrices, character-space points.
struct Posed {
  const Skeleton& skeleton;
  glm::quat facing;
  std::span<const glm::vec3> centroids;
  std::vector<glm::mat4> restModel;
  std::vector<Transform> local;
  std::vector<glm::mat4> model;
  std::vector<std::vector<int32_t>> children;

  Posed(const Skeleton& s, const glm::quat& f, std::span<const glm::vec3> c, std::span<const Transform> pose)
      : skeleton(s), facing(f), centroids(c), restModel(s.size()), local(pose.begin(), pose.end()), model(s.size()), children(s.size()) {
    localToModel(s, s.rest, restModel);
    localToModel(s, local, model);
    for (size_t j = 0; j < s.size(); ++j)
      if (s.parents[j] != kNoParent) children[size_t(s.parents[j])].push_back(int32_t(j));
  }

  glm::vec3 at(int32_t j) const { return glm::inverse(facing) * glm::vec3(model[size_t(j)][3]); }

  // Where the hand is: its joint; else the mean of the forearm's child joints (RobotExpressive's
  // palms and thumb); else the forearm's vertex centroid, carried by the forearm's motion.
  bool hand(const HumanoidRig& rig, Bone handBone, Bone lowerBone, glm::vec3& out) const {
    if (rig.has(handBone)) {
      out = at(rig[handBone]);
      return true;
    }
    const int32_t l = rig[lowerBone];
    if (l >= 0 && !children[size_t(l)].empty()) {
      out = glm::vec3(0.0f);
      for (int32_t c : children[size_t(l)]) out += at(c);
      out /= float(children[size_t(l)].size());
      if (glm::length(out - at(l)) > 1e-6f) return true;
    }
    if (l < 0 || size_t(l) >= centroids.size() || !finite(centroids[size_t(l)])) return false;
    const glm::vec3 moved(model[size_t(l)] * glm::inverse(restModel[size_t(l)]) * glm::vec4(centroids[size_t(l)], 1.0f));
    out = glm::inverse(facing) * moved;
    return true;
  }

  // Turns joint j by a character-space rotation about its own pivot (its children follow).
  void rotate(int32_t j, const glm::quat& characterSpace) {
    const int32_t p = skeleton.parents[size_t(j)];
    const glm::quat parent = p == kNoParent ? glm::identity<glm::quat>() : rotationOf(model[size_t(p)]);
    const glm::quat modelSpace = facing * characterSpace * glm::inverse(facing);
    Transform& t = local[size_t(j)];
    t.rotation = glm::normalize(glm::inverse(parent) * modelSpace * parent * t.rotation);
    localToModel(skeleton, local, model);
  }
};

glm::vec3 spineDown(const Posed& p, const HumanoidRig& rig) {
  if (rig.has(Bone::Hips))
    for (Bone top : {Bone::Neck, Bone::Head, Bone::Chest})
      if (rig.has(top)) {
        const glm::vec3 d = p.at(rig[Bone::Hips]) - p.at(rig[top]);
        if (glm::length(d) > 1e-6f) return glm::normalize(d);
      }
  return {0.0f, -1.0f, 0.0f};
}

struct ArmBones {
  Bone shoulder, upper, lower, hand, upperLeg;
  float side;  // +1 left (character +x), -1 right
};
constexpr std::array<ArmBones, 2> kArms = {{{Bone::LeftShoulder, Bone::LeftUpperArm, Bone::LeftLowerArm, Bone::LeftHand, Bone::LeftUpperLeg, 1.0f},
                                            {Bone::RightShoulder, Bone::RightUpperArm, Bone::RightLowerArm, Bone::RightHand, Bone::RightUpperLeg, -1.0f}}};

float distanceToSegment(glm::vec3 p, glm::vec3 a, glm::vec3 b) {
  const glm::vec3 ab = b - a;
  const float t = glm::dot(ab, ab) > 0.0f ? std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

ArmMeasure measureArm(const Posed& p, const HumanoidRig& rig, const ArmBones& arm) {
  ArmMeasure m;
  glm::vec3 hand;
  if (!rig.has(arm.upper) || !rig.has(arm.lower) || !p.hand(rig, arm.hand, arm.lower, hand)) return m;
  const glm::vec3 shoulder = p.at(rig[arm.upper]), elbow = p.at(rig[arm.lower]);
  m.valid = true;
  m.upperArmToSpineDegrees = degreesBetween(elbow - shoulder, spineDown(p, rig));
  m.elbowBendDegrees = degreesBetween(elbow - shoulder, hand - elbow);
  if (rig.has(Bone::Hips)) {
    const float hips = p.at(rig[Bone::Hips]).y;
    m.handDrop = shoulder.y > hips ? (shoulder.y - hand.y) / (shoulder.y - hips) : 0.0f;
  }
  if (rig.has(Bone::LeftUpperLeg) && rig.has(Bone::RightUpperLeg)) {
    const float hipWidth = glm::length(p.at(rig[Bone::LeftUpperLeg]) - p.at(rig[Bone::RightUpperLeg]));
    float nearest = rig.has(Bone::Hips) ? glm::length(hand - p.at(rig[Bone::Hips])) : 1e30f;
    for (auto [upper, lower] : {std::pair{Bone::LeftUpperLeg, Bone::LeftLowerLeg}, std::pair{Bone::RightUpperLeg, Bone::RightLowerLeg}})
      if (rig.has(upper) && rig.has(lower)) nearest = std::min(nearest, distanceToSegment(hand, p.at(rig[upper]), p.at(rig[lower])));
    m.thighClearance = hipWidth > 0.0f ? nearest / hipWidth : 0.0f;
  }
  return m;
}

std::string note(const char* format, double a, double b = 0.0) {
  char text[160];
  std::snprintf(text, sizeof(text), format, a, b);
  return text;
}

// The hand's finger joints by type, the shallowest of each type first (the finger's base).
struct Hand {
  std::array<int32_t, 5> base{-1, -1, -1, -1, -1};
  std::vector<std::pair<int32_t, int>> joints;  // (joint, type), parents first
};
Hand fingersOf(const Posed& p, int32_t hand) {
  Hand h;
  std::vector<int32_t> stack = {hand};
  while (!stack.empty()) {
    const int32_t j = stack.back();
    stack.pop_back();
    for (int32_t c : p.children[size_t(j)]) {
      const int type = fingerType(p.skeleton.names[size_t(c)]);
      if (type >= 0) {
        h.joints.emplace_back(c, type);
        if (h.base[size_t(type)] < 0) h.base[size_t(type)] = c;
      }
      stack.push_back(c);
    }
  }
  std::sort(h.joints.begin(), h.joints.end());  // skeleton order is parents first
  return h;
}

// The thumb side of the palm: from the outermost finger's base to the innermost's (or the thumb's).
bool acrossPalm(const Posed& p, const Hand& h, glm::vec3& out) {
  int inner = -1, outer = -1;
  for (int t = 1; t <= 4; ++t)
    if (h.base[size_t(t)] >= 0) {
      if (inner < 0) inner = t;
      outer = t;
    }
  if (inner >= 0 && outer > inner) out = p.at(h.base[size_t(inner)]) - p.at(h.base[size_t(outer)]);
  else if (inner >= 0 && h.base[0] >= 0) out = p.at(h.base[0]) - p.at(h.base[size_t(inner)]);
  else return false;
  return glm::length(out) > 1e-6f;
}

void naturalArm(Posed& p, const HumanoidRig& rig, const ArmBones& arm, const NaturalPoseTargets& goal, std::vector<std::string>& notes) {
  const std::string role(boneName(arm.upper));
  const ArmMeasure before = measureArm(p, rig, arm);
  if (!before.valid) {
    if (rig.has(arm.upper)) notes.push_back(role + ": no forearm or hand to aim; left as it is");
    return;
  }
  const bool hanging = before.upperArmToSpineDegrees >= kHangingMin && before.upperArmToSpineDegrees <= kHangingMax;
  const bool bent = before.elbowBendDegrees >= kElbowMin && before.elbowBendDegrees <= kElbowMax;
  if (hanging && bent) {
    notes.push_back(note((role + ": hangs naturally (%.0f deg from the spine, elbow %.0f deg); left as it is").c_str(), before.upperArmToSpineDegrees,
                         before.elbowBendDegrees));
    return;
  }
  const int32_t upper = rig[arm.upper], lower = rig[arm.lower];
  const std::vector<Transform> start = p.local;
  // The upper arm down, out by the abduction and forward by the forward swing; the forearm bent
  // forward from it, in the plane of the upper arm and the forward axis. A bulky figure (the robot's
  // mitts, a heavy costume) needs its arms further out to clear the thighs: the abduction grows in
  // 2-degree steps, up to the natural range's 25, until the hand is kClearance hip widths away.
  glm::vec3 hang, forearm;
  float abduction = goal.abductionDegrees;
  for (;; abduction += 2.0f) {
    localToModel(p.skeleton, p.local = start, p.model);
    const float out = glm::radians(abduction), fwd = glm::radians(goal.forwardDegrees);
    hang = glm::normalize(glm::vec3(arm.side * std::sin(out), -std::cos(out), std::sin(fwd)));
    p.rotate(upper, arc(glm::normalize(p.at(lower) - p.at(upper)), hang));
    glm::vec3 hand;
    p.hand(rig, arm.hand, arm.lower, hand);
    const glm::vec3 ahead = glm::normalize(glm::vec3(0, 0, 1) - glm::dot(glm::vec3(0, 0, 1), hang) * hang);
    const float bend = glm::radians(goal.elbowDegrees);
    forearm = glm::normalize(std::cos(bend) * hang + std::sin(bend) * ahead);
    p.rotate(lower, arc(glm::normalize(hand - p.at(lower)), forearm));
    if (measureArm(p, rig, arm).thighClearance >= kClearance || abduction + 2.0f > kHangingMax - 1.0f) break;
  }
  notes.push_back(note((role + ": %.0f deg from the spine -> %.0f").c_str(), before.upperArmToSpineDegrees, degreesBetween(hang, glm::vec3(0, -1, 0))));
  notes.push_back(note((std::string(boneName(arm.lower)) + ": elbow %.0f deg -> %.0f").c_str(), before.elbowBendDegrees, goal.elbowDegrees));

  if (!rig.has(arm.hand)) return;
  const Hand fingers = fingersOf(p, rig[arm.hand]);
  glm::vec3 across;
  if (!acrossPalm(p, fingers, across)) return;
  // The palm faces the thigh when its thumb side points forward: twist the forearm about its own
  // axis until it does.
  const glm::vec3 a = glm::normalize(across - glm::dot(across, forearm) * forearm);
  const glm::vec3 want = glm::normalize(glm::vec3(0, 0, 1) - glm::dot(glm::vec3(0, 0, 1), forearm) * forearm);
  const float twist = std::atan2(glm::dot(glm::cross(a, want), forearm), glm::dot(a, want));
  p.rotate(lower, glm::angleAxis(twist, forearm));
  notes.push_back(note((std::string(boneName(arm.lower)) + ": turned %.0f deg so the palm faces the thigh").c_str(), glm::degrees(twist)));

  // Fingers curl towards the palm. The palm's normal points to the body's midline: for the left hand
  // forearm x thumb-side, for the right thumb-side x forearm.
  const glm::vec3 palm = arm.side > 0 ? glm::cross(forearm, want) : glm::cross(want, forearm);
  size_t curled = 0;
  for (const auto& [j, type] : fingers.joints) {
    if (p.children[size_t(j)].empty()) continue;  // an end joint: nothing to turn
    const glm::vec3 along = p.at(p.children[size_t(j)].front()) - p.at(j);
    const glm::vec3 axis = glm::cross(along, palm);
    if (glm::length(along) < 1e-6f || glm::length(axis) < 1e-3f * glm::length(along)) continue;
    const float degrees = type == 0 ? goal.thumbCurlDegrees : goal.fingerCurlDegrees;
    p.rotate(j, glm::angleAxis(glm::radians(degrees), glm::normalize(axis)));
    ++curled;
  }
  if (curled) notes.push_back(note((std::string(boneName(arm.hand)) + ": %.0f finger joints curled").c_str(), double(curled)));
}

}  // namespace

glm::quat characterRotation(glm::vec3 degrees) {
  const glm::vec3 r = glm::radians(degrees);
  return glm::angleAxis(r.y, glm::vec3(0, 1, 0)) * glm::angleAxis(r.x, glm::vec3(1, 0, 0)) * glm::angleAxis(r.z, glm::vec3(0, 0, 1));
}

glm::dvec3 turnDegrees(const glm::quat& now, const glm::quat& base, const glm::quat& facing) {
  const glm::dquat f(facing);
  glm::dquat d = glm::inverse(f) * glm::dquat(now) * glm::inverse(glm::dquat(base)) * f;
  if (d.w < 0.0) d = -d;
  const glm::dvec3 v(d.x, d.y, d.z);
  const double sine = glm::length(v);
  return sine > 0.0 ? v / sine * glm::degrees(2.0 * std::atan2(sine, d.w)) : glm::dvec3(0.0);
}

std::string_view restPoseClassName(RestPoseClass c) {
  switch (c) {
    case RestPoseClass::TPose: return "T-pose";
    case RestPoseClass::APose: return "A-pose";
    case RestPoseClass::ArmsDown: return "arms down";
    case RestPoseClass::NoArms: break;
  }
  return "no arms";
}

PoseMeasure measurePose(const Skeleton& skeleton, const HumanoidRig& rig, const glm::quat& facing, std::span<const Transform> local,
                        std::span<const glm::vec3> centroids) {
  const Posed p(skeleton, facing, centroids, local);
  PoseMeasure m;
  for (size_t a = 0; a < kArms.size(); ++a) m.arms[a] = measureArm(p, rig, kArms[a]);
  return m;
}

BasePose computeBasePose(const Skeleton& skeleton, const HumanoidRig& rig, const glm::quat& facing, std::span<const glm::vec3> centroids,
                         const BasePoseSpec& spec, const NaturalPoseTargets& targets) {
  BasePose out;
  Posed p(skeleton, facing, centroids, skeleton.rest);
  float sum = 0.0f;
  int arms = 0;
  for (const ArmBones& arm : kArms) {
    if (!rig.has(arm.upper) || !rig.has(arm.lower)) continue;
    sum += degreesBetween(p.at(rig[arm.lower]) - p.at(rig[arm.upper]), spineDown(p, rig));
    ++arms;
  }
  if (arms > 0) {
    const float mean = sum / float(arms);
    out.restClass = mean >= kTPoseDegrees ? RestPoseClass::TPose : mean >= kAPoseDegrees ? RestPoseClass::APose : RestPoseClass::ArmsDown;
  }
  switch (spec.kind) {
    case BasePoseSpec::Kind::Rest:
      out.notes.push_back("the rest pose, as the file has it");
      break;
    case BasePoseSpec::Kind::Custom:
      for (size_t b = 0; b < kBoneCount; ++b)  // parents first: roles are listed root to tip
        for (const auto& [bone, degrees] : spec.degrees)
          if (size_t(bone) == b && rig.has(bone)) {
            p.rotate(rig[bone], characterRotation(degrees));
            out.notes.push_back(std::string(boneName(bone)) + ": " + note("(%.1f, ", degrees.x) + note("%.1f, ", degrees.y) + note("%.1f) deg", degrees.z));
          } else if (size_t(bone) == b) {
            out.notes.push_back(std::string(boneName(bone)) + ": no such joint in this rig; ignored");
          }
      break;
    case BasePoseSpec::Kind::Natural:
      for (const ArmBones& arm : kArms) naturalArm(p, rig, arm, targets, out.notes);
      break;
  }
  out.local = std::move(p.local);
  return out;
}

}  // namespace prosody::anim
