// A dialogue scene in a job file: a cast on marks, its lines in order on one timeline, and the
// coverage that films it, each camera the whole scene with everyone performing all the time (the
// speaker its line, the others listening). `prosody plan` lists one task per camera; `prosody bake`
// renders each camera's MP4 with the scene's mixed sound.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "animation/params.h"
#include "jobs/characters/staging.h"

namespace prosody::jobs {

struct CastMember {
  std::string id;
  std::optional<std::filesystem::path> character;  // none: the built-in mannequin
  std::filesystem::path assetRoot;
  std::optional<Mark> mark;                        // none: defaultMarks for the cast's size
};

struct SceneLine {
  std::string id;
  size_t speaker = 0;  // into the cast
  std::filesystem::path audio;
  std::optional<double> start;  // seconds on the scene's timeline, as given
  std::optional<double> gap;    // seconds after the previous line's end (negative: an overlap)
};

// The first cut (scene_cut.cpp): which camera is on screen when, decided from the lines on the
// timeline alone, so every farm task computes the same edit. It opens on the master, cuts to each
// line's speaker in their single near the line's start, goes to the listener inside long lines
// (on a nod of theirs where there is one), and never holds a shot under the minimum.
struct CutOptions {
  double lead = 0.0;           // s: the picture cuts to a speaker this long before the line starts (negative: after)
  double jl = 0.0;             // s: 0 straight cuts; else the lines after the first alternate a J-cut (the
                               // picture this long after the line's sound starts) and an L-cut (this long
                               // before the previous line's sound ends)
  double minShot = 1.5;        // s: no shot is shorter
  double establish = 2.0;      // s: the opening master holds at least this long
  double reactionAfter = 5.0;  // s: a line at least this long cuts to a listener inside it
  double reaction = 2.0;       // s: how long the reaction holds
};

struct DialogueScene {
  std::string id;
  std::vector<CastMember> cast;
  std::vector<SceneLine> lines;
  std::vector<Shot> shots;  // coverageShots of the cast: one task each
  uint32_t width = 1280, height = 720;
  double fps = 30.0;
  uint32_t samples = 4;
  uint64_t seed = 1;
  std::string style = "default";
  anim::PerformanceParams params;
  std::string x264Preset = "veryfast";
  CutOptions cut;
};

// A scene's farm tasks: one per camera, then the first cut.
inline size_t sceneTaskCount(const DialogueScene& scene) { return scene.shots.size() + 1; }

// The "scene" object of a job file; `base` resolves relative paths, `file` names the job in
// errors ("job.json: scene.lines[2] (id "l3"): speaker: "carl" is not in the cast"). Throws
// Error(DataErr).
DialogueScene parseScene(const nlohmann::json& scene, const std::filesystem::path& base, const std::string& file);

// The lines on the scene's timeline: each at its explicit start, else its gap after the previous
// line's end, else a natural turn-taking gap of 0.3-0.6 s drawn from the scene's seed (the gaps
// between turns in conversation cluster around 0.2-0.5 s: Stivers et al. 2009, Heldner and Edlund
// 2010). Overlaps are allowed; nothing starts before 0.
struct PlacedLine {
  double start = 0.0, end = 0.0;
};
std::vector<PlacedLine> placeLines(const DialogueScene& scene, std::span<const double> durations);

// Where a camera's video goes: <outDir>/<scene>_<shot>.mp4; the first cut's, <scene>_cut.mp4 (with
// <scene>_cut.otio and <scene>_cut.edl beside it, which reference the cameras' files).
std::filesystem::path shotPath(const std::filesystem::path& outDir, const DialogueScene& scene, const Shot& shot);
std::filesystem::path cutPath(const std::filesystem::path& outDir, const DialogueScene& scene);

// One shot of the cut: a camera from `first` for `frames` frames of the scene's timeline.
struct CutShot {
  size_t shot = 0;  // into DialogueScene::shots; 0 is the master
  uint32_t first = 0, frames = 0;
  std::string why;  // "opening", "line l2", "reaction to l3"
};
// `nods`: per person, when they nod while listening (may be empty). Shots back to back, frame 0 to
// `frames`.
std::vector<CutShot> firstCut(const DialogueScene& scene, std::span<const PlacedLine> timeline, std::span<const std::vector<double>> nods,
                              uint32_t frames, const CutOptions& options);

struct SceneShotResult {
  uint32_t frames = 0;
  double seconds = 0.0;      // the scene's length
  double wallSeconds = 0.0;
  uint32_t validationMessages = 0;
  std::vector<PlacedLine> timeline;
  std::vector<Staged> cast;  // where everyone stood
  std::vector<std::vector<double>> backchannelNods;  // per person: when they nodded while listening
  std::vector<std::vector<float>> aperture;          // per person, per frame: the mouth's opening, 0..1
  // Per person, per frame: degrees between where the gaze is aimed and the person talked to (the
  // aversions at the start of a turn; saccades and the eyes' 30-degree reach are not counted).
  std::vector<std::vector<float>> gazeAway;
  std::vector<CutShot> cut;  // the first cut's task: its shots
  std::vector<std::string> warnings;
};
struct SceneShotRequest {
  std::filesystem::path out;  // the MP4
  std::string device;
  bool validation = false;
  std::function<void(uint32_t done, uint32_t total)> progress;
};
// Renders one camera of the scene (or, for shot == shots.size(), the first cut, each frame from
// the camera the edit puts on screen) to an MP4 with the scene's sound, written whole or not at all.
SceneShotResult renderSceneShot(const DialogueScene& scene, size_t shot, const SceneShotRequest& request);

// A scene job's bake, plan and status (scene_bake.cpp): every camera, or task `taskIndex` alone,
// each <outDir>/<scene>_<camera>.mp4, with <outDir>/<scene>.scene.json (marks, timeline, cameras).
struct Job;
int bakeScene(const Job& job, std::optional<size_t> taskIndex, bool quiet);
void printScenePlan(const DialogueScene& scene);
int sceneStatus(const Job& job);

}  // namespace prosody::jobs
