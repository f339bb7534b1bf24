// The Khronos glTF validator's error codes, from files generated here rather than from the shared
// corpus: one minimal skinned triangle, edited once per code. For every case the validator itself
// (npm's gltf-validator, tests/validator_codes.js) must report the code, so each file really has
// the defect the specification names; Prosody must then refuse it with 65 and the code in its one
// line, or, where published files carry the defect and it can be repaired, import it with a note
// naming the code.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <functional>
#include <limits>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/characters/character.h"
#include "tests/support.h"

using namespace prosody;
using nlohmann::json;

namespace {

// A triangle skinned to a two-joint skeleton (root, child one metre up), every field glTF asks for.
struct Triangle {
  std::array<float, 9> positions{0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::array<uint8_t, 12> joints{0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0};
  std::array<float, 12> weights{0.5f, 0.5f, 0, 0, 0.5f, 0.5f, 0, 0, 0.5f, 0.5f, 0, 0};
  std::array<uint16_t, 3> indices{0, 1, 2};
  json doc = json::parse(R"({
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0, 2]}],
    "nodes": [{"name": "root", "children": [1]}, {"name": "child", "translation": [0, 1, 0]}, {"name": "mesh", "mesh": 0, "skin": 0}],
    "skins": [{"joints": [0, 1], "inverseBindMatrices": 4}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}, "indices": 3}]}],
    "buffers": [{"byteLength": 232}],
    "bufferViews": [
      {"buffer": 0, "byteOffset": 0, "byteLength": 36, "target": 34962},
      {"buffer": 0, "byteOffset": 36, "byteLength": 12, "target": 34962},
      {"buffer": 0, "byteOffset": 48, "byteLength": 48, "target": 34962},
      {"buffer": 0, "byteOffset": 96, "byteLength": 6, "target": 34963},
      {"buffer": 0, "byteOffset": 104, "byteLength": 128}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
      {"bufferView": 1, "componentType": 5121, "count": 3, "type": "VEC4"},
      {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC4"},
      {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"},
      {"bufferView": 4, "componentType": 5126, "count": 2, "type": "MAT4"}]
  })");
};

void put(std::vector<uint8_t>& bin, size_t at, const void* data, size_t size) { std::memcpy(bin.data() + at, data, size); }

void appendChunk(std::vector<uint8_t>& glb, uint32_t type, const std::vector<uint8_t>& data) {
  const uint32_t header[2] = {uint32_t(data.size()), type};
  glb.insert(glb.end(), reinterpret_cast<const uint8_t*>(header), reinterpret_cast<const uint8_t*>(header) + 8);
  glb.insert(glb.end(), data.begin(), data.end());
}

void setLength(std::vector<uint8_t>& glb) {
  const auto length = uint32_t(glb.size());
  std::memcpy(glb.data() + 8, &length, 4);
}

constexpr uint32_t kJson = 0x4E4F534A, kBin = 0x004E4942;

// The triangle as a GLB: JSON padded with spaces, BIN with the five views laid out as the JSON says.
std::vector<uint8_t> glbOf(const Triangle& t) {
  std::vector<uint8_t> bin(232, 0);
  put(bin, 0, t.positions.data(), 36);
  put(bin, 36, t.joints.data(), 12);
  put(bin, 48, t.weights.data(), 48);
  put(bin, 96, t.indices.data(), 6);
  const float identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  float down[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1};  // the child's inverse bind: one metre down
  put(bin, 104, identity, 64);
  put(bin, 168, down, 64);
  std::string text = t.doc.dump();
  while (text.size() % 4) text += ' ';
  std::vector<uint8_t> glb = {'g', 'l', 'T', 'F', 2, 0, 0, 0, 0, 0, 0, 0};
  appendChunk(glb, kJson, std::vector<uint8_t>(text.begin(), text.end()));
  appendChunk(glb, kBin, bin);
  setLength(glb);
  return glb;
}

enum class Outcome { Refused, Repaired, Loaded };

struct Case {
  const char* code;
  Outcome outcome;
  std::function<void(Triangle&)> edit;
  std::function<void(std::vector<uint8_t>&)> bytes = nullptr;  // an edit of the finished GLB, for the container's codes
  bool validatorWarns = false;  // the validator's severity for the code: warning, not error
};

const std::vector<Case>& cases() {
  static const std::vector<Case> all = {
      // The skin and its vertices.
      {"SKIN_NO_COMMON_ROOT", Outcome::Refused, [](Triangle& t) {
         t.doc["nodes"].push_back({{"name", "stray"}});
         t.doc["skins"][0]["joints"] = {0, 3};
       }},
      {"SKIN_SKELETON_INVALID", Outcome::Refused, [](Triangle& t) { t.doc["skins"][0]["skeleton"] = 1; t.doc["skins"][0]["joints"] = {0, 1}; }},
      {"INVALID_IBM_ACCESSOR_COUNT", Outcome::Refused, [](Triangle& t) { t.doc["accessors"][4]["count"] = 1; }},
      {"ACCESSOR_JOINTS_INDEX_OOB", Outcome::Refused, [](Triangle& t) { t.joints[1] = 7; }},
      {"ACCESSOR_JOINTS_INDEX_OOB", Outcome::Repaired, [](Triangle& t) { t.joints[2] = 7; }},  // with zero weight: ignored
      {"ACCESSOR_JOINTS_INDEX_DUPLICATE", Outcome::Repaired, [](Triangle& t) { t.joints[0] = t.joints[1] = 1; }},
      {"ACCESSOR_WEIGHTS_NEGATIVE", Outcome::Refused, [](Triangle& t) { t.weights[0] = 1.5f; t.weights[1] = -0.5f; }},
      {"ACCESSOR_WEIGHTS_NON_NORMALIZED", Outcome::Repaired, [](Triangle& t) { t.weights[0] = 0.3f; }},
      {"MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH", Outcome::Refused, [](Triangle& t) { t.doc["meshes"][0]["primitives"][0]["attributes"]["JOINTS_1"] = 1; }},
      {"NODE_SKIN_WITH_NON_SKINNED_MESH", Outcome::Refused, [](Triangle& t) {
         t.doc["meshes"][0]["primitives"][0]["attributes"].erase("JOINTS_0");
         t.doc["meshes"][0]["primitives"][0]["attributes"].erase("WEIGHTS_0");
       }},
      // The same defect where the scene does not reach: the mesh node left out of every scene.
      {"ACCESSOR_JOINTS_INDEX_OOB", Outcome::Refused, [](Triangle& t) {
         t.joints[1] = 7;
         t.doc["scenes"][0]["nodes"] = {0};
       }},
      {"NODE_SKIN_NO_SCENE", Outcome::Refused, [](Triangle& t) { t.doc["scenes"][0]["nodes"] = {2}; }},
      // The mesh and its accessors.
      {"MESH_PRIMITIVE_INVALID_ATTRIBUTE", Outcome::Refused, [](Triangle& t) { t.doc["meshes"][0]["primitives"][0]["attributes"]["UNKNOWN"] = 0; }},
      {"MESH_INVALID_WEIGHTS_COUNT", Outcome::Refused, [](Triangle& t) { t.doc["meshes"][0]["weights"] = {0.5}; }},
      {"NODE_WEIGHTS_INVALID", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][2]["weights"] = {1.0}; }},
      {"ACCESSOR_INDEX_OOB", Outcome::Refused, [](Triangle& t) { t.indices[2] = 9; }},
      {"MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT", Outcome::Refused, [](Triangle& t) { t.doc["accessors"][2]["count"] = 2; }},
      {"MESH_PRIMITIVES_UNEQUAL_TARGETS_COUNT", Outcome::Refused, [](Triangle& t) {
         json second = t.doc["meshes"][0]["primitives"][0];
         second["targets"] = json::array({{{"POSITION", 0}}});
         t.doc["meshes"][0]["primitives"].push_back(second);
       }},
      {"ACCESSOR_INVALID_FLOAT", Outcome::Refused, [](Triangle& t) { t.weights[4] = std::numeric_limits<float>::quiet_NaN(); }},
      {"MESH_PRIMITIVE_NO_POSITION", Outcome::Loaded, [](Triangle& t) {
         json second = t.doc["meshes"][0]["primitives"][0];
         second["attributes"].erase("POSITION");
         t.doc["meshes"][0]["primitives"].push_back(second);
       }, nullptr, true},
      // The node tree.
      {"NODE_MATRIX_NON_TRS", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][1]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5, 0, 1, 0, 1}; t.doc["nodes"][1].erase("translation"); }},
      {"UNSATISFIED_DEPENDENCY", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][1]["skin"] = 0; }},
      {"UNSATISFIED_DEPENDENCY", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][1]["weights"] = {0.5}; }},
      {"EMPTY_ENTITY", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][2]["children"] = json::array(); }},
      {"NODE_LOOP", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][1]["children"] = {0}; }},
      {"NODE_PARENT_OVERRIDE", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][2]["children"] = {1}; }},
      {"UNRESOLVED_REFERENCE", Outcome::Refused, [](Triangle& t) { t.doc["nodes"][2]["skin"] = 4; }},
      // Buffer views.
      {"VALUE_NOT_IN_RANGE", Outcome::Refused, [](Triangle& t) { t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteLength", 0}}); }},
      {"VALUE_MULTIPLE_OF", Outcome::Refused, [](Triangle& t) { t.doc["bufferViews"][2]["byteStride"] = 18; }},
      {"BUFFER_VIEW_TOO_BIG_BYTE_STRIDE", Outcome::Refused, [](Triangle& t) { t.doc["bufferViews"][1]["byteStride"] = 16; }},
      {"BUFFER_VIEW_INVALID_BYTE_STRIDE", Outcome::Refused, [](Triangle& t) {
         t.doc["bufferViews"][3]["byteStride"] = 4;
         t.doc["bufferViews"][3]["byteLength"] = 8;
       }},
      // The GLB container.
      {"GLB_CHUNK_LENGTH_UNALIGNED", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) {
         const uint32_t unaligned = 13;  // the JSON chunk's length, its padding counted as data no more
         uint32_t json;
         std::memcpy(&json, g.data() + 12, 4);
         std::vector<uint8_t> out(g.begin(), g.begin() + 12);
         const std::vector<uint8_t> text(g.begin() + 20, g.begin() + 20 + json);
         appendChunk(out, kJson, std::vector<uint8_t>(text.begin(), text.begin() + unaligned));
         out.insert(out.end(), text.begin() + unaligned, text.end());  // the rest where a chunk header would start
         g = out;
         setLength(g);
       }},
      {"GLB_DUPLICATE_CHUNK", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) {
         appendChunk(g, kBin, std::vector<uint8_t>(4, 0));
         setLength(g);
       }},
      {"GLB_UNEXPECTED_FIRST_CHUNK", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) { std::memcpy(g.data() + 16, &kBin, 4); }},
      {"GLB_LENGTH_MISMATCH", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) {
         const auto longer = uint32_t(g.size() + 8);
         std::memcpy(g.data() + 8, &longer, 4);
       }},
      {"GLB_UNEXPECTED_END_OF_CHUNK_DATA", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) {
         g.resize(g.size() - 40);  // cut inside the BIN chunk, the header's length still the whole file's
       }},
      {"GLB_INVALID_MAGIC", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) { g[0] = 'x'; }},
      {"GLB_INVALID_VERSION", Outcome::Refused, nullptr, [](std::vector<uint8_t>& g) { g[4] = 1; }},
      {"GLB_EXTRA_DATA", Outcome::Repaired, nullptr, [](std::vector<uint8_t>& g) { g.push_back(0); }, true},
  };
  return all;
}

std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = uint32_t(bytes[i]) << 16 | (i + 1 < bytes.size() ? uint32_t(bytes[i + 1]) << 8 : 0u) | (i + 2 < bytes.size() ? bytes[i + 2] : 0u);
    out += digits[n >> 18 & 63];
    out += digits[n >> 12 & 63];
    out += i + 1 < bytes.size() ? digits[n >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? digits[n & 63] : '=';
  }
  return out;
}

// The triangle's BIN chunk as a data URI in its JSON: a GLB without a BIN chunk, or glTF JSON.
json withDataUri(const Triangle& t) {
  const std::vector<uint8_t> glb = glbOf(t);
  uint32_t jsonLength, binLength;
  std::memcpy(&jsonLength, glb.data() + 12, 4);
  std::memcpy(&binLength, glb.data() + 20 + jsonLength, 4);
  const std::vector<uint8_t> bin(glb.begin() + 28 + jsonLength, glb.begin() + 28 + jsonLength + binLength);
  json doc = t.doc;
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
  return doc;
}

std::string name(size_t i) { return std::to_string(i) + "_" + cases()[i].code + ".glb"; }

}  // namespace

TEST(ValidatorCodes, EveryGeneratedDefectIsNamedByTheValidatorAndByProsody) {
  const auto dir = test::scratchDir("validator_codes");
  std::string files;
  for (size_t i = 0; i < cases().size(); ++i) {
    Triangle t;
    if (cases()[i].edit) cases()[i].edit(t);
    std::vector<uint8_t> glb = glbOf(t);
    if (cases()[i].bytes) cases()[i].bytes(glb);
    jobs::writeFileAtomically(dir / name(i), glb.data(), glb.size());
    files += " '" + (dir / name(i)).string() + "'";
  }
  const std::vector<uint8_t> untouched = glbOf(Triangle{});
  jobs::writeFileAtomically(dir / "valid.glb", untouched.data(), untouched.size());
  const std::filesystem::path modules = test::gltfValidatorModules();
  ASSERT_FALSE(modules.empty());
  const std::string out = test::commandOutput("NODE_PATH='" + modules.string() + "' node '" PROSODY_SOURCE_DIR "/tests/validator_codes.js' '" +
                                              (dir / "valid.glb").string() + "'" + files);
  const json reports = json::parse(out.empty() ? "{}" : out);
  ASSERT_TRUE(reports.is_object() && reports.size() == cases().size() + 1) << out;

  // The untouched triangle: the validator finds nothing, Prosody imports it without a note.
  const json& valid = reports[(dir / "valid.glb").string()];
  EXPECT_TRUE(valid["errors"].empty() && valid["warnings"].empty()) << valid.dump();
  const jobs::Character base = jobs::importCharacter(dir / "valid.glb");
  EXPECT_EQ(base.primitives.size(), 1u);
  EXPECT_TRUE(base.warnings.empty()) << base.warnings.front();

  for (size_t i = 0; i < cases().size(); ++i) {
    const Case& c = cases()[i];
    const std::filesystem::path file = dir / name(i);
    const json& report = reports[file.string()];
    const json& listed = report[c.validatorWarns ? "warnings" : "errors"];
    EXPECT_NE(std::find(listed.begin(), listed.end(), c.code), listed.end()) << name(i) << ": the validator reports " << report.dump();
    const std::string tag = std::string("[") + c.code + "]";
    try {
      const jobs::Character imported = jobs::importCharacter(file);
      EXPECT_NE(c.outcome, Outcome::Refused) << name(i) << " was imported";
      bool noted = false;
      for (const std::string& w : imported.warnings) noted = noted || w.find(tag) != std::string::npos;
      EXPECT_TRUE(noted) << name(i) << ": no note names " << c.code;
      EXPECT_FALSE(imported.primitives.empty()) << name(i);
    } catch (const jobs::Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(c.outcome, Outcome::Refused) << name(i) << " was refused: " << message;
      EXPECT_EQ(e.code(), jobs::Exit::DataErr) << message;
      EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
      EXPECT_NE(message.find(tag), std::string::npos) << name(i) << ": " << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }
}

// inspect refuses what render refuses, with the same line; a valid file with nothing to draw is
// described (exit 0) and render refuses it with the line that says so, and only that file.
TEST(ValidatorCodes, InspectAndRenderAgree) {
  const auto dir = test::scratchDir("validator_inspect");
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  Triangle broken;
  broken.joints[1] = 7;
  broken.doc["scenes"][0]["nodes"] = {0};  // the broken mesh outside the scene: before, "nothing to draw"
  Triangle empty;
  empty.doc["scenes"][0]["nodes"] = {0};
  empty.doc["nodes"][2].erase("mesh");
  empty.doc["nodes"][2].erase("skin");
  empty.doc.erase("meshes");
  for (const auto& [file, t] : {std::pair{"broken.glb", &broken}, std::pair{"empty.glb", &empty}}) {
    const std::vector<uint8_t> glb = glbOf(*t);
    jobs::writeFileAtomically(dir / file, glb.data(), glb.size());
  }
  const auto inspectBroken = test::runProsody({"inspect", (dir / "broken.glb").string()});
  const auto renderBroken = test::runProsody({"render", "--audio", audio.string(), "--character", (dir / "broken.glb").string(), "--out",
                                              (dir / "broken.mp4").string(), "-q"});
  EXPECT_EQ(inspectBroken.exitCode, 65) << inspectBroken.out << inspectBroken.err;
  EXPECT_EQ(renderBroken.exitCode, 65) << renderBroken.err;
  EXPECT_NE(inspectBroken.err.find("[ACCESSOR_JOINTS_INDEX_OOB]"), std::string::npos) << inspectBroken.err;
  EXPECT_NE(renderBroken.err.find("[ACCESSOR_JOINTS_INDEX_OOB]"), std::string::npos) << renderBroken.err;
  EXPECT_EQ(renderBroken.err.find("nothing to draw"), std::string::npos) << renderBroken.err;

  const auto inspectEmpty = test::runProsody({"inspect", (dir / "empty.glb").string()});
  const auto renderEmpty = test::runProsody({"render", "--audio", audio.string(), "--character", (dir / "empty.glb").string(), "--out",
                                             (dir / "empty.mp4").string(), "-q"});
  EXPECT_EQ(inspectEmpty.exitCode, 0) << inspectEmpty.err;
  EXPECT_NE(inspectEmpty.out.find(jobs::kNothingToDraw), std::string::npos) << inspectEmpty.out;
  EXPECT_EQ(renderEmpty.exitCode, 65) << renderEmpty.err;
  EXPECT_NE(renderEmpty.err.find(jobs::kNothingToDraw), std::string::npos) << renderEmpty.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "broken.mp4") || std::filesystem::exists(dir / "empty.mp4"));
}

// Files the validator passes (with warnings at most) import: buffer 0 as a data URI in a GLB, a
// buffer without a uri that nothing reads, bytes after the GLB, a primitive without POSITION.
TEST(ValidatorCodes, FilesTheValidatorPassesImport) {
  const auto dir = test::scratchDir("validator_passes");
  const auto write = [&](const std::string& file, const std::string& bytes) {
    jobs::writeFileAtomically(dir / file, bytes.data(), bytes.size());
    return dir / file;
  };
  std::vector<std::filesystem::path> files;
  {
    std::string text = withDataUri(Triangle{}).dump();
    while (text.size() % 4) text += ' ';
    std::vector<uint8_t> glb = {'g', 'l', 'T', 'F', 2, 0, 0, 0, 0, 0, 0, 0};
    appendChunk(glb, kJson, std::vector<uint8_t>(text.begin(), text.end()));
    setLength(glb);
    files.push_back(write("data_uri_buffer.glb", std::string(glb.begin(), glb.end())));
  }
  {
    json doc = withDataUri(Triangle{});
    doc["buffers"].push_back({{"byteLength", 10}});
    files.push_back(write("buffer_without_uri.gltf", doc.dump()));
  }
  {
    std::vector<uint8_t> glb = glbOf(Triangle{});
    glb.push_back(0);
    files.push_back(write("extra_byte.glb", std::string(glb.begin(), glb.end())));
  }
  {
    Triangle t;
    json second = t.doc["meshes"][0]["primitives"][0];
    second["attributes"].erase("POSITION");
    t.doc["meshes"][0]["primitives"].push_back(second);
    const std::vector<uint8_t> glb = glbOf(t);
    files.push_back(write("primitive_without_position.glb", std::string(glb.begin(), glb.end())));
  }
  const std::filesystem::path modules = test::gltfValidatorModules();
  ASSERT_FALSE(modules.empty());
  std::string args;
  for (const auto& f : files) args += " '" + f.string() + "'";
  const json reports = json::parse(test::commandOutput("NODE_PATH='" + modules.string() + "' node '" PROSODY_SOURCE_DIR "/tests/validator_codes.js'" + args));
  for (const auto& f : files) {
    EXPECT_TRUE(reports[f.string()]["errors"].empty()) << f.filename() << ": " << reports[f.string()].dump();
    try {
      const jobs::Character c = jobs::importCharacter(f);
      EXPECT_EQ(c.primitives.size(), 1u) << f.filename();
    } catch (const jobs::Error& e) {
      ADD_FAILURE() << f.filename() << " refused: " << e.what();
    }
  }
}
