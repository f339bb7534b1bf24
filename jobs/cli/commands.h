// The subcommands behind `prosody`. Each returns an exit code or throws Error.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jobs/runner/render_line.h"

namespace prosody::jobs {

struct ProgressStyle {
  bool quiet = false;
};

int runRender(RenderRequest request, const ProgressStyle& style);
int runCharacter(const std::string& out);
// Prints the skeleton tree, humanoid and face maps, materials and extensions; with `sheet`, also
// renders a contact sheet PNG there.
int runInspect(const std::string& path, const std::string& sheet = "", const anim::BasePoseSpec& basePose = {}, const std::string& assetRoot = "");
int runDevices();
int runDemo(RenderRequest request, const std::string& text, const ProgressStyle& style);

// faithful | robust; throws Error(Usage) naming `option` (--mode, --analysis).
audio::AnalysisMode parseAnalysisMode(const std::string& name, const std::string& option);

struct AnalyzeOptions {
  std::string audio, out, plot;
  audio::AnalysisMode mode = audio::AnalysisMode::Robust;
  double fps = 30.0;
  int contextRate = 48000;   // the AudioContext's rate the audio is resampled to (44100 or 48000)
  std::optional<double> pollRate;  // faithful: how often the page polls the analyser; default 60 Hz (requestAnimationFrame) or the fps if higher
};
int runAnalyze(const AnalyzeOptions& options);

struct BenchOptions {
  double seconds = 10.0;
  uint32_t width = 1280, height = 720;
  double fps = 30.0;
  std::string audio;  // empty: a synthetic speech-like line
  std::string device;
  std::string preset = "veryfast";
  uint32_t samples = 4;
  uint32_t renderers = 0;     // end to end: RenderRequest::renderers
  bool json = false;          // the report as JSON on stdout
  bool aaQuality = false;     // antialiasing quality (PSNR against a supersampled frame) instead of speed
  std::string aaCrops;        // with aaQuality: a PNG of the three crops side by side
  bool fullFrames = false;    // shade every pixel of every frame (the renderer's cropToCharacter off)
  bool allTriangles = false;  // draw the triangles no frame shows too (no per-line cull)
  bool featuresOnly = false;  // time the audio analysis alone
  std::string reference;      // also time the review composition against this video
  std::string character;      // glTF/GLB/VRM to bench; empty: the built-in mannequin
  std::vector<std::string> characters;  // a table instead: the mannequin and these, each in its own process
  bool markdown = false;                // that table, of the mannequin alone without characters
  std::vector<std::string> sizes{"640x360", "1280x720"};  // the table's image sizes, WxH
};
int runBench(const BenchOptions& options);

// The method's measured targets on the given clips, as a Markdown table (stdout, and `out` if set).
struct MotionReportOptions {
  std::vector<std::string> audio;
  std::string out, style = "default", params, character;
  bool track = false;
  uint32_t trackSize = 512;
};
int runMotionReport(const MotionReportOptions& options);

struct LipSyncOptions {
  std::string audio, transcript;  // transcript text; empty: from the audio alone
  std::string out;                // visemes.json: per-frame weights, cues, words, metrics
  std::string cues;               // Rhubarb mouth cues: .tsv or .json
  double fps = 30.0;
  double minAlignment = kAlignmentThreshold;  // a transcript scoring below it is refused (exit 65)
};
int runLipSync(const LipSyncOptions& options);
// The lip-sync targets per clip (Markdown); with a GRID video and its .align file, also the
// transcript-driven track and its word onsets against the reference.
int runLipSyncReport(const std::vector<std::string>& audioFiles, const std::string& gridVideo, const std::string& gridAlign,
                     const std::string& out);

struct TrackOptions {
  std::string reference;  // the actor's video
  std::string out;        // actor.json or actor.csv
  std::string plot;       // actor.png
  std::string align;      // a GRID .align file: the mouth in its words and silences
  double fps = 0.0;       // 0: the video's own rate
  bool quiet = false;
};
int runTrack(const TrackOptions& options);

}  // namespace prosody::jobs
