// Measures for reviewing a performance against the actor's footage: how two motion curves line up
// (correlation and the lag at which they agree best), how motion beats fall on the speech's
// onsets, and how much of the time a figure is still. Pure functions of per-frame curves; units
// cancel, so the render's joint speeds (degrees per second) and the actor's pixel differences
// compare directly. See README.md, "Review against the actor", for the definitions.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace prosody::anim {

// Pearson correlation of a and b over their common length; 0 when either is constant.
double pearson(std::span<const float> a, std::span<const float> b);

struct LagCorrelation {
  double r = 0.0;      // the best correlation found
  int lagFrames = 0;   // > 0: b runs late, b[i + lag] goes with a[i]
};
// The highest Pearson r of a[i] against b[i + lag] for lag in -maxLag..maxLag (ties: the smallest |lag|).
LagCorrelation bestLag(std::span<const float> a, std::span<const float> b, int maxLag);

// Frames where x has a local maximum above its mean plus k standard deviations, at least
// minSpacing frames apart (the higher of two close peaks wins).
std::vector<uint32_t> peakFrames(std::span<const float> x, float k = 1.0f, uint32_t minSpacing = 3);

// Audio onset strength per frame: the rise of loudness over the previous frame, never negative.
std::vector<float> onsetStrength(std::span<const float> loudness);

// Share of motion beats that fall within `toleranceFrames` of an audio onset; 0 without beats.
double beatAlignment(std::span<const uint32_t> motionBeats, std::span<const uint32_t> audioOnsets, uint32_t toleranceFrames);

// Share of frames whose motion is below a quarter of the curve's 90th percentile.
double stillness(std::span<const float> motion);

}  // namespace prosody::anim
