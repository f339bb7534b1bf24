#include <gtest/gtest.h>

#include "animation/rig.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "tests/support.h"

using namespace prosody;
using anim::Bone;

namespace {
anim::Skeleton named(std::vector<std::string> names) {
  anim::Skeleton s;
  s.names = std::move(names);
  s.parents.assign(s.names.size(), anim::kNoParent);
  s.rest.resize(s.names.size());
  return s;
}
}  // namespace

TEST(Rig, NormalisesCommonPrefixes) {
  EXPECT_EQ(anim::normalizeJointName("mixamorig:LeftForeArm"), "leftforearm");
  EXPECT_EQ(anim::normalizeJointName("J_Bip_L_UpperArm"), "lupperarm");
  EXPECT_EQ(anim::normalizeJointName("Left arm"), "leftarm");
}

TEST(Rig, ResolvesMixamoBlenderAndVrmNames) {
  const auto mixamo = anim::resolveHumanoid(named({"mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine2", "mixamorig:Head",
                                                   "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:RightHand"}));
  EXPECT_EQ(mixamo[Bone::Hips], 0);
  EXPECT_EQ(mixamo[Bone::Chest], 2);
  EXPECT_EQ(mixamo[Bone::Head], 3);
  EXPECT_EQ(mixamo[Bone::LeftUpperArm], 4);
  EXPECT_EQ(mixamo[Bone::LeftLowerArm], 5);
  EXPECT_EQ(mixamo[Bone::RightHand], 6);
  const auto blender = anim::resolveHumanoid(named({"Torso", "UpperArm.L", "LowerArm.R", "Head"}));
  EXPECT_EQ(blender[Bone::Chest], 0);
  EXPECT_EQ(blender[Bone::LeftUpperArm], 1);
  EXPECT_EQ(blender[Bone::RightLowerArm], 2);
  EXPECT_FALSE(blender.has(Bone::Jaw));
}

TEST(Rig, PrefersSkinJointsOverMeshNodesOfTheSameName) {
  const anim::Skeleton s = named({"Head", "Head"});
  const std::vector<uint8_t> isJoint = {0, 1};
  EXPECT_EQ(anim::resolveHumanoid(s, isJoint)[Bone::Head], 1);
}

TEST(Rig, TheMannequinHasEveryRole) {
  const jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  const anim::HumanoidRig rig = anim::resolveHumanoid(c.skeleton, c.isSkinJoint);
  for (size_t b = 0; b < anim::kBoneCount; ++b)
    EXPECT_GE(rig.joints[b], 0) << "missing " << anim::boneName(static_cast<Bone>(b));
}
