#include "animation/performance.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include "animation/audio/loudness.h"
#include "animation/base_pose.h"
#include "animation/gestures.h"
#include "animation/review_metrics.h"

namespace prosody::anim {
namespace {

// splitmix64: a tiny, portable generator. std:: distributions differ between standard libraries,
// which would make the same seed give different performances on different machines.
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
constexpr double kSaccadeSeconds = 0.04;     // eye saccades take 30-50 ms

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// A per-frame blend specified at 30 fps, for another frame rate: the same time constant.
double blendAt(double blendPer30, double fps) { return 1.0 - std::pow(1.0 - blendPer30, 30.0 / fps); }

}  // namespace

Performance::Performance(const Skeleton& skeleton, const HumanoidRig& rig, FaceMap face, size_t morphChannelCount,
                         const audio::FeatureTrack& features, VisemeTrack visemes, const PerformanceParams& params,
                         const PerformanceContext& context)
    : skeleton_(&skeleton), rig_(rig), face_(std::move(face)), visemes_(std::move(visemes)), morphChannelCount_(morphChannelCount),
      params_(params), context_(context) {
  const double fps = context.fps;
  const size_t n = std::max<size_t>(features.frames.size(), 1);

  // Every layer plays from the base pose: its deltas are conjugated by the base pose's orientations.
  base_ = context.basePose.size() == skeleton.size() ? context.basePose : skeleton.rest;
  std::vector<glm::mat4> model(skeleton.size());
  localToModel(skeleton, base_, model);
  parentRest_.assign(skeleton.size(), glm::identity<glm::quat>());
  for (size_t j = 0; j < skeleton.size(); ++j)
    if (skeleton.parents[j] != kNoParent) parentRest_[j] = rotationOf(model[size_t(skeleton.parents[j])]);

  // Directions the weight shift and the brow joints move along, in their parents' frames.
  const auto inParent = [&](int32_t joint, glm::vec3 characterSpace) {
    const int32_t parent = skeleton.parents[size_t(joint)];
    const glm::vec3 d = context.facing * characterSpace;
    return parent == kNoParent ? d : glm::vec3(glm::inverse(model[size_t(parent)]) * glm::vec4(d, 0.0f));
  };
  if (rig.has(Bone::Hips)) hipsLeft_ = inParent(rig[Bone::Hips], {1.0f, 0.0f, 0.0f});
  if (rig.has(Bone::LeftUpperLeg) && rig.has(Bone::LeftFoot))
    legLength_ = glm::distance(glm::vec3(model[size_t(rig[Bone::LeftUpperLeg])][3]), glm::vec3(model[size_t(rig[Bone::LeftFoot])][3]));
  for (int32_t j : face_.browJoints) browUp_.push_back(j >= 0 && size_t(j) < skeleton.size() ? inParent(j, {0.0f, 0.001f, 0.0f}) : glm::vec3(0.0f));

  for (Bone b : {Bone::Chest, Bone::Hips, Bone::Head, Bone::LeftEye, Bone::RightEye})
    if (!rig.has(b)) warnings_.push_back("no " + std::string(boneName(b)) + " joint: its layer is skipped");

  // Lip sync: the viseme track, one entry per video frame, as long as the features.
  visemes_.frames.resize(n, VisemeWeights{1.0f});
  visemes_.aperture.resize(n, 0.0f);
  visemes_.openWeight.resize(n, 0.0f);
  if (!face_.hasMouth()) warnings_.push_back("no mouth morph targets or jaw joint: lip sync is skipped");
  if (!face_.hasBrows()) warnings_.push_back("no brow morph targets, expressions or joints: the brow layer is skipped");

  // Breathing amplitude: halved in speech, full in phrase breaks, blended at 0.1 per 30 fps frame.
  breathAmplitude_.assign(n, 1.0f);
  const double k = blendAt(0.1, fps);
  double y = features.frames.empty() || features.frames[0].phraseBreak ? 1.0 : params.speechBreathFactor;
  for (size_t i = 0; i < features.frames.size(); ++i) {
    const double goal = features.frames[i].phraseBreak ? 1.0 : params.speechBreathFactor;
    breathAmplitude_[i] = static_cast<float>(y += k * (goal - y));
  }

  nodDegrees_.assign(n, 0.0f);
  tiltDegrees_.assign(n, 0.0f);
  planPauseRelease(features);
  planNods(features);
  planTilts(features);
  planGestures(features, context.seed);
  planBrows(features);
  planWeightShifts(features, context.seed);
  planGaze(context.seed);
  planHeadSteadying();
  planCarriage(features, context.seed);  // last: it measures what the other layers give the head

  // Pauses and phrase breaks, for the event log.
  for (const char* kind : {"pause", "phraseBreak"}) {
    const bool pause = std::string(kind) == "pause";
    for (size_t i = 0; i < features.frames.size(); ++i) {
      const auto flag = [&](size_t j) { return pause ? features.frames[j].pause : features.frames[j].phraseBreak; };
      if (!flag(i) || (i > 0 && flag(i - 1))) continue;
      size_t end = i;
      while (end < features.frames.size() && flag(end)) ++end;
      events_.push_back({kind, "", double(i) / fps, double(i) / fps, double(end) / fps, 0.0, 0.0, features.frames[i].loudness, features.frames[i].rmsAverage,
                         features.frames[i].broadband, 0.0f});
    }
  }
  std::stable_sort(events_.begin(), events_.end(), [](const PerformanceEvent& a, const PerformanceEvent& b) { return a.start < b.start; });
}

void Performance::planPauseRelease(const audio::FeatureTrack& f) {
  const double fps = context_.fps;
  release_.assign(std::max<size_t>(f.frames.size(), 1), 1.0f);
  for (size_t i = 0; i < f.frames.size(); ++i) {
    if (!f.frames[i].pause || (i > 0 && f.frames[i - 1].pause)) continue;
    size_t end = i;
    while (end < f.frames.size() && f.frames[end].pause) ++end;
    pauses_.push_back({i, end});
    // Eased from 1 at the pause's first frame to 0 at its deadline (its last frame, if sooner).
    const double span = std::max(std::min(1.0, double(end - 1 - i) / fps), 1.0 / fps);
    for (size_t j = i; j < end; ++j) release_[j] = static_cast<float>(1.0 - smoothstep(double(j - i) / fps / span));
  }
}

double Performance::secondsToPause(size_t i) const {
  for (const auto& [start, end] : pauses_)
    if (end > i) return (double(start) - double(i)) / context_.fps;
  return 1e9;
}

double Performance::secondsToPauseDeadline(size_t i) const {
  for (const auto& [start, end] : pauses_)
    if (end > i) return (std::min(double(start) + context_.fps, double(end)) - double(i)) / context_.fps;
  return 1e9;
}

void Performance::planNods(const audio::FeatureTrack& f) {
  const double fps = context_.fps, p = params_.nodCooldownSeconds;
  const double attack = params_.nodAttackSeconds, release = params_.nodReleaseSeconds, blend = blendAt(params_.nodBlend, fps);
  const auto shape = [&](double dt, double back) {
    return dt < 0.0 || dt > attack + back ? 0.0 : dt < attack ? smoothstep(dt / attack) : 1.0 - smoothstep((dt - attack) / back);
  };
  // What the smoothing leaves of a lone nod's peak: the input is scaled by its inverse, so a nod
  // planned at 3 degrees shows 3 degrees. The filter also lags: it settles about 1/blend frames
  // after its input.
  double response = 0.0, peakResponse = 0.0;
  for (int j = 0; j <= int(std::ceil((attack + release) * fps + 4.0 / blend)); ++j) {
    response += blend * (shape(j / fps, release) - response);
    peakResponse = std::max(peakResponse, response);
  }
  const double gain = peakResponse > 0.0 ? 1.0 / peakResponse : 1.0, lag = 1.0 / (blend * fps);
  // The pause that follows each frame: a nod must be back by min(its start + 1 s, its end) ("the
  // character should not hold a nodded position during silence"), so one that a short pause
  // interrupts returns sooner.
  std::vector<double> deadline(f.frames.size(), 1e9);
  size_t pauseEnd = f.frames.size();  // one past the pause that frame i is in, walking back
  for (size_t i = f.frames.size(); i-- > 0;) {
    if (!f.frames[i].pause) {
      deadline[i] = i + 1 < f.frames.size() ? deadline[i + 1] : 1e9;
      continue;
    }
    if (i + 1 == f.frames.size() || !f.frames[i + 1].pause) pauseEnd = i + 1;
    deadline[i] = std::min(double(i) / fps + 1.0, double(pauseEnd) / fps) - lag;
  }
  std::vector<float> speech;
  for (const audio::FeatureFrame& fr : f.frames)
    if (!fr.pause) speech.push_back(fr.loudness);
  const double stressed = params_.nodStressLoudness * audio::quantile(speech, 0.9);
  struct Planned {
    size_t frame;
    double depth, back;
  };
  std::vector<Planned> planned;
  const size_t firstNod = events_.size();
  double last = -1e9;
  for (size_t i = 0; i < f.frames.size(); ++i) {
    const audio::FeatureFrame& fr = f.frames[i];
    const double t = double(i) / fps;
    if (!fr.peak || fr.pause || t - last < p || fr.loudness < stressed) continue;
    last = t;
    // Deeper for stronger peaks: the ratio of loudness to its moving average.
    const double ratio = fr.rmsAverage > 0.0f ? fr.loudness / fr.rmsAverage : params_.nodFullStrength;
    const double s = std::clamp((ratio - params_.nodMinStrength) / (params_.nodFullStrength - params_.nodMinStrength), 0.0, 1.0);
    const double depth = params_.nodMinDegrees + s * (params_.nodMaxDegrees - params_.nodMinDegrees);
    const double back = std::clamp(deadline[i] - t - attack, std::min(release, 0.1), release);
    events_.push_back({"nod", "", t, t + attack, t + attack + back, depth, 0.0, fr.loudness, fr.rmsAverage, fr.broadband, fr.semitones});
    planned.push_back({i, depth, back});
  }
  // A listener's backchannel nods: the lower third of the nod range, the method's shape, outside
  // the release of pauses (the listener's own silence is where they come).
  std::vector<Planned> backchannel;
  for (double t : context_.backchannelNods) {
    const auto frame = size_t(std::max(0.0, std::round(t * fps)));
    if (frame >= f.frames.size()) continue;
    const double depth = params_.nodMinDegrees + (params_.nodMaxDegrees - params_.nodMinDegrees) / 3.0;
    events_.push_back({"nod", "backchannel", double(frame) / fps, double(frame) / fps + attack, double(frame) / fps + attack + release, depth,
                       0.0, f.frames[frame].loudness, f.frames[frame].rmsAverage, f.frames[frame].broadband, f.frames[frame].semitones});
    backchannel.push_back({frame, depth, release});
  }
  std::vector<uint8_t> kept(planned.size(), 1);
  const auto draw = [&] {
    std::vector<double> raw(nodDegrees_.size(), 0.0), listening(backchannel.empty() ? 0 : nodDegrees_.size(), 0.0);
    const auto add = [&](std::vector<double>& into, const Planned& n) {
      const double t = double(n.frame) / fps;
      for (size_t j = n.frame; j < into.size() && double(j) / fps - t <= attack + n.back; ++j)
        into[j] = std::max(into[j], gain * n.depth * shape(double(j) / fps - t, n.back));
    };
    for (size_t k = 0; k < planned.size(); ++k)
      if (kept[k]) add(raw, planned[k]);
    for (const Planned& n : backchannel) add(listening, n);
    double y = 0.0, heard = 0.0;
    for (size_t j = 0; j < raw.size(); ++j) {
      nodDegrees_[j] = static_cast<float>(y = (y + blend * (raw[j] - y)) * release_[j]);
      if (!listening.empty()) nodDegrees_[j] += static_cast<float>(heard += blend * (listening[j] - heard));
    }
  };
  draw();
  // Restraint by the style's measure: while the nods alone move the head's pitch more than the
  // style's headPitchSdDegrees (calm on evenly loud speech), the weakest nod goes (the later of
  // equals), never the last one. Every nod left keeps its depth inside the method's range.
  for (size_t left = planned.size(); left > 1 && params_.headPitchSdDegrees > 0.0 && standardDeviation(nodDegrees_) > params_.headPitchSdDegrees; --left) {
    size_t weakest = planned.size();
    for (size_t k = 0; k < planned.size(); ++k)
      if (kept[k] && (weakest == planned.size() || planned[k].depth <= planned[weakest].depth)) weakest = k;
    kept[weakest] = 0;
    draw();
  }
  for (size_t k = planned.size(); k-- > 0;)
    if (!kept[k]) events_.erase(events_.begin() + long(firstNod + k));
  if (blend < 1.0) settleNodEvents(firstNod);
}

// The events carry the apex and end that the smoothed nod has (later than the literal shape's).
void Performance::settleNodEvents(size_t firstNod) {
  const double fps = context_.fps;
  for (size_t e = firstNod; e < events_.size(); ++e) {
    PerformanceEvent& nod = events_[e];
    const auto from = size_t(std::lround(nod.start * fps));
    size_t apex = from;
    for (size_t j = from; j < nodDegrees_.size() && double(j) / fps <= nod.end + 0.2; ++j)
      if (nodDegrees_[j] > nodDegrees_[apex]) apex = j;
    size_t end = apex;
    while (end + 1 < nodDegrees_.size() && nodDegrees_[end + 1] > 0.05 * nod.degrees) ++end;
    nod.peak = double(apex) / fps;
    nod.end = std::max(nod.end, double(end) / fps);
  }
}

void Performance::planTilts(const audio::FeatureTrack& f) {
  // Restraint by the style's measure, as the nods': while the tilts alone roll the head more than
  // headRollSdDegrees, only wider pitch swings tilt it (half a semitone more each time, up to 12).
  const size_t firstTilt = events_.size();
  for (double semitones = params_.tiltSemitones;; semitones += 0.5) {
    planTiltsAt(f, semitones);
    if (params_.headRollSdDegrees <= 0.0 || standardDeviation(tiltDegrees_) <= params_.headRollSdDegrees || semitones >= 12.0) break;
    events_.erase(events_.begin() + long(firstTilt), events_.end());
  }
}

void Performance::planTiltsAt(const audio::FeatureTrack& f, double semitonesToTilt) {
  // The pitch contour, held across unvoiced frames within speech and released in pauses, is
  // compared with the baseline: a rise past tiltSemitones tilts one way, a fall the other, and the
  // side alternates from one rise to the next so the head never settles to one side.
  const double fps = context_.fps, blend = blendAt(params_.tiltBlend, fps), pauseBlend = blendAt(params_.pauseBlend, fps);
  double contour = 0.0, target = 0.0, angle = 0.0;
  int state = 0;  // +1 risen, -1 fallen, 0 neutral
  double side = 1.0;
  for (size_t i = 0; i < f.frames.size(); ++i) {
    const audio::FeatureFrame& fr = f.frames[i];
    if (fr.pause) {
      contour = 0.0;
      if (target != 0.0) events_.push_back({"tilt", "neutral", double(i) / fps, double(i) / fps, double(i) / fps, 0.0, 0.0, fr.loudness, fr.rmsAverage, fr.broadband, 0.0f});
      target = 0.0;
      state = 0;
    } else if (fr.voiced) {
      contour += 0.35 * (fr.semitones - contour);  // a light smoothing of the contour itself
    }
    const double thr = semitonesToTilt;
    const int now = contour > thr ? 1 : (contour < -thr ? -1 : state);
    if (now != state && now != 0 && !fr.pause) {
      if (now == 1 && state != 0) side = -side;  // alternate from one rise to the next
      const double extent = std::clamp((std::abs(contour) - thr) / 4.0, 0.0, 1.0);
      const double degrees = params_.tiltMinDegrees + extent * (params_.tiltMaxDegrees - params_.tiltMinDegrees);
      target = (now == 1 ? side : -side) * degrees;
      events_.push_back({"tilt", target > 0 ? "right" : "left",  // +z rolls the crown to the character's right
 double(i) / fps, double(i) / fps, double(i) / fps, target, 0.0, fr.loudness, fr.rmsAverage,
                         fr.broadband, fr.semitones});
      state = now;
    }
    angle += (fr.pause ? pauseBlend : blend) * (target - angle);
    // The blend alone returns in a time of its own (0.4 s to a third): a short pause ended with a
    // tilt still standing. The release brings it to neutral by the pause's deadline.
    if (fr.pause) angle *= release_[i] / std::max(i > 0 ? release_[i - 1] : 1.0f, 1e-6f);
    if (release_[i] == 0.0f) angle = 0.0;
    tiltDegrees_[i] = static_cast<float>(angle);
  }
}

void Performance::planGestures(const audio::FeatureTrack& f, uint64_t seed) {
  const double fps = context_.fps;
  SplitMix64 rng{seed ^ 0x6e57e5ull};
  const auto& pool = gesturePool();
  // Speech rate around each frame: amplitude peaks per second over +-5 s. Dense dialogue lengthens the
  // cooldown towards its maximum, slow speech shortens it towards its minimum.
  std::vector<int> peakPrefix(f.frames.size() + 1, 0);
  for (size_t i = 0; i < f.frames.size(); ++i) peakPrefix[i + 1] = peakPrefix[i] + (f.frames[i].peak && (i == 0 || !f.frames[i - 1].peak));
  // The cooldown runs in speech time: "one gesture every 2 to 4 seconds" of talking, so a pause does
  // not use it up and the next phrase does not open with a gesture by default.
  // The first gesture waits for the speaker to get going (a second of speech), as people rarely
  // gesture on their first syllable.
  double speechClock = 0.0, nextAllowed = 1.0;
  int previous = -1;
  for (size_t i = 0; i < f.frames.size(); ++i) {
    const audio::FeatureFrame& fr = f.frames[i];
    const double t = double(i) / fps;
    if (!fr.pause) speechClock += 1.0 / fps;
    if (!fr.emphasis || fr.pause || speechClock < nextAllowed) continue;
    double total = 0.0;
    for (size_t g = 0; g < pool.size(); ++g)
      if (int(g) != previous) total += g < params_.gestureWeights.size() ? std::max(0.0, params_.gestureWeights[g]) : 1.0;
    if (total <= 0.0) break;
    double pick = rng.uniform(0.0, total);
    size_t chosen = 0;
    for (size_t g = 0; g < pool.size(); ++g) {
      if (int(g) == previous) continue;
      const double w = g < params_.gestureWeights.size() ? std::max(0.0, params_.gestureWeights[g]) : 1.0;
      chosen = g;
      if (pick < w) break;
      pick -= w;
    }
    ActiveGesture a{chosen, t, rng.uniform(params_.gestureEaseInSeconds[0], params_.gestureEaseInSeconds[1]),
                    rng.uniform(params_.gestureHoldSeconds[0], params_.gestureHoldSeconds[1]),
                    rng.uniform(params_.gestureEaseOutSeconds[0], params_.gestureEaseOutSeconds[1])};
    // Done by the next pause's deadline: the hold gives way first, then the ease-out down to the
    // method's shortest; a gesture that still does not fit is not started (the speaker is stopping).
    const double room = secondsToPauseDeadline(i);
    if (a.easeIn + a.hold + a.easeOut > room) a.hold = std::max(0.0, room - a.easeIn - a.easeOut);
    if (a.easeIn + a.hold + a.easeOut > room) a.easeOut = std::max(params_.gestureEaseOutSeconds[0], room - a.easeIn);
    if (a.easeIn + a.hold + a.easeOut > room + 1e-9) continue;
    gestures_.push_back(a);
    events_.push_back({"gesture", std::string(pool[chosen].name), t, t + a.easeIn, t + a.easeIn + a.hold + a.easeOut, 0.0, 0.0, fr.loudness,
                       fr.rmsAverage, fr.broadband, fr.semitones});
    previous = int(chosen);
    const auto lo = static_cast<size_t>(std::max<double>(0.0, double(i) - 5.0 * fps));
    const size_t hi = std::min(f.frames.size(), i + static_cast<size_t>(5.0 * fps));
    const double rate = double(peakPrefix[hi] - peakPrefix[lo]) / (double(hi - lo) / fps);  // peaks per second
    const double density = std::clamp((rate - 1.0) / 2.0, 0.0, 1.0);                      // 1/s slow .. 3/s fast
    const double cooldown = params_.gestureCooldownSeconds[0] + density * (params_.gestureCooldownSeconds[1] - params_.gestureCooldownSeconds[0]);
    nextAllowed = speechClock + std::max(cooldown, a.easeIn + a.hold + a.easeOut);
  }
}

void Performance::planCarriage(const audio::FeatureTrack& f, uint64_t seed) {
  const double fps = context_.fps;
  const size_t n = f.frames.size();
  carriage_.assign(std::max<size_t>(n, 1), glm::vec3(0.0f));
  if (n < 2 || (params_.headPitchSdDegrees <= 0.0 && params_.headRollSdDegrees <= 0.0)) return;
  SplitMix64 rng{seed ^ 0xca7713e5ull};
  // Unit postures (each axis about 1 standard deviation), held from one change to the next.
  std::vector<glm::dvec3> unit(n, glm::dvec3(0.0));
  glm::dvec3 posture(0.0);
  double side = rng.uniform(0.0, 1.0) < 0.5 ? 1.0 : -1.0, last = -1e9;
  for (size_t i = 0; i < n; ++i) {
    const audio::FeatureFrame& fr = f.frames[i];
    const double t = double(i) / fps;
    if (fr.pause) {
      posture = glm::dvec3(0.0);
      last = -1e9;
      continue;
    }
    if (last < -1e8 || (fr.emphasis && t - last >= params_.carriageHoldSeconds)) {
      // Pitch and roll alternate (up then down, one side then the other), so that a line of few
      // postures still swings; yaw is free.
      const double r = std::sqrt(3.0);
      posture = {-side * rng.uniform(0.5, 1.5), rng.uniform(-r, r), side * rng.uniform(0.5, 1.5)};
      side = -side;
      last = t;
    }
    unit[i] = posture;
  }
  // Heavily smoothed, released in pauses.
  const double blend = blendAt(params_.tiltBlend, fps);
  glm::dvec3 y(0.0);
  for (size_t i = 0; i < n; ++i) unit[i] = y = (y + blend * (unit[i] - y)) * double(release_[i]);
  // The size that brings each axis to its target with what the other layers give it: solve
  // var(x + a c) = target^2 for a >= 0.
  const auto size = [&](const std::vector<double>& x, int axis, double target) {
    double mx = 0.0, mc = 0.0;
    for (size_t i = 0; i < n; ++i) mx += x[i], mc += unit[i][axis];
    mx /= double(n), mc /= double(n);
    double vx = 0.0, vc = 0.0, cov = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double dx = x[i] - mx, dc = unit[i][axis] - mc;
      vx += dx * dx, vc += dc * dc, cov += dx * dc;
    }
    vx /= double(n), vc /= double(n), cov /= double(n);
    if (vc <= 1e-12 || vx >= target * target) return 0.0;
    const double a = (-cov + std::sqrt(std::max(cov * cov - vc * (vx - target * target), 0.0))) / vc;
    double peak = 0.0;
    for (size_t i = 0; i < n; ++i) peak = std::max(peak, std::abs(unit[i][axis]));
    return std::clamp(a, 0.0, peak > 0.0 ? params_.carriageMaxDegrees / peak : 0.0);
  };
  // What the other layers give the head: its turn from the base pose, in the character's frame, as
  // the motion report measures it (every layer but this one, evaluated frame by frame).
  std::vector<double> pitch(n, 0.0), roll(n, 0.0);
  if (rig_.has(Bone::Head)) {
    std::vector<Transform> local(skeleton_->size());
    std::vector<float> weights(morphChannelCount_);
    Scratch model;
    std::vector<glm::mat4> pose(skeleton_->size());
    localToModel(*skeleton_, base_, pose);
    const glm::quat base = rotationOf(pose[size_t(rig_[Bone::Head])]);
    for (size_t i = 0; i < n; ++i) {
      evaluate(uint32_t(i), local, weights, model);
      localToModel(*skeleton_, local, pose);
      const glm::dvec3 r = turnDegrees(rotationOf(pose[size_t(rig_[Bone::Head])]), base, context_.facing);
      pitch[i] = r.x;
      roll[i] = r.z;
    }
  }
  const double ap = size(pitch, 0, params_.headPitchSdDegrees), ar = size(roll, 2, params_.headRollSdDegrees);
  for (size_t i = 0; i < n; ++i)
    carriage_[i] = glm::vec3(float(ap * unit[i].x), float(ar * params_.carriageYawShare * unit[i].y), float(ar * unit[i].z));
}

void Performance::planBrows(const audio::FeatureTrack& f) {
  const double fps = context_.fps;
  const size_t n = f.frames.size();
  browWeight_.assign(std::max<size_t>(n, 1), 0.0f);
  std::vector<float> semitones(n);
  std::vector<uint8_t> voiced(n);
  double speechSeconds = 0.0;
  std::vector<double> speechClock(n);  // seconds of speech before each frame: the cooldown runs in it
  for (size_t i = 0; i < n; ++i) {
    semitones[i] = f.frames[i].semitones;
    voiced[i] = f.frames[i].voiced && !f.frames[i].pause;
    speechClock[i] = speechSeconds;
    speechSeconds += f.frames[i].pause ? 0.0 : 1.0 / fps;
  }
  struct Accent {
    size_t frame;
    double rise, weight;
  };
  std::vector<Accent> accents;
  std::vector<float> rises;
  const std::vector<uint32_t> found = pitchAccents(semitones, voiced, fps, float(params_.browAccentSemitones), params_.browAccentWindowSeconds, &rises);
  const auto emphasisReach = static_cast<size_t>(std::lround(0.15 * fps));
  for (size_t k = 0; k < found.size(); ++k) {
    const size_t i = found[k];
    if (semitones[i] < 0.0f) continue;  // a high: at or above the line's median pitch
    bool emphasis = false;
    for (size_t j = i > emphasisReach ? i - emphasisReach : 0; j <= std::min(n - 1, i + emphasisReach); ++j) emphasis = emphasis || f.frames[j].emphasis;
    const double s = std::clamp((rises[k] - params_.browAccentSemitones) / 4.0, 0.0, 1.0);
    const double w = (params_.browMinWeight + s * (params_.browMaxWeight - params_.browMinWeight)) * (emphasis ? params_.browEmphasisBoost : 1.0);
    accents.push_back({i, rises[k], std::min(w, 1.0)});
  }
  // A line without a pitch accent (a flat or sparsely voiced contour) still raises them once, "at
  // the start of a new point": its first emphasis point, at the smallest weight.
  for (size_t i = 0; i < n && accents.empty(); ++i)
    if (f.frames[i].emphasis && !f.frames[i].pause) accents.push_back({i, params_.browAccentSemitones, params_.browMinWeight});
  // The strongest win the cooldown (in speech time, as the gestures'), ties the earlier, up to
  // browMaxPer10Seconds of speech (one at least).
  std::stable_sort(accents.begin(), accents.end(), [](const Accent& a, const Accent& b) { return a.weight > b.weight; });
  const auto budget = std::max<size_t>(1, size_t(std::floor(speechSeconds * params_.browMaxPer10Seconds / 10.0)));
  std::vector<Accent> chosen;
  for (const Accent& a : accents) {
    bool free = chosen.size() < budget;
    for (const Accent& b : chosen) free = free && std::abs(speechClock[a.frame] - speechClock[b.frame]) >= params_.browCooldownSeconds;
    if (free) chosen.push_back(a);
  }
  std::sort(chosen.begin(), chosen.end(), [](const Accent& a, const Accent& b) { return a.frame < b.frame; });
  const auto mix = [](const double (&r)[2], double s) { return r[0] + s * (r[1] - r[0]); };
  for (const Accent& a : chosen) {
    const audio::FeatureFrame& fr = f.frames[a.frame];
    const double s = std::clamp((a.rise - params_.browAccentSemitones) / 4.0, 0.0, 1.0);
    size_t spoken = a.frame;  // the onset leads the accent, but not back into the pause before it
    while (spoken > 0 && !f.frames[spoken - 1].pause && double(a.frame - spoken + 1) / fps <= params_.browLeadSeconds) --spoken;
    const double onset = std::max(double(spoken) / fps, double(a.frame) / fps - params_.browLeadSeconds);
    const double rise = params_.browRiseSeconds[1] - s * (params_.browRiseSeconds[1] - params_.browRiseSeconds[0]);
    double hold = mix(params_.browHoldSeconds, s), release = mix(params_.browReleaseSeconds, s);
    // Relaxed in pauses: down by the next pause's first 150 ms, the hold giving way first, then the
    // release to its shortest; a raise that cannot be done by then is left out.
    const double room = double(a.frame) / fps + secondsToPause(a.frame) + 0.15 - onset;
    if (rise + hold + release > room) hold = std::max(0.0, room - rise - release);
    if (rise + hold + release > room) release = std::max(params_.browReleaseSeconds[0], room - rise);
    if (rise + hold + release > room + 1e-9) continue;
    events_.push_back({"brow", "raise", onset, onset + rise, onset + rise + hold + release, 0.0, a.weight, fr.loudness, fr.rmsAverage,
                       fr.broadband, fr.semitones});
    for (size_t j = size_t(std::ceil(onset * fps)); j < browWeight_.size() && double(j) / fps <= onset + rise + hold + release; ++j) {
      const double dt = double(j) / fps - onset;
      const double e = dt < rise ? smoothstep(dt / rise) : dt < rise + hold ? 1.0 : 1.0 - smoothstep((dt - rise - hold) / release);
      browWeight_[j] = std::max(browWeight_[j], static_cast<float>(a.weight * e));
    }
  }
}

void Performance::planWeightShifts(const audio::FeatureTrack& f, uint64_t seed) {
  const double fps = context_.fps;
  weightShift_.assign(std::max<size_t>(f.frames.size(), 1), 0.0f);
  SplitMix64 rng{seed ^ 0x5e1f5ull};
  double side = rng.uniform(0.0, 1.0) < 0.5 ? 1.0 : -1.0, from = 0.0;
  size_t done = 0;  // frames up to here are planned
  for (const auto& [start, end] : pauses_) {
    const double length = double(end - start) / fps;
    // A pause is a whole run of pause frames, so one that starts after frame 0 follows speech.
    if (start == 0 || length < params_.weightShiftMinPauseSeconds) continue;
    // The speaker settles for a tenth of a second, then shifts; done before the pause ends.
    const double begin = double(start) / fps + 0.1, duration = std::min(params_.weightShiftSeconds, length - 0.15);
    if (duration <= 0.0) continue;
    for (size_t j = done; j < weightShift_.size() && double(j) / fps < begin; ++j) weightShift_[j] = static_cast<float>(from);
    size_t j = size_t(std::ceil(begin * fps));
    for (; j < weightShift_.size() && double(j) / fps <= begin + duration; ++j)
      weightShift_[j] = static_cast<float>(from + (side - from) * smoothstep((double(j) / fps - begin) / duration));
    done = j;
    const audio::FeatureFrame& fr = f.frames[start];
    events_.push_back({"weightShift", side > 0 ? "left" : "right", begin, begin + duration, begin + duration, params_.weightShiftDegrees, 0.0,
                       fr.loudness, fr.rmsAverage, fr.broadband, 0.0f});
    from = side;
    side = -side;
  }
  for (size_t j = done; j < weightShift_.size(); ++j) weightShift_[j] = static_cast<float>(from);
}

void Performance::planGaze(uint64_t seed) {
  SplitMix64 rng{seed ^ 0x5acc4de5ull};
  const double duration = double(frameCount()) / context_.fps;
  saccades_.push_back({0.0, glm::vec2(0.0f)});
  for (double t = rng.uniform(params_.saccadeIntervalSeconds[0], params_.saccadeIntervalSeconds[1]); t < duration;
       t += rng.uniform(params_.saccadeIntervalSeconds[0], params_.saccadeIntervalSeconds[1]))
    saccades_.push_back({t, glm::vec2(rng.uniform(-1.0, 1.0), rng.uniform(-0.6, 0.6)) * float(params_.saccadeDegrees)});
  // Blinks every 2..6 s (resting blink rate of about 15 per minute), first within 0.5..3 s.
  SplitMix64 blinks{seed ^ 0xb1e55ed5eedull};
  for (double t = blinks.uniform(0.5, 3.0); t < duration; t += blinks.uniform(2.0, 6.0)) blinkStarts_.push_back(t);
}

// A gaze aversion eases away over its first 0.35 s and back over its last (smoothstep), alternating
// sides, 20 degrees aside and 10 down: where speakers look while they plan a turn (Kendon 1967;
// Argyle and Cook 1976 find the look away at the start of long utterances and back at their end).
constexpr double kAversionEaseSeconds = 0.35;
constexpr float kAversionYawDegrees = 20.0f, kAversionPitchDegrees = 10.0f;

float Performance::aversionAt(double t) const {
  for (const auto& [start, end] : context_.gazeAversions) {
    if (t < start || t >= end) continue;
    const double ease = std::min(kAversionEaseSeconds, (end - start) / 2.0);
    return static_cast<float>(smoothstep(std::min(1.0, std::min(t - start, end - t) / ease)));
  }
  return 0.0f;
}

glm::vec3 Performance::gazeTargetAt(double t, const glm::vec3& from) const {
  const float w = aversionAt(t);
  if (w <= 0.0f) return context_.gazeTarget;
  size_t index = 0;
  while (index + 1 < context_.gazeAversions.size() && t >= context_.gazeAversions[index].second) ++index;
  const float side = index % 2 == 0 ? 1.0f : -1.0f;
  const glm::quat away = context_.facing * characterRotation({kAversionPitchDegrees * w, side * kAversionYawDegrees * w, 0.0f}) *
                         glm::inverse(context_.facing);
  return from + away * (context_.gazeTarget - from);
}

float Performance::blinkClosure(uint32_t frame) const {
  const double t = frame / context_.fps;
  for (double start : blinkStarts_) {
    const double dt = t - start;
    if (dt < 0.0) break;
    if (dt < kBlinkCloseSeconds) return static_cast<float>(dt / kBlinkCloseSeconds);
    if (dt < kBlinkCloseSeconds + kBlinkOpenSeconds) return static_cast<float>(1.0 - (dt - kBlinkCloseSeconds) / kBlinkOpenSeconds);
  }
  return 0.0f;
}

float Performance::gestureWeight(uint32_t frame) const {
  const double t = frame / context_.fps;
  for (const ActiveGesture& g : gestures_) {
    const double dt = t - g.start;
    if (dt < 0.0 || dt > g.easeIn + g.hold + g.easeOut) continue;
    if (dt < g.easeIn) return static_cast<float>(smoothstep(dt / g.easeIn));
    if (dt < g.easeIn + g.hold) return 1.0f;
    return static_cast<float>(1.0 - smoothstep((dt - g.easeIn - g.hold) / g.easeOut));
  }
  return 0.0f;
}

void Performance::planHeadSteadying() {
  headSteady_.assign(frameCount(), glm::identity<glm::quat>());
  if (!rig_.has(Bone::Head) || gestures_.empty()) return;
  // The head and the joints above it, root first: a gesture key on any of them turns the head.
  std::vector<int32_t> chain;
  for (int32_t j = rig_[Bone::Head]; j >= 0 && j != kNoParent; j = skeleton_->parents[size_t(j)]) chain.insert(chain.begin(), j);
  const double blend = blendAt(params_.headSteadyBlend, context_.fps);
  glm::quat steady = glm::identity<glm::quat>();
  for (uint32_t i = 0; i < frameCount(); ++i) {
    const float g = gestureWeight(i) * static_cast<float>(params_.gestureScale);
    const double t = i / context_.fps;
    glm::quat moved = glm::identity<glm::quat>();  // the gesture's turn of the head, character space
    for (const ActiveGesture& a : gestures_) {
      if (g <= 0.0f || t < a.start || t > a.start + a.easeIn + a.hold + a.easeOut) continue;
      for (int32_t joint : chain)
        for (const GestureKey& key : gesturePool()[a.pool].keys)
          if (rig_[key.bone] == joint) moved = moved * characterRotation(key.degrees * g);
    }
    steady = glm::normalize(glm::slerp(steady, moved, static_cast<float>(blend)));
    headSteady_[i] = steady * glm::inverse(moved);
  }
}

float Performance::headOffsetDegrees(uint32_t frame) const {
  const uint32_t i = std::min(frame, frameCount() - 1);
  glm::quat q = characterRotation(glm::vec3(nodDegrees_[i], 0.0f, tiltDegrees_[i]) + carriage_[i]);
  const float g = gestureWeight(frame) * static_cast<float>(params_.gestureScale);
  const double t = frame / context_.fps;
  for (const ActiveGesture& a : gestures_) {
    if (t < a.start || t > a.start + a.easeIn + a.hold + a.easeOut) continue;
    for (const GestureKey& key : gesturePool()[a.pool].keys)
      if (key.bone == Bone::Head) q = characterRotation(key.degrees * g) * q;
  }
  return glm::degrees(2.0f * std::acos(std::clamp(std::abs(q.w), 0.0f, 1.0f)));
}

// Adds a rotation given in character space about the joint's own pivot: conjugating by the parent's
// rest orientation turns it into the joint's local frame, whatever the rig's bone axes are.
void Performance::addRotation(std::span<Transform> local, int32_t joint, const glm::quat& characterSpace) const {
  if (joint < 0) return;
  const glm::quat& p = parentRest_[size_t(joint)];
  const glm::quat modelSpace = context_.facing * characterSpace * glm::inverse(context_.facing);
  Transform& t = local[size_t(joint)];
  t.rotation = glm::normalize(glm::inverse(p) * modelSpace * p * t.rotation);
}

void Performance::evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights) const {
  Scratch scratch;
  evaluate(frame, local, weights, scratch);
}

// 1. Breathing and hip sway, and the weight shift held at frame i.
void Performance::poseBreathSwayAndWeight(uint32_t i, double t, std::span<Transform> local) const {
  // Inhale and exhale as raised cosines so the chest never jerks.
  if (rig_.has(Bone::Chest)) {
    const double phase = std::fmod(t, params_.breathCycleSeconds);
    const double inhale = params_.inhaleSeconds, exhale = params_.breathCycleSeconds - inhale;
    const double rise = phase < inhale ? 0.5 - 0.5 * std::cos(std::numbers::pi * phase / inhale)
                                       : 0.5 + 0.5 * std::cos(std::numbers::pi * (phase - inhale) / exhale);
    local[size_t(rig_[Bone::Chest])].scale.y *= static_cast<float>(1.0 + params_.breathScale * breathAmplitude_[i] * rise);
  }
  const double sway = params_.swayDegrees * std::sin(2.0 * std::numbers::pi * t / params_.swayPeriodSeconds);
  addRotation(local, rig_[Bone::Hips], characterRotation({0.0f, 0.0f, static_cast<float>(sway)}));
  // Keep the head level over the swaying hips, as people do, and the feet where they stand.
  addRotation(local, rig_[Bone::Spine], characterRotation({0.0f, 0.0f, static_cast<float>(-0.6 * sway)}));
  for (Bone leg : {Bone::LeftUpperLeg, Bone::RightUpperLeg}) addRotation(local, rig_[leg], characterRotation({0.0f, 0.0f, static_cast<float>(-sway)}));
  // The weight shift: the hips slide over the standing leg and drop on the free side (+z rolls the
  // left hip up); the legs lean back under them so the feet stay where they were; the spine and the
  // neck take the roll back.
  if (const float shift = weightShift_[i]; shift != 0.0f && rig_.has(Bone::Hips)) {
    const double slide = params_.weightShiftMetres * shift, drop = params_.weightShiftDegrees * shift;
    local[size_t(rig_[Bone::Hips])].translation += hipsLeft_ * static_cast<float>(slide);
    addRotation(local, rig_[Bone::Hips], characterRotation({0.0f, 0.0f, static_cast<float>(drop)}));
    const double lean = glm::degrees(std::asin(std::clamp(slide / std::max(legLength_, 0.1), -1.0, 1.0)));
    for (Bone leg : {Bone::LeftUpperLeg, Bone::RightUpperLeg})
      addRotation(local, rig_[leg], characterRotation({0.0f, 0.0f, static_cast<float>(-drop - lean)}));
    addRotation(local, rig_[Bone::Spine], characterRotation({0.0f, 0.0f, static_cast<float>(-0.6 * drop)}));
    addRotation(local, rig_[rig_.has(Bone::Neck) ? Bone::Neck : Bone::Chest], characterRotation({0.0f, 0.0f, static_cast<float>(-0.4 * drop)}));
  }
}

// The head's share of the turn towards the gaze target, from where the body has put it.
glm::quat Performance::headGazeBase(double t, std::span<Transform> local, Scratch& model) const {
  glm::quat gazeBase = glm::identity<glm::quat>();
  if (rig_.has(Bone::Head)) {
    model.resize(skeleton_->size());
    localToModel(*skeleton_, local, model);
    const glm::vec3 headPos(model[size_t(rig_[Bone::Head])][3]);
    const glm::vec3 d = glm::inverse(context_.facing) * (gazeTargetAt(t, headPos) - headPos);  // in character space
    const float yaw = std::atan2(d.x, d.z), pitch = -std::atan2(d.y, std::sqrt(d.x * d.x + d.z * d.z));
    const auto share = static_cast<float>(params_.headFollowsGaze);
    gazeBase = glm::angleAxis(yaw * share, glm::vec3(0, 1, 0)) * glm::angleAxis(pitch * share, glm::vec3(1, 0, 0));
  }

  return gazeBase;
}

void Performance::poseGestures(uint32_t frame, double t, std::span<Transform> local) const {
  const float g = gestureWeight(frame) * static_cast<float>(params_.gestureScale);
  if (g > 0.0f) {
    for (const ActiveGesture& a : gestures_) {
      const double dt = t - a.start;
      if (dt < 0.0 || dt > a.easeIn + a.hold + a.easeOut) continue;
      for (const GestureKey& key : gesturePool()[a.pool].keys) addRotation(local, rig_[key.bone], characterRotation(key.degrees * g));
    }
  }
}

void Performance::poseBrows(uint32_t i, std::span<Transform> local, std::span<float> weights) const {
  const float brow = browWeight_[i];
  if (!(brow > 0.0f)) return;
  for (const MorphBind& b : face_.browRaise)
    if (b.channel >= 0 && size_t(b.channel) < weights.size())
      weights[size_t(b.channel)] = std::clamp(brow * b.weight * float(params_.browGain), 0.0f, 2.0f);
  for (size_t k = 0; k < face_.browJoints.size(); ++k)
    if (const int32_t j = face_.browJoints[k]; j >= 0 && size_t(j) < local.size())
      local[size_t(j)].translation += browUp_[k] * (4.0f * brow * float(params_.browGain));
}

// Each eye turned from where it points now to the target, plus the current saccade.
void Performance::poseEyes(double t, std::span<Transform> local, Scratch& model) const {
  model.resize(skeleton_->size());
  localToModel(*skeleton_, local, model);
  glm::vec2 saccade(0.0f);
  for (const auto& [start, offset] : saccades_) {
    if (start > t) break;
    const glm::vec2 previous = saccade;
    saccade = glm::mix(previous, offset, static_cast<float>(std::clamp((t - start) / kSaccadeSeconds, 0.0, 1.0)));
  }
  for (Bone eye : {Bone::LeftEye, Bone::RightEye}) {
    const int32_t j = rig_[eye];
    if (j < 0) continue;
    // Rest forward is the character's facing; the head's motion since rest carried it to `now`.
    const glm::quat sinceRest = rotationOf(model[size_t(j)]) *
                                glm::inverse(glm::normalize(parentRest_[size_t(j)] * base_[size_t(j)].rotation));
    const glm::vec3 now = sinceRest * (context_.facing * glm::vec3(0, 0, 1));
    glm::vec3 want = glm::normalize(gazeTargetAt(t, glm::vec3(model[size_t(j)][3])) - glm::vec3(model[size_t(j)][3]));
    want = context_.facing * characterRotation({-saccade.y, saccade.x, 0.0f}) * glm::inverse(context_.facing) * want;
    const float angle = std::acos(std::clamp(glm::dot(now, want), -1.0f, 1.0f));
    if (angle < 1e-5f) continue;
    const glm::vec3 axis = glm::normalize(glm::cross(now, want));
    const glm::quat turn = glm::angleAxis(std::min(angle, glm::radians(30.0f)), axis);  // eyes turn at most 30 degrees
    // Into the eye's parent frame as it is posed now.
    const glm::quat parentNow = skeleton_->parents[size_t(j)] == kNoParent
                                    ? glm::identity<glm::quat>()
                                    : rotationOf(model[size_t(skeleton_->parents[size_t(j)])]);
    local[size_t(j)].rotation = glm::normalize(glm::inverse(parentNow) * turn * parentNow * local[size_t(j)].rotation);
  }
}

// No eye bones, but look expressions (VRM lookAt "expression"): the angle between where the head
// points and the target, plus the saccade, onto lookUp/Down/Left/Right.
void Performance::poseLookExpressions(double t, std::span<Transform> local, std::span<float> weights, Scratch& model) const {
  model.resize(skeleton_->size());
  localToModel(*skeleton_, local, model);
  const int32_t h = rig_[Bone::Head];
  const glm::quat sinceRest = rotationOf(model[size_t(h)]) * glm::inverse(glm::normalize(parentRest_[size_t(h)] * base_[size_t(h)].rotation));
  const glm::vec3 ahead = glm::inverse(context_.facing) * (sinceRest * (context_.facing * glm::vec3(0, 0, 1)));
  const glm::vec3 want = glm::inverse(context_.facing) * (gazeTargetAt(t, glm::vec3(model[size_t(h)][3])) - glm::vec3(model[size_t(h)][3]));
  glm::vec2 saccade(0.0f);
  for (const auto& [start, offset] : saccades_)
    if (start <= t) saccade = offset;
  const float yaw = glm::degrees(std::atan2(want.x, want.z) - std::atan2(ahead.x, ahead.z)) + saccade.x;
  const float pitch = glm::degrees(std::atan2(want.y, glm::length(glm::vec2(want.x, want.z))) -
                                   std::atan2(ahead.y, glm::length(glm::vec2(ahead.x, ahead.z)))) + saccade.y;
  const std::array<float, 4> amount = {std::max(pitch, 0.0f), std::max(-pitch, 0.0f), std::max(yaw, 0.0f), std::max(-yaw, 0.0f)};
  for (size_t k = 0; k < 4; ++k)
    for (const MorphBind& b : face_.look[k])
      if (size_t(b.channel) < weights.size())
        weights[size_t(b.channel)] = std::clamp(amount[k] / std::max(face_.lookRangeDegrees[k], 1.0f), 0.0f, 1.0f) * b.weight;
}

void Performance::evaluate(uint32_t frame, std::span<Transform> local, std::span<float> weights, Scratch& model) const {
  assert(local.size() == skeleton_->size() && weights.size() == morphChannelCount_);
  std::copy(base_.begin(), base_.end(), local.begin());
  std::fill(weights.begin(), weights.end(), 0.0f);
  const uint32_t i = std::min(frame, frameCount() - 1);
  const double t = frame / context_.fps;
  poseBreathSwayAndWeight(i, t, local);
  // 4 (base). Gaze: the head turns a share of the way to the target; the eyes do the rest below.
  const glm::quat gazeBase = headGazeBase(t, local, model);
  // 2. Nod and tilt, added on top of the gaze base: forward pitch (+x) and lateral roll (z).
  const glm::quat nodTilt = characterRotation(glm::vec3(nodDegrees_[i], 0.0f, tiltDegrees_[i]) + carriage_[i]);
  addRotation(local, rig_[Bone::Head], nodTilt * gazeBase);
  // 3. Gestures: the active one's authored deltas, scaled by its envelope.
  poseGestures(frame, t, local);
  // The head holds steady over the torso's turn and catches up (planHeadSteadying).
  addRotation(local, rig_[Bone::Head], headSteady_[i]);
  // 3b. Brows: the raise's morphs, or the brow joints lifted up to 4 mm.
  poseBrows(i, local, weights);
  // 4. Gaze: each eye turned from where it points now to the target, plus the current saccade; or,
  // with no eye bones, the look expressions.
  if (rig_.has(Bone::LeftEye) || rig_.has(Bone::RightEye)) poseEyes(t, local, model);
  else if (face_.hasLook() && rig_.has(Bone::Head)) poseLookExpressions(t, local, weights, model);
  const float blink = blinkClosure(frame);
  for (const std::vector<MorphBind>* binds : {&face_.blinkLeft, &face_.blinkRight})
    for (const MorphBind& b : *binds)
      if (size_t(b.channel) < weights.size()) weights[size_t(b.channel)] = blink * b.weight;

  // 5. Lip sync: visemes onto the face map's morphs, or the aperture onto the jaw.
  applyVisemes(face_, visemes_.frames[i], weights);
  if (face_.jaw && rig_.has(Bone::Jaw)) addRotation(local, rig_[Bone::Jaw], characterRotation({14.0f * visemes_.aperture[i], 0.0f, 0.0f}));
}

}  // namespace prosody::anim
