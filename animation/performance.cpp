#include "animation/performance.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include "animation/audio/loudness.h"

namespace prosody::anim {
namespace {

// splitmix64: a tiny, portable generator. std:: distributions differ between standard libraries,
// which would make the same seed give different blinks on different machines.
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53; }
};

constexpr double kBlinkCloseSeconds = 0.06;  // lids fall fast...
constexpr double kBlinkOpenSeconds = 0.10;   // ...and rise slower (blink kinematics studies)

}  // namespace

FaceChannels FaceChannels::resolve(std::span<const std::string> names) {
  FaceChannels f;
  for (size_t i = 0; i < names.size(); ++i) {
    const auto idx = static_cast<int32_t>(i);
    const std::string& n = names[i];
    if (n == "jawOpen") f.jawOpen = idx;
    if (n == "viseme_sil") f.visemeSil = idx;
    if (n == "viseme_aa") f.visemeAa = idx;
    if (n == "viseme_O") f.visemeO = idx;
    if (n == "eyeBlinkLeft" || n == "eyeBlink_L") f.blinkLeft = idx;
    if (n == "eyeBlinkRight" || n == "eyeBlink_R") f.blinkRight = idx;
  }
  return f;
}

Performance::Performance(const Skeleton& skeleton, const HumanoidRig& rig, FaceChannels face,
                         size_t morphChannelCount, std::span<const float> rms, const PerformanceSettings& settings)
    : skeleton_(&skeleton), rig_(rig), face_(face), morphChannelCount_(morphChannelCount), settings_(settings) {
  const double fps = settings.fps;
  // Mouth: loudness relative to this line's loud frames, so quiet and loud recordings both open the
  // mouth fully on stressed syllables; fast attack, slower release so the jaw does not chatter.
  const float reference = std::max(audio::quantile(rms, 0.95), 1e-4f);
  std::vector<float> target(rms.size());
  for (size_t i = 0; i < rms.size(); ++i) {
    const float gated = rms[i] < 0.4f * settings.speechThreshold ? 0.0f : rms[i];
    target[i] = std::pow(std::clamp(gated / reference, 0.0f, 1.0f), 0.8f);
  }
  mouthOpen_ = audio::attackRelease(target, fps, 0.03, 0.08);
  for (float& m : mouthOpen_) m = m < 1e-3f ? 0.0f : m;  // the follower decays forever; silence is closed
  if (mouthOpen_.empty()) mouthOpen_.push_back(0.0f);

  // Breathing amplitude: half while speaking, full in phrase breaks (method), smoothed with a blend
  // of 0.1 per 30 fps frame (the method's 0.05..0.15 range) expressed as a time constant.
  const auto breakFrames = static_cast<size_t>(std::ceil(settings.phraseBreakSeconds * fps));
  std::vector<float> amplitude(rms.size());
  size_t quietRun = breakFrames;  // the line starts as if after a pause
  for (size_t i = 0; i < rms.size(); ++i) {
    quietRun = rms[i] < settings.speechThreshold ? quietRun + 1 : 0;
    amplitude[i] = quietRun >= breakFrames ? 1.0f : 0.5f;
  }
  // Starts settled at the first frame's amplitude instead of rising from zero.
  const double k = 1.0 - std::exp(-1.0 / (((1.0 / 30.0) / 0.1) * fps));
  double y = amplitude.empty() ? 1.0 : amplitude.front();
  breathAmplitude_.resize(std::max<size_t>(amplitude.size(), 1), 1.0f);
  for (size_t i = 0; i < amplitude.size(); ++i) breathAmplitude_[i] = static_cast<float>(y += k * (amplitude[i] - y));

  // Blinks every 2..6 s (resting blink rate of about 15 per minute), first within 0.5..3 s.
  SplitMix64 rng{settings.seed ^ 0xb1e55ed5eedull};
  const double duration = static_cast<double>(mouthOpen_.size()) / fps;
  for (double t = rng.uniform(0.5, 3.0); t < duration; t += rng.uniform(2.0, 6.0)) blinkStarts_.push_back(t);
}

float Performance::blinkClosure(uint32_t frame) const {
  const double t = frame / settings_.fps;
  for (double start : blinkStarts_) {
    const double dt = t - start;
    if (dt < 0.0) break;
    if (dt < kBlinkCloseSeconds) return static_cast<float>(dt / kBlinkCloseSeconds);
    if (dt < kBlinkCloseSeconds + kBlinkOpenSeconds)
      return static_cast<float>(1.0 - (dt - kBlinkCloseSeconds) / kBlinkOpenSeconds);
  }
  return 0.0f;
}

void Performance::evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights) const {
  assert(local.size() == skeleton_->size() && weights.size() == morphChannelCount_);
  std::copy(skeleton_->rest.begin(), skeleton_->rest.end(), local.begin());
  std::fill(weights.begin(), weights.end(), 0.0f);
  const uint32_t i = std::min(frame, frameCount() - 1);
  const double t = frame / settings_.fps;

  // Layer 1: breathing. Inhale 1.5 s rising, exhale 2.5 s falling, as a raised-cosine so the chest
  // never jerks at the turning points.
  if (rig_.has(Bone::Chest)) {
    const double phase = std::fmod(t, settings_.breathCycleSeconds);
    const double exhale = settings_.breathCycleSeconds - settings_.inhaleSeconds;
    const double rise = phase < settings_.inhaleSeconds
                            ? 0.5 - 0.5 * std::cos(std::numbers::pi * phase / settings_.inhaleSeconds)
                            : 0.5 + 0.5 * std::cos(std::numbers::pi * (phase - settings_.inhaleSeconds) / exhale);
    const float amp = breathAmplitude_[std::min<size_t>(i, breathAmplitude_.size() - 1)];
    local[static_cast<size_t>(rig_[Bone::Chest])].scale.y *= 1.0f + settings_.breathScale * amp * static_cast<float>(rise);
  }

  // Layers 2-4 (nod and tilt, gestures, gaze) arrive with the performance issue.

  // Blinks belong with gaze; eyelid morphs only.
  const float blink = blinkClosure(frame);
  if (face_.blinkLeft >= 0) weights[static_cast<size_t>(face_.blinkLeft)] = blink;
  if (face_.blinkRight >= 0) weights[static_cast<size_t>(face_.blinkRight)] = blink;

  // Layer 5: lip sync (minimal): mouth opening from loudness onto jaw and open-vowel shapes.
  const float open = mouthOpen_[i];
  if (face_.visemeAa >= 0) weights[static_cast<size_t>(face_.visemeAa)] = open;
  if (face_.visemeSil >= 0) weights[static_cast<size_t>(face_.visemeSil)] = 1.0f - open;
  if (face_.jawOpen >= 0) {
    weights[static_cast<size_t>(face_.jawOpen)] = 0.35f * open;
  } else if (rig_.has(Bone::Jaw)) {
    Transform& jaw = local[static_cast<size_t>(rig_[Bone::Jaw])];
    jaw.rotation = jaw.rotation * glm::angleAxis(glm::radians(settings_.jawMaxDegrees) * open, glm::vec3(1, 0, 0));
  }
}

}  // namespace prosody::anim
