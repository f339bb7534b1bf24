#include <gtest/gtest.h>

#include "jobs/character.h"
#include "jobs/error.h"
#include "animation/performance.h"
#include "jobs/mannequin.h"
#include "tests/support.h"

using namespace prosody;

namespace {


size_t vertexCount(const jobs::Character& c) {
  size_t n = 0;
  for (const auto& p : c.primitives) n += p.positions.size();
  return n;
}

}  // namespace

TEST(Import, MannequinRoundTripsThroughGlb) {
  const jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  EXPECT_EQ(c.skins.size(), 1u);
  EXPECT_GE(c.skins[0].joints.size(), 40u);
  EXPECT_EQ(c.morphChannels, jobs::mannequinMorphNames());
  for (const char* name : {"viseme_sil", "viseme_PP", "viseme_FF", "viseme_TH", "viseme_DD", "viseme_kk", "viseme_CH",
                           "viseme_SS", "viseme_nn", "viseme_RR", "viseme_aa", "viseme_E", "viseme_I", "viseme_O",
                           "viseme_U", "eyeBlinkLeft", "eyeBlinkRight", "jawOpen"})
    EXPECT_NE(std::find(c.morphChannels.begin(), c.morphChannels.end(), name), c.morphChannels.end()) << name;
  // A standing adult: 1.6-1.9 m tall, feet on the floor, facing +Z.
  EXPECT_NEAR(c.boundsMin.y, 0.0f, 0.01f);
  EXPECT_GT(c.boundsMax.y, 1.6f);
  EXPECT_LT(c.boundsMax.y, 1.9f);
  for (const auto& p : c.primitives)
    for (const glm::vec4& w : p.weights) ASSERT_NEAR(w.x + w.y + w.z + w.w, 1.0f, 1e-4f) << p.name;
}

TEST(Import, MannequinGlbIsDeterministic) { EXPECT_EQ(jobs::mannequinGlb(), jobs::mannequinGlb()); }

TEST(Import, CesiumMan) {
  const auto path = test::sharedData("characters/CesiumMan.glb");
  PROSODY_REQUIRE_DATA(path);
  const jobs::Character c = jobs::importCharacter(path);
  ASSERT_EQ(c.skins.size(), 1u);
  EXPECT_EQ(c.skins[0].joints.size(), 19u);
  EXPECT_EQ(c.textures.size(), 1u);
  EXPECT_GT(vertexCount(c), 3000u);
  // Skin joints are stored parents first, and JOINTS_0 follows the same permutation.
  for (size_t i = 1; i < c.skins[0].joints.size(); ++i) EXPECT_LT(c.skins[0].joints[i - 1], c.skins[0].joints[i]);
  EXPECT_GT(c.boundsMax.y - c.boundsMin.y, 1.0f);  // Z-up file turned Y-up by its root node
}

TEST(Import, RiggedFigureAndRobotExpressive) {
  const auto rigged = test::sharedData("characters/RiggedFigure.glb");
  const auto robot = test::sharedData("characters/RobotExpressive.glb");
  PROSODY_REQUIRE_DATA(rigged);
  EXPECT_EQ(jobs::importCharacter(rigged).skins.at(0).joints.size(), 19u);
  const jobs::Character r = jobs::importCharacter(robot);
  EXPECT_EQ(r.skins.size(), 2u);
  for (const char* name : {"Angry", "Surprised", "Sad"})
    EXPECT_NE(std::find(r.morphChannels.begin(), r.morphChannels.end(), name), r.morphChannels.end()) << name;
  EXPECT_FALSE(r.warnings.empty());  // its 14 animations are reported as ignored
}

TEST(Import, VrmImports) {
  const auto path = test::sharedData("characters/vrm/cryptovoxels_vrm0x.vrm");
  PROSODY_REQUIRE_DATA(path);
  EXPECT_EQ(jobs::importCharacter(path).skins.at(0).joints.size(), 57u);
}

TEST(Import, MorphTestModelsKeepTheirTargetNames) {
  const auto path = test::sharedData("characters/morph_tests/AnimatedMorphCube/AnimatedMorphCube.gltf");
  PROSODY_REQUIRE_DATA(path);
  const jobs::Character c = jobs::importCharacter(path);
  ASSERT_FALSE(c.primitives.empty());
  EXPECT_EQ(c.primitives[0].morphCount, 2u);
  EXPECT_EQ(c.morphChannels.size(), 2u);
  for (const char* p : {"MorphPrimitivesTest/MorphPrimitivesTest.gltf", "MorphStressTest/MorphStressTest.gltf",
                        "SimpleMorph/SimpleMorph.gltf"})
    EXPECT_NO_THROW(jobs::importCharacter(test::sharedData(std::string("characters/morph_tests/") + p))) << p;
}

TEST(Import, ValidAvatarWithMeshoptGeometryAndWebpTextures) {
  const auto path = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(path);
  const jobs::Character c = jobs::importCharacter(path);  // EXT_meshopt_compression, KHR_mesh_quantization, EXT_texture_webp
  EXPECT_EQ(c.skins.size(), 7u);
  EXPECT_GE(c.textures.size(), 1u);
  for (const auto& t : c.textures) EXPECT_GT(t.width, 0u);
  EXPECT_GE(c.morphChannels.size(), 65u);
  EXPECT_NEAR(c.boundsMax.y - c.boundsMin.y, 1.79, 0.05);  // decoded, dequantized positions: a 1.79 m man
  const anim::FaceMap face = anim::resolveFaceMap(c.morphChannels);
  EXPECT_EQ(face.scheme, "rocketbox");
  EXPECT_FALSE(face.visemes[size_t(anim::Viseme::aa)].empty());
  EXPECT_FALSE(face.blinkLeft.empty());
  const anim::HumanoidRig rig = jobs::humanoidRig(c);
  EXPECT_TRUE(rig.has(anim::Bone::Head) && rig.has(anim::Bone::LeftEye) && rig.has(anim::Bone::RightEye));
}

TEST(Import, DracoIsRefusedByName) {
  const std::string text = R"({"asset": {"version": "2.0"}, "extensionsRequired": ["KHR_draco_mesh_compression"]})";
  const std::vector<uint8_t> bytes(text.begin(), text.end());
  try {
    jobs::importCharacterFromMemory(bytes, "draco.gltf", false);
    FAIL();
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
    EXPECT_NE(std::string(e.what()).find("KHR_draco_mesh_compression"), std::string::npos) << e.what();
  }
}

TEST(Import, ValidatorOkFilesImport) {
  const auto dir = test::sharedData("characters/validator_ok");
  PROSODY_REQUIRE_DATA(dir);
  EXPECT_NO_THROW(jobs::importCharacter(dir / "skin_valid.gltf"));
  EXPECT_NO_THROW(jobs::importCharacter(dir / "node_skinned_mesh_without_skin.gltf"));
  EXPECT_NO_THROW(jobs::importCharacter(test::sharedData("characters/skin_tests/simple_skin_assimp.gltf")));
}

TEST(Import, EveryEdgeCaseIsAClearDataError) {
  const auto dir = test::sharedData("characters/edge_cases");
  PROSODY_REQUIRE_DATA(dir);
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    ++files;
    try {
      jobs::importCharacter(entry.path());
      ADD_FAILURE() << "accepted " << entry.path();
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::DataErr) << entry.path() << ": " << e.what();
      const std::string msg = e.what();
      EXPECT_EQ(msg.find(entry.path().string()), 0u) << "message does not start with the file: " << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
    }
  }
  EXPECT_GE(files, 25);
}

TEST(Import, MissingFileIsNoInput) {
  try {
    jobs::importCharacter("no/such/character.glb");
    FAIL();
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::NoInput);
  }
}

TEST(Import, HumanoidRolesFromNamesAndTheVrmMap) {
  const auto cesium = test::sharedData("characters/CesiumMan.glb");
  const auto vrm = test::sharedData("characters/vrm/cryptovoxels_vrm0x.vrm");
  PROSODY_REQUIRE_DATA(cesium);
  using anim::Bone;
  const jobs::Character c = jobs::importCharacter(cesium);
  const anim::HumanoidRig cr = jobs::humanoidRig(c);
  EXPECT_EQ(c.skeleton.names[size_t(cr[Bone::Head])], "Skeleton_neck_joint_2");
  EXPECT_TRUE(cr.has(Bone::LeftUpperArm) && cr.has(Bone::RightLowerLeg));
  const jobs::Character v = jobs::importCharacter(vrm);
  EXPECT_FALSE(v.declaredHumanoid.empty());
  const anim::HumanoidRig vr = jobs::humanoidRig(v);
  EXPECT_EQ(v.skeleton.names[size_t(vr[Bone::LeftLowerArm])], "Left elbow");  // only the VRM map says so
  // An explicit map wins; a wrong one is a clear error.
  EXPECT_EQ(jobs::humanoidRig(v, {{"head", "Neck"}})[Bone::Head], v.skeleton.find("Neck"));
  EXPECT_THROW(jobs::humanoidRig(v, {{"tail", "Neck"}}), jobs::Error);
  EXPECT_THROW(jobs::humanoidRig(v, {{"head", "NoSuchJoint"}}), jobs::Error);
}

TEST(Import, NumbersTooLargeForADoubleAreADataError) {  // found by tests/fuzz/fuzz_character.cpp
  const std::string text = R"({"asset": {"version": "2.0"}, "nodes": [{"translation": [1e999, 0, 0]}]})";
  const std::vector<uint8_t> bytes(text.begin(), text.end());
  try {
    jobs::importCharacterFromMemory(bytes, "huge.gltf", false);
    FAIL();
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
    EXPECT_EQ(std::string(e.what()).rfind("huge.gltf: ", 0), 0u) << e.what();
  }
}
