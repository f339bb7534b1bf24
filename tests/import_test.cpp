#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "animation/performance.h"
#include "jobs/base/error.h"
#include "jobs/characters/character.h"
#include "jobs/characters/character_cache.h"
#include "jobs/characters/mannequin.h"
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

// Parity with the Khronos glTF validator on its own test files: every file whose report (beside
// it, from the validator) has errors is refused with one line naming the file; every file whose
// report has none loads.
TEST(Import, EveryFileTheValidatorRefusesIsRefused) {
  int refused = 0, loaded = 0;
  for (const char* folder : {"characters/edge_cases", "characters/validator_ok"}) {
    const auto dir = test::sharedData(folder);
    PROSODY_REQUIRE_DATA(dir);
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
      const std::string name = entry.path().string();
      if (name.size() < 12 || name.substr(name.size() - 12) != ".report.json") continue;
      const std::filesystem::path file = name.substr(0, name.size() - 12);
      const nlohmann::json report = nlohmann::json::parse(test::readFile(entry.path()));
      const int errors = report["issues"]["numErrors"].get<int>();
      try {
        jobs::importCharacter(file);
        EXPECT_EQ(errors, 0) << "accepted " << file << ", which the validator reports " << errors << " error(s) in";
        ++loaded;
      } catch (const jobs::Error& e) {
        EXPECT_GT(errors, 0) << "refused " << file << ", which the validator passes: " << e.what();
        EXPECT_EQ(e.code(), jobs::Exit::DataErr) << file << ": " << e.what();
        const std::string msg = e.what();
        EXPECT_EQ(msg.find(file.string()), 0u) << "message does not start with the file: " << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
        // The code named at the end of the line is one the validator reports for this file.
        const size_t open = msg.rfind(" ["), close = msg.rfind(']');
        EXPECT_TRUE(open != std::string::npos && close == msg.size() - 1) << "no validator code at the end: " << msg;
        const std::string code = open != std::string::npos && close == msg.size() - 1 ? msg.substr(open + 2, close - open - 2) : "";
        bool reported = false;
        for (const auto& m : report["issues"]["messages"]) reported = reported || (m["code"] == code && m["severity"] == 0);
        EXPECT_TRUE(reported) << file << ": Prosody names " << code << ", the validator does not: " << report["issues"]["messages"].dump();
        ++refused;
      }
    }
  }
  EXPECT_GE(refused, 28);
  EXPECT_GE(loaded, 2);
}

// Broken objects the scene never uses are refused as the validator refuses them, with the JSON
// pointer of the broken reference: each case edits the mannequin's JSON and keeps its binary chunk.
TEST(Import, BrokenObjectsNothingUsesAreStillRefused) {
  using nlohmann::json;
  const std::vector<uint8_t> glb = jobs::mannequinGlb();
  struct Case {
    const char* code;     // the validator's name for it
    const char* pointer;  // what the message must name
    std::function<void(json&)> edit;
  };
  const std::vector<Case> cases = {
      {"UNRESOLVED_REFERENCE", "/accessors/", [](json& d) { d["accessors"].push_back({{"bufferView", 999}, {"componentType", 5126}, {"count", 1}, {"type", "VEC3"}}); }},
      {"ACCESSOR_TOO_LONG", "elements do not fit bufferView 0", [](json& d) { d["accessors"].push_back({{"bufferView", 0}, {"componentType", 5126}, {"count", 100000000}, {"type", "VEC3"}}); }},
      {"ACCESSOR_OFFSET_ALIGNMENT", "/byteOffset: 3 is not a multiple", [](json& d) { d["accessors"].push_back({{"bufferView", 0}, {"byteOffset", 3}, {"componentType", 5126}, {"count", 1}, {"type", "SCALAR"}}); }},
      {"ACCESSOR_NORMALIZED_INVALID", "/normalized", [](json& d) { d["accessors"].push_back({{"bufferView", 0}, {"componentType", 5126}, {"normalized", true}, {"count", 1}, {"type", "SCALAR"}}); }},
      {"ACCESSOR_SPARSE_COUNT_OUT_OF_RANGE", "/sparse/count", [](json& d) {
         d["accessors"].push_back({{"componentType", 5126}, {"count", 1}, {"type", "SCALAR"},
                                   {"sparse", {{"count", 5}, {"indices", {{"bufferView", 0}, {"componentType", 5125}}}, {"values", {{"bufferView", 0}}}}}});
       }},
      {"UNRESOLVED_REFERENCE", "/mesh: mesh 42 does not exist", [](json& d) { d["nodes"].push_back({{"mesh", 42}}); }},
      {"UNRESOLVED_REFERENCE", "/skin: skin 42 does not exist", [](json& d) { d["nodes"].push_back({{"skin", 42}}); }},
      {"NODE_MATRIX_TRS", "a matrix and translation", [](json& d) {
         d["nodes"].push_back({{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}, {"translation", {1, 0, 0}}});
       }},
      {"ROTATION_NON_UNIT", "/rotation: not a unit quaternion", [](json& d) { d["nodes"].push_back({{"rotation", {0, 0, 0, 2}}}); }},
      {"UNRESOLVED_REFERENCE", "/scenes/1/nodes/0: node 999", [](json& d) { d["scenes"].push_back({{"nodes", {999}}}); }},
      {"SCENE_NON_ROOT_NODE", "is not a root node", [](json& d) { d["scenes"].push_back({{"nodes", {1}}}); }},
      {"UNRESOLVED_REFERENCE", "/scene: scene 7", [](json& d) { d["scene"] = 7; }},
      {"UNRESOLVED_REFERENCE", "/textures/0/source: image 9", [](json& d) { d["textures"] = json::array({{{"source", 9}}}); }},
      {"UNRESOLVED_REFERENCE", "baseColorTexture/index: texture 9", [](json& d) {
         d["materials"].push_back({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 9}}}}}});
       }},
      {"UNRESOLVED_REFERENCE", "/images/0/bufferView: bufferView 999", [](json& d) { d["images"] = json::array({{{"bufferView", 999}, {"mimeType", "image/png"}}}); }},
      {"ONE_OF_MISMATCH", "/images/0: expected exactly one of uri and bufferView", [](json& d) { d["images"] = json::array({json::object()}); }},
      {"UNRESOLVED_REFERENCE", "/meshes/", [](json& d) { d["meshes"].push_back({{"primitives", {{{"attributes", {{"POSITION", 999}}}}}}}); }},
      {"UNRESOLVED_REFERENCE", "/skins/", [](json& d) { d["skins"].push_back({{"joints", {999}}}); }},
      {"UNRESOLVED_REFERENCE", "/samplers/0/input", [](json& d) {
         d["animations"] = json::array({{{"channels", json::array()}, {"samplers", {{{"input", 999}, {"output", 0}}}}}});
       }},
      {"UNRESOLVED_REFERENCE", "/bufferViews/", [](json& d) { d["bufferViews"].push_back({{"buffer", 9}, {"byteLength", 4}}); }},
  };
  for (const Case& c : cases) {
    const std::vector<uint8_t> bytes = test::editGlbJson(glb, c.edit);
    try {
      jobs::importCharacterFromMemory(bytes, "edited.glb");
      ADD_FAILURE() << c.code << " (" << c.pointer << ") accepted";
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::DataErr) << c.code;
      EXPECT_NE(std::string(e.what()).find(c.pointer), std::string::npos) << c.code << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(std::string("[") + c.code + "]"), std::string::npos) << c.code << ": " << e.what();
    }
  }
  // The unedited mannequin loads: the checks refuse only what is broken.
  EXPECT_NO_THROW(jobs::importCharacterFromMemory(test::editGlbJson(glb, [](json&) {}), "unedited.glb"));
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

// External URIs stay inside the character's folder (or the asset root a job names): a file cannot
// read what lies outside it, by "..", an absolute path, a scheme, percent-encoding or a symlink.
TEST(Import, ExternalUrisStayInsideTheAssetRoot) {
  const auto source = test::sharedData("characters/morph_tests/SimpleMorph/SimpleMorph.gltf");
  PROSODY_REQUIRE_DATA(source);
  const auto dir = test::scratchDir("asset_root");
  std::filesystem::create_directories(dir / "chars");
  std::filesystem::copy_file(source.parent_path() / "simpleMorphGeometry.bin", dir / "outside.bin");
  std::filesystem::copy_file(source.parent_path() / "simpleMorphGeometry.bin", dir / "chars" / "inside.bin");
  std::filesystem::copy_file(source.parent_path() / "simpleMorphAnimation.bin", dir / "chars" / "simpleMorphAnimation.bin");
  std::filesystem::create_directory_symlink(dir, dir / "chars" / "up");
  const nlohmann::json doc = nlohmann::json::parse(test::readFile(source));
  auto write = [&](const std::string& name, const std::string& uri) {
    nlohmann::json d = doc;
    d["buffers"][0]["uri"] = uri;
    std::ofstream(dir / "chars" / name) << d.dump();
    return dir / "chars" / name;
  };
  EXPECT_NO_THROW(jobs::importCharacter(write("ok.gltf", "inside.bin")));
  const std::pair<const char*, const char*> refused[] = {{"../outside.bin", "leads outside"},
                                                         {"..%2Foutside.bin", "leads outside"},
                                                         {"up/outside.bin", "leads outside"},
                                                         {"/etc/passwd", "is an absolute path"},
                                                         {"file:///etc/passwd", "is not a relative path"},
                                                         {"https://example.com/a.bin", "is not a relative path"}};
  for (const auto& [uri, why] : refused) {
    const auto file = write("bad.gltf", uri);
    try {
      jobs::importCharacter(file);
      ADD_FAILURE() << uri << " was read";
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::DataErr) << uri;
      const std::string msg = e.what();
      EXPECT_NE(msg.find("/buffers/0/uri: \"" + std::string(uri) + "\""), std::string::npos) << msg;
      EXPECT_NE(msg.find(why), std::string::npos) << msg;
    }
  }
  // A studio's shared tree: with the folder above as the asset root, ".." inside it is fine.
  EXPECT_NO_THROW(jobs::importCharacter(write("shared.gltf", "../outside.bin"), dir));
}

// The import cache (character_cache.h): every shared GLB and VRM written and read back is the same
// character byte for byte; a second import of the file comes from the cache and is the first's; a
// cache file cut short or not one at all reads as nothing (and never crashes), and the file is
// imported again.
TEST(Import, EverySharedCharacterComesBackFromTheCacheAsImported) {
  const auto dir = test::scratchDir("import_cache");
  std::filesystem::remove_all(dir);
  ::setenv("PROSODY_CACHE_DIR", dir.c_str(), 1);
  for (const char* file : {"characters/VALID_Black_M_1_Default.glb", "characters/CesiumMan.glb", "characters/RiggedFigure.glb",
                           "characters/RobotExpressive.glb", "characters/vrm/cryptovoxels_vrm0x.vrm"}) {
    SCOPED_TRACE(file);
    const auto path = test::sharedData(file);
    PROSODY_REQUIRE_DATA(path);
    const jobs::Character imported = jobs::importCharacter(path, {}, true);
    const std::vector<uint8_t> bytes = jobs::writeCharacter(imported);
    const std::optional<jobs::Character> back = jobs::readCharacter(bytes);
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(jobs::writeCharacter(*back), bytes);
    EXPECT_EQ(back->primitives.size(), imported.primitives.size());
    EXPECT_EQ(back->textures.size(), imported.textures.size());
    const jobs::Character again = jobs::importCharacter(path, {}, true);  // from the cache now
    EXPECT_EQ(jobs::writeCharacter(again), bytes);
    // Cut anywhere, or not a cache file: nothing, never a crash or a huge allocation.
    for (size_t cut : {size_t(0), size_t(7), size_t(8), size_t(9), bytes.size() / 3, bytes.size() / 2, bytes.size() - 1})
      EXPECT_FALSE(jobs::readCharacter(std::span<const uint8_t>(bytes).first(cut)).has_value()) << cut;
    std::vector<uint8_t> flipped = bytes;
    flipped[0] ^= 1;
    EXPECT_FALSE(jobs::readCharacter(flipped).has_value());
    std::vector<uint8_t> huge = bytes;
    std::memset(huge.data() + 8, 0xff, 8);  // the first string's length
    EXPECT_FALSE(jobs::readCharacter(huge).has_value());
  }
  size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    std::filesystem::resize_file(e.path(), std::filesystem::file_size(e.path()) / 2);  // every entry cut short
  }
  EXPECT_EQ(files, 5u);
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  const jobs::Character fresh = jobs::importCharacter(valid, {}, true);  // the cut entry is ignored, and written anew
  ::setenv("PROSODY_CACHE_DIR", "off", 1);
  EXPECT_EQ(jobs::writeCharacter(fresh), jobs::writeCharacter(jobs::importCharacter(valid, {}, true)));
  ::unsetenv("PROSODY_CACHE_DIR");
}
