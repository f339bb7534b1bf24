// The review metrics on synthetic motion, with answers computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "animation/review_metrics.h"

using namespace prosody;

namespace {

std::vector<float> bumps(size_t n, size_t shift = 0) {
  // Irregular beats, so that no lag but the true one lines them up.
  std::vector<float> x(n, 0.0f);
  for (size_t c : {20u, 47u, 61u, 95u, 130u, 151u, 190u})
    for (int d = -3; d <= 3; ++d)
      if (c + shift + size_t(d + 3) >= 3 && c + shift + size_t(d + 3) - 3 < n) x[c + shift + size_t(d + 3) - 3] = float(4 - std::abs(d));
  return x;
}

}  // namespace

TEST(Review, IdenticalCurvesCorrelateAtOneWithLagZero) {
  const std::vector<float> a = bumps(220);
  EXPECT_NEAR(anim::pearson(a, a), 1.0, 1e-12);
  const anim::LagCorrelation best = anim::bestLag(a, a, 30);
  EXPECT_NEAR(best.r, 1.0, 1e-12);
  EXPECT_EQ(best.lagFrames, 0);
}

TEST(Review, AShiftedCopyGivesItsLag) {
  const std::vector<float> actor = bumps(220), late = bumps(220, 7);
  const anim::LagCorrelation best = anim::bestLag(actor, late, 30);
  EXPECT_EQ(best.lagFrames, 7);  // the second runs 7 frames late
  EXPECT_GT(best.r, 0.99);
  EXPECT_LT(anim::pearson(actor, late), 0.2);  // at lag 0 they hardly agree
  EXPECT_EQ(anim::bestLag(late, actor, 30).lagFrames, -7);
}

TEST(Review, ConstantCurvesHaveNoCorrelation) {
  const std::vector<float> flat(50, 1.0f), a = bumps(50);
  EXPECT_EQ(anim::pearson(flat, a), 0.0);
  EXPECT_EQ(anim::bestLag(flat, a, 5).r, 0.0);
}

TEST(Review, BeatsOnsetsAlignmentAndStillness) {
  const std::vector<float> a = bumps(220);
  const std::vector<uint32_t> peaks = anim::peakFrames(a, 1.0f);
  EXPECT_EQ(peaks, (std::vector<uint32_t>{20, 47, 61, 95, 130, 151, 190}));
  // Onsets 2 frames before each of the first four beats, none near the rest: 4 of 7 within 3 frames.
  const std::vector<uint32_t> onsets = {18, 45, 59, 93, 300};
  EXPECT_NEAR(anim::beatAlignment(peaks, onsets, 3), 4.0 / 7.0, 1e-12);
  EXPECT_NEAR(anim::beatAlignment(peaks, onsets, 1), 0.0, 1e-12);
  EXPECT_EQ(anim::beatAlignment({}, onsets, 3), 0.0);
  const std::vector<float> loud = {0.0f, 0.5f, 0.25f, 0.75f};
  EXPECT_EQ(anim::onsetStrength(loud), (std::vector<float>{0.0f, 0.5f, 0.0f, 0.5f}));
  // Seven bumps of seven frames in 220: 171 frames at 0. The 90th percentile is 2 (a bump's
  // second step), a quarter of it 0.5, so exactly the 171 resting frames are still.
  EXPECT_NEAR(anim::stillness(a), 171.0 / 220.0, 1e-12);
}

// A nod is a dip of the pitch (down, > 0) of at least 1.5 degrees that comes back within 0.4 s;
// a slow lean or a jitter of half a degree is none.
TEST(Review, NodsAreDipsThatComeBack) {
  const double fps = 30.0;
  std::vector<float> pitch(150, 0.0f);
  for (int i = 0; i < 150; ++i) pitch[size_t(i)] = 0.4f * float(std::sin(i * 2.1));  // jitter
  for (const int at : {30, 90})
    for (int k = -6; k <= 6; ++k) pitch[size_t(at + k)] += 3.0f * float(std::exp(-k * k / 8.0));  // two 3-degree nods
  const std::vector<uint32_t> nods = anim::findNods(pitch, fps);
  ASSERT_EQ(nods.size(), 2u);
  EXPECT_NEAR(double(nods[0]), 30.0, 1.0);
  EXPECT_NEAR(double(nods[1]), 90.0, 1.0);
  std::vector<float> lean(150);
  for (int i = 0; i < 150; ++i) lean[size_t(i)] = float(i) * 0.1f;  // 15 degrees, slowly
  EXPECT_TRUE(anim::findNods(lean, fps).empty());
}

TEST(Review, PowerAboveAFrequencyAndFilledGaps) {
  const double fps = 30.0;
  std::vector<float> slow(300), fast(300);
  for (size_t i = 0; i < 300; ++i) {
    slow[i] = float(std::sin(2.0 * std::numbers::pi * 1.0 * double(i) / fps));
    fast[i] = float(std::sin(2.0 * std::numbers::pi * 6.0 * double(i) / fps));
  }
  const std::span<const float> slowOnly[1] = {slow}, fastOnly[1] = {fast}, both[2] = {slow, fast};
  EXPECT_LT(anim::powerShareAbove(slowOnly, fps, 3.0), 0.01);
  EXPECT_GT(anim::powerShareAbove(fastOnly, fps, 3.0), 0.99);
  EXPECT_NEAR(anim::powerShareAbove(both, fps, 3.0), 0.5, 0.01);
  const std::vector<float> values = {0, 9, 2, 9, 4, 9};
  const std::vector<uint8_t> present = {0, 0, 1, 0, 1, 0};
  EXPECT_EQ(anim::fillGaps(values, present), (std::vector<float>{2, 2, 2, 3, 4, 4}));
  EXPECT_EQ(anim::differences(values), (std::vector<float>{0, 9, -7, 7, -5, 5}));
}
