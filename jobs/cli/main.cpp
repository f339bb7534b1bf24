// prosody: parses arguments and dispatches; every failure becomes one line and a sysexits code.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <iostream>

extern "C" {
#include <libavutil/log.h>
}

#include "jobs/base/error.h"
#include "jobs/base/timecode.h"
#include "jobs/cli/commands.h"
#include "jobs/review/feature_table.h"
#include "jobs/runner/bake_job.h"
#include "jobs/runner/params_json.h"
#include "renderer/renderer.h"

using namespace prosody::jobs;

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
  cmd->add_option("--params", line.params, "JSON file of performance parameter overrides (README, \"Performance parameters\")");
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
  cmd->add_option("--width", req.width, "image width in pixels")->capture_default_str();
  cmd->add_option("--height", req.height, "image height in pixels")->capture_default_str();
  cmd->add_option("--fps", line.fps, "frames per second: 24, 25, 30, 29.97 (30000/1001), 23.976, 59.94 or a fraction like 24000/1001")
      ->capture_default_str();
  cmd->add_option("--start-timecode", req.startTimecode, "the first frame's timecode, HH:MM:SS:FF (HH:MM:SS;FF drop-frame at 29.97/59.94); default 00:00:00:00");
  cmd->add_option("--background", line.background, "stage (backdrop, floor, contact shadow) or none: the character over transparent black, with alpha (MOV ProRes 4444, EXR, PNG)")
      ->capture_default_str();
  cmd->add_option("--colorspace", line.colorspace, "EXR pixels: linear-rec709, acescg (OpenColorIO) or srgb; video stays BT.709")->capture_default_str();
  cmd->add_option("--camera", camera, "framing: closeup, medium or full")->capture_default_str();
  cmd->add_option("--camera-turn", req.cameraTurn, "degrees the camera is turned about the character from its front, -180..180 (+: towards its left; 90: its left profile), to match the footage's angle")
      ->capture_default_str();
  cmd->add_option("--seed", req.seed, "seed for every random choice (blinks, later gestures)")->capture_default_str();
  cmd->add_option("--device", req.device, "Vulkan device by index or name substring (see `prosody devices`)");
  cmd->add_option("--samples", req.samples, "MSAA samples, 1 or 4")->capture_default_str();
  cmd->add_option("--x264-preset", req.x264Preset, "x264 speed preset for MP4 output")->capture_default_str();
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
  req.analysis = parseAnalysisMode(line.analysis);
  req.params = loadParams(req.style, line.params);
  if (!line.character.empty()) req.character = line.character;
  if (!line.boneMap.empty()) req.boneMap = loadBoneMap(line.boneMap);
  req.basePose = parseBasePose(line.basePose);
  if (!line.visemeMap.empty()) req.visemeMap = loadVisemeMap(line.visemeMap);
  if (!line.transcriptFile.empty()) req.transcript = readTranscriptFile(line.transcriptFile);
  if (line.gaze.size() == 3) req.gazeTarget = glm::vec3(line.gaze[0], line.gaze[1], line.gaze[2]);
}

}  // namespace

extern "C" void onSignal(int) { prosody::jobs::requestStop(); }

int main(int argc, char** argv) {
  // Ctrl-C or a scheduler's SIGTERM stops between frames, so temporaries are removed and the
  // output path is left as it was.
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  av_log_set_level(AV_LOG_ERROR);  // libav chatter would bury our one-line messages
  CLI::App app{"Prosody: turns dialogue audio into video of a character performing it.\n"
               "Exit codes: 0 ok, 64 usage, 65 bad data, 66 missing input, 69 missing tool, 70 internal, 74 I/O, 75 retry."};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", "prosody 0.1.0");
  ProgressStyle style;
  app.add_flag("-q,--quiet", style.quiet, "no progress output");

  RenderRequest render;
  std::string renderAudio, renderOut;
  LineOptions renderLineOptions;
  CLI::App* renderCmd = app.add_subcommand("render", "render one dialogue line to an MP4 or an EXR/PNG sequence");
  std::string renderReference;
  renderCmd->add_option("--audio", renderAudio, "the line's audio (any format ffmpeg reads); default with --reference: its audio");
  renderCmd->add_option("--out", renderOut, "out.mp4, out.mov (ProRes 422), frames/%05d.exr, frames/%05d.png, a folder (EXR), or line.glb")->required();
  renderCmd->add_option("--reference", renderReference, "the actor's video: the output shows it beside the render, with burn-ins");
  renderCmd->add_flag("--stacked", render.stacked, "with --reference: the actor above the render instead of to its left");
  renderCmd->add_flag("--overlay", render.overlay, "with --reference: draw the actor's tracked face landmarks over the footage");
  renderCmd->add_option("--review-sheet", render.reviewSheet, "with --reference: a one-page review PNG (moments, timeline, motion vs the actor)");
  addRenderOptions(renderCmd, render, renderLineOptions);

  std::string characterOut;
  CLI::App* characterCmd = app.add_subcommand("character", "write the built-in mannequin as a GLB");
  characterCmd->add_option("--out", characterOut, "path of the .glb to write")->required();

  std::string inspectPath, inspectSheet, inspectBasePose = "natural", inspectAssetRoot;
  CLI::App* inspectCmd = app.add_subcommand("inspect", "print a character's skeleton, humanoid and face maps, materials; render a contact sheet");
  inspectCmd->add_option("character", inspectPath, "glTF/GLB/VRM file")->required();
  inspectCmd->add_option("--sheet", inspectSheet, "sheet.png: front and three-quarter views (rest and base pose), the mouth at aa, O, PP, a blink");
  inspectCmd->add_option("--asset-root", inspectAssetRoot, "folder its external buffers and textures may come from (default: its own)");
  inspectCmd->add_option("--base-pose", inspectBasePose, "natural, rest or a JSON file of role -> [x, y, z] degrees")->capture_default_str();

  CLI::App* devicesCmd = app.add_subcommand("devices", "list the Vulkan devices Prosody can render on");

  RenderRequest demo;
  std::string demoOut = "prosody-demo.mp4";
  LineOptions demoLineOptions;
  std::string demoText =
      "Hello. I am the Prosody mannequin. Give me any line of dialogue, and I will perform it for you, in sync.";
  CLI::App* demoCmd = app.add_subcommand("demo", "speak a line with espeak-ng and render it with the built-in character");
  demoCmd->add_option("--out", demoOut, "output path")->capture_default_str();
  demoCmd->add_option("--text", demoText, "what to say");
  addRenderOptions(demoCmd, demo, demoLineOptions);

  AnalyzeOptions analyze;
  std::string analyzeMode = "robust";
  CLI::App* analyzeCmd = app.add_subcommand("analyze", "write the per-frame audio features as JSON or CSV, and a timeline PNG");
  analyzeCmd->add_option("--audio", analyze.audio, "the line's audio (any format ffmpeg reads)")->required();
  analyzeCmd->add_option("--out", analyze.out, "features.json or features.csv")->required();
  analyzeCmd->add_option("--plot", analyze.plot, "timeline.png: waveform, RMS, peaks, pitch, bands, pauses");
  analyzeCmd->add_option("--mode", analyzeMode, "faithful (Web Audio AnalyserNode) or robust")->capture_default_str();
  std::string analyzeFps = "30", lipsyncFps = "30", benchFps = "30";
  analyzeCmd->add_option("--fps", analyzeFps, "frames per second of the table (29.97 means 30000/1001)")->capture_default_str();
  analyzeCmd->add_option("--context-rate", analyze.contextRate, "the AudioContext's sample rate: 44100 or 48000")->capture_default_str();
  analyzeCmd->add_option("--poll-rate", analyze.pollRate, "faithful: how often a page polls the analyser (Hz)")->capture_default_str();

  std::vector<std::string> reportAudio;
  std::string reportOut, reportStyle = "default";
  CLI::App* reportCmd = app.add_subcommand("motion-report", "measure the performance against the method's targets on speech clips");
  reportCmd->add_option("audio", reportAudio, "speech clips")->required();
  reportCmd->add_option("--out", reportOut, "also write the table to this Markdown file");
  reportCmd->add_option("--style", reportStyle, "performance style")->capture_default_str();

  LipSyncOptions lipsync;
  std::string lipsyncTranscriptFile;
  CLI::App* lipsyncCmd = app.add_subcommand("lipsync", "write a line's per-frame visemes (JSON) and Rhubarb mouth cues (TSV/JSON)");
  lipsyncCmd->add_option("--audio", lipsync.audio, "the line's audio (any format ffmpeg reads)")->required();
  lipsyncCmd->add_option("--transcript", lipsync.transcript, "what the line says (English): phones aligned to the audio");
  lipsyncCmd->add_option("--transcript-file", lipsyncTranscriptFile, "the transcript from a text file");
  lipsyncCmd->add_option("--out", lipsync.out, "visemes.json: 15 Oculus viseme weights per frame, cues, words, metrics");
  lipsyncCmd->add_option("--cues", lipsync.cues, "mouth cues in Rhubarb's shapes A-H, X: cues.tsv or cues.json");
  lipsyncCmd->add_option("--fps", lipsyncFps, "frames per second (29.97 means 30000/1001)")->capture_default_str();
  lipsyncCmd->add_option("--min-alignment", lipsync.minAlignment, "refuse (exit 65) a transcript whose alignment scores below this (0 accepts any)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));

  std::vector<std::string> lipsyncReportAudio, grid;
  std::string lipsyncReportOut;
  CLI::App* lipsyncReportCmd = app.add_subcommand("lipsync-report", "measure lip sync against its targets on speech clips");
  lipsyncReportCmd->add_option("audio", lipsyncReportAudio, "speech clips");
  lipsyncReportCmd->add_option("--grid", grid, "a GRID video and its .align file: transcript alignment against the word timings")->expected(2);
  lipsyncReportCmd->add_option("--out", lipsyncReportOut, "also write the table to this Markdown file");

  TrackOptions track;
  std::string trackFps = "0";
  CLI::App* trackCmd = app.add_subcommand("track", "measure the actor in a reference video: face landmarks, head pose, mouth opening");
  trackCmd->add_option("--reference", track.reference, "the actor's video (any format ffmpeg reads)")->required();
  trackCmd->add_option("--out", track.out, "actor.json or actor.csv: per frame the face box, 68 landmarks, pitch/yaw/roll, mouth opening and width");
  trackCmd->add_option("--plot", track.plot, "actor.png: mouth opening and head pose against time");
  trackCmd->add_option("--align", track.align, "a GRID .align file: report the mouth in its words and silences");
  trackCmd->add_option("--fps", trackFps, "frames per second of the track: tracked at the video's own rate, pose and mouth interpolated to these frame times (default: the video's own)");

  std::string jobFile;
  BakeOptions bakeOptions;
  std::string onlyList;
  long taskIndex = -1;
  CLI::App* bakeCmd = app.add_subcommand("bake", "render every line of a job file: parallel, resumable, with a report");
  bakeCmd->add_option("job", jobFile, "job file (JSON, see README)")->required();
  bakeCmd->add_option("--workers", bakeOptions.workers, "lines rendered at once (default: half the cores)");
  bakeCmd->add_option("--only", onlyList, "comma-separated line ids");
  bakeCmd->add_flag("--force", bakeOptions.force, "re-render lines that are up to date");
  bakeCmd->add_option("--out-dir", bakeOptions.outDir, "output folder (default: the job's outDir)");
  bakeCmd->add_option("--task-index", taskIndex, "run only this task: one line, or the job's chunk of lines (plan order); default from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX");
  bakeCmd->add_flag("--machine-readable", bakeOptions.machineReadable, "openjd_progress / openjd_status lines on stdout");
  CLI::App* planCmd = app.add_subcommand("plan", "print a job's task list: index and line id");
  planCmd->add_option("job", jobFile, "job file")->required();
  std::string statusOut;
  CLI::App* statusCmd = app.add_subcommand("status", "summarise a job's done, missing, stale and failed lines from its manifests");
  statusCmd->add_option("job", jobFile, "job file")->required();
  statusCmd->add_option("--out-dir", statusOut, "output folder (default: the job's outDir)");
  CLI::App* bakeReportCmd = app.add_subcommand("report", "rebuild a bake's review page (OUT/report.html) from its manifests, without rendering");
  bakeReportCmd->add_option("job", jobFile, "job file")->required();
  bakeReportCmd->add_option("--out-dir", statusOut, "output folder (default: the job's outDir)");

  BenchOptions bench;
  CLI::App* benchCmd = app.add_subcommand("bench", "measure render, encode and end-to-end speed on this machine");
  benchCmd->add_option("--seconds", bench.seconds, "line length")->capture_default_str();
  benchCmd->add_option("--width", bench.width)->capture_default_str();
  benchCmd->add_option("--height", bench.height)->capture_default_str();
  benchCmd->add_option("--fps", benchFps)->capture_default_str();
  benchCmd->add_option("--audio", bench.audio, "use this line instead of a synthetic one");
  benchCmd->add_option("--device", bench.device, "Vulkan device by index or name");
  benchCmd->add_option("--x264-preset", bench.preset)->capture_default_str();
  benchCmd->add_option("--samples", bench.samples, "MSAA samples, 1 or 4")->capture_default_str();
  benchCmd->add_option("--reference", bench.reference, "also time composing the review against this video, and its H.264 and ProRes encodes");
  benchCmd->add_flag("--aa-quality", bench.aaQuality, "antialiasing quality: 1x and 4x MSAA against a frame rendered at twice the size, PSNR over all and edge pixels");
  benchCmd->add_option("--aa-crops", bench.aaCrops, "with --aa-quality: write the three crops side by side to this PNG");
  benchCmd->add_flag("--json", bench.json, "print the report as JSON (stdout), for machines");
  benchCmd->add_flag("--full-frames", bench.fullFrames, "shade every pixel of every frame, as before the character's rectangle was cropped");
  benchCmd->add_flag("--features-only", bench.featuresOnly, "time the audio feature analysis (both modes) and stop");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "prosody: %s (see --help)\n", e.what());
    return static_cast<int>(Exit::Usage);
  }

  try {
    if (*renderCmd) {
      render.audio = renderAudio;
      render.reference = renderReference;
      render.outputs = {renderOut};
      applyLineOptions(render, renderLineOptions);
      return runRender(render, style);
    }
    if (*characterCmd) return runCharacter(characterOut);
    if (*inspectCmd) return runInspect(inspectPath, inspectSheet, parseBasePose(inspectBasePose), inspectAssetRoot);
    if (*devicesCmd) return runDevices();
    if (*demoCmd) {
      applyLineOptions(demo, demoLineOptions);
      if (demo.transcript.empty()) demo.transcript = demoText;  // the demo knows what it says
      demo.outputs = {demoOut};
      return runDemo(demo, demoText, style);
    }
    if (*benchCmd) {
      bench.fps = parseFrameRate(benchFps).value();
      return runBench(bench);
    }
    if (*reportCmd) return runMotionReport(reportAudio, reportOut, reportStyle);
    if (*lipsyncCmd) {
      if (!lipsyncTranscriptFile.empty()) lipsync.transcript = readTranscriptFile(lipsyncTranscriptFile);
      if (lipsync.out.empty() && lipsync.cues.empty()) throw Error(Exit::Usage, "lipsync: give --out and/or --cues");
      lipsync.fps = parseFrameRate(lipsyncFps).value();
      return runLipSync(lipsync);
    }
    if (*lipsyncReportCmd) return runLipSyncReport(lipsyncReportAudio, grid.empty() ? "" : grid[0], grid.empty() ? "" : grid[1], lipsyncReportOut);
    if (*trackCmd) {
      if (trackFps != "0") track.fps = parseFrameRate(trackFps).value();
      track.quiet = style.quiet;
      return runTrack(track);
    }
    if (*planCmd) return runPlan(jobFile);
    if (*statusCmd) return runStatus(jobFile, statusOut);
    if (*bakeReportCmd) return runReport(jobFile, statusOut);
    if (*bakeCmd) {
      for (size_t at = 0; !onlyList.empty() && at != std::string::npos;) {
        const size_t comma = onlyList.find(',', at);
        bakeOptions.only.push_back(onlyList.substr(at, comma == std::string::npos ? comma : comma - at));
        at = comma == std::string::npos ? comma : comma + 1;
      }
      if (taskIndex >= 0) bakeOptions.taskIndex = size_t(taskIndex);
      bakeOptions.quiet = style.quiet;
      return runBake(jobFile, bakeOptions);
    }
    if (*analyzeCmd) {
      analyze.mode = parseAnalysisMode(analyzeMode);
      analyze.fps = parseFrameRate(analyzeFps).value();
      return runAnalyze(analyze);
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "prosody: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const prosody::render::RenderError& e) {
    std::fprintf(stderr, "prosody: renderer: %s\n", e.what());
    return static_cast<int>(e.deviceLost() ? Exit::TempFail : Exit::Unavailable);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "prosody: internal error: %s\n", e.what());
    return static_cast<int>(Exit::Software);
  }
  return static_cast<int>(Exit::Usage);
}
