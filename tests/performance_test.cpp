// The performance layers on synthetic feature tracks, with the method's numbers as the expectations.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "animation/performance.h"
#include "animation/review_metrics.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "jobs/characters/scene.h"
#include "tests/support.h"

using namespace prosody;
using audio::FeatureFrame;

namespace {

constexpr double kFps = 30.0;

// Speech at a steady level with nothing notable: no peaks, no emphasis, voiced at the baseline.
audio::FeatureTrack speech(double seconds) {
  audio::FeatureTrack t;
  t.settings.fps = kFps;
  t.frames.resize(static_cast<size_t>(seconds * kFps));
  for (FeatureFrame& f : t.frames) {
    f.loudness = f.rms = f.rmsAverage = 0.2f;
    f.voiced = true;
    f.pitchHz = 120.0f;
    f.broadband = 0.5f;
  }
  return t;
}

audio::FeatureTrack silence(double seconds) {
  audio::FeatureTrack t;
  t.settings.fps = kFps;
  t.frames.resize(static_cast<size_t>(seconds * kFps));
  for (FeatureFrame& f : t.frames) f.pause = f.phraseBreak = true;
  return t;
}

void burst(audio::FeatureTrack& t, double at, bool emphasis = false) {
  FeatureFrame& f = t.frames[static_cast<size_t>(std::lround(at * kFps))];
  f.loudness = 0.5f;
  f.peak = true;
  f.emphasis = emphasis;
}

struct Rig {
  jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  anim::HumanoidRig rig = anim::resolveHumanoid(c.skeleton, c.isSkinJoint);

  anim::Performance make(const audio::FeatureTrack& t, uint64_t seed = 7, glm::vec3 gaze = {0.0f, 1.62f, 3.0f},
                         anim::PerformanceParams params = {}) const {
    anim::PerformanceContext ctx;
    ctx.fps = kFps;
    ctx.seed = seed;
    ctx.gazeTarget = gaze;
    return anim::Performance(c.skeleton, rig, anim::resolveFaceMap(c.morphChannels), c.morphChannels.size(), t, {}, params, ctx);
  }
  glm::quat head(const anim::Performance& p, uint32_t frame) const {
    std::vector<anim::Transform> local(c.skeleton.size());
    std::vector<float> w(c.morphChannels.size());
    p.evaluate(frame, local, w);
    return local[size_t(rig[anim::Bone::Head])].rotation;
  }
};

std::vector<anim::PerformanceEvent> eventsOf(const anim::Performance& p, const std::string& kind) {
  std::vector<anim::PerformanceEvent> out;
  for (const auto& e : p.events())
    if (e.kind == kind) out.push_back(e);
  return out;
}

float degreesBetween(const glm::quat& a, const glm::quat& b) {
  return glm::degrees(2.0f * std::acos(std::clamp(std::abs(glm::dot(glm::normalize(a), glm::normalize(b))), 0.0f, 1.0f)));
}

}  // namespace

// The literal nod (nodBlend 1): the method's 150 ms down and 300 ms back, exactly.
TEST(Performance, OneLoudBurstGivesExactlyOneNodWithTheMethodsTiming) {
  Rig r;
  audio::FeatureTrack t = speech(3.0);
  burst(t, 1.0);
  anim::PerformanceParams literal;
  literal.nodBlend = 1.0;
  const auto p = r.make(t, 7, {0.0f, 1.62f, 3.0f}, literal);
  const auto nods = eventsOf(p, "nod");
  ASSERT_EQ(nods.size(), 1u);
  EXPECT_NEAR(nods[0].start, 1.0, 1e-9);
  EXPECT_NEAR(nods[0].peak - nods[0].start, 0.15, 1e-9);  // 150 ms down
  EXPECT_NEAR(nods[0].end - nods[0].peak, 0.30, 1e-9);    // 300 ms back
  EXPECT_GE(nods[0].degrees, 2.0);
  EXPECT_LE(nods[0].degrees, 5.0);
  // The curve: zero before, the depth at 150 ms, zero again after 450 ms.
  EXPECT_EQ(p.nodDegrees()[29], 0.0f);
  EXPECT_NEAR(p.nodDegrees()[30 + 4], nods[0].degrees * 0.9, nods[0].degrees * 0.15);  // 133 ms: nearly down
  EXPECT_NEAR(p.nodDegrees()[30 + 5], nods[0].degrees, 0.02 * nods[0].degrees);        // 167 ms: just past the apex
  EXPECT_EQ(p.nodDegrees()[30 + 14], 0.0f);                                            // 467 ms
}

// The default nod goes through the method's "generous smoothing" (blend 0.15 per 60 Hz frame): it
// still reaches its depth, a little later, and is back within 700 ms; its velocity keeps under a
// tenth of its power above 3 Hz (the literal shape's: 20%), so the head does not follow syllables.
TEST(Performance, TheDefaultNodIsSmoothedButKeepsItsDepth) {
  Rig r;
  audio::FeatureTrack t = speech(3.0);
  burst(t, 1.0);
  const auto p = r.make(t);
  const auto nods = eventsOf(p, "nod");
  ASSERT_EQ(nods.size(), 1u);
  EXPECT_NEAR(nods[0].start, 1.0, 1e-9);
  EXPECT_GT(nods[0].peak - nods[0].start, 0.15);
  EXPECT_LT(nods[0].peak - nods[0].start, 0.30);
  EXPECT_LT(nods[0].end - nods[0].start, 0.70);
  const std::span<const float> nod = p.nodDegrees();
  const float deepest = *std::max_element(nod.begin(), nod.end());
  EXPECT_NEAR(deepest, nods[0].degrees, 0.03 * nods[0].degrees);
  EXPECT_NEAR(nod[size_t(std::lround(nods[0].peak * kFps))], deepest, 1e-6);
  EXPECT_EQ(nod[29], 0.0f);
  EXPECT_LT(nod[size_t(1.7 * kFps)], 0.05f * deepest);
  const std::vector<float> velocity = anim::differences(nod);
  const std::span<const float> curves[1] = {velocity};
  EXPECT_LT(anim::powerShareAbove(curves, kFps, 3.0), 0.10);
  anim::PerformanceParams literal;
  literal.nodBlend = 1.0;
  const auto q = r.make(t, 7, {0.0f, 1.62f, 3.0f}, literal);
  const std::vector<float> literalVelocity = anim::differences(q.nodDegrees());
  const std::span<const float> literalCurves[1] = {literalVelocity};
  EXPECT_GT(anim::powerShareAbove(literalCurves, kFps, 3.0), 0.15);
}

TEST(Performance, BurstsInsideTheCooldownGiveOneNod) {
  Rig r;
  audio::FeatureTrack t = speech(3.0);
  burst(t, 1.0);
  burst(t, 1.3);  // 300 ms later, inside the 500 ms cooldown
  burst(t, 1.7);  // 700 ms after the first: a second nod
  const auto nods = eventsOf(r.make(t), "nod");
  ASSERT_EQ(nods.size(), 2u);
  EXPECT_GE(nods[1].start - nods[0].start, 0.5);
}

TEST(Performance, EmphasisTrainGivesSpacedGesturesNeverTheSameTwice) {
  Rig r;
  audio::FeatureTrack t = speech(30.0);
  for (double at = 0.5; at < 29.5; at += 0.4) burst(t, at, true);
  const auto p = r.make(t, 11);
  const auto gestures = eventsOf(p, "gesture");
  ASSERT_GE(gestures.size(), 6u);
  for (size_t i = 1; i < gestures.size(); ++i) {
    EXPECT_GE(gestures[i].start - gestures[i - 1].start, 2.0 - 1e-9);
    EXPECT_NE(gestures[i].name, gestures[i - 1].name);
    EXPECT_GE(gestures[i].peak - gestures[i].start, 0.1 - 1e-9);  // ease in 100..200 ms
    EXPECT_LE(gestures[i].peak - gestures[i].start, 0.2 + 1e-9);
    EXPECT_GE(gestures[i].end - gestures[i].peak, 0.7 - 1e-9);    // hold 300..500 + ease out 400..600
    EXPECT_LE(gestures[i].end - gestures[i].peak, 1.1 + 1e-9);
  }
  // This train is dense (2.5 peaks/s): the cooldown lengthens towards 4 s.
  EXPECT_GT((gestures.back().start - gestures.front().start) / double(gestures.size() - 1), 3.0);
  for (size_t w = 0; w + 10 < 30; ++w) {
    int inWindow = 0;
    for (const auto& g : gestures) inWindow += g.start >= double(w) && g.start < double(w) + 10.0;
    EXPECT_LE(inWindow, 5);
  }
}

TEST(Performance, SilenceIsBreathingOnlyAtFullAmplitude) {
  Rig r;
  const auto p = r.make(silence(8.0));
  EXPECT_TRUE(eventsOf(p, "nod").empty());
  EXPECT_TRUE(eventsOf(p, "tilt").empty());
  EXPECT_TRUE(eventsOf(p, "gesture").empty());
  for (float a : p.breathAmplitude()) EXPECT_FLOAT_EQ(a, 1.0f);
  std::vector<anim::Transform> local(r.c.skeleton.size());
  std::vector<float> w(r.c.morphChannels.size());
  float lo = 2.0f, hi = 0.0f;
  const size_t chest = size_t(r.rig[anim::Bone::Chest]);
  for (uint32_t i = 0; i < p.frameCount(); ++i) {
    p.evaluate(i, local, w);
    lo = std::min(lo, local[chest].scale.y);
    hi = std::max(hi, local[chest].scale.y);
    EXPECT_EQ(p.mouthOpen()[i], 0.0f);
  }
  EXPECT_GE(lo, 1.0f);
  EXPECT_NEAR(hi, 1.02f, 1e-4f);  // full inhale
  // The head holds still: only the fixed gaze base, and the sway below it.
  EXPECT_LT(degreesBetween(r.head(p, 10), r.head(p, 200)), 1e-3f);
}

TEST(Performance, BreathingHalvesInSpeech) {
  Rig r;
  const auto p = r.make(speech(6.0));
  EXPECT_NEAR(p.breathAmplitude()[150], 0.5f, 0.01f);
}

TEST(Performance, RisingThenFallingPitchGivesAlternatingTilts) {
  Rig r;
  audio::FeatureTrack t = speech(12.0);
  auto setPitch = [&](double from, double to, float semitones) {
    for (size_t i = size_t(from * kFps); i < size_t(to * kFps); ++i) t.frames[i].semitones = semitones;
  };
  setPitch(1.0, 3.0, 5.0f);    // rise
  setPitch(3.0, 5.0, -5.0f);   // fall
  setPitch(5.0, 5.5, 0.0f);
  setPitch(6.0, 8.0, 5.0f);    // rise again
  setPitch(8.0, 10.0, -5.0f);  // fall again
  anim::PerformanceParams literal;  // the method's tilts alone: no restraint by the style's roll target, no carriage
  literal.headPitchSdDegrees = literal.headRollSdDegrees = 0.0;
  const auto p = r.make(t, 7, {0.0f, 1.62f, 3.0f}, literal);
  std::vector<anim::PerformanceEvent> tilts;
  for (const auto& e : eventsOf(p, "tilt"))
    if (e.name != "neutral") tilts.push_back(e);
  ASSERT_EQ(tilts.size(), 4u);
  for (const auto& e : tilts) {
    EXPECT_GE(std::abs(e.degrees), 2.0);
    EXPECT_LE(std::abs(e.degrees), 4.0);
  }
  EXPECT_LT(tilts[0].degrees * tilts[1].degrees, 0.0);  // a fall tilts the other way
  EXPECT_LT(tilts[0].degrees * tilts[2].degrees, 0.0);  // the next rise alternates the side
  // Heavy smoothing: the head drifts, it does not snap; no frame moves the tilt more than 0.4 degrees.
  for (size_t i = 1; i < p.tiltDegrees().size(); ++i) EXPECT_LT(std::abs(p.tiltDegrees()[i] - p.tiltDegrees()[i - 1]), 0.4f);
  float peak = 0.0f;
  for (float d : p.tiltDegrees()) peak = std::max(peak, std::abs(d));
  EXPECT_LE(peak, 4.0f);
  EXPECT_GT(peak, 1.5f);
}

TEST(Performance, PausesReturnTheHeadToNeutralWithinASecond) {
  Rig r;
  audio::FeatureTrack t = speech(8.0);
  for (size_t i = size_t(1.0 * kFps); i < size_t(3.0 * kFps); ++i) t.frames[i].semitones = 6.0f;
  burst(t, 2.9);
  for (size_t i = size_t(3.0 * kFps); i < size_t(6.0 * kFps); ++i) t.frames[i].pause = t.frames[i].phraseBreak = true;
  const auto p = r.make(t);
  EXPECT_GT(std::abs(p.tiltDegrees()[size_t(2.9 * kFps)]), 1.5f);
  EXPECT_LT(std::abs(p.tiltDegrees()[size_t(4.0 * kFps)]), 1.0f);
  EXPECT_LT(p.nodDegrees()[size_t(4.0 * kFps)], 0.05f);  // the smoothed nod's tail: under a twentieth of a degree
}

TEST(Performance, GazeIsTheBaseAndTheNodIsAddedOnTop) {
  Rig r;
  audio::FeatureTrack t = speech(3.0);
  burst(t, 1.0);
  // A target to the character's left and above: the head's base turns towards it.
  anim::PerformanceParams nodOnly;
  nodOnly.headPitchSdDegrees = nodOnly.headRollSdDegrees = 0.0;  // no carriage
  const auto p = r.make(t, 7, glm::vec3(1.5f, 2.2f, 2.5f), nodOnly);
  const glm::quat neutral = r.head(p, 10), apex = r.head(p, 35);
  EXPECT_GT(degreesBetween(neutral, glm::identity<glm::quat>()), 3.0f);  // gaze base
  // The difference between apex and neutral is the nod alone, about the character's x axis.
  const glm::quat delta = apex * glm::inverse(neutral);
  const glm::vec3 axis = glm::normalize(glm::axis(delta));
  EXPECT_GT(std::abs(axis.x), 0.99f);
  EXPECT_NEAR(degreesBetween(apex, neutral), p.nodDegrees()[35], 0.05f);
}

TEST(Performance, SameInputsSamePosesBitForBit) {
  Rig r;
  audio::FeatureTrack t = speech(10.0);
  for (double at = 0.5; at < 9.5; at += 0.7) burst(t, at, true);
  const auto a = r.make(t, 3), b = r.make(t, 3), c = r.make(t, 4);
  std::vector<anim::Transform> la(r.c.skeleton.size()), lb(la.size());
  std::vector<float> wa(r.c.morphChannels.size()), wb(wa.size());
  bool seedMatters = false;
  for (uint32_t i = 0; i < a.frameCount(); ++i) {
    a.evaluate(i, la, wa);
    b.evaluate(i, lb, wb);
    ASSERT_EQ(0, std::memcmp(la.data(), lb.data(), la.size() * sizeof(anim::Transform))) << i;
    ASSERT_EQ(wa, wb);
    seedMatters = seedMatters || a.blinkClosure(i) != c.blinkClosure(i) || a.gestureWeight(i) != c.gestureWeight(i);
  }
  EXPECT_TRUE(seedMatters);
}

TEST(Performance, ARigWithoutBonesWarnsAndStillPoses) {
  anim::Skeleton s;
  s.names = {"root", "mesh"};
  s.parents = {anim::kNoParent, 0};
  s.rest.resize(2);
  audio::FeatureTrack t = speech(2.0);
  burst(t, 1.0, true);
  anim::PerformanceContext ctx;
  const anim::Performance p(s, anim::resolveHumanoid(s), {}, 0, t, {}, {}, ctx);
  EXPECT_FALSE(p.warnings().empty());
  std::vector<anim::Transform> local(2);
  std::vector<float> w;
  for (uint32_t i = 0; i < p.frameCount(); ++i) p.evaluate(i, local, w);
  EXPECT_EQ(local[1].rotation, glm::identity<glm::quat>());
}

TEST(Performance, BlinksAtARestingRate) {
  Rig r;
  const auto p = r.make(silence(60.0));
  int blinks = 0;
  for (uint32_t i = 1; i < p.frameCount(); ++i) blinks += p.blinkClosure(i) > 0.0f && p.blinkClosure(i - 1) == 0.0f;
  EXPECT_GE(blinks, 10);
  EXPECT_LE(blinks, 30);
}

TEST(Performance, StylesStayInsideTheMethodsRanges) {
  for (const std::string& name : anim::styleNames()) {
    const anim::PerformanceParams p = anim::styleParams(name);
    EXPECT_GE(p.nodMinDegrees, 2.0) << name;
    EXPECT_LE(p.nodMaxDegrees, 5.0) << name;
    EXPECT_GE(p.nodCooldownSeconds, 0.4) << name;
    EXPECT_LE(p.nodCooldownSeconds, 0.6) << name;
    EXPECT_GE(p.tiltMinDegrees, 2.0) << name;
    EXPECT_LE(p.tiltMaxDegrees, 4.0) << name;
    EXPECT_GE(p.swayDegrees, 1.0) << name;
    EXPECT_LE(p.swayDegrees, 2.0) << name;
    EXPECT_GE(p.swayPeriodSeconds, 6.0) << name;
    EXPECT_LE(p.swayPeriodSeconds, 10.0) << name;
    EXPECT_GE(p.gestureCooldownSeconds[0], 2.0) << name;
    EXPECT_LE(p.gestureCooldownSeconds[1], 4.0) << name;
  }
  EXPECT_THROW(anim::styleParams("frantic"), std::invalid_argument);
}

TEST(Performance, ACharacterFacingMinusZNodsTowardsItsOwnFront) {
  // The mannequin turned 180 degrees (as VRM 0.x files face): the same nod must dip the head towards
  // where the character looks, not throw it back.
  for (float yaw : {0.0f, 180.0f, 90.0f}) {
    const jobs::Character c = jobs::importCharacterFromMemory(test::transformedMannequin(1.0f, yaw), "turned");
    const anim::HumanoidRig rig = jobs::humanoidRig(c);
    anim::PerformanceContext ctx;
    ctx.fps = kFps;
    ctx.facing = jobs::characterFacing(c);
    const glm::vec3 forward = ctx.facing * glm::vec3(0, 0, 1);
    EXPECT_NEAR(forward.x, std::sin(glm::radians(yaw)), 1e-3) << yaw;
    EXPECT_NEAR(forward.z, std::cos(glm::radians(yaw)), 1e-3) << yaw;
    ctx.gazeTarget = glm::vec3(0.0f, 1.62f, 0.0f) + 3.0f * forward;  // the camera, in front of it
    audio::FeatureTrack t = speech(3.0);
    burst(t, 1.0);
    const anim::Performance p(c.skeleton, rig, anim::resolveFaceMap(c.morphChannels), c.morphChannels.size(), t, {}, {}, ctx);
    ASSERT_EQ(eventsOf(p, "nod").size(), 1u);
    std::vector<anim::Transform> local(c.skeleton.size());
    std::vector<float> w(c.morphChannels.size());
    std::vector<glm::mat4> model(c.skeleton.size());
    auto headForward = [&](uint32_t frame) {
      p.evaluate(frame, local, w);
      anim::localToModel(c.skeleton, local, model);
      const glm::quat sinceRest = anim::rotationOf(model[size_t(rig[anim::Bone::Head])]) *
                                  glm::inverse(anim::rotationOf([&] {
                                    std::vector<glm::mat4> rest(c.skeleton.size());
                                    anim::localToModel(c.skeleton, c.skeleton.rest, rest);
                                    return rest[size_t(rig[anim::Bone::Head])];
                                  }()));
      return sinceRest * forward;
    };
    const glm::vec3 before = headForward(29), apex = headForward(35);
    EXPECT_LT(apex.y, before.y - std::sin(glm::radians(1.5f))) << "yaw " << yaw << ": the head dips at the nod";
    EXPECT_GT(glm::dot(apex, forward), 0.9f) << yaw;  // and still looks ahead
  }
}

TEST(Performance, WithoutEyeBonesLookExpressionsFollowTheTarget) {
  // VRM lookAt "expression": no eye joints, the eyes are morph targets. A target to the character's
  // left and above turns lookLeft and lookUp on, the others stay off.
  Rig r;
  anim::HumanoidRig rig = r.rig;
  rig[anim::Bone::LeftEye] = rig[anim::Bone::RightEye] = -1;
  anim::FaceMap face = anim::resolveFaceMap(r.c.morphChannels);
  const std::array<std::string, 4> names = {"browInnerUp", "viseme_U", "eyeBlinkLeft", "eyeBlinkRight"};  // stand-ins
  face.blinkLeft.clear();
  face.blinkRight.clear();
  for (size_t k = 0; k < 4; ++k) {
    const auto it = std::find(r.c.morphChannels.begin(), r.c.morphChannels.end(), names[k]);
    ASSERT_NE(it, r.c.morphChannels.end());
    face.look[k] = {{int32_t(it - r.c.morphChannels.begin()), 1.0f}};
    face.visemes[size_t(anim::Viseme::U)].clear();
  }
  face.lookRangeDegrees = {20.0f, 20.0f, 20.0f, 20.0f};
  anim::PerformanceContext ctx;
  ctx.fps = kFps;
  ctx.gazeTarget = {1.5f, 2.4f, 3.0f};  // left (+x) and above the head
  const anim::Performance p(r.c.skeleton, rig, face, r.c.morphChannels.size(), silence(2.0), {}, {}, ctx);
  std::vector<anim::Transform> local(r.c.skeleton.size());
  std::vector<float> w(r.c.morphChannels.size());
  p.evaluate(10, local, w);
  auto weight = [&](size_t k) { return w[size_t(face.look[k][0].channel)]; };
  EXPECT_GT(weight(0), 0.2f) << "lookUp";
  EXPECT_EQ(weight(1), 0.0f) << "lookDown";
  EXPECT_GT(weight(2), 0.2f) << "lookLeft";
  EXPECT_EQ(weight(3), 0.0f) << "lookRight";
}

// A gesture that leans the torso (forwardLean, a 100-200 ms ease-in) no longer swings the head with
// it: the head holds steady in space and catches up, so its fastest turn is far slower, and once
// the gesture holds, the head sits where it would have without the steadying.
TEST(Performance, TheHeadHoldsSteadyOverALeaningTorso) {
  Rig r;
  audio::FeatureTrack t = speech(4.0);
  burst(t, 1.5, true);
  anim::PerformanceParams steady;
  steady.gestureWeights = {0.0, 1.0, 0.0, 0.0, 0.0};  // forwardLean only
  steady.nodMaxDegrees = steady.nodMinDegrees = 0.0;  // no nod on the burst: the gesture alone
  steady.headPitchSdDegrees = steady.headRollSdDegrees = 0.0;  // no carriage either
  anim::PerformanceParams riding = steady;
  riding.headSteadyBlend = 1.0;
  const auto a = r.make(t, 7, {0.0f, 1.62f, 3.0f}, steady), b = r.make(t, 7, {0.0f, 1.62f, 3.0f}, riding);
  const auto gestures = eventsOf(a, "gesture");
  ASSERT_EQ(gestures.size(), 1u);
  ASSERT_EQ(gestures[0].name, "forwardLean");
  const auto headWorld = [&](const anim::Performance& p, uint32_t frame) {
    std::vector<anim::Transform> local(r.c.skeleton.size());
    std::vector<float> w(r.c.morphChannels.size());
    p.evaluate(frame, local, w);
    std::vector<glm::mat4> model(local.size());
    anim::localToModel(r.c.skeleton, local, model);
    return anim::rotationOf(model[size_t(r.rig[anim::Bone::Head])]);
  };
  float fastestSteady = 0.0f, fastestRiding = 0.0f;
  for (uint32_t i = 1; i < a.frameCount(); ++i) {
    fastestSteady = std::max(fastestSteady, degreesBetween(headWorld(a, i), headWorld(a, i - 1)));
    fastestRiding = std::max(fastestRiding, degreesBetween(headWorld(b, i), headWorld(b, i - 1)));
  }
  EXPECT_GT(fastestRiding, 0.5f);  // the lean turns the head visibly within a frame
  EXPECT_LT(fastestSteady, 0.6f * fastestRiding);
  const auto hold = uint32_t(std::lround((gestures[0].peak + 0.25) * kFps));
  EXPECT_LT(degreesBetween(headWorld(a, hold), headWorld(b, hold)), 0.25f);
}

// A pitch accent (a rise of 4 semitones over 200 ms, at the line's high) raises the brows once,
// briefly, with the method's envelope; the cooldown keeps a second accent 0.8 s later from raising
// them again; a flat contour raises them at most once (its first emphasis: a new point).
TEST(Performance, PitchAccentsRaiseTheBrowsBrieflyWithACooldown) {
  Rig r;
  audio::FeatureTrack t = speech(8.0);
  auto accent = [&](double at) {
    for (int k = -6; k <= 3; ++k) t.frames[size_t(std::lround(at * kFps)) + size_t(k)].semitones = k <= 0 ? 4.0f + 0.67f * float(k) : 4.0f - float(k);
  };
  accent(2.0);
  accent(2.8);
  accent(6.0);
  const auto p = r.make(t);
  ASSERT_TRUE(p.face().hasBrows());
  const auto raises = eventsOf(p, "brow");
  ASSERT_EQ(raises.size(), 2u);
  EXPECT_NEAR(raises[0].peak, 2.0, 0.2);
  EXPECT_NEAR(raises[1].peak, 6.0, 0.2);
  for (const auto& e : raises) {
    EXPECT_GE(e.peak - e.start, 0.1 - 1e-9);
    EXPECT_LE(e.peak - e.start, 0.2 + 1e-9);
    EXPECT_GE(e.end - e.peak, 0.3);  // hold + release 300-500 ms
    EXPECT_LE(e.end - e.peak, 0.8 + 1e-9);
    EXPECT_GE(e.weight, 0.45);
    EXPECT_LE(e.weight, 1.0);
  }
  // The morph follows the curve: browInnerUp at the apex, nothing between raises.
  std::vector<anim::Transform> local(r.c.skeleton.size());
  std::vector<float> w(r.c.morphChannels.size());
  const auto channel = size_t(std::find(r.c.morphChannels.begin(), r.c.morphChannels.end(), "browInnerUp") - r.c.morphChannels.begin());
  p.evaluate(uint32_t(std::lround(raises[0].peak * kFps)), local, w);
  EXPECT_GT(w[channel], 0.4f);
  p.evaluate(uint32_t(4.0 * kFps), local, w);
  EXPECT_EQ(w[channel], 0.0f);
  EXPECT_LE(eventsOf(r.make(speech(8.0)), "brow").size(), 1u);
}

// Relaxed in pauses: an accent just before a pause still comes down by the pause's first 150 ms,
// and no raise starts in a pause.
TEST(Performance, BrowsAreDownInPauses) {
  Rig r;
  audio::FeatureTrack t = speech(6.0);
  for (int k = -6; k <= 0; ++k) t.frames[size_t(2.6 * kFps) + size_t(k)].semitones = 4.0f + 0.67f * float(k);
  for (size_t i = size_t(2.7 * kFps); i < size_t(4.0 * kFps); ++i) t.frames[i].pause = t.frames[i].phraseBreak = true;
  const auto p = r.make(t);
  for (size_t i = size_t((2.7 + 0.15) * kFps) + 1; i < size_t(4.0 * kFps); ++i) EXPECT_EQ(p.browWeight()[i], 0.0f) << i;
  for (const auto& e : eventsOf(p, "brow")) EXPECT_FALSE(t.frames[size_t(std::lround(e.start * kFps))].pause);
}

// "A pause in speech triggers a weight shift": one in each pause of 0.7 s or more after speech,
// alternating legs, eased inside the pause and never in speech; the feet stay where they were and
// the head stays level.
TEST(Performance, PausesShiftTheWeightAndTheFeetStay) {
  Rig r;
  audio::FeatureTrack t = speech(12.0);
  for (auto [from, to] : {std::pair{0.0, 1.0}, {3.0, 3.4}, {5.0, 5.8}, {8.0, 9.5}})
    for (size_t i = size_t(from * kFps); i < size_t(to * kFps); ++i) t.frames[i].pause = t.frames[i].phraseBreak = true;
  const auto p = r.make(t);
  const auto shifts = eventsOf(p, "weightShift");
  ASSERT_EQ(shifts.size(), 2u);  // not the opening pause (no speech before) nor the 0.4 s one
  EXPECT_GE(shifts[0].start, 5.0);
  EXPECT_LE(shifts[0].end, 5.8);
  EXPECT_GE(shifts[1].start, 8.0);
  EXPECT_LE(shifts[1].end, 9.5);
  EXPECT_NE(shifts[0].name, shifts[1].name);
  for (size_t i = 1; i < t.frames.size(); ++i)
    if (!t.frames[i].pause) {
      EXPECT_EQ(p.weightShift()[i], p.weightShift()[i - 1]) << "shifting in speech at frame " << i;
    }
  // Feet and head: the same frame (weight over one leg, at 7 s) with and without the shift, and the
  // feet over the whole line (the sway turns the legs back under the hips too).
  anim::PerformanceParams still;
  still.weightShiftMetres = still.weightShiftDegrees = 0.0;
  const auto q = r.make(t, 7, {0.0f, 1.62f, 3.0f}, still);
  std::vector<anim::Transform> local(r.c.skeleton.size());
  std::vector<float> w(r.c.morphChannels.size());
  std::vector<glm::mat4> model(r.c.skeleton.size());
  auto at = [&](const anim::Performance& perf, double seconds, anim::Bone b) {
    perf.evaluate(uint32_t(seconds * kFps), local, w);
    anim::localToModel(r.c.skeleton, local, model);
    return model[size_t(r.rig[b])];
  };
  for (anim::Bone foot : {anim::Bone::LeftFoot, anim::Bone::RightFoot})
    for (double s : {2.0, 4.0, 7.0, 10.0}) {
      const glm::vec3 rest(at(q, 0.0, foot)[3]), shifted(at(p, s, foot)[3]);
      EXPECT_LT(glm::distance(rest, shifted), 0.006f) << "a foot slid " << glm::distance(rest, shifted) << " m at " << s << " s";
    }
  const glm::vec3 hipsStill(at(q, 7.0, anim::Bone::Hips)[3]), hipsShifted(at(p, 7.0, anim::Bone::Hips)[3]);
  EXPECT_GT(glm::distance(hipsStill, hipsShifted), 0.015f);
  EXPECT_LT(degreesBetween(anim::rotationOf(at(q, 7.0, anim::Bone::Head)), anim::rotationOf(at(p, 7.0, anim::Bone::Head))), 0.5f);
}

// Pauses of 0.3 to 1.5 s built into speech at several points of a tilt: the head (nod, tilt,
// carriage, gesture) is within 1 degree of neutral by min(the pause's start + 1 s, its end), in
// every style. The blend alone left 37% of a tilt standing at the end of a 0.4 s pause.
TEST(Performance, EveryPauseReleasesTheHeadWhateverItsLength) {
  Rig r;
  for (const std::string& style : anim::styleNames())
    for (double pause : {0.3, 0.4, 0.6, 0.9, 1.2, 1.5})
      for (double into : {0.1, 0.3, 0.8, 1.5}) {  // seconds after the rise that sets the tilt
        audio::FeatureTrack t = speech(8.0);
        for (size_t i = size_t(1.0 * kFps); i < size_t(4.0 * kFps); ++i) t.frames[i].semitones = 6.0f;
        for (double at = 0.6; at < 7.5; at += 0.45) burst(t, at, true);
        const double start = 1.0 + into;
        const auto from = size_t(std::lround(start * kFps)), to = size_t(std::lround((start + pause) * kFps));
        for (size_t i = from; i < to; ++i) t.frames[i] = audio::FeatureFrame{}, t.frames[i].pause = t.frames[i].phraseBreak = true;
        const auto p = r.make(t, 7, {0.0f, 1.62f, 3.0f}, anim::styleParams(style));
        const uint32_t check = uint32_t(std::min(from + size_t(kFps), to - 1));
        EXPECT_LE(p.headOffsetDegrees(check), 1.0f) << style << ", a " << pause << " s pause " << into << " s into the tilt";
      }
}
