// A line's audio features for people and tools: per-frame tables (JSON or CSV) and a timeline picture
// (`prosody analyze`).
#pragma once

#include <filesystem>
#include <span>
#include <string>

#include "animation/audio/features.h"

namespace prosody::jobs {

// The table as JSON (an object with the settings and one object per frame) or CSV (one row per
// frame), chosen by the extension; written atomically. Throws Error(Usage) for other extensions.
void writeFeatureTable(const std::filesystem::path& path, const audio::FeatureTrack& track, const std::string& audioName);

// A PNG timeline: waveform with RMS and its moving average, peak and emphasis marks, the pitch
// contour over its baseline, the three bands, pauses shaded, a time axis in seconds.
void writeTimeline(const std::filesystem::path& path, const audio::FeatureTrack& track, std::span<const float> samples,
                   const std::string& title);

}  // namespace prosody::jobs
