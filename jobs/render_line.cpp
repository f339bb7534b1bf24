#include "jobs/render_line.h"

#include <atomic>
#include <chrono>

#include "animation/rig.h"
#include "jobs/audio_decode.h"
#include "jobs/bake.h"
#include "jobs/error.h"
#include "jobs/mannequin.h"

namespace prosody::jobs {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::atomic<bool> gStop{false};


}  // namespace

void requestStop() { gStop.store(true); }

CameraPreset parseCamera(const std::string& name) {
  if (name == "closeup") return CameraPreset::Closeup;
  if (name == "medium") return CameraPreset::Medium;
  if (name == "full") return CameraPreset::Full;
  throw Error(Exit::Usage, "--camera " + name + ": expected closeup, medium or full");
}

Character loadCharacter(const std::optional<std::filesystem::path>& path) {
  if (path) return importCharacter(*path);
  return importCharacterFromMemory(mannequinGlb(), "built-in mannequin");
}

LinePlan planLine(const Character& character, const DecodedAudio& audio, const PlanOptions& o) {
  LinePlan plan;
  plan.clock = audio::FrameClock{double(audio.sampleRate), o.fps, audio::frameCountFor(audio.mono.size(), audio.sampleRate, o.fps)};
  audio::FeatureSettings featureSettings;
  featureSettings.mode = o.analysis;
  featureSettings.fps = o.fps;
  plan.features = audio::analyzeFeatures(audio.mono, audio.sampleRate, plan.clock.frameCount, featureSettings);
  anim::PerformanceContext context;
  context.fps = o.fps;
  context.seed = o.seed;
  context.gazeTarget = o.gazeTarget;
  const anim::HumanoidRig rig = humanoidRig(character, o.boneMap);
  plan.performance = std::make_unique<anim::Performance>(character.skeleton, rig, anim::FaceChannels::resolve(character.morphChannels),
                                                         character.morphChannels.size(), plan.features, o.params, context);
  return plan;
}

RenderResult renderLine(const RenderRequest& req) {
  const Clock::time_point start = Clock::now();
  if (req.width == 0 || req.height == 0 || req.width > 8192 || req.height > 8192)
    throw Error(Exit::Usage, "--width/--height: expected 1..8192 pixels");
  if (!(req.fps >= 1.0 && req.fps <= 240.0)) throw Error(Exit::Usage, "--fps: expected 1..240 frames per second");
  const OutputTarget target = parseOutput(req.out);

  const DecodedAudio audio = decodeAudio(req.audio);
  const Character character = loadCharacter(req.character);

  // Features and performance: all tracks are computed up front, so frame i is a pure function of i.
  const render::Camera camera = frameCamera(character, req.camera, float(req.width) / float(req.height));
  PlanOptions planOptions;
  planOptions.fps = req.fps;
  planOptions.seed = req.seed;
  planOptions.analysis = req.analysis;
  planOptions.params = req.params;
  planOptions.boneMap = req.boneMap;
  planOptions.gazeTarget = req.gazeTarget ? *req.gazeTarget : glm::vec3(glm::inverse(camera.view)[3]);
  const LinePlan plan = planLine(character, audio, planOptions);
  const audio::FrameClock& clock = plan.clock;
  const anim::Performance& performance = *plan.performance;
  const BakeInfo bake{req.audio.filename().string(), req.fps, clock.frameCount, req.style};
  if (target.kind == OutputKind::Glb) {
    writeAnimatedGlb(target.path, req.character, character, performance, bake);
    if (!req.events.empty()) writeEvents(req.events, performance, req.params, bake);
    RenderResult glb;
    glb.warnings = performance.warnings();
    glb.frames = clock.frameCount;
    glb.audioSeconds = audio.seconds();
    glb.device = "none (baked animation)";
    glb.output = target;
    glb.wallSeconds = since(start);
    return glb;
  }

  render::RendererOptions options;
  options.width = req.width;
  options.height = req.height;
  options.format = target.kind == OutputKind::Exr ? render::PixelFormat::LinearHalf : render::PixelFormat::Srgb8;
  options.samples = req.samples;
  options.device = req.device;
  options.validation = req.validation;
  std::unique_ptr<render::Renderer> renderer;
  try {
    renderer = std::make_unique<render::Renderer>(options);
  } catch (const render::RenderError& e) {
    throw Error(e.deviceLost() ? Exit::TempFail : Exit::Unavailable, std::string("renderer: ") + e.what());
  }
  CharacterInstance instance(character, *renderer);
  const render::Stage stage = stageFor(character);

  std::unique_ptr<FrameSink> sink;
  if (target.kind == OutputKind::Mp4) {
    VideoSettings video{req.width, req.height, req.fps, req.x264Preset, 18};
    sink = openMp4(target.path, video, audio);
  } else {
    sink = openSequence(target, req.width, req.height, clock.frameCount);
  }

  RenderResult result;
  result.frames = clock.frameCount;
  result.audioSeconds = audio.seconds();
  result.device = renderer->device().name;
  result.output = target;
  result.warnings = performance.warnings();
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  std::vector<std::byte> pixels(renderer->frameBytes());
  for (uint32_t f = 0; f < clock.frameCount; ++f) {
    if (gStop.load()) throw Error(Exit::TempFail, target.path.string() + ": interrupted at frame " + std::to_string(f) + "; nothing written");
    performance.evaluate(f, local, weights);
    const Clock::time_point t0 = Clock::now();
    try {
      renderer->render(camera, stage, instance.pose(local, weights), pixels);
    } catch (const render::RenderError& e) {
      throw Error(e.deviceLost() ? Exit::TempFail : Exit::Software, std::string("renderer: ") + e.what());
    }
    const Clock::time_point t1 = Clock::now();
    sink->write(f, pixels);
    result.renderSeconds += std::chrono::duration<double>(t1 - t0).count();
    result.writeSeconds += since(t1);
    if (req.progress) req.progress(f + 1, clock.frameCount);
  }
  const Clock::time_point t2 = Clock::now();
  sink->finish();
  result.writeSeconds += since(t2);
  if (!req.events.empty()) writeEvents(req.events, performance, req.params, bake);
  result.validationMessages = renderer->validationMessages();
  result.wallSeconds = since(start);
  return result;
}

}  // namespace prosody::jobs
