#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "animation/audio/loudness.h"

using namespace prosody::audio;

TEST(Loudness, FrameCountIsCeilOfDurationTimesFps) {
  EXPECT_EQ(frameCountFor(11 * 48000, 48000, 30.0), 330u);      // exact: no extra frame
  EXPECT_EQ(frameCountFor(11 * 48000 + 1, 48000, 30.0), 331u);  // one sample more needs one frame more
  EXPECT_EQ(frameCountFor(0, 48000, 30.0), 1u);
  EXPECT_EQ(frameCountFor(48000, 48000, 29.97), 30u);
}

TEST(Loudness, AttackIsFasterThanRelease) {
  std::vector<float> step(60, 0.0f);
  for (size_t i = 10; i < 30; ++i) step[i] = 1.0f;
  const std::vector<float> y = attackRelease(step, 30.0, 0.03, 0.3);
  EXPECT_GT(y[12], 0.8f);  // two frames after onset with a 30 ms attack
  EXPECT_GT(y[32], 0.6f);  // two frames after offset with a 300 ms release
  EXPECT_LT(y[59], 0.1f);
}

TEST(Loudness, Quantile) {
  const std::vector<float> v = {5, 1, 4, 2, 3};
  EXPECT_FLOAT_EQ(quantile(v, 0.0), 1.0f);
  EXPECT_FLOAT_EQ(quantile(v, 0.5), 3.0f);
  EXPECT_FLOAT_EQ(quantile(v, 1.0), 5.0f);
  EXPECT_FLOAT_EQ(quantile({}, 0.5), 0.0f);
}
