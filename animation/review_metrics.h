// Measures for reviewing a performance against the actor's footage: how two motion curves line up
// (correlation and the lag at which they agree best), how motion beats fall on the speech's
// onsets, and how much of the time a figure is still. Pure functions of per-frame curves; units
// cancel, so the render's joint speeds (degrees per second) and the actor's pixel differences
// compare directly. See jobs/review/README.md for the definitions.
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

// Nods in a pitch curve (degrees, > 0 down), one definition for the actor and the render: a local
// maximum of the pitch that rises at least `minDegrees` above the lowest pitch in the `windowSeconds`
// before it and falls back by as much within `windowSeconds` after it; nods at least 0.3 s apart
// (the deeper of two closer ones counts). Returns the frames of the nods' deepest points.
std::vector<uint32_t> findNods(std::span<const float> pitch, double fps, float minDegrees = 1.5f, double windowSeconds = 0.4);

// Pitch accents, the yardstick the brows are judged by (not the rule that places them): frames of a
// voiced contour (semitones; `voiced` 0 elsewhere) that are its highest within +-100 ms and rise at
// least `minSemitones` above its lowest voiced value of the `windowSeconds` before, within the same
// voiced stretch (unvoiced gaps of up to 150 ms bridged); at least 0.3 s apart (the higher wins).
// `rises`, when given, gets each accent's rise in semitones.
std::vector<uint32_t> pitchAccents(std::span<const float> semitones, std::span<const uint8_t> voiced, double fps,
                                   float minSemitones = 1.5f, double windowSeconds = 0.3, std::vector<float>* rises = nullptr);

// Standard deviation of x (population), 0 for fewer than two samples.
double standardDeviation(std::span<const float> x);

// Share of the summed power of velocity curves (one per axis, equal lengths) above `hz`, from their
// discrete Fourier transforms; 0 for fewer than 8 frames or no power.
double powerShareAbove(std::span<const std::span<const float>> curves, double fps, double hz = 3.0);

// x[i] - x[i - 1], with 0 for the first sample: how a curve changes, without its level.
std::vector<float> differences(std::span<const float> x);

// Missing samples (where `present` is 0) filled by linear interpolation between the nearest present
// ones, held at the ends (all 0 when none is present), so correlations run over a whole curve.
std::vector<float> fillGaps(std::span<const float> values, std::span<const uint8_t> present);

}  // namespace prosody::anim
