// The base pose on every shared humanoid: arms hang naturally at rest and through whole performances
// of real speech, hands clear of the thighs, gestures still move the hands, on every rig's own bone
// conventions (T-pose VALID and VRM 0.x facing -Z, A-pose CesiumMan and RiggedFigure, the robot and
// the mannequin standing with arms down).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/base_pose.h"
#include "animation/performance.h"
#include "jobs/base/error.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "jobs/characters/scene.h"
#include "jobs/media/audio_decode.h"
#include "jobs/runner/params_json.h"
#include "tests/support.h"

using namespace prosody;
using anim::Bone;

namespace {

constexpr double kFps = 30.0;
// The hand joint (the wrist) stays this many hip widths (the distance between the two upper-leg
// joints) from the thigh bones and the hips joint: a thigh's radius is about half a hip width, a
// wrist's about a sixth, so 0.6 leaves the hand beside the thigh, not in it.
constexpr float kThighClearance = 0.6f;

struct Humanoid {
  std::string name;
  jobs::Character character;
  anim::HumanoidRig rig;
  glm::quat facing;
  std::vector<glm::vec3> centroids;
  anim::RestPoseClass expected;
};

std::vector<Humanoid> sharedHumanoids() {
  std::vector<Humanoid> out;
  auto add = [&](const std::string& name, jobs::Character c, anim::RestPoseClass expected) {
    const anim::HumanoidRig rig = jobs::humanoidRig(c);
    const glm::quat facing = jobs::characterFacing(c, rig);
    std::vector<glm::vec3> centroids = jobs::jointCentroids(c);
    out.push_back({name, std::move(c), rig, facing, std::move(centroids), expected});
  };
  add("mannequin", jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin"), anim::RestPoseClass::ArmsDown);
  const std::pair<const char*, anim::RestPoseClass> files[] = {{"characters/CesiumMan.glb", anim::RestPoseClass::APose},
                                                               {"characters/RiggedFigure.glb", anim::RestPoseClass::APose},
                                                               {"characters/RobotExpressive.glb", anim::RestPoseClass::ArmsDown},
                                                               {"characters/VALID_Black_M_1_Default.glb", anim::RestPoseClass::TPose},
                                                               {"characters/vrm/cryptovoxels_vrm0x.vrm", anim::RestPoseClass::TPose}};
  for (const auto& [file, expected] : files) {
    const auto path = test::sharedData(file);
    if (std::filesystem::exists(path)) add(path.filename().string(), jobs::importCharacter(path), expected);
  }
  return out;
}

anim::BasePose natural(const Humanoid& h) { return anim::computeBasePose(h.character.skeleton, h.rig, h.facing, h.centroids, {}); }

// The stance: upper arm 5-25 degrees from the spine, elbow 5-30, the hand below the shoulder by a
// third of the shoulder's height above the hips, clear of the thighs. In a gesture (a palm raise
// bends the elbow 75 degrees) the hand stays clear of the thighs.
void expectNatural(const Humanoid& h, const anim::PoseMeasure& m, const std::string& when, bool stance = true) {
  for (size_t a = 0; a < 2; ++a) {
    const anim::ArmMeasure& arm = m.arms[a];
    const std::string what = h.name + (a == 0 ? " left arm " : " right arm ") + when + " (" + std::to_string(arm.upperArmToSpineDegrees) + " deg from the spine, elbow " +
                             std::to_string(arm.elbowBendDegrees) + ")";
    ASSERT_TRUE(arm.valid) << what;
    EXPECT_GE(arm.thighClearance, kThighClearance) << what;
    if (!stance) continue;
    EXPECT_GE(arm.handDrop, 1.0f / 3.0f) << what;
    EXPECT_GE(arm.upperArmToSpineDegrees, 5.0f) << what;
    EXPECT_LE(arm.upperArmToSpineDegrees, 25.0f) << what;
    EXPECT_GE(arm.elbowBendDegrees, 5.0f) << what;
    EXPECT_LE(arm.elbowBendDegrees, 30.0f) << what;
  }
}

}  // namespace

TEST(BasePose, ClassifiesEachSharedRestPose) {
  for (const Humanoid& h : sharedHumanoids()) {
    const anim::BasePose base = natural(h);
    EXPECT_EQ(anim::restPoseClassName(base.restClass), anim::restPoseClassName(h.expected)) << h.name;
    ASSERT_EQ(base.local.size(), h.character.skeleton.size());
  }
}

TEST(BasePose, EverySharedHumanoidStandsNaturally) {
  const auto humanoids = sharedHumanoids();
  if (humanoids.size() < 6) GTEST_SKIP() << "shared characters not found";
  for (const Humanoid& h : humanoids) {
    const anim::BasePose base = natural(h);
    expectNatural(h, anim::measurePose(h.character.skeleton, h.rig, h.facing, base.local, h.centroids), "in the base pose");
    // The T- and A-posed rigs really did start elsewhere.
    if (h.expected == anim::RestPoseClass::TPose || h.expected == anim::RestPoseClass::APose) {
      const anim::PoseMeasure rest = anim::measurePose(h.character.skeleton, h.rig, h.facing, h.character.skeleton.rest, h.centroids);
      EXPECT_GT(rest.arms[0].upperArmToSpineDegrees, 45.0f) << h.name;
    }
  }
}

TEST(BasePose, ArmsDownRigsAndTheRestChoiceKeepTheRig) {
  for (const Humanoid& h : sharedHumanoids()) {
    anim::BasePoseSpec rest;
    rest.kind = anim::BasePoseSpec::Kind::Rest;
    const anim::BasePose kept = anim::computeBasePose(h.character.skeleton, h.rig, h.facing, h.centroids, rest);
    for (size_t j = 0; j < kept.local.size(); ++j) EXPECT_EQ(kept.local[j].rotation, h.character.skeleton.rest[j].rotation) << h.name;
    if (h.name != "mannequin") continue;
    // The mannequin already hangs its arms within the ranges: natural leaves it bit for bit.
    const anim::BasePose base = natural(h);
    for (size_t j = 0; j < base.local.size(); ++j) EXPECT_EQ(base.local[j].rotation, h.character.skeleton.rest[j].rotation) << j;
  }
}

TEST(BasePose, AHousePoseFromAFileTurnsTheNamedRoles) {
  const auto path = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(path);
  const auto dir = test::scratchDir("base_pose_file");
  {
    std::ofstream f(dir / "house.json");
    f << R"({"leftUpperArm": [0, 0, -80], "rightUpperArm": [0, 0, 80]})";
  }
  const anim::BasePoseSpec spec = jobs::parseBasePose((dir / "house.json").string());
  ASSERT_EQ(spec.degrees.size(), 2u);
  std::vector<Humanoid> all = sharedHumanoids();
  const Humanoid& valid = *std::find_if(all.begin(), all.end(), [&](const Humanoid& h) { return h.name == path.filename().string(); });
  const anim::BasePose base = anim::computeBasePose(valid.character.skeleton, valid.rig, valid.facing, valid.centroids, spec);
  const anim::PoseMeasure m = anim::measurePose(valid.character.skeleton, valid.rig, valid.facing, base.local, valid.centroids);
  // From 94 degrees out, 80 down: about 14 from the spine, elbows as the rig has them.
  for (const anim::ArmMeasure& arm : m.arms) EXPECT_NEAR(arm.upperArmToSpineDegrees, 14.0f, 3.0f);

  {
    std::ofstream f(dir / "bad.json");
    f << R"({"leftUpperArm": [0, 0]})";
  }
  try {
    jobs::parseBasePose((dir / "bad.json").string());
    ADD_FAILURE() << "a rotation with two numbers was accepted";
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
    EXPECT_NE(std::string(e.what()).find("leftUpperArm: expected [x, y, z]"), std::string::npos) << e.what();
  }
  try {
    jobs::parseBasePose(nlohmann::json::parse(R"({"leftWing": [0, 0, 1]})"), "job.json: lines[0]: basePose");
    ADD_FAILURE() << "an unknown role was accepted";
  } catch (const jobs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("leftWing: not a humanoid role"), std::string::npos) << e.what();
  }
}

TEST(BasePose, NamesThatMisleadAreCheckedAgainstTheHierarchy) {
  for (const Humanoid& h : sharedHumanoids()) {
    const auto& parents = h.character.skeleton.parents;
    for (auto [upper, lower] : {std::pair{Bone::LeftUpperArm, Bone::LeftLowerArm}, std::pair{Bone::RightUpperArm, Bone::RightLowerArm}}) {
      ASSERT_TRUE(h.rig.has(upper) && h.rig.has(lower)) << h.name;
      EXPECT_EQ(parents[size_t(h.rig[lower])], h.rig[upper]) << h.name << ": the forearm hangs from the upper arm";
    }
    for (auto [lower, hand] : {std::pair{Bone::LeftLowerArm, Bone::LeftHand}, std::pair{Bone::RightLowerArm, Bone::RightHand}}) {
      if (!h.rig.has(hand)) continue;
      int32_t p = parents[size_t(h.rig[hand])];
      while (p != anim::kNoParent && p != h.rig[lower]) p = parents[size_t(p)];
      EXPECT_EQ(p, h.rig[lower]) << h.name << ": the hand is under its forearm";
    }
    if (h.name == "CesiumMan.glb") {
      // Its left arm is numbered backwards ("__4_" > "__3_" > "__2_"); its clavicles match no name.
      EXPECT_EQ(h.character.skeleton.names[size_t(h.rig[Bone::LeftUpperArm])], "Skeleton_arm_joint_L__3_");
      EXPECT_TRUE(h.rig.has(Bone::LeftShoulder) && h.rig.has(Bone::RightShoulder));
    }
    if (h.name == "RobotExpressive.glb") {
      EXPECT_FALSE(h.rig.has(Bone::LeftHand)) << "its Hand.L is a mesh node at the root";
    }
  }
}

// Whole performances of every shared speech clip on every shared humanoid: the stance holds between
// gestures, the hands stay clear of the thighs at every frame, and the gestures still show.
TEST(BasePose, HoldsThroughWholePerformancesOfRealSpeech) {
  const auto humanoids = sharedHumanoids();
  const char* clips[] = {"audio/jfk_inaugural_1961_male_en.wav", "audio/cmu_arctic_aew_a0002_male_en.wav", "audio/ljspeech_LJ001-0001_female_en.wav",
                         "audio/librispeech_1995-1837-0001_female_en.wav", "audio/aishell1_BAC009S0724W0121_zh.wav",
                         "audio/gb0_bush_radio_address_2008_male_en_full.wav"};
  if (humanoids.size() < 6 || !std::filesystem::exists(test::sharedData(clips[0]))) GTEST_SKIP() << "shared data not found";
  for (const char* clip : clips) {
    const jobs::DecodedAudio audio = jobs::decodeAudio(test::sharedData(clip));
    audio::FeatureSettings settings;
    settings.fps = kFps;
    const uint32_t frames = audio::frameCountFor(audio.mono.size(), audio.sampleRate, kFps);
    const audio::FeatureTrack features = audio::analyzeFeatures(audio.mono, audio.sampleRate, frames, settings);
    for (const Humanoid& h : humanoids) {
      anim::PerformanceContext ctx;
      ctx.fps = kFps;
      ctx.facing = h.facing;
      ctx.gazeTarget = glm::vec3(glm::inverse(jobs::frameCamera(h.character, jobs::CameraPreset::Medium, 16.0f / 9.0f).view)[3]);
      ctx.basePose = natural(h).local;
      const anim::Performance p(h.character.skeleton, h.rig, anim::FaceMap{}, h.character.morphChannels.size(), features, {}, {}, ctx);
      std::vector<anim::Transform> local(h.character.skeleton.size());
      std::vector<float> weights(h.character.morphChannels.size());
      float worstClearance = 1e9f, gestureHand = 0.0f;
      glm::vec3 restHand[2];
      for (uint32_t f = 0; f < p.frameCount(); ++f) {
        p.evaluate(f, local, weights);
        const anim::PoseMeasure m = anim::measurePose(h.character.skeleton, h.rig, h.facing, local, h.centroids);
        const bool still = p.gestureWeight(f) == 0.0f;
        std::string gesture;
        for (const anim::PerformanceEvent& e : p.events())
          if (e.kind == "gesture" && f / kFps >= e.start && f / kFps <= e.end) gesture = " (in " + e.name + ")";
        const std::string when = std::string("at frame ") + std::to_string(f) + " of " + clip + gesture;
        expectNatural(h, m, when, still);
        if (::testing::Test::HasFailure()) return;  // one frame's report is enough
        for (const anim::ArmMeasure& arm : m.arms) worstClearance = std::min(worstClearance, arm.thighClearance);
        // How far the gestures carry a hand from where it hangs, in shoulder heights above the hips.
        for (size_t a = 0; a < 2; ++a) {
          const float drop = m.arms[a].handDrop;
          if (f == 0) restHand[a].x = drop;
          gestureHand = std::max(gestureHand, restHand[a].x - drop);
        }
      }
      const size_t gestures = size_t(std::count_if(p.events().begin(), p.events().end(), [](const auto& e) { return e.kind == "gesture"; }));
      if (gestures > 0) {
        EXPECT_GT(gestureHand, 0.2f) << h.name << " on " << clip << ": the gestures lift a hand visibly";
      }
      std::printf("%-32s %-48s %3zu gestures, least thigh clearance %.2f hip widths, hand lifted %.2f\n", h.name.c_str(), clip, gestures,
                  double(worstClearance), double(gestureHand));
    }
  }
}
