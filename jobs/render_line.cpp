#include "jobs/render_line.h"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <future>

#include "animation/rig.h"
#include "jobs/audio_decode.h"
#include "jobs/bake.h"
#include "jobs/error.h"
#include "jobs/fnv.h"
#include "jobs/frame_pipeline.h"
#include "jobs/image_quality.h"
#include "jobs/imaging.h"
#include "jobs/mannequin.h"

namespace prosody::jobs {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::atomic<bool> gStop{false};


}  // namespace

void requestStop() { gStop.store(true); }
bool stopRequested() { return gStop.load(); }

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
  auto loaded = std::make_shared<const Character>(loadCharacter(path, assetRoot));
  std::lock_guard lock(characters_->mutex);
  return characters_->loaded.emplace(key, std::move(loaded)).first->second;
}

std::pair<render::Renderer*, CharacterInstance*> RenderContext::renderer(const render::RendererOptions& o, const Character& c) {
  Slot* slot = nullptr;
  for (auto& s : slots_) {
    const render::RendererOptions& k = s->options;
    if (k.width == o.width && k.height == o.height && k.format == o.format && k.samples == o.samples && k.device == o.device &&
        k.validation == o.validation)
      slot = s.get();
  }
  if (!slot) {
    auto fresh = std::make_unique<Slot>();
    fresh->options = o;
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

Character loadCharacter(const std::optional<std::filesystem::path>& path, const std::filesystem::path& assetRoot) {
  if (path) return importCharacter(*path, assetRoot);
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
  const anim::HumanoidRig rig = humanoidRig(character, o.boneMap);
  context.facing = characterFacing(character, rig);
  context.basePose = basePoseFor(character, rig, o.basePose).local;

  // Lip sync: phones of the transcript where one is given and aligns, else the audio's own cues. The
  // faithful mode's mouth follows any sound, as its features do.
  anim::LipSyncSettings lipSync;
  lipSync.voiceActivity = o.analysis == audio::AnalysisMode::Robust;
  anim::VisemeTrack visemes;
  if (!o.transcript.empty()) {
    try {
      Alignment alignment = alignTranscript(audio.mono, audio.sampleRate, o.transcript);
      plan.alignment = alignment.judged;
      for (const std::string& w : alignment.guessed) plan.warnings.push_back("transcript: \"" + w + "\" is not in the dictionary; spelled by letter rules");
      if (alignment.judged.score >= kAlignmentThreshold) {
        visemes = anim::lipSyncFromPhones(alignment.phones, speech, o.fps, plan.clock.frameCount, lipSync);
        plan.transcriptUsed = true;
      } else {
        plan.warnings.push_back(transcriptMismatch(alignment.judged) + "; lip sync falls back to the audio alone");
      }
    } catch (const Error& e) {
      if (e.code() != Exit::DataErr) throw;
      plan.warnings.push_back(std::string(e.what()) + "; lip sync falls back to the audio alone");
    }
  }
  if (visemes.frames.empty()) visemes = anim::lipSyncFromAudio(speech, o.fps, plan.clock.frameCount, lipSync);
  anim::FaceMap face;
  try {
    face = anim::resolveFaceMap(character.morphChannels, character.expressions, o.visemeMap, rig.has(anim::Bone::Jaw));
    face.lookRangeDegrees = character.lookRangeDegrees;
  } catch (const std::invalid_argument& e) {
    throw Error(Exit::DataErr, character.source + ": " + e.what());
  }
  plan.performance = std::make_unique<anim::Performance>(character.skeleton, rig, std::move(face), character.morphChannels.size(),
                                                         plan.features, std::move(visemes), o.params, context);
  return plan;
}

namespace {
// The line's name in files and burn-ins: its job id, or the audio's (or reference's) stem.
std::string lineName(const RenderRequest& req) {
  return req.label.empty() ? (req.audio.empty() ? req.reference : req.audio).stem().string() : req.label;
}
}  // namespace

RenderResult renderLine(const RenderRequest& req) {
  const Clock::time_point start = Clock::now();
  if (req.width == 0 || req.height == 0 || req.width > 8192 || req.height > 8192)
    throw Error(Exit::Usage, "--width/--height: expected 1..8192 pixels");
  if (!(req.fps >= 1.0 && req.fps <= 240.0)) throw Error(Exit::Usage, "--fps: expected 1..240 frames per second");
  if (req.outputs.empty()) throw Error(Exit::Usage, "--out: no output given");
  std::vector<OutputTarget> targets;
  for (const std::string& out : req.outputs) targets.push_back(parseOutput(out));
  const Timecode startCode = parseTimecode(req.startTimecode.empty() ? "00:00:00:00" : req.startTimecode, frameRateOf(req.fps));
  if (req.transparent) {
    if (!req.reference.empty()) throw Error(Exit::Usage, "--background none: a review against --reference needs the stage; render the alpha pass separately");
    for (const OutputTarget& t : targets)
      if (t.kind == OutputKind::Mp4)
        throw Error(Exit::Usage, "--out " + t.path.string() + ": MP4 (H.264) cannot carry alpha; use .mov (ProRes 4444), an EXR or a PNG sequence");
  }

  // With a reference and no separate audio, the line's audio is the reference's own track.
  if (req.audio.empty() && req.reference.empty()) throw Error(Exit::Usage, "--audio: required (or give --reference with its own audio)");
  if (!req.reviewSheet.empty() && req.reference.empty()) throw Error(Exit::Usage, "--review-sheet: needs --reference, the actor's video");
  // One render pass per pixel format: sRGB for video and PNG, linear half floats for EXR.
  std::vector<std::vector<OutputTarget>> passes(2);
  for (const OutputTarget& t : targets)
    if (t.kind != OutputKind::Glb) passes[t.kind == OutputKind::Exr ? 1 : 0].push_back(t);
  auto passOptions = [&](size_t pass) {
    render::RendererOptions options;
    options.width = req.width;
    options.height = req.height;
    options.format = pass == 1 ? render::PixelFormat::LinearHalf : render::PixelFormat::Srgb8;
    options.samples = req.samples;
    options.device = req.device;
    options.validation = req.validation;
    options.cropToCharacter = !req.fullFrames;
    return options;
  };
  // The device of the first pass starts and compiles its shaders (about 0.27 s on lavapipe) while
  // the audio is decoded and analysed and the character loaded; a bake's context keeps its own.
  std::future<std::unique_ptr<render::Renderer>> early;
  const size_t firstPass = passes[0].empty() ? 1 : 0;
  if (!req.context && !passes[firstPass].empty())
    early = std::async(std::launch::async, [options = passOptions(firstPass)] {
      auto renderer = std::make_unique<render::Renderer>(options);
      renderer->prepare();
      return renderer;
    });

  std::unique_ptr<Review> review;
  if (!req.reference.empty()) {
    ReviewRequest rr{req.reference, req.stacked, req.reviewSheet, lineName(req), req.overlay, startCode};
    review = std::make_unique<Review>(rr, req.width, req.height, req.fps);
  }
  DecodedAudio audio;
  try {
    audio = decodeAudio(req.audio.empty() ? req.reference : req.audio);
  } catch (const Error& e) {
    if (req.audio.empty() && e.code() == Exit::DataErr)
      throw Error(Exit::DataErr, req.reference.string() + ": the reference has no usable audio track (" + e.what() + "); give the line's audio with --audio");
    throw;
  }
  std::shared_ptr<const Character> sharedCharacter =
      req.context ? req.context->character(req.character, req.assetRoot) : std::make_shared<const Character>(loadCharacter(req.character, req.assetRoot));
  const Character& character = *sharedCharacter;
  if (character.primitives.empty())
    throw Error(Exit::DataErr, character.source + ": nothing to draw: the scene has no mesh with triangles (expected a character)");

  // Features and performance: all tracks are computed up front, so frame i is a pure function of i.
  const render::Camera camera = frameCamera(character, req.camera, float(req.width) / float(req.height), req.cameraTurn);
  PlanOptions planOptions;
  planOptions.fps = req.fps;
  planOptions.seed = req.seed;
  planOptions.analysis = req.analysis;
  planOptions.params = req.params;
  planOptions.boneMap = req.boneMap;
  planOptions.basePose = req.basePose;
  planOptions.transcript = req.transcript;
  planOptions.visemeMap = req.visemeMap;
  planOptions.gazeTarget = req.gazeTarget ? *req.gazeTarget : glm::vec3(glm::inverse(camera.view)[3]);
  const LinePlan plan = planLine(character, audio, planOptions);
  audio::FrameClock clock = plan.clock;
  if (review) {
    // Aligned on the audio, both from 0; the longer of the two sets the length, never cut: the
    // character holds its last pose, the actor's last frame holds, the audio is padded with silence.
    clock.frameCount = std::max(clock.frameCount, uint32_t(std::ceil(review->referenceSeconds() * req.fps - 1e-6)));
    const size_t want = size_t(std::ceil(double(clock.frameCount) / req.fps * audio.muxRate)) * size_t(audio.muxChannels);
    if (audio.mux.size() < want) audio.mux.resize(want, 0.0f);
    review->begin(plan, character, clock.frameCount, audio.seconds());
  }
  const anim::Performance& performance = *plan.performance;
  BakeInfo bake{(req.audio.empty() ? req.reference : req.audio).filename().string(), req.fps, clock.frameCount, req.style,
                plan.warnings, plan.alignment, plan.transcriptUsed, {}, {}, false};
  for (const audio::FeatureFrame& f : plan.features.frames) {
    bake.speechProbability.push_back(f.speechProbability);
    bake.speech.push_back(f.speech);
  }
  bake.speechGates = plan.features.settings.mode == audio::AnalysisMode::Robust && plan.features.settings.voiceActivity;

  RenderResult result;
  result.frames = clock.frameCount;
  result.audioSeconds = audio.seconds();
  result.outputs = targets;
  result.warnings = performance.warnings();
  result.checks = checkPerformance(performance, req.fps);
  result.warnings.insert(result.warnings.end(), plan.warnings.begin(), plan.warnings.end());
  if (review && std::abs(review->referenceSeconds() - audio.seconds()) > 0.5 / req.fps) {
    char note[200];
    std::snprintf(note, sizeof(note), "reference %.2f s, audio %.2f s: %s to %.2f s", review->referenceSeconds(), audio.seconds(),
                  review->referenceSeconds() > audio.seconds() ? "the render holds its last pose and the audio is padded with silence"
                                                               : "the actor's last frame holds",
                  clock.frameCount / req.fps);
    result.warnings.push_back(note);
  }
  result.device = "none (baked animation)";
  // The analysis signal has done its work (features, lip sync, alignment are planned): only the
  // mux track goes on, so a long line holds its audio once, not twice.
  std::vector<float>().swap(audio.mono);

  for (const OutputTarget& t : targets)
    if (t.kind == OutputKind::Glb) writeAnimatedGlb(t.path, req.character, character, performance, bake);
  if (review && passes[0].empty()) throw Error(Exit::Usage, "--reference: needs a video or PNG output to compose the review into");
  const uint32_t totalFrames = clock.frameCount * uint32_t(!passes[0].empty() + !passes[1].empty());
  uint32_t framesDone = 0;
  // The contact shadow under the base pose: a T-posed rig's arms hang, and its shadow with them.
  render::Stage stage = stageFor(character, performance.basePose());
  stage.backdrop = !req.transparent;
  for (size_t pass = 0; pass < passes.size(); ++pass) {
    if (passes[pass].empty()) continue;
    const render::RendererOptions options = passOptions(pass);
    std::unique_ptr<render::Renderer> ownRenderer;
    std::unique_ptr<CharacterInstance> ownInstance;
    render::Renderer* renderer = nullptr;
    CharacterInstance* instance = nullptr;
    try {
      if (req.context) {
        std::tie(renderer, instance) = req.context->renderer(options, character);
      } else {
        ownRenderer = pass == firstPass && early.valid() ? early.get() : std::make_unique<render::Renderer>(options);
        ownInstance = std::make_unique<CharacterInstance>(character, *ownRenderer);
        renderer = ownRenderer.get();
        instance = ownInstance.get();
      }
    } catch (const render::RenderError& e) {
      throw Error(e.deviceLost() ? Exit::TempFail : Exit::Unavailable, std::string("renderer: ") + e.what());
    }
    const uint32_t validationBefore = renderer->validationMessages();
    std::vector<std::unique_ptr<FrameSink>> sinks;
    // With a reference, the sRGB outputs get the composed review frame; EXR keeps the render alone.
    const bool composed = review && pass == 0;
    const uint32_t outW = composed ? review->width() : req.width, outH = composed ? review->height() : req.height;
    for (const OutputTarget& t : passes[pass]) {
      if (t.kind == OutputKind::Mp4 || t.kind == OutputKind::Mov)
        sinks.push_back(openMp4(t.path, VideoSettings{outW, outH, req.fps, req.x264Preset, 18, t.kind == OutputKind::Mov, req.transparent, startCode}, audio));
      else
        sinks.push_back(openSequence(t, outW, outH, clock.frameCount, SequenceSettings{req.fps, startCode, req.transparent, req.colorSpace, lineName(req), &audio}));
    }
    result.device = renderer->device().name;
    std::vector<anim::Transform> local(character.skeleton.size());
    std::vector<float> weights(character.morphChannels.size());
    // PROSODY_FRAME_HASHES=DIR records, per frame, an FNV-1a hash of the rendered pixels (before any
    // review composition or encoding) and one of the pose handed to the renderer (joint transforms
    // and morph weights) in DIR/<line>.framehashes ("frame pixels pose"), to tell an animation, a
    // renderer and an encoder difference apart when two renders of a line disagree.
    const char* hashDir = pass == 0 ? std::getenv("PROSODY_FRAME_HASHES") : nullptr;
    std::string hashes;
    // The thumbnail: the middle frame as the sRGB outputs get it, box-filtered to 160 pixels wide.
    const bool thumbnail = pass == 0 && !req.thumbnail.empty();
    const uint32_t thumbW = 160, thumbH = std::max<uint32_t>(2, uint32_t(std::lround(160.0 * outH / outW)) & ~1u);
    std::vector<uint8_t> thumb;
    // Frame f + 1 renders while the writer composes and encodes frame f (three buffers in flight).
    FramePipeline pipeline(3, renderer->frameBytes(), [&](uint32_t f, std::span<const std::byte> pixels) {
      const Clock::time_point t1 = Clock::now();
      const std::span<const std::byte> out = composed ? review->compose(f, pixels) : pixels;
      for (auto& sink : sinks) sink->write(f, out);
      if (thumbnail && f == clock.frameCount / 2) thumb = shrinkRgba8(reinterpret_cast<const uint8_t*>(out.data()), outW, outH, thumbW, thumbH);
      result.writeSeconds += since(t1);
      if (req.progress) req.progress(++framesDone, totalFrames);
    });
    for (uint32_t f = 0; f < clock.frameCount; ++f) {
      if (gStop.load()) throw Error(Exit::TempFail, req.outputs.front() + ": interrupted at frame " + std::to_string(f) + "; nothing written");
      performance.evaluate(f, local, weights);
      const std::span<std::byte> pixels = pipeline.acquire();
      const Clock::time_point t0 = Clock::now();
      try {
        renderer->render(camera, stage, instance->pose(local, weights), pixels);
      } catch (const render::RenderError& e) {
        throw Error(e.deviceLost() ? Exit::TempFail : Exit::Software, std::string("renderer: ") + e.what());
      }
      const Clock::time_point t1 = Clock::now();
      if (hashDir) {
        Fnv h, pose;
        h.add(pixels.data(), pixels.size());
        pose.add(local.data(), local.size() * sizeof(anim::Transform));
        pose.add(weights.data(), weights.size() * sizeof(float));
        hashes += std::to_string(f) + " " + h.hex() + " " + pose.hex() + "\n";
      }
      result.renderSeconds += std::chrono::duration<double>(t1 - t0).count();
      pipeline.submit(f);
    }
    pipeline.finish();
    if (hashDir && *hashDir) {
      const std::string name = lineName(req);
      writeFileAtomically(std::filesystem::path(hashDir) / (name + ".framehashes"), hashes.data(), hashes.size());
    }
    const Clock::time_point t2 = Clock::now();
    for (auto& sink : sinks) sink->finish();
    if (!thumb.empty()) {
      try {  // the image module may be absent: a video needs none, and the page does without
        std::vector<unsigned char> png;
        if (imaging::api().encodeFrame(imaging::FrameInfo{}, thumbW, thumbH, reinterpret_cast<const std::byte*>(thumb.data()), png).empty())
          writeFileAtomically(req.thumbnail, png.data(), png.size());
      } catch (const Error&) {
      }
    }
    result.writeSeconds += since(t2);
    result.validationMessages += renderer->validationMessages() - validationBefore;
  }
  if (review) result.review = review->finish();
  if (!req.events.empty()) writeEvents(req.events, performance, req.params, bake, result.review ? &*result.review : nullptr);
  result.wallSeconds = since(start);
  return result;
}

}  // namespace prosody::jobs
