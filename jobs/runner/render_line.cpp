#include "jobs/runner/render_line.h"
#include "jobs/runner/line_pass.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <future>
#include <thread>

#include "animation/rig.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/base/fnv.h"
#include "jobs/characters/hidden_triangles.h"
#include "jobs/characters/mannequin.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/imaging.h"
#include "jobs/runner/bake.h"
#include "jobs/runner/frame_pipeline.h"
#include "jobs/speech/lipsync_source.h"

namespace prosody::jobs {

using namespace line;

bool isX264Preset(const std::string& name) {
  return std::find(kX264PresetNames.begin(), kX264PresetNames.end(), name) != kX264PresetNames.end();
}

CameraPreset parseCamera(const std::string& name) {
  if (name == "closeup") return CameraPreset::Closeup;
  if (name == "medium") return CameraPreset::Medium;
  if (name == "full") return CameraPreset::Full;
  throw Error(Exit::Usage, "--camera " + name + ": expected closeup, medium or full");
}

struct RenderContext::SharedCharacters {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<const Character>> loaded;  // "" = the built-in mannequin
};

struct RenderContext::Slot {
  render::RendererOptions options;
  uint32_t index = 0;
  std::unique_ptr<render::Renderer> renderer;
  std::map<const Character*, std::unique_ptr<CharacterInstance>> instances;
  std::vector<std::shared_ptr<const Character>> keepAlive;  // the characters the instances point at
};

RenderContext::RenderContext(std::shared_ptr<SharedCharacters> characters) : characters_(std::move(characters)) {}
RenderContext::~RenderContext() = default;
std::shared_ptr<RenderContext::SharedCharacters> RenderContext::makeSharedCharacters() { return std::make_shared<SharedCharacters>(); }

std::shared_ptr<const Character> RenderContext::character(const std::optional<std::filesystem::path>& path, const std::filesystem::path& assetRoot) {
  const std::string key = path ? std::filesystem::absolute(*path).lexically_normal().string() + "\n" + assetRoot.string() : std::string();
  {
    std::lock_guard lock(characters_->mutex);
    if (auto it = characters_->loaded.find(key); it != characters_->loaded.end()) return it->second;
  }
  // Loaded outside the lock so workers import different characters at once; a bad file throws here
  // each time it is asked for and is never cached.
  // A bake's import is on the way to its first frame (its renderers start when a line needs them):
  // the import cache takes a quarter second off a farm task's first line on VALID.
  auto loaded = std::make_shared<const Character>(loadCharacter(path, assetRoot, true));
  std::lock_guard lock(characters_->mutex);
  return characters_->loaded.emplace(key, std::move(loaded)).first->second;
}

std::pair<render::Renderer*, CharacterInstance*> RenderContext::renderer(const render::RendererOptions& o, const Character& c,
                                                                         uint32_t index) {
  Slot* slot = nullptr;
  for (auto& s : slots_) {
    const render::RendererOptions& k = s->options;
    if (k.width == o.width && k.height == o.height && k.format == o.format && k.samples == o.samples && k.device == o.device &&
        k.validation == o.validation && k.cropToCharacter == o.cropToCharacter && k.yuvPlanes == o.yuvPlanes && s->index == index)
      slot = s.get();
  }
  if (!slot) {
    auto fresh = std::make_unique<Slot>();
    fresh->options = o;
    fresh->index = index;
    fresh->renderer = std::make_unique<render::Renderer>(o);
    ++created_;
    slots_.push_back(std::move(fresh));
    slot = slots_.back().get();
  }
  auto& instance = slot->instances[&c];
  if (!instance) {
    instance = std::make_unique<CharacterInstance>(c, *slot->renderer);
    std::lock_guard lock(characters_->mutex);
    for (const auto& [key, loaded] : characters_->loaded)
      if (loaded.get() == &c) slot->keepAlive.push_back(loaded);
  }
  return {slot->renderer.get(), instance.get()};
}

Character loadCharacter(const std::optional<std::filesystem::path>& path, const std::filesystem::path& assetRoot, bool useCache) {
  if (path) return importCharacter(*path, assetRoot, useCache);
  return importCharacterFromMemory(mannequinGlb(), "built-in mannequin");
}

PerformanceChecks checkPerformance(const anim::Performance& p, double fps) {
  PerformanceChecks c;
  std::vector<double> gestures;
  for (const anim::PerformanceEvent& e : p.events()) {
    ++c.counts[e.kind];
    if (e.kind == "gesture") gestures.push_back(e.start);
    if (e.kind == "pause" && e.end - e.start > 0.3 + 1e-9 && p.frameCount() > 0) {
      ++c.pauses;
      const auto at = static_cast<uint32_t>(std::lround(std::min(e.start + 1.0, e.end) * fps));
      const double off = p.headOffsetDegrees(std::min(at, p.frameCount() - 1));
      c.worstPauseDegrees = std::max(c.worstPauseDegrees, off);
      c.pausesNeutral += off <= 1.0;
    }
  }
  for (double start : gestures) {
    int n = 0;
    for (double t : gestures) n += t >= start && t < start + 10.0;
    c.maxGesturesIn10s = std::max(c.maxGesturesIn10s, n);
  }
  return c;
}

LinePlan planLine(const Character& character, const DecodedAudio& audio, const PlanOptions& o) {
  LinePlan plan;
  plan.clock = audio::FrameClock{double(audio.sampleRate), o.fps, audio::frameCountFor(audio.mono.size(), audio.sampleRate, o.fps)};
  audio::FeatureSettings featureSettings;
  featureSettings.mode = o.analysis;
  featureSettings.fps = o.fps;
  // Speech frames and voice activity, for the features and the lip sync alike.
  const audio::SpeechAnalysis speech = audio::analyzeSpeech(audio.mono, audio.sampleRate);
  if (o.analysis == audio::AnalysisMode::Faithful && audio.pcm16Mono) {
    DecodedAudio webAudio = audio;  // the browser's 16-bit mapping, for the faithful features only
    toWebAudioPcm16(webAudio);
    plan.features = audio::analyzeFeatures(webAudio.mono, audio.sampleRate, plan.clock.frameCount, featureSettings, &speech);
  } else {
    plan.features = audio::analyzeFeatures(audio.mono, audio.sampleRate, plan.clock.frameCount, featureSettings, &speech);
  }
  anim::PerformanceContext context;
  context.fps = o.fps;
  context.seed = o.seed;
  context.gazeTarget = o.gazeTarget;
  context.backchannelNods = o.backchannelNods;
  context.gazeAversions = o.gazeAversions;
  const anim::HumanoidRig rig = humanoidRig(character, o.boneMap);
  context.facing = characterFacing(character, rig);
  context.basePose = basePoseFor(character, rig, o.basePose).local;

  // Lip sync: phones of the transcript where one is given and aligns, else the audio's own cues. The
  // faithful mode's mouth follows any sound, as its features do.
  LipSyncChoice lipSync;
  lipSync.transcript = o.transcript;
  if (o.transcriptTrusted) lipSync.minAlignment = 0.0;
  lipSync.settings.voiceActivity = o.analysis == audio::AnalysisMode::Robust;
  LipSyncSource mouth = chooseLipSync(audio.mono, audio.sampleRate, speech, o.fps, plan.clock.frameCount, lipSync);
  if (mouth.alignment) plan.alignment = mouth.alignment->judged;
  plan.transcriptUsed = mouth.transcriptUsed;
  plan.warnings = std::move(mouth.warnings);  // the first the plan has
  anim::FaceMap face;
  try {
    face = anim::resolveFaceMap(character.morphChannels, character.expressions, o.visemeMap, rig.has(anim::Bone::Jaw), character.skeleton.names);
    face.lookRangeDegrees = character.lookRangeDegrees;
  } catch (const std::invalid_argument& e) {
    throw Error(Exit::DataErr, character.source + ": " + e.what());
  }
  plan.performance = std::make_unique<anim::Performance>(character.skeleton, rig, std::move(face), character.morphChannels.size(),
                                                         plan.features, std::move(mouth.visemes), o.params, context);
  return plan;
}

namespace line {

// The line's name in files and burn-ins: its job id, or the audio's (or reference's) stem.
std::string lineName(const RenderRequest& req) {
  return req.label.empty() ? (req.audio.empty() ? req.reference : req.audio).stem().string() : req.label;
}

namespace {
// A pass whose every output is an H.264 MP4 of the render alone (no review to compose, no frame
// hashes of the RGBA) takes the frames as the renderer's Y'CbCr planes: no colour conversion on the
// host, and 1.5 bytes a pixel instead of 4 from the renderer to the encoder.
bool planesPass(const RenderRequest& req, const LineOutputs& outputs, size_t pass) {
  if (pass != 0 || outputs.passes[0].empty() || !req.reference.empty() || std::getenv("PROSODY_FRAME_HASHES")) return false;
  return std::all_of(outputs.passes[0].begin(), outputs.passes[0].end(), [](const OutputTarget& t) { return t.kind == OutputKind::Mp4; });
}

}  // namespace

render::RendererOptions passOptions(const RenderRequest& req, const LineOutputs& outputs, size_t pass) {
  render::RendererOptions options;
  options.width = req.width;
  options.height = req.height;
  options.format = pass == 1 ? render::PixelFormat::LinearHalf : render::PixelFormat::Srgb8;
  options.samples = req.samples;
  options.device = req.device;
  options.validation = req.validation;
  options.cropToCharacter = !req.fullFrames;
  options.yuvPlanes = planesPass(req, outputs, pass);
  return options;
}

// Two renderers take turns on a line's frames where that is faster: on a CPU device (lavapipe's
// queue thread waits for its rasterisers inside each frame, most likely at the pipeline barriers,
// so one device does not set up a frame while it rasterises the last, even with frames in flight;
// two devices do, each on its own threads) and a line long enough to repay the second device's
// start. The pixels are the same whichever renders a frame.
bool wantsTwoRenderers(const RenderRequest& req, uint32_t frames) {
  if (req.renderers != 0) return req.renderers >= 2;
  return frames >= kTwoRenderersFrames && std::thread::hardware_concurrency() >= 2;
}
bool takesTurns(uint32_t renderers, const render::Renderer& first) { return renderers >= 2 || first.device().type == "cpu"; }

}  // namespace line

// A line's render, in stages: check the request (nothing decoded yet), start the device, plan the
// line (decode, analyse, align, perform: pure data), then per pass of a pixel format its frames
// (pose, render, compose, write) through the frame ring. Each stage hands the next what it made.
namespace {

// Every file the request writes names a different path: "--events x.mp4 --out x.mp4" wrote the
// event log inside the video and exited 0. Paths are compared after resolving "." and links.
void checkDistinctOutputs(const RenderRequest& req, const LineOutputs& out) {
  std::vector<std::pair<std::string, std::filesystem::path>> files;
  for (const OutputTarget& t : out.targets) {
    files.emplace_back("--out " + t.path.string(), t.path);
    if (t.kind == OutputKind::Exr || t.kind == OutputKind::Png) files.emplace_back("--out " + t.path.string() + "'s sound", sidecarWavPath(t));
  }
  if (!req.events.empty()) files.emplace_back("--events " + req.events, req.events);
  if (!req.reviewSheet.empty()) files.emplace_back("--review-sheet " + req.reviewSheet, req.reviewSheet);
  if (!req.thumbnail.empty()) files.emplace_back("the thumbnail " + req.thumbnail.string(), req.thumbnail);
  std::error_code ec;
  for (auto& [name, path] : files) path = std::filesystem::weakly_canonical(std::filesystem::absolute(path, ec), ec);
  for (size_t i = 0; i < files.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (files[i].second == files[j].second)
        throw Error(Exit::Usage, files[i].first + ": the same file as " + files[j].first + "; give each output its own path");
}

// Everything a request can get wrong that needs no file opened: Error(Usage).
LineOutputs checkRequest(const RenderRequest& req) {
  if (req.width == 0 || req.height == 0 || req.width > 8192 || req.height > 8192)
    throw Error(Exit::Usage, "--width/--height: expected 1..8192 pixels");
  if (!(req.fps >= 1.0 && req.fps <= 240.0)) throw Error(Exit::Usage, "--fps: expected 1..240 frames per second");
  if (req.samples != 1 && req.samples != 4) throw Error(Exit::Usage, "--samples: expected 1 or 4");
  if (!isX264Preset(req.x264Preset))
    throw Error(Exit::Usage, "--x264-preset " + req.x264Preset + ": expected one of x264's presets (ultrafast .. placebo)");
  if (req.outputs.empty()) throw Error(Exit::Usage, "--out: no output given");
  LineOutputs out;
  for (const std::string& o : req.outputs) out.targets.push_back(parseOutput(o));
  out.start = req.startTimecode.empty() ? midnight(frameRateOf(req.fps)) : parseTimecode(req.startTimecode, frameRateOf(req.fps));
  if (req.transparent) {
    if (!req.reference.empty()) throw Error(Exit::Usage, "--background none: a review against --reference needs the stage; render the alpha pass separately");
    for (const OutputTarget& t : out.targets)
      if (t.kind == OutputKind::Mp4)
        throw Error(Exit::Usage, "--out " + t.path.string() + ": MP4 (H.264) cannot carry alpha; use .mov (ProRes 4444), an EXR or a PNG sequence");
  }
  // With a reference and no separate audio, the line's audio is the reference's own track.
  if (req.audio.empty() && req.reference.empty()) throw Error(Exit::Usage, "--audio: required (or give --reference with its own audio)");
  if (!req.reviewSheet.empty() && req.reference.empty()) throw Error(Exit::Usage, "--review-sheet: needs --reference, the actor's video");
  for (const OutputTarget& t : out.targets)
    if (t.kind != OutputKind::Glb) out.passes[t.kind == OutputKind::Exr ? 1 : 0].push_back(t);
  checkDistinctOutputs(req, out);
  return out;
}

// The device of the first pass starts and compiles its shaders (about 0.27 s on lavapipe) while
// the audio is decoded and analysed and the character loaded; a bake's context keeps its own.
// second: the renderer that takes turns with it (started once the line's length is known, joining
// at the first frame after it is ready), null where the device is one that does not take turns.
EarlyRenderer startRenderer(const RenderRequest& req, const LineOutputs& outputs, bool second = false) {
  if (req.context || outputs.passes[outputs.firstPass()].empty()) return {};
  // The built-in mannequin's meshes are plain (no texture, no vertex colour): its pipeline is the one to compile.
  return std::async(std::launch::async,
                    [options = passOptions(req, outputs, outputs.firstPass()), plain = !req.character, second, renderers = req.renderers] {
                      auto renderer = std::make_unique<render::Renderer>(options);
                      if (second && !takesTurns(renderers, *renderer)) return std::unique_ptr<render::Renderer>();
                      renderer->prepare(plain);
                      return renderer;
                    });
}

DecodedAudio decodeLineAudio(const RenderRequest& req) {
  try {
    return decodeAudio(req.audio.empty() ? req.reference : req.audio);
  } catch (const Error& e) {
    if (req.audio.empty() && e.code() == Exit::DataErr)
      throw Error(Exit::DataErr, req.reference.string() + ": the reference has no usable audio track (" + e.what() + "); give the line's audio with --audio");
    throw;
  }
}

std::shared_ptr<const Character> lineCharacter(const RenderRequest& req) {
  std::shared_ptr<const Character> character =
      req.context ? req.context->character(req.character, req.assetRoot) : std::make_shared<const Character>(loadCharacter(req.character, req.assetRoot));
  if (character->primitives.empty())
    throw Error(Exit::DataErr, character->source + ": " + kNothingToDraw);
  return character;
}

PlanOptions planOptionsFor(const RenderRequest& req, const render::Camera& camera) {
  PlanOptions o;
  o.fps = req.fps;
  o.seed = req.seed;
  o.analysis = req.analysis;
  o.params = req.params;
  o.boneMap = req.boneMap;
  o.basePose = req.basePose;
  o.transcript = req.transcript;
  o.transcriptTrusted = req.transcriptTrusted;
  o.visemeMap = req.visemeMap;
  o.gazeTarget = req.gazeTarget ? *req.gazeTarget : glm::vec3(glm::inverse(camera.view)[3]);
  return o;
}

// Aligned on the audio, both from 0; the longer of the two sets the length, never cut: the
// character holds its last pose, the actor's last frame holds, the audio is padded with silence.
uint32_t reviewFrameCount(const Review& review, uint32_t frames, DecodedAudio& audio, double fps) {
  frames = std::max(frames, uint32_t(std::ceil(review.referenceSeconds() * fps - 1e-6)));
  const size_t want = size_t(std::ceil(double(frames) / fps * audio.muxRate)) * size_t(audio.muxChannels);
  if (audio.mux.size() < want) audio.mux.resize(want, 0.0f);
  return frames;
}

BakeInfo bakeInfoFor(const RenderRequest& req, const LinePlan& plan, uint32_t frames) {
  BakeInfo bake{(req.audio.empty() ? req.reference : req.audio).filename().string(), req.fps, frames, req.style,
                plan.warnings, plan.alignment, plan.transcriptUsed, req.transcriptTrusted, {}, {}, false};
  for (const audio::FeatureFrame& f : plan.features.frames) {
    bake.speechProbability.push_back(f.speechProbability);
    bake.speech.push_back(f.speech);
  }
  bake.speechGates = plan.features.settings.mode == audio::AnalysisMode::Robust && plan.features.settings.voiceActivity;
  return bake;
}

// What the line is before a frame is drawn: its length, outputs, warnings and the method's checks.
RenderResult describeLine(const RenderRequest& req, const LineOutputs& outputs, const LinePlan& plan, const Review* review,
                          const DecodedAudio& audio, uint32_t frames) {
  RenderResult result;
  result.frames = frames;
  result.audioSeconds = audio.seconds();
  result.outputs = outputs.targets;
  result.warnings = plan.performance->warnings();
  result.checks = checkPerformance(*plan.performance, req.fps);
  result.warnings.insert(result.warnings.end(), plan.warnings.begin(), plan.warnings.end());
  result.warnings.insert(result.warnings.end(), audio.warnings.begin(), audio.warnings.end());
  if (review && std::abs(review->referenceSeconds() - audio.seconds()) > 0.5 / req.fps) {
    char note[200];
    std::snprintf(note, sizeof(note), "reference %.2f s, audio %.2f s: %s to %.2f s", review->referenceSeconds(), audio.seconds(),
                  review->referenceSeconds() > audio.seconds() ? "the render holds its last pose and the audio is padded with silence"
                                                               : "the actor's last frame holds",
                  frames / req.fps);
    result.warnings.push_back(note);
  }
  result.device = "none (baked animation)";
  return result;
}

}  // namespace

RenderResult renderLine(const RenderRequest& req) {
  const Clock::time_point start = Clock::now();
  const LineOutputs outputs = checkRequest(req);
  EarlyRenderer early = startRenderer(req, outputs);
  std::unique_ptr<Review> review;
  if (!req.reference.empty())
    review = std::make_unique<Review>(ReviewRequest{req.reference, req.stacked, req.reviewSheet, lineName(req), req.overlay, outputs.start},
                                      req.width, req.height, req.fps);
  DecodedAudio audio = decodeLineAudio(req);
  const std::shared_ptr<const Character> sharedCharacter = lineCharacter(req);
  const Character& character = *sharedCharacter;

  // The plan: features and performance, all tracks computed up front, so frame i is a pure function of i.
  const render::Camera camera = frameCamera(character, req.camera, float(req.width) / float(req.height), req.cameraTurn);
  const LinePlan plan = planLine(character, audio, planOptionsFor(req, camera));
  const anim::Performance& performance = *plan.performance;
  uint32_t frames = plan.clock.frameCount;
  if (review) {
    frames = reviewFrameCount(*review, frames, audio, req.fps);
    review->begin(performance, plan.features, character, frames, audio.seconds());
  }
  EarlyRenderer second = wantsTwoRenderers(req, frames) ? startRenderer(req, outputs, true) : EarlyRenderer{};
  const BakeInfo bake = bakeInfoFor(req, plan, frames);
  RenderResult result = describeLine(req, outputs, plan, review.get(), audio, frames);
  // The analysis signal has done its work (features, lip sync, alignment are planned): only the
  // mux track goes on, so a long line holds its audio once, not twice.
  std::vector<float>().swap(audio.mono);

  // The frames: the GLBs need none; then one pass per pixel format.
  for (const OutputTarget& t : outputs.targets)
    if (t.kind == OutputKind::Glb) writeAnimatedGlb(t.path, req.character, character, performance, bake);
  if (review && outputs.passes[0].empty()) throw Error(Exit::Usage, "--reference: needs a video or PNG output to compose the review into");
  // The contact shadow under the base pose: a T-posed rig's arms hang, and its shadow with them.
  render::Stage stage = stageFor(character, performance.basePose());
  stage.backdrop = !req.transparent;
  LineFrames line{req, outputs, character, performance, camera, stage, audio, frames, review.get(),
                  frames * uint32_t(!outputs.passes[0].empty() + !outputs.passes[1].empty()), 0, {}};
  if (!req.allTriangles && (!outputs.passes[0].empty() || !outputs.passes[1].empty()))
    line.triangles = shownTriangles(character, performance, frames, &stopFlag());
  for (size_t pass = 0; pass < outputs.passes.size(); ++pass)
    if (!outputs.passes[pass].empty()) renderPass(line, pass, early, second, result);

  if (review) result.review = review->finish();
  if (!req.events.empty()) writeEvents(req.events, performance, req.params, bake, result.review ? &*result.review : nullptr);
  result.wallSeconds = since(start);
  return result;
}

}  // namespace prosody::jobs
