// One camera of a dialogue scene (dialogue_scene.h): every person planned over the whole scene from
// their own lines placed on its timeline (silence where the others speak, so they listen: breathing,
// sway, blinks and saccades, mouth shut, no speech gestures), looking at the person they talk to,
// all of them drawn in one frame on their marks, with the scene's mixed sound.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "jobs/base/error.h"
#include "jobs/base/stop.h"
#include "jobs/characters/hidden_triangles.h"
#include "jobs/characters/scene.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/output.h"
#include "jobs/runner/dialogue_scene.h"
#include "jobs/runner/render_line.h"

namespace prosody::jobs {
namespace {

constexpr int kRate = 48000;
constexpr double kTailSeconds = 0.5;  // after the last line: the listener's reaction, the breath out
constexpr double kMaxSceneSeconds = 3600.0;

// A silent track of the scene's length at the analysis rate, mono: what one person says, or all.
DecodedAudio silentTrack(size_t samples, int64_t created) {
  DecodedAudio a;
  a.mono.assign(samples, 0.0f);
  a.sampleRate = kRate;
  a.muxChannels = 1;
  a.muxRate = kRate;
  a.sourceChannels = 1;
  a.sourceRate = kRate;
  a.createdUnix = created;
  return a;
}

void addAt(std::vector<float>& into, std::span<const float> samples, double start) {
  const size_t at = size_t(std::llround(start * kRate));
  for (size_t i = 0; i < samples.size() && at + i < into.size(); ++i) into[at + i] += samples[i];
}

void clipToFullScale(std::vector<float>& s) {
  for (float& x : s) x = std::clamp(x, -1.0f, 1.0f);
}

// Each person's own track and the scene's mix, every line at its place on the timeline.
struct SceneSound {
  std::vector<DecodedAudio> perPerson;
  DecodedAudio mix;
  std::vector<PlacedLine> timeline;
  double seconds = 0.0;
  uint32_t frames = 0;  // of video at the scene's rate, as long as the mix
  std::vector<std::string> warnings;
};
SceneSound sceneSound(const DialogueScene& scene) {
  std::vector<DecodedAudio> decoded;
  std::vector<double> durations;
  int64_t created = 0;
  for (const SceneLine& l : scene.lines) {
    decoded.push_back(decodeAudio(l.audio, kRate));
    durations.push_back(decoded.back().seconds());
    created = std::max(created, decoded.back().createdUnix);
  }
  SceneSound s;
  s.timeline = placeLines(scene, durations);
  for (const PlacedLine& p : s.timeline) s.seconds = std::max(s.seconds, p.end);
  s.seconds += kTailSeconds;
  if (s.seconds > kMaxSceneSeconds)
    throw Error(Exit::DataErr, "scene " + scene.id + ": its lines run to " + std::to_string(int(s.seconds)) + " s; a scene is at most an hour");
  const size_t samples = size_t(std::ceil(s.seconds * kRate));
  s.perPerson.assign(scene.cast.size(), silentTrack(samples, created));
  s.mix = silentTrack(samples, created);
  for (size_t i = 0; i < scene.lines.size(); ++i) {
    addAt(s.perPerson[scene.lines[i].speaker].mono, decoded[i].mono, s.timeline[i].start);
    addAt(s.mix.mono, decoded[i].mono, s.timeline[i].start);
    for (const std::string& w : decoded[i].warnings) s.warnings.push_back(scene.lines[i].id + ": " + w);
  }
  for (DecodedAudio& a : s.perPerson) clipToFullScale(a.mono);
  clipToFullScale(s.mix.mono);
  s.mix.mux = s.mix.mono;
  s.frames = audio::frameCountFor(s.mix.mono.size(), kRate, scene.fps);
  return s;
}

glm::vec3 eyesOf(const Staged& s) { return s.headBase + (s.crown - s.headBase) * 0.35f; }

// Whom a person looks at: the one they talk with, or with three or more the others' midpoint (a
// gaze that follows the turns is the next layer).
glm::vec3 gazeFor(const std::vector<Staged>& cast, size_t who) {
  glm::vec3 eyes(0.0f);
  for (size_t i = 0; i < cast.size(); ++i)
    if (i != who) eyes += eyesOf(cast[i]);
  return eyes / float(cast.size() - 1);
}

// The floor's contact shadows: the first person's as the stage's own, the others' beside it.
render::Stage sceneStage(const std::vector<Character>& characters, const std::vector<Staged>& cast,
                         const std::vector<std::unique_ptr<anim::Performance>>& perf) {
  render::Stage stage;
  stage.floorHeight = 0.0f;
  for (size_t i = 0; i < cast.size() && i < 4; ++i) {
    const render::Stage own = stageFor(characters[i], perf[i]->basePose());
    const glm::vec3 feet(cast[i].feet.x, 0.0f, cast[i].feet.z);
    if (i == 0) {
      stage.contactCenter = feet;
      stage.contactRadius = own.contactRadius;
    } else {
      stage.moreContacts[i - 1] = glm::vec4(feet, own.contactRadius);
    }
  }
  return stage;
}

// splitmix64 of the scene's seed, the listener and the candidate: whether a pause gets a nod.
double draw(uint64_t seed, uint64_t listener, uint64_t k) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + listener * 0xD1B54A32D192ED03ull + k + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return double(z >> 11) / double(1ull << 53);
}

// A listener's backchannel nods: about 0.2 s into the speaker's pauses inside a line and after
// the line's end (a phrase end), the moments listeners nod in (Yngve 1970's backchannels;
// Ward and Tsukahara 2000 find them cued by the speaker's pauses and falling pitch), each kept
// with a seeded 0.75 chance and at least 3 s after the last, so not every pause gets one and there
// are at most 3.3 per 10 s.
constexpr double kBackchannelLatency = 0.2, kBackchannelCooldown = 3.0, kBackchannelChance = 0.75;
std::vector<double> backchannelNods(const DialogueScene& scene, const std::vector<PlacedLine>& timeline,
                                    const std::vector<audio::FeatureTrack>& features, size_t listener) {
  std::vector<double> candidates;
  for (size_t l = 0; l < scene.lines.size(); ++l) {
    const size_t speaker = scene.lines[l].speaker;
    if (speaker == listener) continue;
    const audio::FeatureTrack& f = features[speaker];
    const double fps = f.settings.fps;
    const size_t first = size_t(std::ceil(timeline[l].start * fps)), last = size_t(timeline[l].end * fps);
    for (size_t i = first + 1; i < last && i < f.frames.size(); ++i)
      if (f.frames[i].pause && !f.frames[i - 1].pause) candidates.push_back(double(i) / fps + kBackchannelLatency);
    candidates.push_back(timeline[l].end + kBackchannelLatency);
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<double> nods;
  for (size_t k = 0; k < candidates.size(); ++k) {
    if (!nods.empty() && candidates[k] - nods.back() < kBackchannelCooldown) continue;
    if (draw(scene.seed, listener, k) < kBackchannelChance) nods.push_back(candidates[k]);
  }
  return nods;
}

// A speaker looks away as a turn of 2 s or more begins, for its first 1.5 s or 30% (whichever is
// shorter), and is back on the listener well before the turn ends.
std::vector<std::pair<double, double>> gazeAversions(const DialogueScene& scene, const std::vector<PlacedLine>& timeline, size_t speaker) {
  std::vector<std::pair<double, double>> spans;
  for (size_t l = 0; l < scene.lines.size(); ++l) {
    const double length = timeline[l].end - timeline[l].start;
    if (scene.lines[l].speaker == speaker && length >= 2.0) spans.emplace_back(timeline[l].start, timeline[l].start + std::min(1.5, 0.3 * length));
  }
  return spans;
}

// Everyone's performance over the whole scene, looking at the person they talk to (in their own
// model space: the placement undone); what each did goes into `result`.
// Twice: the first plan's features give each listener the speakers' pauses to nod in.
std::vector<std::unique_ptr<anim::Performance>> performEveryone(const DialogueScene& scene, const std::vector<Character>& characters,
                                                                const SceneSound& sound, SceneShotResult& result) {
  std::vector<PlanOptions> options(characters.size());
  std::vector<audio::FeatureTrack> features;
  for (size_t i = 0; i < characters.size(); ++i) {
    PlanOptions& o = options[i];
    o.fps = scene.fps;
    o.seed = scene.seed + i;
    o.params = scene.params;
    o.gazeTarget = glm::vec3(glm::inverse(result.cast[i].placement) * glm::vec4(gazeFor(result.cast, i), 1.0f));
    o.gazeAversions = gazeAversions(scene, sound.timeline, i);
    features.push_back(planLine(characters[i], sound.perPerson[i], o).features);
  }
  std::vector<std::unique_ptr<anim::Performance>> perf;
  for (size_t i = 0; i < characters.size(); ++i) {
    options[i].backchannelNods = backchannelNods(scene, sound.timeline, features, i);
    LinePlan plan = planLine(characters[i], sound.perPerson[i], options[i]);
    for (const std::string& w : plan.warnings) result.warnings.push_back(scene.cast[i].id + ": " + w);
    result.backchannelNods.push_back(options[i].backchannelNods);
    result.aperture.push_back(plan.performance->visemes().aperture);
    result.gazeAway.emplace_back();
    const glm::vec3 head = glm::vec3(glm::inverse(result.cast[i].placement) * glm::vec4(eyesOf(result.cast[i]), 1.0f));
    for (uint32_t f = 0; f < sound.frames; ++f) {
      const glm::vec3 target = plan.performance->gazeTargetAt(f / scene.fps, head);
      const float c = glm::dot(glm::normalize(target - head), glm::normalize(options[i].gazeTarget - head));
      result.gazeAway.back().push_back(glm::degrees(std::acos(std::clamp(c, -1.0f, 1.0f))));
    }
    perf.push_back(std::move(plan.performance));
  }
  return perf;
}

}  // namespace

SceneShotResult renderSceneShot(const DialogueScene& scene, size_t shotIndex, const SceneShotRequest& req) {
  const auto t0 = std::chrono::steady_clock::now();
  if (shotIndex > scene.shots.size()) throw Error(Exit::Usage, "scene " + scene.id + ": no camera " + std::to_string(shotIndex));
  const bool isCut = shotIndex == scene.shots.size();
  SceneShotResult result;
  std::vector<Character> characters;
  for (const CastMember& c : scene.cast) characters.push_back(loadCharacter(c.character, c.assetRoot));
  const std::vector<Mark> marks = [&] {
    if (scene.cast.front().mark) {
      std::vector<Mark> given;
      for (const CastMember& c : scene.cast) given.push_back(*c.mark);
      return given;
    }
    return defaultMarks(scene.cast.size());
  }();
  for (size_t i = 0; i < characters.size(); ++i) result.cast.push_back(stage(characters[i], marks[i]));
  const SceneSound sound = sceneSound(scene);
  result.timeline = sound.timeline;
  result.seconds = sound.seconds;
  result.warnings = sound.warnings;

  std::vector<std::unique_ptr<anim::Performance>> perf = performEveryone(scene, characters, sound, result);
  const uint32_t frames = sound.frames;
  result.frames = frames;

  render::RendererOptions ro;
  ro.width = scene.width;
  ro.height = scene.height;
  ro.samples = scene.samples;
  ro.device = req.device;
  ro.validation = req.validation;
  render::Renderer renderer(ro);
  std::vector<std::unique_ptr<CharacterInstance>> instances;
  for (size_t i = 0; i < characters.size(); ++i) {
    instances.push_back(std::make_unique<CharacterInstance>(characters[i], renderer));
    instances.back()->setPlacement(result.cast[i].placement);
    instances.back()->showTriangles(shownTriangles(characters[i], *perf[i], frames));
  }
  const render::Stage stageSet = sceneStage(characters, result.cast, perf);
  std::vector<render::Camera> cameras;
  for (const Shot& shot : scene.shots) cameras.push_back(shotCamera(shot, result.cast, float(scene.width) / float(scene.height)));
  // The camera on screen at each frame: this task's, or the first cut's. Every task works the cut
  // out, so the scene's record is the same whichever task writes it last.
  result.cut = firstCut(scene, sound.timeline, result.backchannelNods, frames, scene.cut);
  std::vector<uint32_t> onScreen(frames, uint32_t(shotIndex));
  if (isCut)
    for (const CutShot& c : result.cut) std::fill_n(onScreen.begin() + c.first, c.frames, uint32_t(c.shot));
  auto sink = openMp4(req.out, VideoSettings{scene.width, scene.height, scene.fps, scene.x264Preset, 18}, sound.mix);
  std::vector<std::vector<anim::Transform>> local(characters.size());
  std::vector<std::vector<float>> weights(characters.size());
  for (size_t i = 0; i < characters.size(); ++i) {
    local[i].resize(characters[i].skeleton.size());
    weights[i].resize(characters[i].morphChannels.size());
  }
  anim::Performance::Scratch scratch;
  std::vector<render::Draw> draws;
  std::vector<std::byte> pixels(renderer.frameBytes());
  for (uint32_t f = 0; f < frames; ++f) {
    if (stopRequested()) throw Error(Exit::TempFail, req.out.string() + ": interrupted at frame " + std::to_string(f) + "; nothing written");
    draws.clear();
    for (size_t i = 0; i < characters.size(); ++i) {
      perf[i]->evaluate(f, local[i], weights[i], scratch);
      const std::span<const render::Draw> d = instances[i]->pose(local[i], weights[i]);
      draws.insert(draws.end(), d.begin(), d.end());
    }
    try {
      renderer.render(cameras[onScreen[f]], stageSet, draws, pixels);
    } catch (const render::RenderError& e) {
      throw Error(e.deviceLost() ? Exit::TempFail : Exit::Software, std::string("renderer: ") + e.what());
    }
    sink->write(f, pixels);
    if (req.progress) req.progress(f + 1, frames);
  }
  sink->finish();
  result.validationMessages = renderer.validationMessages();
  result.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace prosody::jobs
