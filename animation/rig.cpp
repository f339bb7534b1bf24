#include "animation/rig.h"

#include <algorithm>
#include <cctype>
#include <unordered_map>
#include <vector>

namespace prosody::anim {
namespace {

struct RoleAliases {
  Bone bone;
  int side;  // 0 centre, 1 left, 2 right
  std::vector<std::string_view> names;
};

const std::vector<RoleAliases>& roles() {
  static const std::vector<RoleAliases> kRoles = {
      // CesiumMan-style COLLADA names ("Skeleton_torso_joint_1"...) come last in each list.
      {Bone::Hips, 0, {"hips", "hip", "pelvis", "root", "torsojoint1"}},
      {Bone::Spine, 0, {"spine", "abdomen", "spine01", "spine1", "torsojoint2"}},
      {Bone::Chest, 0, {"chest", "upperchest", "spine2", "spine02", "torso", "spine1", "spine03", "torsojoint3"}},
      {Bone::Neck, 0, {"neck", "neck01", "neck1", "neckjoint1"}},
      {Bone::Head, 0, {"head", "neckjoint2"}},
      {Bone::Jaw, 0, {"jaw", "jawbone", "lowerjaw", "jawroot"}},
      {Bone::LeftEye, 1, {"eye"}},
      {Bone::RightEye, 2, {"eye"}},
      {Bone::LeftShoulder, 1, {"shoulder", "clavicle", "armjoint@1"}},
      {Bone::LeftUpperArm, 1, {"upperarm", "arm", "armjoint@2"}},
      {Bone::LeftLowerArm, 1, {"lowerarm", "forearm", "armjoint@3"}},
      {Bone::LeftHand, 1, {"hand", "palm"}},
      {Bone::RightShoulder, 2, {"shoulder", "clavicle", "armjoint@1"}},
      {Bone::RightUpperArm, 2, {"upperarm", "arm", "armjoint@2"}},
      {Bone::RightLowerArm, 2, {"lowerarm", "forearm", "armjoint@3"}},
      {Bone::RightHand, 2, {"hand", "palm"}},
      {Bone::LeftUpperLeg, 1, {"upperleg", "upleg", "thigh", "legjoint@1"}},
      {Bone::LeftLowerLeg, 1, {"lowerleg", "leg", "shin", "calf", "legjoint@2"}},
      {Bone::LeftFoot, 1, {"foot", "legjoint@3"}},
      {Bone::RightUpperLeg, 2, {"upperleg", "upleg", "thigh", "legjoint@1"}},
      {Bone::RightLowerLeg, 2, {"lowerleg", "leg", "shin", "calf", "legjoint@2"}},
      {Bone::RightFoot, 2, {"foot", "legjoint@3"}},
  };
  return kRoles;
}

// Spellings of a sided name: "leftarm", "arml", "larm", "armleft".
// "@" in an alias marks where the side goes ("armjoint@1" -> "armjointl1").
std::vector<std::string> sidedSpellings(std::string_view base, int side) {
  if (side == 0) return {std::string(base)};
  const std::string word = side == 1 ? "left" : "right";
  const std::string letter = side == 1 ? "l" : "r";
  const std::string b(base);
  if (const size_t at = b.find('@'); at != std::string::npos)
    return {b.substr(0, at) + letter + b.substr(at + 1), b.substr(0, at) + word + b.substr(at + 1)};
  return {word + b, b + word, b + letter, letter + b};
}

}  // namespace

std::string_view boneName(Bone bone) {
  // The VRM humanoid bone names (VRM 0.x and 1.0 share these).
  static constexpr std::array<std::string_view, kBoneCount> kNames = {
      "hips", "spine", "chest", "neck", "head", "jaw", "leftEye", "rightEye",
      "leftShoulder", "leftUpperArm", "leftLowerArm", "leftHand",
      "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",
      "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg", "rightLowerLeg", "rightFoot"};
  return kNames[static_cast<size_t>(bone)];
}

std::string normalizeJointName(std::string_view name) {
  for (std::string_view prefix : {"mixamorig:", "mixamorig_", "J_Bip_C_", "J_Bip_", "DEF-", "Bip01 ", "Bip01_", "Skeleton_"}) {
    if (name.size() > prefix.size() && name.substr(0, prefix.size()) == prefix) {
      name.remove_prefix(prefix.size());
      break;
    }
  }
  std::string out;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

bool boneFromName(std::string_view name, Bone& bone) {
  for (size_t b = 0; b < kBoneCount; ++b) {
    if (boneName(static_cast<Bone>(b)) == name) {
      bone = static_cast<Bone>(b);
      return true;
    }
  }
  return false;
}

HumanoidRig resolveHumanoid(const Skeleton& skeleton, std::span<const uint8_t> isSkinJoint) {
  // Later insertions win, so insert the less preferred first: non-joints, then joints; each in
  // reverse order so the first joint of a name wins.
  std::unordered_map<std::string, int32_t> byName;
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = skeleton.size(); i-- > 0;) {
      const bool skinJoint = !isSkinJoint.empty() && isSkinJoint[i] != 0;
      if ((pass == 1) == skinJoint) byName[normalizeJointName(skeleton.names[i])] = static_cast<int32_t>(i);
    }
  }

  HumanoidRig rig;
  for (const RoleAliases& role : roles()) {
    for (std::string_view alias : role.names) {
      for (const std::string& spelling : sidedSpellings(alias, role.side)) {
        auto it = byName.find(spelling);
        if (it == byName.end()) continue;
        bool taken = false;
        for (int32_t j : rig.joints) taken = taken || j == it->second;
        if (taken) continue;
        rig[role.bone] = it->second;
        break;
      }
      if (rig.has(role.bone)) break;
    }
  }
  // Names can mislead where the hierarchy does not: CesiumMan's left arm runs "arm_joint_L__4_" >
  // "__3_" > "__2_", the reverse of its right arm's numbering. A forearm above its upper arm swaps
  // with it, a hand must hang below its forearm, and a clavicle no name matched is the upper arm's
  // parent when that hangs off the torso.
  const auto parentOf = [&](int32_t j) { return j >= 0 ? skeleton.parents[size_t(j)] : kNoParent; };
  const auto isAncestor = [&](int32_t a, int32_t j) {
    for (int32_t p = parentOf(j); p != kNoParent; p = parentOf(p))
      if (p == a) return true;
    return false;
  };
  for (auto [shoulder, upper, lower] : {std::array{Bone::LeftShoulder, Bone::LeftUpperArm, Bone::LeftLowerArm},
                                        std::array{Bone::RightShoulder, Bone::RightUpperArm, Bone::RightLowerArm}}) {
    if (rig.has(upper) && rig.has(lower) && isAncestor(rig[lower], rig[upper])) std::swap(rig[upper], rig[lower]);
    // A "hand" outside its forearm is some other node of that name (RobotExpressive's hand meshes
    // sit at the root beside its rig): the arm has no hand joint then.
    const Bone hand = upper == Bone::LeftUpperArm ? Bone::LeftHand : Bone::RightHand;
    if (rig.has(hand) && rig.has(lower) && !isAncestor(rig[lower], rig[hand])) rig[hand] = -1;
    const int32_t clavicle = parentOf(rig[upper]);
    if (rig.has(shoulder) || clavicle == kNoParent || std::find(rig.joints.begin(), rig.joints.end(), clavicle) != rig.joints.end()) continue;
    const int32_t torso = parentOf(clavicle);
    for (Bone b : {Bone::Chest, Bone::Spine, Bone::Neck})
      if (torso != kNoParent && rig[b] == torso) rig[shoulder] = clavicle;
  }
  return rig;
}

}  // namespace prosody::anim
