#include "jobs/cli/commands.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <memory>

#include "animation/rig.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/base/timecode.h"
#include "jobs/characters/mannequin.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/output.h"
#include "jobs/runner/params_json.h"
#include "jobs/speech/phoneme_align.h"

extern char** environ;

namespace prosody::jobs {
namespace {

// A live line on a terminal, plain "progress:" lines every 10% otherwise (logs, CI).
std::function<void(uint32_t, uint32_t)> progressPrinter(const ProgressStyle& style, const std::string& label) {
  if (style.quiet) return {};
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  return [tty, label, start](uint32_t done, uint32_t total) {
    const int percent = static_cast<int>(100.0 * done / total);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = elapsed / done * (total - done);
    if (tty) {
      std::fprintf(stderr, "\r%s: frame %u/%u (%d%%), %.0f s left   ", label.c_str(), done, total, percent, eta);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || (done * 10 / total) != ((done - 1) * 10 / total)) {
      std::fprintf(stderr, "progress: %s %u/%u frames (%d%%), %.0f s left\n", label.c_str(), done, total, percent, eta);
    }
  };
}

}  // namespace

int runRender(RenderRequest request, const ProgressStyle& style) {
  request.progress = progressPrinter(style, request.label.empty() ? request.audio.filename().string() : request.label);
  const RenderResult r = renderLine(request);
  for (const std::string& w : r.warnings) std::fprintf(stderr, "prosody: note: %s\n", w.c_str());
  if (!style.quiet)
    std::fprintf(stderr, "wrote %s: %u frames, %.2f s of audio, in %.2f s (render %.2f s, write %.2f s) on %s%s\n",
                 r.outputs.front().path.string().c_str(), r.frames, r.audioSeconds, r.wallSeconds, r.renderSeconds, r.writeSeconds,
                 r.renderers > 1 ? "two devices of " : "", r.device.c_str());
  if (request.validation && r.validationMessages > 0) {
    std::fprintf(stderr, "prosody: %u Vulkan validation messages\n", r.validationMessages);
    return static_cast<int>(Exit::Software);
  }
  return 0;
}

int runCharacter(const std::string& out) {
  const std::vector<uint8_t> glb = mannequinGlb();
  writeFileAtomically(out, glb.data(), glb.size());
  std::fprintf(stderr, "wrote %s (%zu bytes)\n", out.c_str(), glb.size());
  return 0;
}

int runDevices() {
  const std::vector<render::DeviceInfo> devices = render::listDevices();
  if (devices.empty()) {
    std::fprintf(stderr, "prosody: no Vulkan 1.3 device (install mesa-vulkan-drivers for lavapipe)\n");
    return static_cast<int>(Exit::Unavailable);
  }
  for (const render::DeviceInfo& d : devices)
    std::printf("%u: %s (%s; %s; Vulkan %u.%u)\n", d.index, d.name.c_str(), d.type.c_str(), d.driver.c_str(),
                d.apiVersion >> 22, (d.apiVersion >> 12) & 0x3ff);
  return 0;
}

int runDemo(RenderRequest request, const std::string& text, const ProgressStyle& style) {
  const std::filesystem::path wav = temporaryBeside(std::filesystem::temp_directory_path() / "prosody-demo.wav");
  std::string textArg = text;
  const char* args[] = {"espeak-ng", "-v", "en-us", "-s", "150", "-w", wav.c_str(), textArg.c_str(), nullptr};
  pid_t pid;
  if (posix_spawnp(&pid, "espeak-ng", nullptr, nullptr, const_cast<char* const*>(args), environ) != 0)
    throw Error(Exit::Unavailable, "espeak-ng: not found; the demo speaks its line with it (Debian: apt-get install espeak-ng)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw Error(Exit::Unavailable, "espeak-ng failed to synthesise the demo line");
  request.audio = wav;
  request.label = "demo";
  struct Cleanup {
    std::filesystem::path p;
    ~Cleanup() { std::error_code ec; std::filesystem::remove(p, ec); }
  } cleanup{wav};
  return runRender(request, style);
}

// The command line of render and demo (they share the line's options), character and devices.
namespace {

struct LineOptions {
  std::string camera = "medium", character, analysis = "robust", params, boneMap, visemeMap, transcriptFile, basePose = "natural";
  std::string fps = "30", background = "stage", colorspace = "linear-rec709";
  std::vector<float> gaze;
};

void addRenderOptions(CLI::App* cmd, RenderRequest& req, LineOptions& line) {
  std::string& camera = line.camera;
  std::string& character = line.character;
  cmd->add_option("--analysis", line.analysis, "audio features: robust, or faithful (Web Audio AnalyserNode)")->capture_default_str();
  cmd->add_option("--style", req.style, "performance style: calm, default or animated")->capture_default_str();
  cmd->add_option("--params", line.params, "JSON file of performance parameter overrides (animation/README.md, \"Performance parameters\")");
  cmd->add_option("--events", req.events, "write every nod, tilt, gesture, pause and phrase break to this JSON file");
  cmd->add_option("--gaze", line.gaze, "where the eyes look: X Y Z in metres, character space (default: the camera)")->expected(3);
  cmd->add_option("--bone-map", line.boneMap, "JSON object of humanoid role -> joint name, e.g. {\"head\": \"Bip_Head\"}");
  cmd->add_option("--base-pose", line.basePose, "the stance every layer plays from: natural (arms hanging), rest (as authored) or a JSON file of role -> [x, y, z] degrees")
      ->capture_default_str();
  cmd->add_option("--transcript", req.transcript, "what the line says (English): lip sync from its aligned phones");
  cmd->add_option("--transcript-file", line.transcriptFile, "the transcript from a text file");
  cmd->add_option("--viseme-map", line.visemeMap, "JSON object of viseme -> morph target name(s), e.g. {\"aa\": \"MouthA\"}");
  cmd->add_option("--character", character, "glTF/GLB/VRM character (default: the built-in mannequin)");
  cmd->add_option("--asset-root", req.assetRoot, "folder the character's external buffers and textures may come from (default: the character's own)");
  cmd->add_option("--width", req.width, "image width in pixels")->check(CLI::Range(1u, 8192u))->capture_default_str();
  cmd->add_option("--height", req.height, "image height in pixels")->check(CLI::Range(1u, 8192u))->capture_default_str();
  cmd->add_option("--fps", line.fps, "frames per second: 24, 25, 30, 29.97 (30000/1001), 23.976, 59.94 or a fraction like 24000/1001")
      ->capture_default_str();
  cmd->add_option("--start-timecode", req.startTimecode, "the first frame's timecode, HH:MM:SS:FF (HH:MM:SS;FF drop-frame at 29.97/59.94); default 00:00:00:00");
  cmd->add_option("--background", line.background, "stage (backdrop, floor, contact shadow) or none: the character over transparent black, with alpha (MOV ProRes 4444, EXR, PNG)")
      ->capture_default_str();
  cmd->add_option("--colorspace", line.colorspace, "EXR pixels: linear-rec709, acescg (OpenColorIO) or srgb; video stays BT.709")->capture_default_str();
  cmd->add_option("--camera", camera, "framing: closeup, medium or full")->capture_default_str();
  cmd->add_option("--camera-turn", req.cameraTurn, "degrees the camera is turned about the character from its front, -180..180 (+: towards its left; 90: its left profile), to match the footage's angle")
      ->capture_default_str();
  cmd->add_option("--seed", req.seed, "seed for every random choice (blinks, later gestures)")
      ->check(digitsUpTo(uint64_t(INT64_MAX)))
      ->capture_default_str();
  cmd->add_option("--device", req.device, "Vulkan device by index or name substring (see `prosody devices`)");
  cmd->add_option("--samples", req.samples, "MSAA samples, 1 or 4")->check(kSampleCounts)->capture_default_str();
  cmd->add_option("--renderers", req.renderers,
                  "devices taking turns on the frames, 1 or 2; 0 picks: two on a CPU device (lavapipe) for lines of 3 s or more, with two cores or more (the pixels are the same)")
      ->check(CLI::Range(0u, 2u))
      ->capture_default_str();
  cmd->add_option("--x264-preset", req.x264Preset, "x264 speed preset for MP4 output")->check(kX264Presets)->capture_default_str();
  cmd->add_flag("--validation", req.validation, "enable the Vulkan validation layer");
}

void applyLineOptions(RenderRequest& req, const LineOptions& line) {
  req.camera = parseCamera(line.camera);
  if (!(req.cameraTurn >= -180.0f && req.cameraTurn <= 180.0f)) {
    char got[32];
    std::snprintf(got, sizeof(got), "%g", double(req.cameraTurn));
    throw Error(Exit::Usage, std::string("--camera-turn: expected degrees from -180 to 180, got ") + got);
  }
  req.fps = parseFrameRate(line.fps).value();
  if (line.background != "stage" && line.background != "none")
    throw Error(Exit::Usage, "--background: expected stage or none, got \"" + line.background + "\"");
  req.transparent = line.background == "none";
  req.colorSpace = parseColorSpace(line.colorspace);
  req.analysis = parseAnalysisMode(line.analysis, "--analysis");
  req.params = loadParams(req.style, line.params);
  if (!line.character.empty()) req.character = line.character;
  if (!line.boneMap.empty()) req.boneMap = loadBoneMap(line.boneMap);
  req.basePose = parseBasePose(line.basePose);
  if (!line.visemeMap.empty()) req.visemeMap = loadVisemeMap(line.visemeMap);
  if (!line.transcriptFile.empty()) req.transcript = readTranscriptFile(line.transcriptFile);
  if (line.gaze.size() == 3) req.gazeTarget = glm::vec3(line.gaze[0], line.gaze[1], line.gaze[2]);
}

}  // namespace

Subcommand addRenderCommand(CLI::App& app, const ProgressStyle& style) {
  struct State {
    RenderRequest render;
    std::string renderAudio, renderOut, renderReference;
    LineOptions renderLineOptions;
  };
  auto s = std::make_shared<State>();
  RenderRequest& render = s->render;
  CLI::App* renderCmd = app.add_subcommand("render", "render one dialogue line to an MP4 or an EXR/PNG sequence");
  renderCmd->add_option("--audio", s->renderAudio, "the line's audio (any format ffmpeg reads); default with --reference: its audio");
  renderCmd->add_option("--out", s->renderOut, "out.mp4, out.mov (ProRes 422), frames/%05d.exr, frames/%05d.png, a folder (EXR), or line.glb")->required();
  renderCmd->add_option("--reference", s->renderReference, "the actor's video: the output shows it beside the render, with burn-ins");
  renderCmd->add_flag("--stacked", render.stacked, "with --reference: the actor above the render instead of to its left");
  renderCmd->add_flag("--overlay", render.overlay, "with --reference: draw the actor's tracked face landmarks over the footage");
  renderCmd->add_option("--review-sheet", render.reviewSheet, "with --reference: a one-page review PNG (moments, timeline, motion vs the actor)");
  addRenderOptions(renderCmd, render, s->renderLineOptions);
  return {renderCmd, [s, &style] {
            s->render.audio = s->renderAudio;
            s->render.reference = s->renderReference;
            s->render.outputs = {s->renderOut};
            applyLineOptions(s->render, s->renderLineOptions);
            return runRender(s->render, style);
          }};
}

Subcommand addCharacterCommand(CLI::App& app) {
  auto characterOut = std::make_shared<std::string>();
  CLI::App* characterCmd = app.add_subcommand("character", "write the built-in mannequin as a GLB");
  characterCmd->add_option("--out", *characterOut, "path of the .glb to write")->required();
  return {characterCmd, [characterOut] { return runCharacter(*characterOut); }};
}

Subcommand addDevicesCommand(CLI::App& app) {
  return {app.add_subcommand("devices", "list the Vulkan devices Prosody can render on"), [] { return runDevices(); }};
}

Subcommand addDemoCommand(CLI::App& app, const ProgressStyle& style) {
  struct State {
    RenderRequest demo;
    std::string demoOut = "prosody-demo.mp4";
    LineOptions demoLineOptions;
    std::string demoText = "Hello. I am the Prosody mannequin. Give me any line of dialogue, and I will perform it for you, in sync.";
  };
  auto s = std::make_shared<State>();
  CLI::App* demoCmd = app.add_subcommand("demo", "speak a line with espeak-ng and render it with the built-in character");
  demoCmd->add_option("--out", s->demoOut, "output path")->capture_default_str();
  demoCmd->add_option("--text", s->demoText, "what to say");
  addRenderOptions(demoCmd, s->demo, s->demoLineOptions);
  return {demoCmd, [s, &style] {
            applyLineOptions(s->demo, s->demoLineOptions);
            if (s->demo.transcript.empty()) {  // the demo knows what it says
              s->demo.transcript = s->demoText;
              s->demo.transcriptTrusted = true;
            }
            s->demo.outputs = {s->demoOut};
            return runDemo(s->demo, s->demoText, style);
          }};
}

}  // namespace prosody::jobs
