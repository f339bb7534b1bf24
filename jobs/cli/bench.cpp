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
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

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

// The processor's model name, as /proc/cpuinfo gives it ("AMD EPYC 7B13"); "unknown CPU" without one.
std::string cpuModel() {
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      const size_t start = line.find_first_not_of(" \t", line.find(':') + 1);
      return start == std::string::npos ? "unknown CPU" : line.substr(start);
    }
  return "unknown CPU";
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
  run.seconds = secondsSince(t0);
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
  // Every file read before the first row is benched: a bad one is refused at once, not after
  // minutes of the rows before it.
  for (const std::string& c : o.characters) {
    requireRegularFile(c, "--characters");
    (void)loadCharacter(std::filesystem::path(c), {}, true);
  }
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
      machine = r["machine"]["device"].get<std::string>() + " (" + r["machine"]["driver"].get<std::string>() + "), " +
                r["machine"]["cpu"].get<std::string>() + ", " + std::to_string(r["machine"]["cpus"].get<unsigned>()) + " CPUs";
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

namespace {

// What CLI11's checks let through, and what only the bench's own stages refuse, before anything runs.
void checkBenchOptions(const BenchOptions& o) {
  // An empty value ("--samples ''") keeps the default's type but not its value.
  if (o.samples != 1 && o.samples != 4) throw Error(Exit::Usage, "--samples: expected 1 or 4");
  if (!(o.seconds >= 0.1 && o.seconds <= 3600.0)) throw Error(Exit::Usage, "--seconds: expected 0.1..3600");
  // The encode stages and prosody render's MP4 are H.264 (yuv420p): an odd size failed inside x264 with 70.
  if (!o.aaQuality && !o.featuresOnly && (o.width % 2 || o.height % 2))
    throw Error(Exit::Usage, "--width " + std::to_string(o.width) + " --height " + std::to_string(o.height) +
                                 ": the bench encodes H.264 (yuv420p), which needs an even width and height");
  if (!isX264Preset(o.preset)) throw Error(Exit::Usage, "--x264-preset " + o.preset + ": expected one of x264's presets (ultrafast .. placebo)");
  if (!o.character.empty()) requireRegularFile(o.character, "character file");  // before a minute of stages, not after
}

// The median of five runs of `stage`, in seconds.
template <class Stage>
double medianOfFive(Stage&& stage) {
  std::vector<double> runs;
  for (int r = 0; r < 5; ++r) {
    const Clock::time_point t0 = Clock::now();
    stage();
    runs.push_back(secondsSince(t0));
  }
  std::sort(runs.begin(), runs.end());
  return runs[2];
}

// The audio path before any frame: feature analysis in both modes, and lip sync from the audio
// (speech analysis in 10 ms frames, LPC formants, the viseme track).
void timeAudioPath(const BenchOptions& o, const DecodedAudio& audio, nlohmann::json& report) {
  const uint32_t frames = audio::frameCountFor(audio.mono.size(), audio.sampleRate, o.fps);
  for (audio::AnalysisMode mode : {audio::AnalysisMode::Robust, audio::AnalysisMode::Faithful}) {
    audio::FeatureSettings fs;
    fs.mode = mode;
    fs.fps = o.fps;
    const double t = medianOfFive([&] { (void)audio::analyzeFeatures(audio.mono, audio.sampleRate, frames, fs); });
    report["features"][std::string(audio::modeName(mode))] = {{"seconds", round3(t)}, {"shareOfDuration", round3(t / audio.seconds())}};
    if (!o.json)
      std::printf("  features (%s) for %.1f s of audio at %.0f fps: %.3f s, %.3f%% of the duration\n",
                  std::string(audio::modeName(mode)).c_str(), audio.seconds(), o.fps, t, 100.0 * t / audio.seconds());
  }
  const double t = medianOfFive([&] { (void)anim::lipSyncFromAudio(audio::analyzeSpeech(audio.mono, audio.sampleRate), o.fps, frames); });
  report["lipSyncFromAudio"] = {{"seconds", round3(t)}, {"shareOfDuration", round3(t / audio.seconds())}};
  if (!o.json)
    std::printf("  lip sync (audio) for %.1f s of audio: %.3f s, %.3f%% of the duration\n", audio.seconds(), t, 100.0 * t / audio.seconds());
}

// One line on one character, planned as prosody render plans it: what every stage renders.
struct BenchScene {
  const Character& character;
  const anim::Performance& perf;
  render::Camera camera;
  render::Stage stage;
  std::vector<std::vector<uint32_t>> shown;  // per primitive, the triangles some frame shows; empty: all
  uint32_t frames = 0;
  double cullSeconds = 0.0;  // finding them, before the first frame
};

// The character's size and what its frames drive.
struct CharacterFigures {
  size_t vertices = 0, triangles = 0, drawn = 0, morphTargets = 0;
  double activeMean = 0.0;  // morph channels with a non-zero weight a frame
  size_t activeMax = 0;
};

CharacterFigures countGeometry(const BenchScene& scene) {
  CharacterFigures c;
  for (size_t p = 0; p < scene.character.primitives.size(); ++p) {
    const Primitive& prim = scene.character.primitives[p];
    c.vertices += prim.positions.size();
    c.triangles += prim.indices.size() / 3;
    c.drawn += (scene.shown.empty() ? prim.indices.size() : scene.shown[p].size()) / 3;
    c.morphTargets += prim.morphCount;
  }
  return c;
}

// Stage 1, render only (animate, GPU skinning, raster, readback), keeping 30 frames for the
// encode stages; it also counts the morph channels each frame drives.
struct RenderFigures {
  double seconds = 0.0;
  double shadedShare = 0.0;  // of all the frames' pixels, those inside the rectangles drawn
  std::vector<std::vector<std::byte>> kept;
};
RenderFigures timeRender(const BenchScene& scene, render::Renderer& renderer, CharacterInstance& instance, CharacterFigures& figures) {
  const Character& character = scene.character;
  std::vector<uint8_t> channelUsed(character.morphChannels.size(), 0);  // a channel some target has
  for (const Primitive& prim : character.primitives)
    for (int32_t ch : prim.morphChannels) channelUsed[size_t(ch)] = 1;
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  std::vector<std::byte> pixels(renderer.frameBytes());
  anim::Performance::Scratch scratch;
  RenderFigures r;
  double shadedPixels = 0.0, activeSum = 0.0;
  const Clock::time_point t0 = Clock::now();
  for (uint32_t f = 0; f < scene.frames; ++f) {
    scene.perf.evaluate(f, local, weights, scratch);
    renderer.render(scene.camera, scene.stage, instance.pose(local, weights), pixels);
    shadedPixels += double(renderer.lastShaded().area());
    if (r.kept.size() < 30) r.kept.push_back(pixels);
    size_t active = 0;
    for (size_t c = 0; c < weights.size(); ++c) active += channelUsed[c] && weights[c] != 0.0f;
    activeSum += double(active);
    figures.activeMax = std::max(figures.activeMax, active);
  }
  r.seconds = secondsSince(t0);
  const render::RendererOptions& ro = renderer.options();
  r.shadedShare = shadedPixels / (double(scene.frames) * ro.width * ro.height);
  figures.activeMean = activeSum / std::max<uint32_t>(scene.frames, 1);
  return r;
}

// The same frames through a renderer of other options: 64 pixels high (what the vertices and
// triangles cost with next to no pixels), or to the encoder's Y'CbCr planes as prosody render does
// for an MP4 (the conversion on the device, the planes read back instead of RGBA).
double timeFramesWith(const BenchScene& scene, const render::RendererOptions& options) {
  render::Renderer renderer(options);
  CharacterInstance instance(scene.character, renderer);
  instance.showTriangles(scene.shown);
  std::vector<anim::Transform> local(scene.character.skeleton.size());
  std::vector<float> weights(scene.character.morphChannels.size());
  anim::Performance::Scratch scratch;
  std::vector<std::byte> out(options.yuvPlanes ? renderer.planeLayout().bytes : renderer.frameBytes());
  const Clock::time_point t0 = Clock::now();
  for (uint32_t f = 0; f < scene.frames; ++f) {
    scene.perf.evaluate(f, local, weights, scratch);
    if (options.yuvPlanes) {
      renderer.submit(scene.camera, scene.stage, instance.pose(local, weights));
      renderer.collect({}, out);
    } else {
      renderer.render(scene.camera, scene.stage, instance.pose(local, weights), out);
    }
  }
  return secondsSince(t0);
}

// Stage 1c, readback's host side: the copy out of the mapped buffer every frame makes.
double timeHostCopy(const std::vector<std::vector<std::byte>>& kept, uint32_t frames) {
  std::vector<std::byte> to(kept.front().size());
  const Clock::time_point t0 = Clock::now();
  for (uint32_t f = 0; f < frames; ++f) std::memcpy(to.data(), kept[f % kept.size()].data(), to.size());
  return secondsSince(t0);
}

// Stage 2: colour conversion alone (swscale, RGBA -> BT.709 yuv420p), x264 alone on frames converted
// beforehand, packets dropped (the writer's own encoder, jobs/media/video_encoder.h), then the whole
// MP4 writer: swscale + x264 + AAC + mux.
struct EncodeFigures {
  double convertSeconds = 0.0, x264Seconds = 0.0, encodeSeconds = 0.0;
};
EncodeFigures timeEncode(const BenchOptions& o, const std::vector<std::vector<std::byte>>& kept, uint32_t frames, const DecodedAudio& audio,
                         const std::filesystem::path& dir) {
  EncodeFigures e;
  const VideoSettings vs{o.width, o.height, o.fps, o.preset, 18};
  VideoEncoder converter(vs, "bench", true);
  std::vector<av::FramePtr> converted;
  Clock::time_point t0 = Clock::now();
  for (uint32_t f = 0; f < frames; ++f) {
    const AVFrame* picture = converter.convert(kept[f % kept.size()], f);
    if (converted.size() < kept.size()) converted.emplace_back(av_frame_clone(picture));
  }
  e.convertSeconds = secondsSince(t0);
  VideoEncoder x264(vs, "bench", true);
  size_t bytes = 0;
  auto drop = [&](AVPacket* p) { bytes += size_t(p->size); };
  av::FramePtr picture(av_frame_alloc());
  t0 = Clock::now();
  for (uint32_t f = 0; f < frames; ++f) {
    av_frame_unref(picture.get());
    av::check(av_frame_ref(picture.get(), converted[f % converted.size()].get()), "av_frame_ref", "bench", Exit::Software);
    picture->pts = f;
    x264.encode(picture.get(), drop);
  }
  x264.encode(nullptr, drop);
  e.x264Seconds = secondsSince(t0);
  if (bytes == 0) throw Error(Exit::Software, "bench: x264 wrote nothing");
  t0 = Clock::now();
  auto sink = openMp4(dir / "encode.mp4", vs, audio);
  for (uint32_t f = 0; f < frames; ++f) sink->write(f, kept[f % kept.size()]);
  sink->finish();
  e.encodeSeconds = secondsSince(t0);
  return e;
}

// Stage 3, EXR writes: half-float linear frames from a renderer of their own, 30 distinct frames;
// only the writes are timed.
double timeExrWrites(const BenchScene& scene, render::RendererOptions options, uint32_t exrFrames, const std::filesystem::path& dir) {
  options.format = render::PixelFormat::LinearHalf;
  render::Renderer linear(options);
  CharacterInstance instance(scene.character, linear);
  std::vector<anim::Transform> local(scene.character.skeleton.size());
  std::vector<float> weights(scene.character.morphChannels.size());
  anim::Performance::Scratch scratch;
  std::vector<std::byte> half(linear.frameBytes());
  auto sink = openSequence(OutputTarget{OutputKind::Exr, dir / "exr" / "%05d.exr"}, options.width, options.height, exrFrames);
  double seconds = 0.0;
  for (uint32_t f = 0; f < exrFrames; ++f) {
    scene.perf.evaluate(f, local, weights, scratch);
    linear.render(scene.camera, scene.stage, instance.pose(local, weights), half);
    const Clock::time_point t0 = Clock::now();
    sink->write(f, half);
    seconds += secondsSince(t0);
  }
  sink->finish();
  return seconds;
}

// Stage 3b, with a reference: the review composition (actor decode and scale, copy, burn-ins,
// strip), H.264 and ProRes encodes of the composed frames, and the actor's track alone.
struct ReviewFigures {
  double composeSeconds = 0.0, h264Seconds = 0.0, proresSeconds = 0.0, trackSeconds = 0.0;
  uint32_t width = 0, height = 0;
  ActorTrack track;
};
ReviewFigures timeReview(const BenchOptions& o, const BenchScene& scene, const LinePlan& plan, const std::vector<std::vector<std::byte>>& kept,
                         const DecodedAudio& audio, const std::filesystem::path& dir) {
  ReviewFigures r;
  const uint32_t frames = scene.frames;
  Review review(ReviewRequest{o.reference, false, {}, "bench", false, midnight(frameRateOf(o.fps))}, o.width, o.height, o.fps);
  review.begin(*plan.performance, plan.features, scene.character, frames, audio.seconds());  // tracks the actor, loading the landmark model once
  Clock::time_point t0 = Clock::now();
  r.track = trackActor(o.reference);  // at the footage's own rate and size (at most 640 wide)
  r.trackSeconds = secondsSince(t0);
  r.width = review.width();
  r.height = review.height();
  std::vector<std::vector<std::byte>> composed;
  t0 = Clock::now();
  for (uint32_t f = 0; f < frames; ++f) {
    const std::span<const std::byte> out = review.compose(f, kept[f % kept.size()]);
    if (composed.size() < 30) composed.emplace_back(out.begin(), out.end());
  }
  r.composeSeconds = secondsSince(t0);
  for (bool prores : {false, true}) {
    t0 = Clock::now();
    auto sink = openMp4(dir / (prores ? "review.mov" : "review.mp4"), VideoSettings{r.width, r.height, o.fps, o.preset, 18, prores}, audio);
    for (uint32_t f = 0; f < frames; ++f) sink->write(f, composed[f % composed.size()]);
    sink->finish();
    (prores ? r.proresSeconds : r.h264Seconds) = secondsSince(t0);
  }
  return r;
}

// Stage 4, end to end as `prosody render` runs it, in this process.
RenderResult timeEndToEnd(const BenchOptions& o, const std::string& audioPath, const std::filesystem::path& dir) {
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
  if (!o.character.empty()) req.character = o.character;
  return renderLine(req);
}

// Every stage's time, per frame in milliseconds, and what bounds the run.
struct BenchFigures {
  double seconds = 0.0;  // of audio
  uint32_t frames = 0, exrFrames = 0;
  CharacterFigures character;
  RenderFigures render;
  double geometrySeconds = 0.0, planesSeconds = 0.0, copySeconds = 0.0, exrSeconds = 0.0, cullSeconds = 0.0;
  EncodeFigures encode;
  std::optional<ReviewFigures> review;
  RenderResult endToEnd;
  ChildRun process, fixed;
  double ms(double s, uint32_t n) const { return 1000.0 * s / std::max<uint32_t>(n, 1); }
  double renderMs() const { return ms(render.seconds, frames); }
  double geometryMs() const { return ms(geometrySeconds, frames); }
  double x264Ms() const { return ms(encode.x264Seconds, frames); }
  double encodeMs() const { return ms(encode.encodeSeconds, frames); }
  double e2eMs() const { return ms(endToEnd.wallSeconds, frames); }
  // Which part of the render: the geometry (what a frame 64 pixels high costs) or the pixels (the rest).
  bool byGeometry() const { return geometryMs() >= renderMs() - geometryMs(); }
  // Render and encode overlap (frames in flight), so the slower of the two bounds a line when each
  // has cores to itself; on lavapipe they share the same cores, and the sum is the honest limit.
  std::string bound(const render::DeviceInfo& device) const {
    const std::string part = byGeometry() ? "geometry: vertices and triangles" : "pixels: raster and shading";
    if (renderMs() < encodeMs()) return "encode (x264)";
    return device.type != "cpu" ? "render (" + part + ")" : "render (" + part + "; lavapipe on the same cores as the encoder)";
  }
};

void addReport(const BenchOptions& o, const BenchFigures& b, const render::DeviceInfo& device, const std::string& characterName,
               const Character& character, nlohmann::json& report) {
  const CharacterFigures& c = b.character;
  report["machine"] = {{"device", device.name},
                       {"deviceType", device.type},
                       {"driver", device.driver},
                       {"cpu", cpuModel()},
                       {"cpus", std::thread::hardware_concurrency()}};
  report["settings"] = {{"width", o.width}, {"height", o.height}, {"fps", o.fps}, {"frames", b.frames}, {"msaa", o.samples},
                        {"x264Preset", o.preset}, {"x264Threads", kX264Threads}, {"endToEndRenderers", b.endToEnd.renderers}, {"fullFrames", o.fullFrames},
                        {"allTriangles", o.allTriangles}, {"character", characterName}};
  report["character"] = {{"name", characterName}, {"vertices", c.vertices}, {"triangles", c.triangles}, {"trianglesDrawn", c.drawn},
                         {"primitives", character.primitives.size()}, {"textures", character.textures.size()}, {"morphTargets", c.morphTargets},
                         {"morphChannels", character.morphChannels.size()},
                         {"morphChannelsActive", {{"mean", round3(c.activeMean)}, {"max", c.activeMax}}}};
  report["msPerFrame"] = {{"render", round3(b.renderMs())},
                          {"render64High", round3(b.geometryMs())},
                          {"renderToPlanes", round3(b.ms(b.planesSeconds, b.frames))},
                          {"readbackHostCopy", round3(b.ms(b.copySeconds, b.frames))},
                          {"colourConversion", round3(b.ms(b.encode.convertSeconds, b.frames))},
                          {"x264Alone", round3(b.x264Ms())},
                          {"encodeAndMux", round3(b.encodeMs())},
                          {"exrWrite", round3(b.ms(b.exrSeconds, b.exrFrames))},
                          {"endToEnd", round3(b.e2eMs())}};
  report["shadedShare"] = round3(b.render.shadedShare);
  report["hiddenTriangles"] = {{"seconds", round3(b.cullSeconds)}, {"msPerFrame", round3(b.ms(b.cullSeconds, b.frames))}};
  report["endToEnd"] = {{"wallSeconds", round3(b.endToEnd.wallSeconds)}, {"fps", round3(b.frames / b.endToEnd.wallSeconds)},
                        {"realTimeFactor", round3(b.seconds / b.endToEnd.wallSeconds)}};
  report["ratios"] = {{"endToEndOverRenderPlusX264", round3(b.e2eMs() / (b.renderMs() + b.x264Ms()))}, {"endToEndOverX264", round3(b.e2eMs() / b.x264Ms())}};
  report["bound"] = b.bound(device);
  report["boundBy"] = b.renderMs() >= b.encodeMs() ? std::string(b.byGeometry() ? "render (geometry)" : "render (pixels)") : "encode";
  report["peakRssMiB"] = round3(peakRssMiB());
  report["process"] = {{"wallSeconds", round3(b.process.seconds)}, {"realTimeFactor", round3(b.seconds / b.process.seconds)},
                       {"peakRssMiB", round3(b.process.peakRssMiB)}};
  report["fixedCost"] = {{"lineSeconds", 0.5}, {"width", 64}, {"height", 64}, {"wallSeconds", round3(b.fixed.seconds)},
                         {"peakRssMiB", round3(b.fixed.peakRssMiB)}};
  if (const std::optional<ReviewFigures>& r = b.review) {
    const ActorTrack& t = r->track;
    report["review"] = {{"width", r->width}, {"height", r->height}, {"composeMsPerFrame", round3(b.ms(r->composeSeconds, b.frames))},
                        {"h264Fps", round3(b.frames / r->h264Seconds)}, {"proresFps", round3(b.frames / r->proresSeconds)},
                        {"actorTrack", {{"width", t.width}, {"height", t.height}, {"frames", t.frames.size()}, {"detections", t.detections},
                                        {"msPerFrame", round3(b.ms(r->trackSeconds, uint32_t(t.frames.size())))}}}};
  }
}

void printBench(const BenchOptions& o, const BenchFigures& b, const render::DeviceInfo& device, const std::string& characterName,
                const Character& character) {
  const CharacterFigures& c = b.character;
  const uint32_t frames = b.frames;
  const double renderMs = b.renderMs(), copyMs = b.ms(b.copySeconds, frames), convertMs = b.ms(b.encode.convertSeconds, frames);
  const double planesMs = b.ms(b.planesSeconds, frames), x264Ms = b.x264Ms(), encodeMs = b.encodeMs(), e2eMs = b.e2eMs();
  std::printf("prosody bench: %.1f s line, %ux%u @ %.0f fps (%u frames), %ux MSAA, %s, x264 %s (%d threads), %u CPUs, device: %s\n",
              b.seconds, o.width, o.height, o.fps, frames, o.samples, characterName.c_str(), o.preset.c_str(), kX264Threads,
              std::thread::hardware_concurrency(), device.name.c_str());
  std::printf("  character: %zu vertices, %zu of %zu triangles drawn (the rest hidden in every frame), %zu textures, %zu morph targets "
              "on %zu channels, %.1f channels driven a frame (at most %zu)\n",
              c.vertices, c.drawn, c.triangles, character.textures.size(), c.morphTargets, character.morphChannels.size(), c.activeMean, c.activeMax);
  std::printf("  render (animate + skin + raster + readback):   %7.1f fps  (%6.2f ms/frame; %.0f%% of the pixels shaded%s)\n",
              1000.0 / renderMs, renderMs, 100.0 * b.render.shadedShare, o.fullFrames ? ", --full-frames" : ": the character's rectangle, the still stage kept");
  std::printf("    of which the geometry (the same frames 64 pixels high): %6.2f ms/frame\n", b.geometryMs());
  std::printf("  finding the triangles no frame shows (before the first frame): %.3f s (%.2f ms/frame)%s\n", b.cullSeconds,
              b.ms(b.cullSeconds, frames), o.allTriangles ? " (--all-triangles: all drawn)" : "");
  std::printf("    of which readback's host copy:               %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / copyMs, copyMs);
  std::printf("  render to Y'CbCr planes (the MP4 path: converted on the device): %.1f fps  (%.2f ms/frame)\n", 1000.0 / planesMs, planesMs);
  std::printf("  colour conversion alone (swscale to yuv420p):  %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / convertMs, convertMs);
  std::printf("  x264 alone (converted frames, no mux):         %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / x264Ms, x264Ms);
  std::printf("  encode and mux (swscale + x264 + AAC + MP4):   %7.1f fps  (%6.2f ms/frame)\n", 1000.0 / encodeMs, encodeMs);
  std::printf("  EXR write (half RGBA, zip, OpenImageIO):       %7.1f fps  (%6.2f ms/frame)\n", b.exrFrames / b.exrSeconds,
              b.ms(b.exrSeconds, b.exrFrames));
  if (const std::optional<ReviewFigures>& r = b.review) {
    const ActorTrack& t = r->track;
    std::printf("  review compose (actor decode + scale, burn-ins): %5.1f fps  (%6.2f ms/frame, %ux%u)\n", frames / r->composeSeconds,
                b.ms(r->composeSeconds, frames), r->width, r->height);
    std::printf("  review encode, H.264 / ProRes 422:             %7.1f / %.1f fps\n", frames / r->h264Seconds, frames / r->proresSeconds);
    std::printf("  actor track (decode, detect, landmarks, pose): %7.1f fps  (%6.2f ms/frame at %ux%u, %u detections in %zu frames)\n",
                double(t.frames.size()) / r->trackSeconds, b.ms(r->trackSeconds, uint32_t(t.frames.size())), t.width, t.height, t.detections,
                t.frames.size());
  }
  std::printf("  end to end (decode ... MP4, frames in flight): %7.1f fps  (%6.2f ms/frame; %.2f s wall, %.2fx real time)\n",
              1000.0 / e2eMs, e2eMs, b.endToEnd.wallSeconds, b.seconds / b.endToEnd.wallSeconds);
  std::printf("  end to end / (render + x264 alone): %.2f;  end to end / x264 alone: %.1f\n", e2eMs / (renderMs + x264Ms), e2eMs / x264Ms);
  std::printf("  prosody render in its own process: %.2f s (%.2fx real time), peak memory %.0f MiB\n", b.process.seconds,
              b.seconds / b.process.seconds, b.process.peakRssMiB);
  std::printf("  fixed cost (prosody render of a 0.5 s line at 64x64): %.2f s, peak memory %.0f MiB\n", b.fixed.seconds, b.fixed.peakRssMiB);
  std::printf("  bound by: %s\n", b.bound(device).c_str());
  std::printf("  peak memory of this bench (RSS): %.0f MiB\n", peakRssMiB());
}

// Every stage of the line on its character, as `bench` times them.
BenchFigures timeStages(const BenchOptions& o, const BenchScene& scene, const LinePlan& plan, const DecodedAudio& audio, const std::string& audioPath,
                        render::Renderer& renderer, CharacterInstance& instance, const std::filesystem::path& dir) {
  BenchFigures b;
  b.seconds = audio.seconds();
  b.frames = scene.frames;
  b.cullSeconds = scene.cullSeconds;
  b.character = countGeometry(scene);
  b.render = timeRender(scene, renderer, instance, b.character);
  render::RendererOptions small = renderer.options();  // 1a: 64 pixels high
  small.height = 64;
  small.width = std::max(1u, uint32_t(std::lround(64.0 * o.width / o.height)));
  b.geometrySeconds = timeFramesWith(scene, small);
  render::RendererOptions planes = renderer.options();  // 1b: to the encoder's planes
  planes.yuvPlanes = true;
  b.planesSeconds = timeFramesWith(scene, planes);
  b.copySeconds = timeHostCopy(b.render.kept, scene.frames);
  b.encode = timeEncode(o, b.render.kept, scene.frames, audio, dir);
  b.exrFrames = std::min<uint32_t>(scene.frames, 30);
  b.exrSeconds = timeExrWrites(scene, renderer.options(), b.exrFrames, dir);
  if (!o.reference.empty()) b.review = timeReview(o, scene, plan, b.render.kept, audio, dir);
  b.endToEnd = timeEndToEnd(o, audioPath, dir);
  // 5. As a user runs it: prosody render in a process of its own, the line at this size (wall time
  // from exec to exit, peak memory), and a 0.5 s line at 64x64: the fixed cost a farm of short
  // lines pays per line (libraries, device, character, plan) with next to no frames.
  b.process = renderProcess(o, audioPath, o.width, o.height, dir);
  const std::string shortLine = (dir / "short.wav").string();
  writeWav(shortLine, syntheticLine(0.5, 48000), 48000);
  b.fixed = renderProcess(o, shortLine, 64, 64, dir);
  return b;
}

}  // namespace

int runBench(const BenchOptions& o) {
  if (!o.characters.empty() || o.markdown) return runBenchTable(o);
  checkBenchOptions(o);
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
  timeAudioPath(o, audio, report);
  if (o.featuresOnly) {
    if (o.json) std::printf("%s\n", report.dump(2).c_str());
    return 0;
  }
  const Character character = loadCharacter(o.character.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.character));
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
  // 0. What prosody render does before the first frame: the triangles no frame shows left out.
  const Clock::time_point h0 = Clock::now();
  std::vector<std::vector<uint32_t>> shown = o.allTriangles ? std::vector<std::vector<uint32_t>>() : shownTriangles(character, perf, plan.clock.frameCount);
  const double cullSeconds = secondsSince(h0);
  instance.showTriangles(shown);
  const BenchScene scene{character, perf, camera, stageFor(character, perf.basePose()), std::move(shown), plan.clock.frameCount, cullSeconds};
  const BenchFigures figures = timeStages(o, scene, plan, audio, audioPath, renderer, instance, dir);
  addReport(o, figures, renderer.device(), characterName, character, report);
  if (o.json) std::printf("%s\n", report.dump(2).c_str());
  else printBench(o, figures, renderer.device(), characterName, character);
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
  benchCmd->add_flag("--markdown", bench.markdown, "print the README's table: the built-in mannequin (and --characters) at each of --sizes");
  benchCmd->add_option("--characters", bench.characters, "a table: the built-in mannequin and these characters, at each of --sizes, each in its own process");
  benchCmd->add_option("--sizes", bench.sizes, "with --characters: image sizes, WIDTHxHEIGHT")->delimiter(',')->capture_default_str();
  return {benchCmd, [s] {
            s->options.fps = parseFrameRate(s->fps).value();
            return runBench(s->options);
          }};
}

}  // namespace prosody::jobs
