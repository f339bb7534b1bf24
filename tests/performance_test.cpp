#include <gtest/gtest.h>

#include "animation/performance.h"
#include "jobs/character.h"
#include "jobs/mannequin.h"

using namespace prosody;

namespace {

struct Fixture {
  jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  anim::HumanoidRig rig = anim::resolveHumanoid(c.skeleton, c.isSkinJoint);
  anim::FaceChannels face = anim::FaceChannels::resolve(c.morphChannels);

  anim::Performance make(const std::vector<float>& rms, uint64_t seed = 7) const {
    anim::PerformanceSettings s;
    s.seed = seed;
    return anim::Performance(c.skeleton, rig, face, c.morphChannels.size(), rms, s);
  }
};

// 10 s at 30 fps: 2 s silence, 6 s of syllables, 2 s silence.
std::vector<float> speechLike() {
  std::vector<float> rms(300, 0.0f);
  for (size_t i = 60; i < 240; ++i) rms[i] = (i / 6) % 2 ? 0.2f : 0.06f;
  return rms;
}

}  // namespace

TEST(Performance, SameSeedSamePoseDifferentSeedDifferentBlinks) {
  Fixture f;
  const auto a = f.make(speechLike(), 7), b = f.make(speechLike(), 7), c = f.make(speechLike(), 8);
  std::vector<anim::Transform> la(f.c.skeleton.size()), lb(la.size());
  std::vector<float> wa(f.c.morphChannels.size()), wb(wa.size());
  bool blinksDiffer = false;
  for (uint32_t i = 0; i < 300; ++i) {
    a.evaluate(i, la, wa);
    b.evaluate(i, lb, wb);
    ASSERT_EQ(wa, wb) << "frame " << i;
    blinksDiffer = blinksDiffer || a.blinkClosure(i) != c.blinkClosure(i);
  }
  EXPECT_TRUE(blinksDiffer);
}

TEST(Performance, MouthClosedInSilenceOpenInSpeech) {
  Fixture f;
  const auto p = f.make(speechLike());
  EXPECT_EQ(p.mouthOpen()[30], 0.0f);
  EXPECT_EQ(p.mouthOpen()[299], 0.0f);
  float maxOpen = 0.0f;
  for (size_t i = 60; i < 240; ++i) maxOpen = std::max(maxOpen, p.mouthOpen()[i]);
  EXPECT_GT(maxOpen, 0.8f);
}

TEST(Performance, BreathingStaysWithinTheMethodsRangeAndHalvesInSpeech) {
  Fixture f;
  const auto p = f.make(speechLike());
  std::vector<anim::Transform> local(f.c.skeleton.size());
  std::vector<float> w(f.c.morphChannels.size());
  const size_t chest = size_t(f.rig[anim::Bone::Chest]);
  float lo = 2.0f, hi = 0.0f;
  for (uint32_t i = 0; i < 300; ++i) {
    p.evaluate(i, local, w);
    lo = std::min(lo, local[chest].scale.y);
    hi = std::max(hi, local[chest].scale.y);
  }
  EXPECT_GE(lo, 1.0f);
  EXPECT_LE(hi, 1.02f + 1e-6f);
  EXPECT_GT(hi, 1.015f);  // full inhale reached in the opening silence (1.5 s into the line)
  EXPECT_NEAR(p.breathAmplitude()[20], 1.0f, 1e-3f);
  EXPECT_NEAR(p.breathAmplitude()[200], 0.5f, 0.02f);
}

TEST(Performance, BlinksAtARestingRate) {
  Fixture f;
  const auto p = f.make(std::vector<float>(1800, 0.0f));  // one minute
  int blinks = 0;
  for (uint32_t i = 1; i < 1800; ++i) blinks += p.blinkClosure(i) > 0.0f && p.blinkClosure(i - 1) == 0.0f;
  EXPECT_GE(blinks, 10);
  EXPECT_LE(blinks, 30);
}
