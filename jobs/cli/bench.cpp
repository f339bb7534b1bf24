// `prosody bench`: render-only, encode-only and end-to-end speed for one line, and peak memory.
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/lipsync.h"
#include "jobs/base/error.h"
#include "jobs/base/inputs.h"
#include "jobs/base/timecode.h"
#include "jobs/characters/hidden_triangles.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/output.h"
#include "jobs/media/video_encoder.h"
#include "jobs/review/actor_track.h"
#include "jobs/review/canvas.h"
#include "jobs/review/review.h"
#include "jobs/runner/bake.h"
#include "jobs/runner/render_line.h"

namespace prosody::jobs {
namespace {

using Clock = std::chrono::steady_clock;

// A speech-like test line: a voiced harmonic source around 120 Hz with slow intonation, in
// syllables of ~200 ms, phrases of ~2 s and short pauses between them.
std::vector<float> syntheticLine(double seconds, int rate) {
  std::vector<float> s(static_cast<size_t>(seconds * rate));
  double phase = 0.0;
  for (size_t i = 0; i < s.size(); ++i) {
    const double t = double(i) / rate;
    const double f0 = 120.0 * (1.0 + 0.12 * std::sin(2 * std::numbers::pi * 0.35 * t));
    phase += 2 * std::numbers::pi * f0 / rate;
    double voice = 0.0;
    for (int h = 1; h <= 12; ++h) voice += std::sin(h * phase) / h;
    const double syllable = std::pow(std::max(0.0, std::sin(2 * std::numbers::pi * 2.5 * t)), 2.0);
    const double phrase = std::fmod(t, 2.4) < 2.0 ? 1.0 : 0.0;
    s[i] = static_cast<float>(0.25 * voice * syllable * phrase);
  }
  return s;
}

double peakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;
}

// How the bench names a character: its file's name, or the built-in mannequin for none.
std::string characterLabel(const std::string& path) {
  return path.empty() ? "built-in mannequin" : std::filesystem::path(path).filename().string();
}

// A folder of the bench's own in the temporary directory, removed with everything in it.
struct ScratchDir {
  std::filesystem::path path;
  explicit ScratchDir(const std::string& prefix) : path(std::filesystem::temp_directory_path() / (prefix + std::to_string(::getpid()))) {
    std::error_code ec;
    std::filesystem::create_directories(path, ec);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
};

// A live process's peak resident memory (VmHWM), MiB; 0 once it has gone.
double processPeakMiB(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::strtod(line.c_str() + 6, nullptr) / 1024.0;
  return 0.0;
}

// This program run again with `args` in a process of its own: what a user's `prosody ...` costs from
// exec to exit (libraries loaded, device started, nothing warm), its peak memory, and its stdout.
// The peak is read from /proc while it runs: a spawned child's rusage starts from the parent's
// peak (Linux keeps ru_maxrss across execve), the bench's own, which is larger.
struct ChildRun {
  int exitCode = -1;
  double seconds = 0.0;
  double peakRssMiB = 0.0;
  std::string out;
  std::string lastError;  // its last line on stderr
};
ChildRun runChild(const std::vector<std::string>& args, const std::filesystem::path& dir) {
  std::vector<std::string> all{"/proc/self/exe"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::filesystem::path outPath = dir / "child.out", errPath = dir / "child.err";
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&files, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ChildRun run;
  pid_t pid = 0;
  const Clock::time_point t0 = Clock::now();
  const int spawned = posix_spawn(&pid, "/proc/self/exe", &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (spawned != 0) throw Error(Exit::Software, std::string("bench: cannot start a child process: ") + std::strerror(spawned));
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid || (done < 0 && errno != EINTR)) break;
    run.peakRssMiB = std::max(run.peakRssMiB, processPeakMiB(pid));  // the high-water mark: it only grows
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  run.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  run.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream out(outPath), err(errPath);
  std::stringstream text;
  text << out.rdbuf();
  run.out = text.str();
  for (std::string line; std::getline(err, line);)
    if (!line.empty() && line.rfind("progress:", 0) != 0) run.lastError = line;
  return run;
}

// `prosody render` of the line in a process of its own: wall time from exec to exit and peak memory.
ChildRun renderProcess(const BenchOptions& o, const std::string& audio, uint32_t width, uint32_t height, const std::filesystem::path& dir) {
  std::vector<std::string> args{"--quiet", "render", "--audio", audio, "--width", std::to_string(width), "--height", std::to_string(height),
                                "--out", (dir / "process.mp4").string(), "--x264-preset", o.preset, "--samples", std::to_string(o.samples)};
  if (!o.character.empty()) args.insert(args.end(), {"--character", o.character});
  if (!o.device.empty()) args.insert(args.end(), {"--device", o.device});
  ChildRun run = runChild(args, dir);
  if (run.exitCode != 0) throw Error(Exit::Software, "bench: prosody render exited " + std::to_string(run.exitCode) + ": " + run.lastError);
  return run;
}

}  // namespace

// Antialiasing quality: one frame of the line at 1x and 4x MSAA against the same frame rendered
// at twice the width and height with 4x MSAA and area-downscaled in linear light; PSNR over all
// pixels and over edge pixels, and a crop of the three side by side, magnified 4x.
int runAaQuality(const BenchOptions& o, const Character& character, const LinePlan& plan, const std::filesystem::path& crops) {
  const uint32_t frame = std::min<uint32_t>(plan.clock.frameCount - 1, uint32_t(std::lround(o.fps * 3.0)));
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  plan.performance->evaluate(frame, local, weights);
  const render::Stage stage = stageFor(character, plan.performance->basePose());
  auto renderAt = [&](uint32_t w, uint32_t h, uint32_t samples) {
    render::RendererOptions ro;
    ro.width = w;
    ro.height = h;
    ro.samples = samples;
    ro.device = o.device;
    render::Renderer renderer(ro);
    CharacterInstance instance(character, renderer);
    std::vector<std::byte> px(renderer.frameBytes());
    renderer.render(frameCamera(character, CameraPreset::Medium, float(w) / float(h)), stage, instance.pose(local, weights), px);
    return px;
  };
  const std::vector<std::byte> one = renderAt(o.width, o.height, 1), four = renderAt(o.width, o.height, 4);
  const std::vector<std::byte> reference = downscale2x(renderAt(2 * o.width, 2 * o.height, 4), o.width, o.height);
  const ImagePsnr p1 = imagePsnr(one, reference, o.width, o.height), p4 = imagePsnr(four, reference, o.width, o.height);
  std::printf("antialiasing, frame %u at %ux%u against %ux%u with 4x MSAA, area-downscaled (%zu edge pixels):\n", frame, o.width, o.height,
              2 * o.width, 2 * o.height, p1.edgePixels);
  std::printf("  1x:      %.1f dB, edges %.1f dB\n  4x MSAA: %.1f dB, edges %.1f dB\n", p1.all, p1.edges, p4.all, p4.edges);
  if (!crops.empty()) {
    // An eighth of the frame each way, right of the centre a quarter down (chin, neck, shoulder), 4x.
    const uint32_t cw = std::min(o.width, std::max(8u, o.width / 8)), ch = std::min(o.height, std::max(8u, o.height / 8));
    const uint32_t zoom = 4, gap = 8;
    const uint32_t x0 = std::min(o.width - cw, o.width / 2 - cw / 2 + o.width / 16), y0 = std::min(o.height - ch, o.height / 4);
    const std::span<const std::byte> images[] = {one, four, reference};
    std::vector<std::byte> side = sideBySideCrops(images, o.width, x0, y0, cw, ch, zoom, gap);
    const uint32_t sw = sideBySideWidth(3, cw, zoom, gap);
    Canvas sheet(int(sw), int(ch * zoom), {0.1f, 0.1f, 0.1f});
    sheet.paste(0, 0, reinterpret_cast<const uint8_t*>(side.data()), int(sw), int(ch * zoom));
    sheet.writePng(crops);
    std::printf("  crops (1x, 4x MSAA, reference; %ux%u at (%u, %u), 4x): %s\n", cw, ch, x0, y0, crops.string().c_str());
  }
  return 0;
}

// `--characters`: the built-in mannequin and each file, at each size, every row a bench of its own
// process (`bench --json`), so one character's memory and warm caches are not the next one's.
int runBenchTable(const BenchOptions& o) {
  std::vector<std::pair<uint32_t, uint32_t>> sizes;
  for (const std::string& s : o.sizes) {
    unsigned w = 0, h = 0;
    char x = 0, extra = 0;
    if (std::sscanf(s.c_str(), "%u%c%u%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 1 || h < 1 || w > 8192 || h > 8192)
      throw Error(Exit::Usage, "--sizes " + s + ": expected WIDTHxHEIGHT, e.g. 1280x720");
    if (w % 2 || h % 2) throw Error(Exit::Usage, "--sizes " + s + ": the bench encodes H.264 (yuv420p), which needs an even width and height");
    sizes.emplace_back(w, h);
  }
  for (const std::string& c : o.characters) requireRegularFile(c, "--characters");
  const ScratchDir scratchDir("prosody-bench-table-");
  const std::filesystem::path& dir = scratchDir.path;
  std::vector<std::string> characters{""};
  characters.insert(characters.end(), o.characters.begin(), o.characters.end());
  nlohmann::json rows = nlohmann::json::array();
  std::string machine;
  for (const std::string& c : characters)
    for (const auto& [w, h] : sizes) {
      std::vector<std::string> args{"bench", "--json", "--width", std::to_string(w), "--height", std::to_string(h), "--fps", std::to_string(o.fps),
                                    "--x264-preset", o.preset, "--samples", std::to_string(o.samples), "--renderers", std::to_string(o.renderers)};
      if (o.audio.empty()) args.insert(args.end(), {"--seconds", std::to_string(o.seconds)});
      else args.insert(args.end(), {"--audio", o.audio});
      if (!c.empty()) args.insert(args.end(), {"--character", c});
      if (!o.device.empty()) args.insert(args.end(), {"--device", o.device});
      if (o.fullFrames) args.push_back("--full-frames");
      if (o.allTriangles) args.push_back("--all-triangles");
      const std::string name = characterLabel(c);
      if (!o.json) std::fprintf(stderr, "bench: %s at %ux%u ...\n", name.c_str(), w, h);
      const ChildRun run = runChild(args, dir);
      if (run.exitCode != 0) {
        const int code = run.exitCode;  // the child's own failure (a bad file: 65, 66) passed on; anything else is ours
        throw Error(code == 65 || code == 66 || code == 69 || code == 74 || code == 75 ? Exit(code) : Exit::Software,
                    name + ": bench exited " + std::to_string(code) + ": " + run.lastError);
      }
      nlohmann::json r = nlohmann::json::parse(run.out, nullptr, false);
      if (r.is_discarded()) throw Error(Exit::Software, name + ": bench printed no JSON report");
      machine = r["machine"]["device"].get<std::string>() + ", " + std::to_string(r["machine"]["cpus"].get<unsigned>()) + " CPUs";
      rows.push_back(std::move(r));
    }
  if (o.json) {
    std::printf("%s\n", nlohmann::json{{"machine", machine}, {"rows", rows}}.dump(2).c_str());
    return 0;
  }
  const nlohmann::json& first = rows.front();
  std::printf("%.1f s line at %s fps, %ux MSAA, x264 %s; %s\n\n", first["line"]["seconds"].get<double>(), first["settings"]["fps"].dump().c_str(),
              o.samples, o.preset.c_str(), machine.c_str());
  std::printf("| character | size | triangles drawn / all | morph channels driven a frame (of) | render ms/frame (64 px high) | end to end | fixed cost, 0.5 s line | peak memory | bound by |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const nlohmann::json& r : rows) {
    const nlohmann::json& ch = r["character"];
    const nlohmann::json& s = r["settings"];
    std::printf("| %s | %ux%u | %zu / %zu | %.1f, max %zu (%zu) | %.1f (%.1f) | %.2f s, %.2fx real time | %.2f s | %.0f MiB | %s |\n",
                ch["name"].get<std::string>().c_str(), s["width"].get<unsigned>(), s["height"].get<unsigned>(), ch["trianglesDrawn"].get<size_t>(),
                ch["triangles"].get<size_t>(), ch["morphChannelsActive"]["mean"].get<double>(), ch["morphChannelsActive"]["max"].get<size_t>(),
                ch["morphChannels"].get<size_t>(), r["msPerFrame"]["render"].get<double>(), r["msPerFrame"]["render64High"].get<double>(),
                r["process"]["wallSeconds"].get<double>(), r["process"]["realTimeFactor"].get<double>(), r["fixedCost"]["wallSeconds"].get<double>(),
                r["process"]["peakRssMiB"].get<double>(), r["boundBy"].get<std::string>().c_str());
  }
  return 0;
}

int runBench(const BenchOptions& o) {
  if (!o.characters.empty()) return runBenchTable(o);
  // What CLI11's checks let through as an empty value ("--samples ''" keeps the default's type but not its value).
  if (o.samples != 1 && o.samples != 4) throw Error(Exit::Usage, "--samples: expected 1 or 4");
  if (!(o.seconds >= 0.1 && o.seconds <= 3600.0)) throw Error(Exit::Usage, "--seconds: expected 0.1..3600");
  // The encode stages and prosody render's MP4 are H.264 (yuv420p): an odd size failed inside x264 with 70.
  if (!o.aaQuality && !o.featuresOnly && (o.width % 2 || o.height % 2))
    throw Error(Exit::Usage, "--width " + std::to_string(o.width) + " --height " + std::to_string(o.height) +
                                 ": the bench encodes H.264 (yuv420p), which needs an even width and height");
  if (!isX264Preset(o.preset)) throw Error(Exit::Usage, "--x264-preset " + o.preset + ": expected one of x264's presets (ultrafast .. placebo)");
  if (!o.character.empty()) requireRegularFile(o.character, "character file");  // before a minute of stages, not after
  const ScratchDir scratchDir("prosody-bench-");
  const std::filesystem::path& dir = scratchDir.path;

  std::string audioPath = o.audio;
  if (audioPath.empty()) {
    audioPath = (dir / "line.wav").string();
    writeWav(audioPath, syntheticLine(o.seconds, 48000), 48000);
  }
  const DecodedAudio audio = decodeAudio(audioPath, 48000, o.audio.empty() ? o.seconds : 0.0);

  nlohmann::json report;
  report["line"] = {{"audio", o.audio.empty() ? "synthetic" : o.audio}, {"seconds", round3(audio.seconds())}};
  // Feature analysis, both modes: the median of five runs each.
  for (audio::AnalysisMode mode : {audio::AnalysisMode::Robust, audio::AnalysisMode::Faithful}) {
    std::vector<double> runs;
    audio::FeatureSettings fs;
    fs.mode = mode;
    fs.fps = o.fps;
    for (int r = 0; r < 5; ++r) {
      const Clock::time_point a0 = Clock::now();
      const audio::FeatureTrack track = audio::analyzeFeatures(
          audio.mono, audio.sampleRate, audio::frameCountFor(audio.mono.size(), audio.sampleRate, o.fps), fs);
      runs.push_back(std::chrono::duration<double>(Clock::now() - a0).count());
    }
    std::sort(runs.begin(), runs.end());
    report["features"][std::string(audio::modeName(mode))] = {{"seconds", round3(runs[2])}, {"shareOfDuration", round3(runs[2] / audio.seconds())}};
    if (!o.json)
      std::printf("  features (%s) for %.1f s of audio at %.0f fps: %.3f s, %.3f%% of the duration\n",
                  std::string(audio::modeName(mode)).c_str(), audio.seconds(), o.fps, runs[2], 100.0 * runs[2] / audio.seconds());
  }
  // Lip sync from the audio: speech analysis (10 ms frames, LPC formants) and the viseme track.
  {
    std::vector<double> runs;
    const uint32_t frames = audio::frameCountFor(audio.mono.size(), audio.sampleRate, o.fps);
    for (int r = 0; r < 5; ++r) {
      const Clock::time_point a0 = Clock::now();
      const anim::VisemeTrack track = anim::lipSyncFromAudio(audio::analyzeSpeech(audio.mono, audio.sampleRate), o.fps, frames);
      runs.push_back(std::chrono::duration<double>(Clock::now() - a0).count());
    }
    std::sort(runs.begin(), runs.end());
    report["lipSyncFromAudio"] = {{"seconds", round3(runs[2])}, {"shareOfDuration", round3(runs[2] / audio.seconds())}};
    if (!o.json)
      std::printf("  lip sync (audio) for %.1f s of audio: %.3f s, %.3f%% of the duration\n", audio.seconds(), runs[2],
                  100.0 * runs[2] / audio.seconds());
  }
  if (o.featuresOnly) {
    if (o.json) std::printf("%s\n", report.dump(2).c_str());
    return 0;
  }
  const std::optional<std::filesystem::path> characterPath =
      o.character.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.character);
  const Character character = loadCharacter(characterPath);
  const std::string characterName = characterLabel(o.character);
  PlanOptions planOptions;
  planOptions.fps = o.fps;
  // The camera the line is seen from, which the gaze follows (as prosody render plans it).
  const render::Camera camera = frameCamera(character, CameraPreset::Medium, float(o.width) / float(o.height));
  planOptions.gazeTarget = glm::vec3(glm::inverse(camera.view)[3]);
  const LinePlan plan = planLine(character, audio, planOptions);
  if (o.aaQuality) return runAaQuality(o, character, plan, o.aaCrops);
  render::RendererOptions ro;
  ro.width = o.width;
  ro.height = o.height;
  ro.device = o.device;
  ro.samples = o.samples;
  ro.cropToCharacter = !o.fullFrames;
  render::Renderer renderer(ro);
  CharacterInstance instance(character, renderer);
  const anim::Performance& perf = *plan.performance;
  const uint32_t frames = plan.clock.frameCount;
  // 0. What prosody render does before the first frame: the triangles no frame shows left out.
  const Clock::time_point h0 = Clock::now();
  const std::vector<std::vector<uint32_t>> shown = o.allTriangles ? std::vector<std::vector<uint32_t>>() : shownTriangles(character, perf, frames);
  const double cullSeconds = std::chrono::duration<double>(Clock::now() - h0).count();
  instance.showTriangles(shown);
  const render::Stage stage = stageFor(character, perf.basePose());
  size_t vertices = 0, triangles = 0, drawn = 0, morphTargets = 0;
  for (size_t p = 0; p < character.primitives.size(); ++p) {
    const Primitive& prim = character.primitives[p];
    vertices += prim.positions.size();
    triangles += prim.indices.size() / 3;
    drawn += (shown.empty() ? prim.indices.size() : shown[p].size()) / 3;
    morphTargets += prim.morphCount;
  }
  // Morph channels a frame drives (non-zero weight on a channel some target has).
  std::vector<uint8_t> channelUsed(character.morphChannels.size(), 0);
  for (const Primitive& prim : character.primitives)
    for (int32_t ch : prim.morphChannels) channelUsed[size_t(ch)] = 1;
  double activeSum = 0.0;
  size_t activeMax = 0;

  // 1. Render only (animation + GPU skinning + readback), keeping 30 frames for the encode test.
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  std::vector<std::vector<std::byte>> kept;
  std::vector<std::byte> pixels(renderer.frameBytes());
  double shadedPixels = 0.0;
  const Clock::time_point r0 = Clock::now();
  anim::Performance::Scratch scratch;
  for (uint32_t f = 0; f < frames; ++f) {
    perf.evaluate(f, local, weights, scratch);
    renderer.render(camera, stage, instance.pose(local, weights), pixels);
    shadedPixels += double(renderer.lastShaded().area());
    if (kept.size() < 30) kept.push_back(pixels);
    size_t active = 0;
    for (size_t c = 0; c < weights.size(); ++c) active += channelUsed[c] && weights[c] != 0.0f;
    activeSum += double(active);
    activeMax = std::max(activeMax, active);
  }
  const double renderSeconds = std::chrono::duration<double>(Clock::now() - r0).count();
  // 1a. The same frames 64 pixels high: what the vertices and triangles cost (skinning, morphs,
  // setup) with next to no pixels; the rest of a frame's render is the pixels' (raster, shading,
  // readback).
  double geometrySeconds = 0.0;
  {
    render::RendererOptions go = ro;
    go.height = 64;
    go.width = std::max(1u, uint32_t(std::lround(64.0 * o.width / o.height)));
    render::Renderer small(go);
    CharacterInstance smallInstance(character, small);
    smallInstance.showTriangles(shown);
    std::vector<std::byte> tiny(small.frameBytes());
    const Clock::time_point g0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) {
      perf.evaluate(f, local, weights, scratch);
      small.render(camera, stage, smallInstance.pose(local, weights), tiny);
    }
    geometrySeconds = std::chrono::duration<double>(Clock::now() - g0).count();
  }
  const double shadedShare = shadedPixels / (double(frames) * o.width * o.height);

  // 1b. The same frames rendered to the encoder's Y'CbCr planes, as prosody render does for an MP4
  // (RendererOptions::yuvPlanes): the conversion on the device, the planes read back instead of RGBA.
  double planesSeconds = 0.0;
  {
    render::RendererOptions po = ro;
    po.yuvPlanes = true;
    render::Renderer planesRenderer(po);
    CharacterInstance planesInstance(character, planesRenderer);
    planesInstance.showTriangles(shown);
    std::vector<std::byte> planes(planesRenderer.planeLayout().bytes);
    const Clock::time_point p0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) {
      perf.evaluate(f, local, weights, scratch);
      planesRenderer.submit(camera, stage, planesInstance.pose(local, weights));
      planesRenderer.collect({}, planes);
    }
    planesSeconds = std::chrono::duration<double>(Clock::now() - p0).count();
  }

  // 1c. Readback's host side: the copy out of the mapped buffer every frame makes.
  double copySeconds = 0.0;
  {
    std::vector<std::byte> to(pixels.size());
    const Clock::time_point c0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) std::memcpy(to.data(), kept[f % kept.size()].data(), to.size());
    copySeconds = std::chrono::duration<double>(Clock::now() - c0).count();
  }

  // 2a. Colour conversion alone (swscale, RGBA -> BT.709 yuv420p), then x264 alone on frames
  // converted beforehand, packets dropped: the writer's own encoder (jobs/media/video_encoder.h).
  double convertSeconds = 0.0, x264Seconds = 0.0;
  {
    const VideoSettings vs{o.width, o.height, o.fps, o.preset, 18};
    VideoEncoder converter(vs, "bench", true);
    std::vector<av::FramePtr> converted;
    const Clock::time_point c0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) {
      const AVFrame* picture = converter.convert(kept[f % kept.size()], f);
      if (converted.size() < kept.size()) converted.emplace_back(av_frame_clone(picture));
    }
    convertSeconds = std::chrono::duration<double>(Clock::now() - c0).count();
    VideoEncoder x264(vs, "bench", true);
    size_t bytes = 0;
    auto drop = [&](AVPacket* p) { bytes += size_t(p->size); };
    av::FramePtr picture(av_frame_alloc());
    const Clock::time_point x0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) {
      av_frame_unref(picture.get());
      av::check(av_frame_ref(picture.get(), converted[f % converted.size()].get()), "av_frame_ref", "bench", Exit::Software);
      picture->pts = f;
      x264.encode(picture.get(), drop);
    }
    x264.encode(nullptr, drop);
    x264Seconds = std::chrono::duration<double>(Clock::now() - x0).count();
    if (bytes == 0) throw Error(Exit::Software, "bench: x264 wrote nothing");
  }

  // 2b. Encode and mux: the same number of frames through swscale + x264 + AAC + mux.
  const Clock::time_point e0 = Clock::now();
  {
    auto sink = openMp4(dir / "encode.mp4", VideoSettings{o.width, o.height, o.fps, o.preset, 18}, audio);
    for (uint32_t f = 0; f < frames; ++f) sink->write(f, kept[f % kept.size()]);
    sink->finish();
  }
  const double encodeSeconds = std::chrono::duration<double>(Clock::now() - e0).count();

  // 3. EXR writes: half-float linear frames from a second renderer, 30 distinct frames.
  double exrSeconds = 0.0;
  const uint32_t exrFrames = std::min<uint32_t>(frames, 30);
  {
    render::RendererOptions lo = ro;
    lo.format = render::PixelFormat::LinearHalf;
    render::Renderer linear(lo);
    CharacterInstance linearInstance(character, linear);
    std::vector<std::byte> half(linear.frameBytes());
    auto sink = openSequence(OutputTarget{OutputKind::Exr, dir / "exr" / "%05d.exr"}, o.width, o.height, exrFrames);
    for (uint32_t f = 0; f < exrFrames; ++f) {
      perf.evaluate(f, local, weights, scratch);
      linear.render(camera, stage, linearInstance.pose(local, weights), half);
      const Clock::time_point w0 = Clock::now();
      sink->write(f, half);
      exrSeconds += std::chrono::duration<double>(Clock::now() - w0).count();
    }
    sink->finish();
  }

  // 3b. With a reference: the review composition (actor decode and scale, copy, burn-ins, strip),
  // then H.264 and ProRes encodes of the composed frames.
  double composeSeconds = 0.0, reviewEncodeSeconds = 0.0, proresSeconds = 0.0, trackSeconds = 0.0;
  uint32_t reviewWidth = 0, reviewHeight = 0;
  ActorTrack track;
  if (!o.reference.empty()) {
    Review review(ReviewRequest{o.reference, false, {}, "bench", false, midnight(frameRateOf(o.fps))},
                  o.width, o.height, o.fps);
    review.begin(*plan.performance, plan.features, character, frames, audio.seconds());  // tracks the actor, loading the landmark model once
    const Clock::time_point t0 = Clock::now();
    track = trackActor(o.reference);  // at the footage's own rate and size (at most 640 wide)
    trackSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    reviewWidth = review.width();
    reviewHeight = review.height();
    std::vector<std::vector<std::byte>> composed;
    const Clock::time_point c0 = Clock::now();
    for (uint32_t f = 0; f < frames; ++f) {
      const std::span<const std::byte> out = review.compose(f, kept[f % kept.size()]);
      if (composed.size() < 30) composed.emplace_back(out.begin(), out.end());
    }
    composeSeconds = std::chrono::duration<double>(Clock::now() - c0).count();
    for (bool prores : {false, true}) {
      const Clock::time_point v0 = Clock::now();
      auto sink = openMp4(dir / (prores ? "review.mov" : "review.mp4"), VideoSettings{reviewWidth, reviewHeight, o.fps, o.preset, 18, prores}, audio);
      for (uint32_t f = 0; f < frames; ++f) sink->write(f, composed[f % composed.size()]);
      sink->finish();
      (prores ? proresSeconds : reviewEncodeSeconds) = std::chrono::duration<double>(Clock::now() - v0).count();
    }
  }

  // 4. End to end, as `prosody render` runs it.
  RenderRequest req;
  req.audio = audioPath;
  req.outputs = {(dir / "line.mp4").string()};
  req.width = o.width;
  req.height = o.height;
  req.fps = o.fps;
  req.device = o.device;
  req.x264Preset = o.preset;
  req.samples = o.samples;
  req.renderers = o.renderers;
  req.fullFrames = o.fullFrames;
  req.allTriangles = o.allTriangles;
  if (characterPath) req.character = *characterPath;
  const RenderResult e2e = renderLine(req);
  // 5. As a user runs it: prosody render in a process of its own, the line at this size (wall time
  // from exec to exit, peak memory), and a 0.5 s line at 64x64: the fixed cost a farm of short
  // lines pays per line (libraries, device, character, plan) with next to no frames.
  const ChildRun process = renderProcess(o, audioPath, o.width, o.height, dir);
  const std::string shortLine = (dir / "short.wav").string();
  writeWav(shortLine, syntheticLine(0.5, 48000), 48000);
  const ChildRun fixed = renderProcess(o, shortLine, 64, 64, dir);

  // Per frame, in milliseconds, and what bounds the run.
  auto ms = [&](double seconds, uint32_t n) { return 1000.0 * seconds / std::max<uint32_t>(n, 1); };
  const double renderMs = ms(renderSeconds, frames), copyMs = ms(copySeconds, frames), convertMs = ms(convertSeconds, frames);
  const double planesMs = ms(planesSeconds, frames);
  const double x264Ms = ms(x264Seconds, frames), encodeMs = ms(encodeSeconds, frames), e2eMs = ms(e2e.wallSeconds, frames);
  // Render and encode overlap (frames in flight), so the slower of the two bounds a line when each
  // has cores to itself; on lavapipe they share the same cores, and the sum is the honest limit.
  const double geometryMs = ms(geometrySeconds, frames);
  // Which part of the render: the geometry (what a frame 64 pixels high costs) or the pixels (the rest).
  const bool byGeometry = geometryMs >= renderMs - geometryMs;
  const std::string part = byGeometry ? "geometry: vertices and triangles" : "pixels: raster and shading";
  std::string bound = renderMs >= encodeMs ? "render (" + part + "; lavapipe on the same cores as the encoder)" : "encode (x264)";
  if (renderer.device().type != "cpu") bound = renderMs >= encodeMs ? "render (" + part + ")" : "encode (x264)";
  report["machine"] = {{"device", renderer.device().name}, {"deviceType", renderer.device().type}, {"cpus", std::thread::hardware_concurrency()}};
  report["settings"] = {{"width", o.width}, {"height", o.height}, {"fps", o.fps}, {"frames", frames}, {"msaa", o.samples},
                        {"x264Preset", o.preset}, {"x264Threads", kX264Threads}, {"endToEndRenderers", e2e.renderers}, {"fullFrames", o.fullFrames},
                        {"allTriangles", o.allTriangles}, {"character", characterName}};
  report["character"] = {{"name", characterName}, {"vertices", vertices}, {"triangles", triangles}, {"trianglesDrawn", drawn},
                         {"primitives", character.primitives.size()}, {"textures", character.textures.size()}, {"morphTargets", morphTargets},
                         {"morphChannels", character.morphChannels.size()},
                         {"morphChannelsActive", {{"mean", round3(activeSum / std::max<uint32_t>(frames, 1))}, {"max", activeMax}}}};
  report["msPerFrame"] = {{"render", round3(renderMs)},       {"render64High", round3(geometryMs)},       {"renderToPlanes", round3(planesMs)}, {"readbackHostCopy", round3(copyMs)},
                          {"colourConversion", round3(convertMs)},
                          {"x264Alone", round3(x264Ms)},      {"encodeAndMux", round3(encodeMs)},  {"exrWrite", round3(ms(exrSeconds, exrFrames))},
                          {"endToEnd", round3(e2eMs)}};
  report["shadedShare"] = round3(shadedShare);
  report["hiddenTriangles"] = {{"seconds", round3(cullSeconds)}, {"msPerFrame", round3(ms(cullSeconds, frames))}};
  report["endToEnd"] = {{"wallSeconds", round3(e2e.wallSeconds)}, {"fps", round3(frames / e2e.wallSeconds)},
                        {"realTimeFactor", round3(audio.seconds() / e2e.wallSeconds)}};
  report["ratios"] = {{"endToEndOverRenderPlusX264", round3(e2eMs / (renderMs + x264Ms))}, {"endToEndOverX264", round3(e2eMs / x264Ms)}};
  report["bound"] = bound;
  report["boundBy"] = renderMs >= encodeMs ? std::string(byGeometry ? "render (geometry)" : "render (pixels)") : "encode";
  report["peakRssMiB"] = round3(peakRssMiB());
  report["process"] = {{"wallSeconds", round3(process.seconds)}, {"realTimeFactor", round3(audio.seconds() / process.seconds)},
                       {"peakRssMiB", round3(process.peakRssMiB)}};
  report["fixedCost"] = {{"lineSeconds", 0.5}, {"width", 64}, {"height", 64}, {"wallSeconds", round3(fixed.seconds)},
                         {"peakRssMiB", round3(fixed.peakRssMiB)}};
  if (!o.reference.empty())
    report["review"] = {{"width", reviewWidth}, {"height", reviewHeight}, {"composeMsPerFrame", round3(ms(composeSeconds, frames))},
                        {"h264Fps", round3(frames / reviewEncodeSeconds)}, {"proresFps", round3(frames / proresSeconds)},
                        {"actorTrack", {{"width", track.width}, {"height", track.height}, {"frames", track.frames.size()}, {"detections", track.detections},
                                        {"msPerFrame", round3(ms(trackSeconds, uint32_t(track.frames.size())))}}}};
  if (o.json) {
    std::printf("%s\n", report.dump(2).c_str());
    return 0;
  }

  std::printf("prosody bench: %.1f s line, %ux%u @ %.0f fps (%u frames), %ux MSAA, %s, x264 %s (%d threads), %u CPUs, device: %s\n",
              audio.seconds(), o.width, o.height, o.fps, frames, o.samples, characterName.c_str(), o.preset.c_str(), kX264Threads,
              std::thread::hardware_concurrency(), renderer.device().name.c_str());
  std::printf("  character: %zu vertices, %zu of %zu triangles drawn (the rest hidden in every frame), %zu textures, %zu morph targets "
              "on %zu channels, %.1f channels driven a frame (at most %zu)\n",
              vertices, drawn, triangles, character.textures.size(), morphTargets, character.morphChannels.size(),
              activeSum / std::max<uint32_t>(frames, 1), activeMax);
  std::printf("  render (animate + skin + raster + readback):   %7.1f fps  (%6.2f ms/frame; %.0f%% of the pixels shaded%s)\n",
              1000.0 / renderMs, renderMs, 100.0 * shadedShare, o.fullFrames ? ", --full-frames" : ": the character's rectangle, the still stage kept");
  std::printf("    of which the geometry (the same frames 64 pixels high): %6.2f ms/frame\n", geometryMs);
  std::printf("  finding the triangles no frame shows (before the first frame): %.3f s (%.2f ms/frame)%s\n", cullSeconds,
              ms(cullSeconds, frames), o.allTriangles ? " (--all-triangles: all drawn)" : "");
  std::printf("    of which readback's host copy:               %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / copyMs, copyMs);
  std::printf("  render to Y'CbCr planes (the MP4 path: converted on the device): %.1f fps  (%.2f ms/frame)\n", 1000.0 / planesMs, planesMs);
  std::printf("  colour conversion alone (swscale to yuv420p):  %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / convertMs, convertMs);
  std::printf("  x264 alone (converted frames, no mux):         %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / x264Ms, x264Ms);
  std::printf("  encode and mux (swscale + x264 + AAC + MP4):   %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / encodeMs, encodeMs);
  std::printf("  EXR write (half RGBA, zip, OpenImageIO):       %7.1f fps  (%6.2f ms/frame)\n", exrFrames / exrSeconds, ms(exrSeconds, exrFrames));
  if (!o.reference.empty()) {
    std::printf("  review compose (actor decode + scale, burn-ins): %5.1f fps  (%6.2f ms/frame, %ux%u)\n", frames / composeSeconds,
                ms(composeSeconds, frames), reviewWidth, reviewHeight);
    std::printf("  review encode, H.264 / ProRes 422:             %7.1f / %.1f fps\n", frames / reviewEncodeSeconds, frames / proresSeconds);
    std::printf("  actor track (decode, detect, landmarks, pose): %7.1f fps  (%6.2f ms/frame at %ux%u, %u detections in %zu frames)\n",
                double(track.frames.size()) / trackSeconds, ms(trackSeconds, uint32_t(track.frames.size())), track.width, track.height,
                track.detections, track.frames.size());
  }
  std::printf("  end to end (decode ... MP4, frames in flight): %7.1f fps  (%6.2f ms/frame; %.2f s wall, %.2fx real time)\n",
              1000.0 / e2eMs, e2eMs, e2e.wallSeconds, audio.seconds() / e2e.wallSeconds);
  std::printf("  end to end / (render + x264 alone): %.2f;  end to end / x264 alone: %.1f\n", e2eMs / (renderMs + x264Ms), e2eMs / x264Ms);
  std::printf("  prosody render in its own process: %.2f s (%.2fx real time), peak memory %.0f MiB\n", process.seconds,
              audio.seconds() / process.seconds, process.peakRssMiB);
  std::printf("  fixed cost (prosody render of a 0.5 s line at 64x64): %.2f s, peak memory %.0f MiB\n", fixed.seconds, fixed.peakRssMiB);
  std::printf("  bound by: %s\n", bound.c_str());
  std::printf("  peak memory of this bench (RSS): %.0f MiB\n", peakRssMiB());
  return 0;
}

Subcommand addBenchCommand(CLI::App& app) {
  auto s = std::make_shared<WithFps<BenchOptions>>(WithFps<BenchOptions>{{}, "30"});
  BenchOptions& bench = s->options;
  CLI::App* benchCmd = app.add_subcommand("bench", "measure render, encode and end-to-end speed on this machine");
  benchCmd->add_option("--seconds", bench.seconds, "line length")->check(CLI::Range(0.1, 3600.0))->capture_default_str();
  benchCmd->add_option("--width", bench.width)->check(CLI::Range(1u, 8192u))->capture_default_str();
  benchCmd->add_option("--height", bench.height)->check(CLI::Range(1u, 8192u))->capture_default_str();
  benchCmd->add_option("--fps", s->fps)->capture_default_str();
  benchCmd->add_option("--audio", bench.audio, "use this line instead of a synthetic one");
  benchCmd->add_option("--device", bench.device, "Vulkan device by index or name");
  benchCmd->add_option("--x264-preset", bench.preset)->check(kX264Presets)->capture_default_str();
  benchCmd->add_option("--samples", bench.samples, "MSAA samples, 1 or 4")->check(kSampleCounts)->capture_default_str();
  benchCmd->add_option("--renderers", bench.renderers, "end to end: devices taking turns on the frames, 1 or 2; 0 picks as prosody render does")
      ->check(CLI::Range(0u, 2u))
      ->capture_default_str();
  benchCmd->add_option("--reference", bench.reference, "also time composing the review against this video, and its H.264 and ProRes encodes");
  benchCmd->add_flag("--aa-quality", bench.aaQuality, "antialiasing quality: 1x and 4x MSAA against a frame rendered at twice the size, PSNR over all and edge pixels");
  benchCmd->add_option("--aa-crops", bench.aaCrops, "with --aa-quality: write the three crops side by side to this PNG");
  benchCmd->add_flag("--json", bench.json, "print the report as JSON (stdout), for machines");
  benchCmd->add_flag("--full-frames", bench.fullFrames, "shade every pixel of every frame, as before the character's rectangle was cropped");
  benchCmd->add_flag("--all-triangles", bench.allTriangles, "draw the triangles no frame shows too, as before they were left out per line");
  benchCmd->add_flag("--features-only", bench.featuresOnly, "time the audio feature analysis (both modes) and stop");
  benchCmd->add_option("--character", bench.character, "glTF/GLB/VRM character to bench (default: the built-in mannequin)");
  benchCmd->add_option("--characters", bench.characters, "a table: the built-in mannequin and these characters, at each of --sizes, each in its own process");
  benchCmd->add_option("--sizes", bench.sizes, "with --characters: image sizes, WIDTHxHEIGHT")->delimiter(',')->capture_default_str();
  return {benchCmd, [s] {
            s->options.fps = parseFrameRate(s->fps).value();
            return runBench(s->options);
          }};
}

}  // namespace prosody::jobs
