// Writes what a line's performance did: the event log (JSON) and the character with the performance
// baked in as a glTF animation (GLB) for Blender, Maya or Unreal.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "animation/performance.h"
#include "jobs/characters/character.h"
#include "jobs/review/review.h"
#include "jobs/speech/phoneme_align.h"

namespace prosody::jobs {

struct BakeInfo {
  std::string audio;  // the line's audio file, for the record
  double fps = 30.0;
  uint32_t frames = 0;
  std::string style;
  std::vector<std::string> notes;           // the plan's warnings (transcript, dictionary)
  std::optional<AlignmentScore> alignment;  // the transcript's judgment, when one aligned
  bool transcriptUsed = false;
  bool transcriptTrusted = false;  // used whatever it scored: the audio was spoken from it (the demo)
  std::vector<float> speechProbability;  // voice activity per video frame
  std::vector<uint8_t> speech;
  bool speechGates = false;  // robust mode: the speech cues followed it
};

// A number for JSON, to three decimals (event log, visemes.json, reports).
double round3(double x);

// A transcript's judgment as JSON (event log, `prosody lipsync`): score, threshold, the acoustic gap,
// the implausible words' share and whether its phones drive the lip sync.
nlohmann::ordered_json alignmentJson(const AlignmentScore& judged, bool used, bool trusted = false);

// The review metrics as JSON (event log, bake report).
nlohmann::ordered_json reviewJson(const ReviewMetrics& review);

void writeEvents(const std::filesystem::path& path, const anim::Performance& performance, const anim::PerformanceParams& params,
                 const BakeInfo& info,
                 const ReviewMetrics* review = nullptr);

// The source file (or the built-in mannequin when `source` is empty) with one animation, "prosody":
// rotation and scale curves for every joint the performance moves and morph-weight curves for every
// mesh with targets, sampled at the video rate with LINEAR interpolation. Any animations the file
// had are replaced. Written atomically.
void writeAnimatedGlb(const std::filesystem::path& path, const std::optional<std::filesystem::path>& source,
                      const Character& character, const anim::Performance& performance, const BakeInfo& info);

}  // namespace prosody::jobs
