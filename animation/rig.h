// Humanoid roles resolved once from joint names, so the per-frame code never compares strings.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "animation/skeleton.h"

namespace prosody::anim {

enum class Bone : uint8_t {
  Hips, Spine, Chest, Neck, Head, Jaw, LeftEye, RightEye,
  LeftShoulder, LeftUpperArm, LeftLowerArm, LeftHand,
  RightShoulder, RightUpperArm, RightLowerArm, RightHand,
  LeftUpperLeg, LeftLowerLeg, LeftFoot, RightUpperLeg, RightLowerLeg, RightFoot,
  Count
};
inline constexpr size_t kBoneCount = static_cast<size_t>(Bone::Count);

std::string_view boneName(Bone bone);

// Joint index per humanoid role, -1 where the character has no such joint.
struct HumanoidRig {
  std::array<int32_t, kBoneCount> joints;
  HumanoidRig() { joints.fill(-1); }
  int32_t operator[](Bone b) const { return joints[static_cast<size_t>(b)]; }
  int32_t& operator[](Bone b) { return joints[static_cast<size_t>(b)]; }
  bool has(Bone b) const { return (*this)[b] >= 0; }
};

// Matches common naming schemes (Mixamo "mixamorig:LeftArm", Blender "UpperArm.L", VRM/VRoid
// "J_Bip_L_UpperArm", "Left arm", our mannequin's "upperArm.L"). Case, spaces, dots, underscores and
// known prefixes are ignored. Where several names could fill a role, the first alias listed wins.
// isSkinJoint (empty, or one flag per joint) prefers joints a skin deforms over mesh nodes that share
// their name (RobotExpressive has a mesh node "Head" beside the joint "Head").
HumanoidRig resolveHumanoid(const Skeleton& skeleton, std::span<const uint8_t> isSkinJoint = {});

// The role named as boneName() spells it ("leftUpperArm"), which is also the VRM humanoid's name.
bool boneFromName(std::string_view name, Bone& bone);

// Lower-case alphanumerics of a joint name with known rig prefixes removed ("mixamorig:Head" -> "head").
std::string normalizeJointName(std::string_view name);

}  // namespace prosody::anim
