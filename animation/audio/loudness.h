// Small per-frame helpers shared by the feature extraction and the performance: frame counts,
// attack/release followers and quantiles.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace prosody::audio {

// How video frames map onto the samples: frame i is at t_i = i / fps seconds.
struct FrameClock {
  double sampleRate = 48000.0;  // Hz
  double fps = 30.0;            // video frames per second
  uint32_t frameCount = 0;      // ceil(duration * fps)
};

// Number of video frames that cover `sampleCount` samples: ceil(duration * fps), at least 1.
uint32_t frameCountFor(size_t sampleCount, double sampleRate, double fps);

// One-pole attack/release follower over a per-frame track; constants in seconds. Pure function of
// the whole track, so any frame can be evaluated alone afterwards.
std::vector<float> attackRelease(std::span<const float> track, double fps, double attackSeconds,
                                 double releaseSeconds);

// The q-quantile (0..1) of the values, by nth_element on a copy. 0 for an empty track.
float quantile(std::span<const float> values, double q);

}  // namespace prosody::audio
