// One dialogue line from audio file to finished output: decode, analyse, perform, render, write.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/performance.h"
#include "jobs/base/stop.h"
#include "jobs/characters/scene.h"
#include "jobs/media/output.h"
#include "jobs/review/review.h"
#include "jobs/speech/phoneme_align.h"

namespace prosody::jobs {

// What consecutive lines on one worker can share: loaded characters (read-only, so shared by all
// workers) and, per worker, renderers (a Vulkan device each) with the characters' meshes uploaded.
// A bake keeps one per worker; a single render needs none.
class RenderContext {
 public:
  struct SharedCharacters;  // thread-safe cache of loaded characters, one per bake
  explicit RenderContext(std::shared_ptr<SharedCharacters> characters);
  ~RenderContext();
  static std::shared_ptr<SharedCharacters> makeSharedCharacters();

  std::shared_ptr<const Character> character(const std::optional<std::filesystem::path>& path, const std::filesystem::path& assetRoot = {});
  // A renderer for these options, created on first use and kept; the character's meshes uploaded once.
  // index: which of the renderers taking turns on a line's frames (RenderRequest::renderers).
  std::pair<render::Renderer*, CharacterInstance*> renderer(const render::RendererOptions& options, const Character& character,
                                                            uint32_t index = 0);
  uint32_t renderersCreated() const { return created_; }

 private:
  struct Slot;
  std::shared_ptr<SharedCharacters> characters_;
  std::vector<std::unique_ptr<Slot>> slots_;
  uint32_t created_ = 0;
};

struct RenderRequest {
  std::filesystem::path audio;                      // empty with a reference: the reference's own audio
  std::vector<std::string> outputs;                 // one or more, see parseOutput(); all from one performance
  std::optional<std::filesystem::path> character;   // none: the built-in mannequin
  std::filesystem::path assetRoot;                  // external URIs stay inside it; empty: the character's folder
  uint32_t width = 1280, height = 720;
  double fps = 30.0;                // from parseFrameRate: 29.97 arrives as 30000/1001
  std::string startTimecode;        // the first frame's, HH:MM:SS:FF (';' drop-frame); empty: 00:00:00:00
  bool transparent = false;         // --background none: the character alone, with alpha (not MP4, not with a reference)
  ExrColorSpace colorSpace = ExrColorSpace::LinearRec709;  // of EXR pixels
  CameraPreset camera = CameraPreset::Medium;
  float cameraTurn = 0.0f;          // degrees the camera is turned about the character from its front (+: towards its left; 90: its left profile)
  uint64_t seed = 1;
  audio::AnalysisMode analysis = audio::AnalysisMode::Robust;
  anim::PerformanceParams params;  // a style's defaults with any overrides applied
  std::string style = "default";   // the style `params` started from, for the record
  std::vector<std::pair<std::string, std::string>> boneMap;  // humanoid role -> joint name, overriding the name match
  anim::BasePoseSpec basePose;     // the stance every layer plays from: natural (default), rest, or a file's
  std::optional<glm::vec3> gazeTarget;  // world metres; none: the camera
  std::string transcript;          // what the line says (English): phone-accurate lip sync; empty: audio only
  bool transcriptTrusted = false;  // the audio was spoken from it (PlanOptions::transcriptTrusted)
  anim::VisemeMapSpec visemeMap;   // viseme -> morph names for characters no built-in scheme fits
  std::filesystem::path reference;  // the actor's video: video outputs become side-by-side reviews
  bool stacked = false;             // the actor above the render instead of to its left
  bool overlay = false;             // the actor's tracked landmarks drawn over the footage
  std::string reviewSheet;          // review sheet PNG (needs a reference), or empty
  std::string events;              // where to write the event log (JSON), or empty
  std::filesystem::path thumbnail;  // a PNG, 160 pixels wide, of the video's middle frame (needs an sRGB output), or empty
  std::string device;       // renderer device override
  bool validation = false;  // Vulkan validation layer (the test suite turns it on)
  bool fullFrames = false;  // shade every pixel of every frame (`prosody bench --full-frames`)
  // Draw the triangles no frame of the line shows too (`prosody bench --all-triangles`); the
  // pixels are the same either way, but for a hidden sliver llvmpipe lets through when it is drawn
  // (jobs/characters/hidden_triangles.h).
  bool allTriangles = false;
  uint32_t samples = 4;
  // Devices taking turns on the frames, 1 or 2; 0 picks: two on a CPU device (lavapipe) for lines of
  // kTwoRenderersFrames frames or more on a machine with two cores or more, else one. The pixels
  // are the same either way. Why two help on lavapipe: renderer/README.md.
  uint32_t renderers = 0;
  std::string x264Preset = "veryfast";
  std::string label;                                            // names the line in progress output
  std::function<void(uint32_t done, uint32_t total)> progress;  // called after each frame
  RenderContext* context = nullptr;  // share characters and renderers across lines (bake); null: local
};

// The method's targets a performance can be checked against without a reference (motion-report and
// the bake's page): gestures in any 10 s (at most 5), and each pause longer than 300 ms bringing the
// head within 1 degree of gaze-neutral within 1 s of its start.
struct PerformanceChecks {
  std::map<std::string, int> counts;  // events by kind
  int maxGesturesIn10s = 0;
  int pauses = 0, pausesNeutral = 0;
  double worstPauseDegrees = 0.0;
};
PerformanceChecks checkPerformance(const anim::Performance& performance, double fps);

struct RenderResult {
  uint32_t frames = 0;
  double audioSeconds = 0.0;
  double wallSeconds = 0.0;
  double renderSeconds = 0.0;  // GPU render + readback
  double writeSeconds = 0.0;   // encode/mux or image writes
  // From each pass's first frame submitted to its last collected, summed: the rest of wallSeconds
  // is the line's overhead (audio, character, plan, renderer, and the outputs' finish).
  double framesSeconds = 0.0;
  std::string device;
  uint32_t renderers = 0;  // the most devices that took turns on a pass's frames (RenderRequest::renderers)
  uint32_t validationMessages = 0;
  std::vector<OutputTarget> outputs;
  std::vector<std::string> warnings;  // the character's and the performance's (skipped layers)
  std::optional<ReviewMetrics> review;  // with a reference
  PerformanceChecks checks;
};

// RenderRequest::renderers = 0 gives a line this long two renderers on a CPU device: the second
// device's start (about 0.25 s of CPU, beside the first frames) pays off from about here.
inline constexpr uint32_t kTwoRenderersFrames = 90;

CameraPreset parseCamera(const std::string& name);  // closeup | medium | full; throws Error(Usage)

// x264's speed presets (x264_preset_names), fastest first; anything else failed inside the encoder
// with 70.
inline constexpr std::array<const char*, 10> kX264PresetNames = {"ultrafast", "superfast", "veryfast", "faster", "fast",
                                                                 "medium",    "slow",      "slower",   "veryslow", "placebo"};
bool isX264Preset(const std::string& name);

// Throws Error with the exit code the failure deserves; nothing is left at the output path then.
// Stops between frames, with Error(TempFail), once requestStop() has been called.
RenderResult renderLine(const RenderRequest& request);

// Everything computed before a line's first frame: the frame clock, the per-frame loudness and the
// performance, which refers to `character` (it must outlive the result).
struct LinePlan {
  audio::FrameClock clock;
  audio::FeatureTrack features;
  std::vector<std::string> warnings;      // e.g. words spelled by rules, an alignment that failed
  std::optional<AlignmentScore> alignment;  // with a transcript that aligned: how well it fits the audio
  bool transcriptUsed = false;            // its phones drive the lip sync (it aligned and passed the judgment)
  std::unique_ptr<anim::Performance> performance;
};
struct PlanOptions {
  double fps = 30.0;
  uint64_t seed = 1;
  audio::AnalysisMode analysis = audio::AnalysisMode::Robust;
  anim::PerformanceParams params;
  glm::vec3 gazeTarget{0.0f, 1.6f, 3.0f};  // world space: the camera
  std::vector<std::pair<std::string, std::string>> boneMap;  // role -> joint name overrides
  anim::BasePoseSpec basePose;    // natural: arms hanging whatever pose the rig was authored in
  std::string transcript;         // empty: lip sync from the audio alone
  // The audio was made from the transcript (the demo speaks it with espeak-ng): its phones are used
  // whatever the alignment scores. The score judges whether a transcript is the line's, and
  // PocketSphinx's model of human voices scores a synthetic one low (0.25 for the demo's line).
  bool transcriptTrusted = false;
  anim::VisemeMapSpec visemeMap;  // empty: the character's own names and expressions
  std::vector<double> backchannelNods;  // a scene's listener: seconds (anim::PerformanceContext::backchannelNods)
  std::vector<std::pair<double, double>> gazeAversions;  // a scene's speaker: [start, end) seconds (anim::PerformanceContext)
};
LinePlan planLine(const Character& character, const DecodedAudio& audio, const PlanOptions& options);

// The character a request names: a file, or the built-in mannequin through the same importer.
// `assetRoot`: where its external buffers and images may come from (default: the file's folder).
// useCache: through the import cache (importCharacter).
Character loadCharacter(const std::optional<std::filesystem::path>& path, const std::filesystem::path& assetRoot = {}, bool useCache = false);

}  // namespace prosody::jobs
