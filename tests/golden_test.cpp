// Rendering through real Vulkan (lavapipe in CI) with the validation layer on. Goldens are small
// and compared with an explicit tolerance; a failure writes the actual image and a diff.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <cstring>
#include <deque>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include <nlohmann/json.hpp>

#include "animation/rig.h"
#include "jobs/characters/character.h"
#include "jobs/characters/hidden_triangles.h"
#include "jobs/characters/mannequin.h"
#include "jobs/characters/scene.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/video_encoder.h"
#include "jobs/runner/render_line.h"
#include "renderer/renderer.h"
#include "tests/support.h"

using namespace prosody;

namespace {

constexpr uint32_t kW = 160, kH = 120;

struct Scene {
  jobs::Character character;
  render::Renderer renderer;
  jobs::CharacterInstance instance;
  std::vector<anim::Transform> local;
  std::vector<float> weights;

  Scene(jobs::Character c, render::PixelFormat format = render::PixelFormat::Srgb8)
      : character(std::move(c)), renderer(options(format)), instance(character, renderer),
        local(character.skeleton.rest), weights(character.morphChannels.size(), 0.0f) {}

  static render::RendererOptions options(render::PixelFormat format) {
    render::RendererOptions o;
    o.width = kW;
    o.height = kH;
    o.format = format;
    o.validation = true;
    return o;
  }

  void setWeight(const std::string& name, float w) {
    auto it = std::find(character.morphChannels.begin(), character.morphChannels.end(), name);
    ASSERT_NE(it, character.morphChannels.end()) << name;
    weights[size_t(it - character.morphChannels.begin())] = w;
  }

  void rotate(anim::Bone bone, float degrees, glm::vec3 axis) {
    const int32_t j = anim::resolveHumanoid(character.skeleton, character.isSkinJoint)[bone];
    ASSERT_GE(j, 0);
    local[size_t(j)].rotation = local[size_t(j)].rotation * glm::angleAxis(glm::radians(degrees), axis);
  }

  std::vector<std::byte> render(jobs::CameraPreset preset) {
    std::vector<std::byte> px(renderer.frameBytes());
    renderer.render(jobs::frameCamera(character, preset, float(kW) / kH), jobs::stageFor(character), instance.pose(local, weights), px);
    EXPECT_EQ(renderer.validationMessages(), 0u);
    return px;
  }
};

jobs::Character mannequin() { return jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin"); }

size_t differingPixels(const std::vector<std::byte>& a, const std::vector<std::byte>& b, int threshold = 8) {
  size_t n = 0;
  for (size_t p = 0; p < a.size(); p += 4) {
    int m = 0;
    for (size_t c = 0; c < 3; ++c) m = std::max(m, std::abs(int(a[p + c]) - int(b[p + c])));
    n += m > threshold;
  }
  return n;
}

}  // namespace

TEST(Devices, LavapipeOrAGpuIsListed) {
  const auto devices = render::listDevices();
  ASSERT_FALSE(devices.empty());
  for (const auto& d : devices) EXPECT_FALSE(d.name.empty());
}

TEST(Devices, UnknownDeviceNameIsAClearError) {
  render::RendererOptions o;
  o.width = o.height = 8;
  o.device = "no-such-gpu";
  try {
    render::Renderer r(o);
    FAIL();
  } catch (const render::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-gpu"), std::string::npos);
  }
}

TEST(Golden, MannequinFullBodyAtRest) {
  Scene s(mannequin());
  EXPECT_TRUE(test::matchesGolden("mannequin_full_rest", s.render(jobs::CameraPreset::Full), kW, kH));
}

TEST(Golden, MannequinCloseupVisemeAndBlink) {
  Scene s(mannequin());
  s.setWeight("viseme_aa", 1.0f);
  s.setWeight("eyeBlinkLeft", 1.0f);
  EXPECT_TRUE(test::matchesGolden("mannequin_closeup_aa_blink", s.render(jobs::CameraPreset::Closeup), kW, kH));
}

TEST(Golden, MannequinMediumPosed) {
  Scene s(mannequin());
  s.rotate(anim::Bone::LeftUpperArm, 70.0f, {0, 0, 1});
  s.rotate(anim::Bone::RightLowerArm, -80.0f, {1, 0, 0});
  s.rotate(anim::Bone::Head, 12.0f, {0, 0, 1});
  EXPECT_TRUE(test::matchesGolden("mannequin_medium_posed", s.render(jobs::CameraPreset::Medium), kW, kH));
}

// The mannequin's meshes have no texture and no COLOR_0, so its opaque pipeline reads neither
// (PROSODY_CONSTANT_PLAIN); given a white COLOR_0 the same meshes go through the pipeline that reads
// both. The pictures must agree: at most one step (the interpolated white is not exactly 1 everywhere).
TEST(Render, PlainMeshesLookAsWithAWhiteVertexColour) {
  jobs::Character white = mannequin();
  for (jobs::Primitive& p : white.primitives) p.colors.assign(p.positions.size(), glm::vec4(1.0f));
  Scene plain(mannequin()), coloured(std::move(white));
  plain.rotate(anim::Bone::LeftUpperArm, 70.0f, {0, 0, 1});
  coloured.rotate(anim::Bone::LeftUpperArm, 70.0f, {0, 0, 1});
  for (jobs::CameraPreset preset : {jobs::CameraPreset::Medium, jobs::CameraPreset::Closeup}) {
    const auto a = plain.render(preset);
    const auto b = coloured.render(preset);
    ASSERT_EQ(a.size(), b.size());
    size_t differ = 0;
    int worst = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      const int d = std::abs(int(a[i]) - int(b[i]));
      worst = std::max(worst, d);
      differ += d != 0;
    }
    EXPECT_LE(worst, 1);
    EXPECT_LT(double(differ) / double(a.size()), 0.01);
  }
  EXPECT_EQ(plain.renderer.validationMessages() + coloured.renderer.validationMessages(), 0u);
}

TEST(Golden, CesiumManTextured) {
  const auto path = test::sharedData("characters/CesiumMan.glb");
  PROSODY_REQUIRE_DATA(path);
  Scene s(jobs::importCharacter(path));
  EXPECT_TRUE(test::matchesGolden("cesiumman_full", s.render(jobs::CameraPreset::Full), kW, kH));
}

TEST(Golden, RobotExpressiveMorphs) {
  const auto path = test::sharedData("characters/RobotExpressive.glb");
  PROSODY_REQUIRE_DATA(path);
  Scene s(jobs::importCharacter(path));
  s.setWeight("Surprised", 1.0f);
  EXPECT_TRUE(test::matchesGolden("robot_closeup_surprised", s.render(jobs::CameraPreset::Closeup), kW, kH));
}

TEST(Golden, ValidAvatarTexturedFromMeshopt) {
  const auto path = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(path);
  Scene s(jobs::importCharacter(path));
  EXPECT_TRUE(test::matchesGolden("valid_closeup", s.render(jobs::CameraPreset::Closeup), kW, kH));
}

TEST(Render, GpuSkinningMovesTheArm) {
  Scene s(mannequin());
  const auto rest = s.render(jobs::CameraPreset::Full);
  s.rotate(anim::Bone::LeftUpperArm, 80.0f, {0, 0, 1});
  const auto raised = s.render(jobs::CameraPreset::Full);
  // The arm swings out to the character's left, which is the right half of the image.
  size_t left = 0, right = 0;
  for (uint32_t y = 0; y < kH; ++y)
    for (uint32_t x = 0; x < kW; ++x) {
      const size_t p = (size_t(y) * kW + x) * 4;
      int m = 0;
      for (size_t c = 0; c < 3; ++c) m = std::max(m, std::abs(int(rest[p + c]) - int(raised[p + c])));
      if (m > 8) (x < kW / 2 ? left : right)++;
    }
  EXPECT_GT(right, 100u);
  EXPECT_LT(left, right / 10);
}

TEST(Render, MorphTargetsOpenTheMouth) {
  Scene s(mannequin());
  const auto closed = s.render(jobs::CameraPreset::Closeup);
  s.setWeight("viseme_aa", 1.0f);
  const auto open = s.render(jobs::CameraPreset::Closeup);
  EXPECT_GT(differingPixels(closed, open), 20u);
  s.setWeight("viseme_aa", 0.0f);
  EXPECT_EQ(s.render(jobs::CameraPreset::Closeup), closed);  // and back, exactly
}

TEST(Render, SameInputsSamePixels) {
  Scene a(mannequin()), b(mannequin());
  EXPECT_EQ(a.render(jobs::CameraPreset::Medium), b.render(jobs::CameraPreset::Medium));
}

TEST(Render, LinearHalfMatchesSrgbOutput) {
  Scene srgb(mannequin()), linear(mannequin(), render::PixelFormat::LinearHalf);
  const auto a = srgb.render(jobs::CameraPreset::Full);
  const auto b = linear.render(jobs::CameraPreset::Full);
  ASSERT_EQ(b.size(), a.size() * 2);
  auto halfToFloat = [](uint16_t h) {
    const uint32_t sign = (h >> 15) & 1, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
    float v = exp == 0 ? std::ldexp(float(mant), -24) : std::ldexp(float(mant | 0x400), int(exp) - 25);
    return sign ? -v : v;
  };
  // Resolve and blending differ between an sRGB and a float target along edges, so compare most
  // pixels tightly rather than every pixel.
  size_t close = 0, total = 0;
  for (size_t p = 0; p < size_t(kW) * kH; p += 7) {
    uint16_t h;
    std::memcpy(&h, b.data() + p * 8, 2);
    const float lin = halfToFloat(h);
    close += std::abs(jobs::linearToSrgb(lin) * 255.0 - double(a[p * 4])) < 2.0;
    ++total;
  }
  EXPECT_GT(double(close) / double(total), 0.97);
}

TEST(Golden, LipSyncClosedInAPauseOpenOnAVowel) {
  // The GRID clip with its transcript through the whole plan (features, alignment, visemes, face
  // map), posed at the most open frame and in the pause before the speech.
  const auto path = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(path);
  Scene s(mannequin());
  jobs::PlanOptions o;
  o.transcript = "set white with p two soon";
  const jobs::LinePlan plan = jobs::planLine(s.character, jobs::decodeAudio(path), o);
  const anim::Performance& p = *plan.performance;
  ASSERT_EQ(p.visemes().source, "transcript");
  const auto open = std::max_element(p.mouthOpen().begin(), p.mouthOpen().end()) - p.mouthOpen().begin();
  const uint32_t closed = 8;  // 0.27 s: before "set" at 0.49 s
  ASSERT_LT(p.visemes().openWeight[closed], 0.01f);
  ASSERT_GT(p.mouthOpen()[size_t(open)], 0.5f);
  p.evaluate(closed, s.local, s.weights);
  const auto closedPixels = s.render(jobs::CameraPreset::Closeup);
  p.evaluate(uint32_t(open), s.local, s.weights);
  const auto openPixels = s.render(jobs::CameraPreset::Closeup);
  EXPECT_GT(differingPixels(closedPixels, openPixels), 20u);  // the mouth visibly moves
  EXPECT_TRUE(test::matchesGolden("lipsync_closed", closedPixels, kW, kH));
  EXPECT_TRUE(test::matchesGolden("lipsync_open", openPixels, kW, kH));
}

// The brows at a raise's apex, on every shared character that has brow shapes: the line's own
// performance posed at its strongest raise, against the same pose with the brows left out.
TEST(Golden, BrowsRiseAtARaisesApex) {
  const auto audio = test::sharedData("audio/ljspeech_LJ001-0001_female_en.wav");
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(audio);
  PROSODY_REQUIRE_DATA(valid);
  const jobs::DecodedAudio line = jobs::decodeAudio(audio);
  for (const auto& [name, character] : {std::pair<std::string, jobs::Character>{"mannequin", mannequin()}, {"valid", jobs::importCharacter(valid)}}) {
    Scene s(character);
    const jobs::LinePlan plan = jobs::planLine(s.character, line, {});
    const anim::Performance& p = *plan.performance;
    ASSERT_TRUE(p.face().hasBrows()) << name;
    const anim::PerformanceEvent* strongest = nullptr;
    for (const anim::PerformanceEvent& e : p.events())
      if (e.kind == "brow" && (!strongest || e.weight > strongest->weight)) strongest = &e;
    ASSERT_NE(strongest, nullptr) << name;
    const auto apex = static_cast<uint32_t>(std::lround(strongest->peak * 30.0));
    EXPECT_GT(p.browWeight()[apex], 0.9f * float(strongest->weight)) << name;
    p.evaluate(apex, s.local, s.weights);
    const auto raised = s.render(jobs::CameraPreset::Closeup);
    for (const anim::MorphBind& b : p.face().browRaise) s.weights[size_t(b.channel)] = 0.0f;
    const auto relaxed = s.render(jobs::CameraPreset::Closeup);
    EXPECT_GT(differingPixels(raised, relaxed, 4), 12u) << name << ": the brows do not visibly move";
    EXPECT_TRUE(test::matchesGolden(name + "_brows_raised", raised, kW, kH)) << name;
  }
}

TEST(Golden, EverySharedCharacterAtRest) {
  struct Case {
    const char* file;
    const char* golden;
    jobs::CameraPreset camera;
  };
  const Case cases[] = {{"characters/RiggedFigure.glb", "rest_riggedfigure", jobs::CameraPreset::Full},
                        {"characters/vrm/cryptovoxels_vrm0x.vrm", "rest_vrm0", jobs::CameraPreset::Full},
                        {"characters/RobotExpressive.glb", "rest_robot", jobs::CameraPreset::Full},
                        {"characters/VALID_Black_M_1_Default.glb", "rest_valid", jobs::CameraPreset::Full},
                        {"characters/skin_tests/simple_skin_assimp.gltf", "rest_simple_skin", jobs::CameraPreset::Full},
                        {"characters/morph_tests/MorphStressTest/MorphStressTest.gltf", "rest_morph_stress", jobs::CameraPreset::Full},
                        {"characters/morph_tests/MorphPrimitivesTest/MorphPrimitivesTest.gltf", "rest_morph_primitives", jobs::CameraPreset::Full},
                        {"characters/morph_tests/AnimatedMorphCube/AnimatedMorphCube.gltf", "rest_morph_cube", jobs::CameraPreset::Full},
                        {"characters/morph_tests/SimpleMorph/SimpleMorph.gltf", "rest_simple_morph", jobs::CameraPreset::Full}};
  for (const Case& c : cases) {
    const auto path = test::sharedData(c.file);
    PROSODY_REQUIRE_DATA(path);
    Scene s(jobs::importCharacter(path));
    EXPECT_TRUE(test::matchesGolden(c.golden, s.render(c.camera), kW, kH)) << c.file;
  }
}

// The natural base pose (animation/base_pose.h) of every shared humanoid: the T-posed VALID avatar
// and VRM and the A-posed CesiumMan and RiggedFigure hang their arms; the rest goldens above keep
// what the files hold. New goldens with the base pose (issue 13), the contact shadow sized from it;
// the mannequin's is its rest pose.
TEST(Golden, EverySharedHumanoidInItsBasePose) {
  const std::pair<const char*, const char*> cases[] = {{"characters/CesiumMan.glb", "base_cesiumman"},
                                                       {"characters/RiggedFigure.glb", "base_riggedfigure"},
                                                       {"characters/vrm/cryptovoxels_vrm0x.vrm", "base_vrm0"},
                                                       {"characters/RobotExpressive.glb", "base_robot"},
                                                       {"characters/VALID_Black_M_1_Default.glb", "base_valid"}};
  for (const auto& [file, golden] : cases) {
    const auto path = test::sharedData(file);
    PROSODY_REQUIRE_DATA(path);
    Scene s(jobs::importCharacter(path));
    s.local = jobs::basePoseFor(s.character, jobs::humanoidRig(s.character), {}).local;
    // As renders stage it: the contact shadow sized from the base pose, not the outstretched rest.
    std::vector<std::byte> px(s.renderer.frameBytes());
    s.renderer.render(jobs::frameCamera(s.character, jobs::CameraPreset::Full, float(kW) / kH), jobs::stageFor(s.character, s.local),
                      s.instance.pose(s.local, s.weights), px);
    EXPECT_EQ(s.renderer.validationMessages(), 0u);
    EXPECT_TRUE(test::matchesGolden(golden, px, kW, kH)) << file;
  }
}

TEST(Render, FramingIsScaleFreeAndFindsTheFront) {
  // A 17.6 cm toy of the mannequin frames like the 1.76 m one; one turned to face -Z is filmed from
  // its front, so it looks as the original does, mirrored lighting aside.
  Scene human(mannequin()), toy(jobs::importCharacterFromMemory(test::transformedMannequin(0.1f, 0.0f), "toy"));
  for (jobs::CameraPreset preset : {jobs::CameraPreset::Full, jobs::CameraPreset::Closeup}) {
    const auto a = human.render(preset), b = toy.render(preset);
    EXPECT_LT(differingPixels(a, b, 24), size_t(kW * kH / 50)) << int(preset);
  }
  Scene turned(jobs::importCharacterFromMemory(test::transformedMannequin(1.0f, 180.0f), "turned"));
  const glm::vec3 eye = glm::inverse(jobs::frameCamera(turned.character, jobs::CameraPreset::Medium, 4.0f / 3.0f).view)[3];
  EXPECT_LT(eye.z, -1.0f) << "the camera stands in front of a character facing -Z";
  // Seen from the front, the eyes are in view: the face region differs little from the original's.
  const auto front = human.render(jobs::CameraPreset::Closeup), turnedFront = turned.render(jobs::CameraPreset::Closeup);
  EXPECT_LT(differingPixels(front, turnedFront, 48), size_t(kW * kH / 4));
}

namespace {

std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = uint32_t(bytes[i]) << 16 | (i + 1 < bytes.size() ? uint32_t(bytes[i + 1]) << 8 : 0u) |
                       (i + 2 < bytes.size() ? uint32_t(bytes[i + 2]) : 0u);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// A 1 m quad facing +Z, with per-vertex colours and UVs, and the given material (glTF JSON).
jobs::Character quad(const nlohmann::json& material, std::vector<float> color = {1, 1, 1, 1}) {
  const std::vector<float> positions = {-0.5f, 0, 0, 0.5f, 0, 0, 0.5f, 1, 0, -0.5f, 1, 0};
  const std::vector<float> uvs = {0, 1, 1, 1, 1, 0, 0, 0};
  std::vector<float> colors;
  for (int k = 0; k < 4; ++k) colors.insert(colors.end(), color.begin(), color.end());
  const std::vector<uint16_t> indices = {0, 1, 2, 0, 2, 3};
  std::vector<uint8_t> bin;
  auto append = [&](const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + size);
  };
  append(positions.data(), positions.size() * 4);
  append(uvs.data(), uvs.size() * 4);
  append(colors.data(), colors.size() * 4);
  append(indices.data(), indices.size() * 2);
  // A 4x1 texture: red on the left half, green on the right, as an uncompressed 24-bit BMP (the
  // smallest format stb_image reads; rows are BGR).
  const std::vector<uint8_t> bmp = {'B', 'M', 66, 0, 0, 0, 0, 0, 0, 0, 54, 0, 0, 0, 40, 0, 0, 0, 4, 0, 0, 0, 1, 0, 0, 0, 1, 0, 24, 0,
                                    0, 0, 0, 0, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                    0, 0, 255, 0, 0, 255, 0, 255, 0, 0, 255, 0};
  nlohmann::json doc = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_texture_transform", "KHR_materials_unlit"}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}, {"COLOR_0", 2}}}, {"indices", 3}, {"material", 0}}}}}}},
      {"materials", {material}},
      {"textures", {{{"source", 0}}}},
      {"images", {{{"uri", "data:image/bmp;base64," + base64(bmp)}}}},
      {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                       {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 32}},
                       {{"buffer", 0}, {"byteOffset", 80}, {"byteLength", 64}},
                       {{"buffer", 0}, {"byteOffset", 144}, {"byteLength", 12}}}},
      {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {-0.5, 0, 0}}, {"max", {0.5, 1, 0}}},
                     {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
                     {{"bufferView", 2}, {"componentType", 5126}, {"count", 4}, {"type", "VEC4"}},
                     {{"bufferView", 3}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}}};
  const std::string text = doc.dump();
  return jobs::importCharacterFromMemory(std::vector<uint8_t>(text.begin(), text.end()), "quad.gltf", false);
}

// RGB a quarter of the quad in from its left and from its right edge.
std::array<int, 6> probe(Scene& s) {
  const auto px = s.render(jobs::CameraPreset::Full);
  auto at = [&](uint32_t x, uint32_t y, int c) { return int(px[(size_t(y) * kW + x) * 4 + size_t(c)]); };
  return {at(kW / 2 - 25, kH / 2, 0), at(kW / 2 - 25, kH / 2, 1), at(kW / 2 - 25, kH / 2, 2),
          at(kW / 2 + 25, kH / 2, 0), at(kW / 2 + 25, kH / 2, 1), at(kW / 2 + 25, kH / 2, 2)};
}

}  // namespace

TEST(Render, MaterialsVertexColourAlphaUnlitAndTextureTransform) {
  const nlohmann::json plain = {{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}}}};
  const nlohmann::json textured = {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}, {"extensions", {{"KHR_materials_unlit", nlohmann::json::object()}}}};
  // Vertex colour: a blue COLOR_0 makes a blue quad.
  {
    Scene s(quad(plain, {0, 0, 1, 1}));
    const auto p = probe(s);
    EXPECT_GT(p[2], p[0] + 60) << "blue over red";
    EXPECT_GT(p[2], p[1] + 60) << "blue over green";
  }
  // Unlit texture: exactly the texels, red left and green right.
  Scene texturedScene(quad(textured));
  const auto t = probe(texturedScene);
  EXPECT_GT(t[0], 240);
  EXPECT_LT(t[1], 15);
  EXPECT_GT(t[4], 240);
  EXPECT_LT(t[3], 15);
  // KHR_texture_transform offset by half a texture: the halves swap.
  nlohmann::json shifted = textured;
  shifted["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"] = {{"offset", {0.5, 0}}};
  Scene shiftedScene(quad(shifted));
  const auto sh = probe(shiftedScene);
  EXPECT_GT(sh[1], 240) << "left is green now";
  EXPECT_GT(sh[3], 240) << "right is red now";
  // MASK below the cutoff is not drawn: the backdrop shows; BLEND at half alpha mixes with it.
  Scene backdrop(quad({{"pbrMetallicRoughness", {{"baseColorFactor", {1, 0, 0, 0.2}}}}, {"alphaMode", "MASK"}}));
  const auto masked = probe(backdrop);
  EXPECT_LT(std::abs(masked[0] - masked[1]), 12) << "grey backdrop, no red";
  Scene blended(quad({{"pbrMetallicRoughness", {{"baseColorFactor", {1, 0, 0, 0.5}}}}, {"alphaMode", "BLEND"}, {"extensions", {{"KHR_materials_unlit", nlohmann::json::object()}}}}));
  const auto b = probe(blended);
  EXPECT_GT(b[0], masked[0] + 20) << "redder than the backdrop";
  EXPECT_LT(b[0], 250) << "but not opaque red";
  // Blended in linear light, as an sRGB attachment blends (with MSAA the opaque pass is drawn through a
  // UNORM view, PROSODY_CONSTANT_ENCODE_SRGB, and BLEND has its own pass through the sRGB one): half the
  // backdrop's light plus half of red's, encoded. Blending the encoded bytes would give about 0.5 x 128.
  auto decode = [](int v) { return jobs::srgbToLinear(v / 255.0); };
  auto encode = [](double l) { return 255.0 * jobs::linearToSrgb(l); };
  EXPECT_NEAR(b[0], encode(0.5 + 0.5 * decode(masked[0])), 2.0) << "red over the backdrop, in linear light";
  EXPECT_NEAR(b[1], encode(0.5 * decode(masked[1])), 2.0) << "half the backdrop's green, in linear light";
}

namespace {

// Renders every `step`th frame of a plan at 160x90 (validation on) with the triangles `shown` and with
// all of them, from the camera `cameraAt` gives each frame, and fails at the first frame whose bytes
// differ; then shows all again on the culled renderer and checks that it draws the whole again.
void expectLeftOutUnseen(const jobs::Character& c, const jobs::LinePlan& plan, const std::vector<std::vector<uint32_t>>& shown,
                         uint32_t step, const std::function<render::Camera(uint32_t)>& cameraAt) {
  render::RendererOptions o;
  o.width = 160;
  o.height = 90;
  o.validation = true;
  render::Renderer ra(o), rb(o);
  jobs::CharacterInstance culled(c, ra), whole(c, rb);
  culled.showTriangles(shown);
  std::vector<anim::Transform> local(c.skeleton.size());
  std::vector<float> weights(c.morphChannels.size());
  std::vector<std::byte> pa(ra.frameBytes()), pb(rb.frameBytes());
  for (uint32_t f = 0; f < plan.clock.frameCount; f += step) {
    plan.performance->evaluate(f, local, weights);
    ra.render(cameraAt(f), jobs::stageFor(c), culled.pose(local, weights), pa);
    rb.render(cameraAt(f), jobs::stageFor(c), whole.pose(local, weights), pb);
    ASSERT_TRUE(pa == pb) << "frame " << f << ": a triangle left out shows";
  }
  culled.showTriangles({});
  ra.render(cameraAt(0), jobs::stageFor(c), culled.pose(local, weights), pa);
  rb.render(cameraAt(0), jobs::stageFor(c), whole.pose(local, weights), pb);
  EXPECT_TRUE(pa == pb) << "all triangles shown again";
  EXPECT_EQ(ra.validationMessages() + rb.validationMessages(), 0u);
}

}  // namespace

// A line's renders leave out the triangles no frame of it shows (hidden_triangles.h): at the
// params file's limits, in the animated style, from the front, the side and behind, every frame
// must be the same bytes as with every triangle drawn, and the cull must be worth having.
TEST(Render, TrianglesNoFrameShowsAreLeftOutUnseen) {
  const auto audioPath = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(audioPath);
  const jobs::DecodedAudio audio = jobs::decodeAudio(audioPath, 48000);
  const jobs::Character c = mannequin();
  jobs::PlanOptions options;
  options.params = anim::styleParams("animated");
  options.params.gestureScale = 3.0;  // the limits params_json.cpp allows
  options.params.swayDegrees = 10.0;
  options.params.breathScale = 0.1;
  const jobs::LinePlan plan = jobs::planLine(c, audio, options);
  ASSERT_GE(plan.performance->events().size(), 3u);
  const std::vector<std::vector<uint32_t>> shown = jobs::shownTriangles(c, *plan.performance, plan.clock.frameCount);
  ASSERT_EQ(shown.size(), c.primitives.size()) << "nothing left out: the comparison shows nothing";
  size_t all = 0, drawn = 0;
  for (size_t p = 0; p < c.primitives.size(); ++p) {
    all += c.primitives[p].indices.size() / 3;
    drawn += shown[p].size() / 3;
  }
  EXPECT_GT(all - drawn, all / 5) << drawn << " of " << all << " triangles drawn";
  const jobs::CameraPreset presets[] = {jobs::CameraPreset::Medium, jobs::CameraPreset::Full, jobs::CameraPreset::Closeup};
  const float turns[] = {0.0f, 75.0f, -140.0f};
  expectLeftOutUnseen(c, plan, shown, 2, [&](uint32_t f) { return jobs::frameCamera(c, presets[f % 3], 16.0f / 9.0f, turns[(f / 3) % 3]); });
}

// The same on the shared characters whose parts enclose others (RobotExpressive's joints, the
// VRM's blocks): every frame the same bytes, culled or not.
TEST(Render, TrianglesLeftOutOfSharedCharactersAreUnseen) {
  const auto audioPath = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audioPath);
  const jobs::DecodedAudio audio = jobs::decodeAudio(audioPath, 48000);
  size_t leftOut = 0;
  for (const char* file : {"characters/RobotExpressive.glb", "characters/vrm/cryptovoxels_vrm0x.vrm", "characters/CesiumMan.glb"}) {
    SCOPED_TRACE(file);
    const auto path = test::sharedData(file);
    PROSODY_REQUIRE_DATA(path);
    const jobs::Character c = jobs::importCharacter(path);
    jobs::PlanOptions options;
    options.params = anim::styleParams("animated");
    const jobs::LinePlan plan = jobs::planLine(c, audio, options);
    const std::vector<std::vector<uint32_t>> shown = jobs::shownTriangles(c, *plan.performance, plan.clock.frameCount);
    for (size_t p = 0; p < shown.size(); ++p) leftOut += (c.primitives[p].indices.size() - shown[p].size()) / 3;
    expectLeftOutUnseen(c, plan, shown, 3, [&](uint32_t f) {
      return jobs::frameCamera(c, f % 2 ? jobs::CameraPreset::Medium : jobs::CameraPreset::Full, 16.0f / 9.0f, float(f % 360));
    });
  }
  EXPECT_GT(leftOut, 100u) << "the robot's and the VRM's enclosed parts";
}

// Shading only the character's rectangle (renderer/screen_bounds.h) gives the pixels of drawing the
// whole frame, byte for byte, through a real performance of every kind of shared character: skinned
// and morphing, textured, meshopt-compressed, several meshes, at an odd size with MSAA and in both
// pixel formats. A camera change in the middle redraws everything. The bound must also be useful:
// most frames shade well under the whole image.
TEST(Render, CroppedFramesAreTheWholeFrames) {
  const auto audioPath = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audioPath);
  const jobs::DecodedAudio audio = jobs::decodeAudio(audioPath, 48000, 1.5);
  struct Case {
    const char* file;  // "" for the mannequin
    render::PixelFormat format;
    bool figure = true;  // a figure, narrower than the frame (MorphStressTest's strip fills it)
  };
  const Case cases[] = {{"", render::PixelFormat::Srgb8},
                        {"", render::PixelFormat::LinearHalf},
                        {"characters/CesiumMan.glb", render::PixelFormat::Srgb8},
                        {"characters/RobotExpressive.glb", render::PixelFormat::Srgb8},
                        {"characters/VALID_Black_M_1_Default.glb", render::PixelFormat::Srgb8},
                        {"characters/vrm/cryptovoxels_vrm0x.vrm", render::PixelFormat::Srgb8},
                        {"characters/morph_tests/MorphStressTest/MorphStressTest.gltf", render::PixelFormat::Srgb8, false}};
  constexpr uint32_t w = 241, h = 135;  // odd, about 16:9
  for (const Case& c : cases) {
    SCOPED_TRACE(*c.file ? c.file : "mannequin");
    const std::filesystem::path path = *c.file ? test::sharedData(c.file) : std::filesystem::path();
    if (*c.file) PROSODY_REQUIRE_DATA(path);
    const jobs::Character character = *c.file ? jobs::importCharacter(path) : mannequin();
    render::RendererOptions o;
    o.width = w;
    o.height = h;
    o.format = c.format;
    o.validation = true;
    render::Renderer cropped(o);
    render::Renderer ahead(o);  // frames in flight: each frame submitted before the one before is collected
    o.cropToCharacter = false;
    render::Renderer whole(o);
    jobs::CharacterInstance croppedInstance(character, cropped), wholeInstance(character, whole), aheadInstance(character, ahead);
    std::deque<std::vector<std::byte>> expected;  // the whole frames of those in flight
    std::vector<std::byte> late(ahead.frameBytes());
    auto collectAhead = [&] {
      ahead.collect(late);
      EXPECT_TRUE(late == expected.front()) << "a frame in flight differs, " << expected.size() << " in flight";
      expected.pop_front();
    };
    const jobs::LinePlan plan = jobs::planLine(character, audio, jobs::PlanOptions{});
    const render::Stage stage = jobs::stageFor(character);
    const render::Camera medium = jobs::frameCamera(character, jobs::CameraPreset::Medium, float(w) / h);
    const render::Camera closeup = jobs::frameCamera(character, jobs::CameraPreset::Closeup, float(w) / h);
    std::vector<anim::Transform> local(character.skeleton.size());
    std::vector<float> weights(character.morphChannels.size());
    std::vector<std::byte> a(cropped.frameBytes()), b(whole.frameBytes());
    uint32_t frames = 0;
    double shaded = 0.0;  // the share of the pixels shaded, summed over the frames that may crop
    for (uint32_t f = 0; f < plan.clock.frameCount; f += 3, ++frames) {
      plan.performance->evaluate(f, local, weights);
      const render::Camera& camera = frames == 6 ? closeup : medium;
      cropped.render(camera, stage, croppedInstance.pose(local, weights), a);
      whole.render(camera, stage, wholeInstance.pose(local, weights), b);
      ASSERT_TRUE(a == b) << "frame " << f << " differs; shaded " << cropped.lastShaded().x0 << "," << cropped.lastShaded().y0
                          << " to " << cropped.lastShaded().x1 << "," << cropped.lastShaded().y1;
      EXPECT_EQ(whole.lastShaded(), (render::PixelRect{0, 0, w, h}));
      if (frames == 6 || frames == 7) {
        EXPECT_EQ(cropped.lastShaded(), (render::PixelRect{0, 0, w, h})) << "a new camera redraws the whole frame";
      }
      // A still stage starts from the kept backdrop (drawn into its image at frame 1; back at the
      // medium shot, frame 8 finds it still there); a new one draws it in the pass.
      EXPECT_EQ(cropped.lastCopiedBackdrop(), frames != 0 && frames != 6 && frames != 7) << "frame " << f;
      EXPECT_FALSE(whole.lastCopiedBackdrop());
      if (frames != 0 && frames != 6 && frames != 7) shaded += double(cropped.lastShaded().area()) / (double(w) * h);
      if (ahead.framesInFlight() == render::kMaxFramesInFlight) collectAhead();
      ahead.submit(camera, stage, aheadInstance.pose(local, weights));
      expected.push_back(b);
      if (frames == 4) aheadInstance.showTriangles({});  // the same triangles, set while frames are in flight
    }
    EXPECT_THROW(ahead.render(medium, stage, aheadInstance.pose(local, weights), late), std::logic_error);
    EXPECT_THROW(ahead.submit(medium, stage, aheadInstance.pose(local, weights)), std::logic_error);
    while (ahead.framesInFlight() != 0) collectAhead();
    EXPECT_THROW(ahead.collect(late), std::logic_error);
    EXPECT_EQ(ahead.validationMessages(), 0u);
    const double meanShaded = shaded / (frames - 3);
    std::printf("  %s: %.0f%% of the pixels shaded\n", *c.file ? c.file : "mannequin", 100.0 * meanShaded);
    if (c.figure) {
      EXPECT_LT(meanShaded, 0.8);
    }
    EXPECT_EQ(cropped.validationMessages(), 0u);
    EXPECT_EQ(whole.validationMessages(), 0u);
  }
}

// The bound holds every skinned, morphed vertex: random poses of a random mesh, each vertex
// skinned on the CPU the way the vertex shader does it, all land inside the rectangle.
TEST(Render, SkinBoundsHoldEverySkinnedVertex) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  constexpr uint32_t v = 200, targets = 3, joints = 5;
  std::vector<glm::vec3> positions(v), deltas(v * targets);
  std::vector<glm::u16vec4> js(v);
  std::vector<glm::vec4> ws(v);
  for (uint32_t i = 0; i < v; ++i) {
    positions[i] = glm::vec3(u(rng), u(rng) + 1.0f, u(rng)) * 0.3f;
    for (int k = 0; k < 4; ++k) js[i][k] = uint16_t(rng() % joints);
    glm::vec4 w(std::abs(u(rng)), std::abs(u(rng)), std::abs(u(rng)) * (i % 3 == 0), 0.0f);
    ws[i] = w / (w.x + w.y + w.z + 1e-3f);  // not quite normalised, as files often are
  }
  for (auto& d : deltas) d = glm::vec3(u(rng), u(rng), u(rng)) * 0.05f;
  const render::SkinBounds bounds(positions, js, ws, targets, deltas);
  const glm::mat4 viewProj = glm::perspective(glm::radians(40.0f), 1.5f, 0.1f, 20.0f) *
                             glm::lookAt(glm::vec3(0.3f, 1.2f, 2.5f), glm::vec3(0.0f, 1.0f, 0.0f), glm::vec3(0, 1, 0));
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<glm::mat4> palette(joints);
    for (auto& m : palette)
      m = glm::translate(glm::mat4(1.0f), glm::vec3(u(rng), u(rng), u(rng)) * 0.2f) *
          glm::rotate(glm::mat4(1.0f), u(rng) * 1.5f, glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0, 0, 0.01f))) *
          glm::scale(glm::mat4(1.0f), glm::vec3(1.0f + 0.1f * u(rng)));
    const std::vector<float> morph{u(rng), 1.5f * u(rng), 0.0f};
    glm::vec2 lo(1e9f), hi(-1e9f);
    ASSERT_TRUE(bounds.extend(viewProj, palette, morph, lo, hi));
    const render::PixelRect rect = render::pixelRect(lo, hi, 300, 200, 0);
    for (uint32_t i = 0; i < v; ++i) {
      glm::vec3 p = positions[i];
      for (uint32_t t = 0; t < targets; ++t) p += morph[t] * deltas[t * v + i];
      glm::mat4 skin(0.0f);
      for (int k = 0; k < 4; ++k) skin += ws[i][k] * palette[js[i][k]];
      const glm::vec4 clip = viewProj * (skin * glm::vec4(p, 1.0f));
      const glm::vec2 ndc = glm::vec2(clip) / clip.w;
      const float x = (ndc.x * 0.5f + 0.5f) * 300.0f, y = (0.5f - ndc.y * 0.5f) * 200.0f;
      if (x < 0 || x > 300 || y < 0 || y > 200) continue;  // off screen: clipped
      EXPECT_TRUE(x >= float(rect.x0) - 1e-3f && x <= float(rect.x1) + 1e-3f && y >= float(rect.y0) - 1e-3f &&
                  y <= float(rect.y1) + 1e-3f)
          << "vertex " << i << " at " << x << "," << y << " outside " << rect.x0 << "," << rect.y0 << " to " << rect.x1 << "," << rect.y1;
    }
  }
  // A negative weight cannot be bounded: the whole frame is drawn.
  ws[3].x = -0.2f;
  glm::vec2 lo(1e9f), hi(-1e9f);
  const std::vector<glm::mat4> identity(joints, glm::mat4(1.0f));
  EXPECT_FALSE(render::SkinBounds(positions, js, ws, targets, deltas).extend(viewProj, identity, std::vector<float>(3, 0.0f), lo, hi));
}

// prepare() compiles the shaders early and leaves nothing behind: prepared before the character's
// meshes are added (as renders do, on another thread) or after, the frames are those of a renderer
// never prepared, and the first one is drawn whole.
TEST(Render, PreparedRendererDrawsTheSamePixels) {
  const jobs::Character character = mannequin();
  render::RendererOptions o = Scene::options(render::PixelFormat::Srgb8);
  render::Renderer plain(o), before(o);
  before.prepare();
  jobs::CharacterInstance plainInstance(character, plain), beforeInstance(character, before);
  render::Renderer after(o);
  jobs::CharacterInstance afterInstance(character, after);
  after.prepare();
  std::vector<anim::Transform> local(character.skeleton.rest);
  std::vector<float> weights(character.morphChannels.size(), 0.0f);
  const render::Camera camera = jobs::frameCamera(character, jobs::CameraPreset::Medium, float(kW) / kH);
  std::vector<std::byte> a(plain.frameBytes()), b(a.size()), c(a.size());
  plain.render(camera, jobs::stageFor(character), plainInstance.pose(local, weights), a);
  before.render(camera, jobs::stageFor(character), beforeInstance.pose(local, weights), b);
  after.render(camera, jobs::stageFor(character), afterInstance.pose(local, weights), c);
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(a == c);
  EXPECT_EQ(after.lastShaded(), (render::PixelRect{0, 0, kW, kH}));
  for (const render::Renderer* r : {&plain, &before, &after}) EXPECT_EQ(r->validationMessages(), 0u);
}

// 4x MSAA against the same frame rendered at twice the size and area-downscaled (what `prosody bench
// --aa-quality` measures at 720p): it must stay well above 1x overall and on edges, and the crops of
// 1x, 4x and the reference side by side (renderer/README.md shows them) match their golden.
TEST(Render, MsaaEdgesAgainstASupersampledFrame) {
  const auto audioPath = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(audioPath);
  const jobs::Character character = mannequin();
  const jobs::LinePlan plan = jobs::planLine(character, jobs::decodeAudio(audioPath, 48000, 4.0), jobs::PlanOptions{});
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  plan.performance->evaluate(90, local, weights);
  constexpr uint32_t w = 640, h = 360;
  auto renderAt = [&](uint32_t rw, uint32_t rh, uint32_t samples) {
    render::RendererOptions o;
    o.width = rw;
    o.height = rh;
    o.samples = samples;
    o.validation = true;
    render::Renderer renderer(o);
    jobs::CharacterInstance instance(character, renderer);
    std::vector<std::byte> px(renderer.frameBytes());
    renderer.render(jobs::frameCamera(character, jobs::CameraPreset::Medium, float(rw) / float(rh)), jobs::stageFor(character, plan.performance->basePose()),
                    instance.pose(local, weights), px);
    EXPECT_EQ(renderer.validationMessages(), 0u);
    return px;
  };
  const std::vector<std::byte> one = renderAt(w, h, 1), four = renderAt(w, h, 4);
  const std::vector<std::byte> reference = jobs::downscale2x(renderAt(2 * w, 2 * h, 4), w, h);
  const jobs::ImagePsnr p1 = jobs::imagePsnr(one, reference, w, h), p4 = jobs::imagePsnr(four, reference, w, h);
  std::printf("  1x %.1f dB (edges %.1f), 4x %.1f dB (edges %.1f), %zu edge pixels\n", p1.all, p1.edges, p4.all, p4.edges, p4.edgePixels);
  EXPECT_GT(p4.edgePixels, 2000u);
  EXPECT_GT(p4.all, p1.all + 4.0);
  EXPECT_GT(p4.edges, p1.edges + 5.0);
  EXPECT_GT(p4.edges, 28.0);
  const std::span<const std::byte> images[] = {one, four, reference};
  const uint32_t cw = w / 8, ch = h / 8, zoom = 4, gap = 8;
  const std::vector<std::byte> crops = jobs::sideBySideCrops(images, w, w / 2 - cw / 2 + w / 16, h / 4, cw, ch, zoom, gap);
  EXPECT_TRUE(test::matchesGolden("aa_crops", crops, jobs::sideBySideWidth(3, cw, zoom, gap), ch * zoom));
}

namespace {

// BT.709 limited-range Y'CbCr 4:2:0 of 8-bit sRGB-encoded RGBA, in double precision: each chroma
// sample its 2x2 cell's mean, an odd last column or row taken twice (the renderer's definition).
std::vector<uint8_t> referencePlanes(const std::vector<std::byte>& rgba, uint32_t w, uint32_t h, const render::PlaneLayout& l) {
  std::vector<uint8_t> out(l.bytes, 0);
  auto at = [&](uint32_t x, uint32_t y, int c) { return double(rgba[(size_t(std::min(y, h - 1)) * w + std::min(x, w - 1)) * 4 + c]) / 255.0; };
  auto byte = [](double v) { return uint8_t(std::clamp(std::floor(v + 0.5), 0.0, 255.0)); };
  const double kr = 0.2126, kg = 0.7152, kb = 0.0722;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) out[size_t(y) * l.yStride + x] = byte(16.0 + 219.0 * (kr * at(x, y, 0) + kg * at(x, y, 1) + kb * at(x, y, 2)));
  for (uint32_t cy = 0; cy < (h + 1) / 2; ++cy)
    for (uint32_t cx = 0; cx < (w + 1) / 2; ++cx) {
      double m[3] = {0, 0, 0};
      for (uint32_t dy = 0; dy < 2; ++dy)
        for (uint32_t dx = 0; dx < 2; ++dx)
          for (int c = 0; c < 3; ++c) m[c] += 0.25 * at(2 * cx + dx, 2 * cy + dy, c);
      const double luma = kr * m[0] + kg * m[1] + kb * m[2];
      out[l.cbOffset + size_t(cy) * l.cStride + cx] = byte(128.0 + 224.0 * (m[2] - luma) / (2.0 * (1.0 - kb)));
      out[l.crOffset + size_t(cy) * l.cStride + cx] = byte(128.0 + 224.0 * (m[0] - luma) / (2.0 * (1.0 - kr)));
    }
  return out;
}

}  // namespace

// The renderer's Y'CbCr planes (what H.264 gets from `prosody render`) are the BT.709 conversion
// of its own RGBA frame: through a performance, with frames in flight and the character's
// rectangle cropped (the planes outside it kept from the slot's last frame), at an odd size (the
// last column and row averaged with themselves) and at 640x360, read in place and copied out.
TEST(Render, YuvPlanesAreTheFramesInBt709) {
  const auto audioPath = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audioPath);
  const jobs::DecodedAudio audio = jobs::decodeAudio(audioPath, 48000, 1.0);
  const jobs::Character character = mannequin();
  const jobs::LinePlan plan = jobs::planLine(character, audio, jobs::PlanOptions{});
  struct Case {
    uint32_t w, h;
    bool inPlace;  // false: the frame copied to a buffer, as on a GPU
  };
  for (const Case& run : {Case{241, 135, true}, Case{640, 360, true}, Case{241, 135, false}}) {
    const uint32_t w = run.w, h = run.h;
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h) + (run.inPlace ? "" : ", copied"));
    render::RendererOptions o;
    o.width = w;
    o.height = h;
    o.validation = true;
    o.yuvPlanes = true;
    o.readInPlace = run.inPlace;
    render::Renderer renderer(o);
    jobs::CharacterInstance instance(character, renderer);
    const render::PlaneLayout layout = renderer.planeLayout();
    ASSERT_EQ(layout.bytes, render::planeLayout(w, h).bytes);
    ASSERT_GE(layout.yStride, w);
    const render::Camera camera = jobs::frameCamera(character, jobs::CameraPreset::Medium, float(w) / float(h));
    const render::Stage stage = jobs::stageFor(character);
    std::vector<anim::Transform> local(character.skeleton.size());
    std::vector<float> weights(character.morphChannels.size());
    std::vector<std::byte> rgba(renderer.frameBytes()), planes(layout.bytes);
    size_t samples = 0, off = 0, frames = 0;
    int worst = 0;
    auto check = [&] {
      renderer.collect(rgba, planes);
      const std::vector<uint8_t> expected = referencePlanes(rgba, w, h, layout);
      auto compare = [&](size_t offset, uint32_t stride, uint32_t across, uint32_t down) {
        for (uint32_t y = 0; y < down; ++y)
          for (uint32_t x = 0; x < across; ++x) {
            const size_t i = offset + size_t(y) * stride + x;
            const int d = std::abs(int(planes[i]) - int(expected[i]));
            worst = std::max(worst, d);
            off += d != 0;
            ++samples;
          }
      };
      compare(0, layout.yStride, w, h);
      compare(layout.cbOffset, layout.cStride, (w + 1) / 2, (h + 1) / 2);
      compare(layout.crOffset, layout.cStride, (w + 1) / 2, (h + 1) / 2);
      ++frames;
    };
    for (uint32_t f = 0; f < plan.clock.frameCount; f += 2) {
      plan.performance->evaluate(f, local, weights);
      if (renderer.framesInFlight() == render::kMaxFramesInFlight) check();
      renderer.submit(camera, stage, instance.pose(local, weights));
    }
    while (renderer.framesInFlight() != 0) check();
    std::printf("  %ux%u: %zu frames, %zu of %zu samples off by one (worst %d)\n", w, h, frames, off, samples, worst);
    if (w % 2 == 0 && h % 2 == 0) {
      // Against swscale's conversion of the same frame (what the MP4 writer used before, with
      // accurate rounding): the same luma; chroma filtered a little differently.
      jobs::VideoEncoder encoder(jobs::VideoSettings{w, h, 30.0}, "swscale", false);
      const AVFrame* sws = encoder.convert(rgba, 0);
      int lumaWorst = 0, chromaWorst = 0;
      double chromaSum = 0.0;
      for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
          lumaWorst = std::max(lumaWorst, std::abs(int(sws->data[0][size_t(y) * size_t(sws->linesize[0]) + x]) - int(planes[size_t(y) * layout.yStride + x])));
      for (int c = 1; c < 3; ++c)
        for (uint32_t y = 0; y < h / 2; ++y)
          for (uint32_t x = 0; x < w / 2; ++x) {
            const int d = std::abs(int(sws->data[c][size_t(y) * size_t(sws->linesize[c]) + x]) -
                                   int(planes[(c == 1 ? layout.cbOffset : layout.crOffset) + size_t(y) * layout.cStride + x]));
            chromaWorst = std::max(chromaWorst, d);
            chromaSum += d;
          }
      const double chromaMean = chromaSum / (double(w) * h / 2.0);
      std::printf("  against swscale: luma worst %d, chroma worst %d, mean %.3f\n", lumaWorst, chromaWorst, chromaMean);
      EXPECT_LE(lumaWorst, 1);
      EXPECT_LE(chromaWorst, 8) << "chroma far from swscale's, at an edge";
      EXPECT_LT(chromaMean, 0.2) << "chroma unlike swscale's";
    }
    EXPECT_LE(worst, 1) << "a sample further than rounding from the BT.709 conversion of the frame";
    EXPECT_LT(double(off) / double(samples), 1e-3) << "more than rounding differences";
    EXPECT_LT(renderer.lastShaded().area(), uint64_t(w) * h) << "the last frame was cropped, so the kept planes were tested";
    EXPECT_EQ(renderer.validationMessages(), 0u);
  }
}
