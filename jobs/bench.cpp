// `prosody bench`: render-only, encode-only and end-to-end speed for one line, and peak memory.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/lipsync.h"
#include "jobs/commands.h"
#include "jobs/review.h"
#include "jobs/error.h"
#include "jobs/output.h"
#include "jobs/render_line.h"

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

}  // namespace

int runBench(const BenchOptions& o) {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("prosody-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir, ec);
  struct Cleanup {
    std::filesystem::path p;
    ~Cleanup() { std::error_code e; std::filesystem::remove_all(p, e); }
  } cleanup{dir};

  std::string audioPath = o.audio;
  if (audioPath.empty()) {
    audioPath = (dir / "line.wav").string();
    writeWav(audioPath, syntheticLine(o.seconds, 48000), 48000);
  }
  const DecodedAudio audio = decodeAudio(audioPath, 48000, o.audio.empty() ? o.seconds : 0.0);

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
    std::printf("  lip sync (audio) for %.1f s of audio: %.3f s, %.3f%% of the duration\n", audio.seconds(), runs[2],
                100.0 * runs[2] / audio.seconds());
  }
  if (o.featuresOnly) return 0;
  const Character character = loadCharacter(std::nullopt);
  render::RendererOptions ro;
  ro.width = o.width;
  ro.height = o.height;
  ro.device = o.device;
  ro.samples = o.samples;
  ro.cropToCharacter = !o.fullFrames;
  render::Renderer renderer(ro);
  CharacterInstance instance(character, renderer);
  PlanOptions planOptions;
  planOptions.fps = o.fps;
  const LinePlan plan = planLine(character, audio, planOptions);
  const anim::Performance& perf = *plan.performance;
  const uint32_t frames = plan.clock.frameCount;
  const render::Camera camera = frameCamera(character, CameraPreset::Medium, float(o.width) / float(o.height));
  const render::Stage stage = stageFor(character);

  // 1. Render only (animation + GPU skinning + readback), keeping 30 frames for the encode test.
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  std::vector<std::vector<std::byte>> kept;
  std::vector<std::byte> pixels(renderer.frameBytes());
  double shadedPixels = 0.0;
  const Clock::time_point r0 = Clock::now();
  for (uint32_t f = 0; f < frames; ++f) {
    perf.evaluate(f, local, weights);
    renderer.render(camera, stage, instance.pose(local, weights), pixels);
    shadedPixels += double(renderer.lastShaded().area());
    if (kept.size() < 30) kept.push_back(pixels);
  }
  const double renderSeconds = std::chrono::duration<double>(Clock::now() - r0).count();
  const double shadedShare = shadedPixels / (double(frames) * o.width * o.height);

  // 2. Encode only: the same number of frames through swscale + x264 + AAC + mux.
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
      perf.evaluate(f, local, weights);
      linear.render(camera, stage, linearInstance.pose(local, weights), half);
      const Clock::time_point w0 = Clock::now();
      sink->write(f, half);
      exrSeconds += std::chrono::duration<double>(Clock::now() - w0).count();
    }
    sink->finish();
  }

  // 3b. With a reference: the review composition (actor decode and scale, copy, burn-ins, strip),
  // then H.264 and ProRes encodes of the composed frames.
  double composeSeconds = 0.0, reviewEncodeSeconds = 0.0, proresSeconds = 0.0;
  uint32_t reviewWidth = 0, reviewHeight = 0;
  if (!o.reference.empty()) {
    Review review(ReviewRequest{o.reference, false, {}, "bench"}, o.width, o.height, o.fps);
    review.begin(plan, character, frames, audio.seconds());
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
  const RenderResult e2e = renderLine(req);

  std::printf("prosody bench: %.1f s line, %ux%u @ %.0f fps (%u frames), %ux MSAA, built-in mannequin, x264 %s, device: %s\n",
              audio.seconds(), o.width, o.height, o.fps, frames, o.samples, o.preset.c_str(), renderer.device().name.c_str());
  std::printf("  render only (animate + skin + draw + readback): %7.1f fps  (%.2f ms/frame; %.0f%% of the pixels shaded%s)\n",
              frames / renderSeconds, 1000.0 * renderSeconds / frames, 100.0 * shadedShare,
              o.fullFrames ? ", --full-frames" : ": the character's rectangle, the still stage kept");
  std::printf("  encode only (swscale + x264 + AAC + mux):       %7.1f fps  (%.2f ms/frame)\n", frames / encodeSeconds,
              1000.0 * encodeSeconds / frames);
  std::printf("  EXR write only (half RGBA, zip, OpenImageIO):   %7.1f fps  (%.2f ms/frame)\n", exrFrames / exrSeconds,
              1000.0 * exrSeconds / exrFrames);
  if (!o.reference.empty()) {
    std::printf("  review compose (actor decode + scale, burn-ins): %6.1f fps  (%.2f ms/frame, %ux%u)\n", frames / composeSeconds,
                1000.0 * composeSeconds / frames, reviewWidth, reviewHeight);
    std::printf("  review encode, H.264 / ProRes 422:              %7.1f / %.1f fps\n", frames / reviewEncodeSeconds, frames / proresSeconds);
  }
  std::printf("  end to end (decode ... MP4):                    %7.2f s wall, %.2fx real time (%.2f s of audio)\n",
              e2e.wallSeconds, audio.seconds() / e2e.wallSeconds, audio.seconds());
  std::printf("  peak memory (RSS):                              %7.0f MiB\n", peakRssMiB());
  return 0;
}

}  // namespace prosody::jobs
