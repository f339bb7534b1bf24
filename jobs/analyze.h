// `prosody analyze`: per-frame feature tables (JSON or CSV) and a timeline picture.
#pragma once

#include <filesystem>
#include <string>

#include "animation/audio/features.h"

namespace prosody::jobs {

audio::AnalysisMode parseAnalysisMode(const std::string& name);  // faithful | robust; throws Error(Usage)

// The table as JSON (an object with the settings and one object per frame) or CSV (one row per
// frame), chosen by the extension; written atomically. Throws Error(Usage) for other extensions.
void writeFeatureTable(const std::filesystem::path& path, const audio::FeatureTrack& track, const std::string& audioName);

// A PNG timeline: waveform with RMS and its moving average, peak and emphasis marks, the pitch
// contour over its baseline, the three bands, pauses shaded, a time axis in seconds.
void writeTimeline(const std::filesystem::path& path, const audio::FeatureTrack& track, std::span<const float> samples,
                   const std::string& title);

struct AnalyzeOptions {
  std::string audio, out, plot;
  audio::AnalysisMode mode = audio::AnalysisMode::Robust;
  double fps = 30.0;
  int contextRate = 48000;   // the AudioContext's rate the audio is resampled to (44100 or 48000)
  double pollRate = 60.0;    // faithful: how often the page polls the analyser (requestAnimationFrame)
};
int runAnalyze(const AnalyzeOptions& options);

}  // namespace prosody::jobs
