#include "jobs/review/review.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

#include "animation/audio/loudness.h"
#include "animation/review_metrics.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/video_decode.h"
#include "jobs/review/actor_track.h"
#include "jobs/review/canvas.h"

namespace prosody::jobs {
namespace {

constexpr Color kStripBack{0.12f, 0.12f, 0.14f}, kEnvelope{0.35f, 0.55f, 0.85f}, kPauseShade{0.19f, 0.19f, 0.22f},
    kNod{0.98f, 0.62f, 0.20f}, kGesture{0.35f, 0.85f, 0.45f}, kPlayhead{1.0f, 1.0f, 1.0f}, kWhite{1.0f, 1.0f, 1.0f},
    kInk{0.15f, 0.15f, 0.18f}, kActorInk{0.80f, 0.30f, 0.25f}, kRenderInk{0.20f, 0.40f, 0.80f}, kPanel{0.965f, 0.965f, 0.97f},
    kGrid{0.85f, 0.85f, 0.87f};

uint32_t even(double x) { return std::max<uint32_t>(2, uint32_t(std::lround(x / 2.0)) * 2); }

constexpr int kSheetWidth = 1280;  // the review sheet, pixels

// One pass over the performance: the angular speed (degrees per second) summed over the joints that
// carry it (head, neck, chest and arms, in model space, so a nod, a lean and a palm raise all count),
// and the head's pitch, yaw and roll in the camera's view as the actor's track has them (pitch > 0
// down, yaw > 0 toward the image's left, roll > 0 clockwise; the character faces +Z, the camera).
// The render's motion (summed angular speed of the head, neck, chest and arms, degrees per second)
// and head angles, frame after frame from the poses the render loop hands over.
struct RenderCurves {
  std::vector<float> motion, pitch, yaw, roll;
};
class RenderMotion {
 public:
  RenderMotion() = default;
  // `rig`: the roles the performance plays on (the job's bone map included), so the head measured is
  // the head that nods.
  RenderMotion(const Character& c, const anim::HumanoidRig& rig, uint32_t frames, double fps)
      : skeleton_(&c.skeleton), fps_(fps), model_(c.skeleton.size()) {
    using anim::Bone;
    for (Bone b : {Bone::Head, Bone::Neck, Bone::Chest, Bone::LeftUpperArm, Bone::RightUpperArm, Bone::LeftLowerArm, Bone::RightLowerArm})
      if (rig.has(b)) joints_.push_back(rig[b]);
    previous_.resize(joints_.size());
    // The head's rest orientation: a rig's head bone has axes of its own (Mixamo-style rigs turn it),
    // so the pose is measured as the turn since rest, applied to the character's forward and up.
    head_ = rig[Bone::Head];
    if (head_ >= 0) {
      anim::localToModel(c.skeleton, c.skeleton.rest, model_);
      headRest_ = anim::rotationOf(model_[size_t(head_)]);
    }
    curves_.motion.assign(frames, 0.0f);
  }
  // Frames in order from 0.
  void add(uint32_t f, std::span<const anim::Transform> local) {
    anim::localToModel(*skeleton_, local, model_);
    for (size_t k = 0; k < joints_.size(); ++k) {
      const glm::quat q = anim::rotationOf(model_[size_t(joints_[k])]);
      if (f > 0 && f < curves_.motion.size()) {
        const float d = std::clamp(std::abs(glm::dot(q, previous_[k])), 0.0f, 1.0f);
        curves_.motion[f] += glm::degrees(2.0f * std::acos(d)) * float(fps_);
      }
      previous_[k] = q;
    }
    if (head_ >= 0) {
      const glm::quat q = anim::rotationOf(model_[size_t(head_)]) * glm::inverse(headRest_);
      const glm::vec3 forward = q * glm::vec3(0, 0, 1), up = q * glm::vec3(0, 1, 0);
      curves_.pitch.push_back(glm::degrees(std::asin(std::clamp(-forward.y, -1.0f, 1.0f))));
      curves_.yaw.push_back(glm::degrees(-std::atan2(forward.x, forward.z)));
      curves_.roll.push_back(glm::degrees(std::atan2(up.x, up.y)));
    }
  }
  // After the last frame: the first frame has no speed of its own and takes the second's.
  void finish() {
    if (curves_.motion.size() > 1) curves_.motion[0] = curves_.motion[1];
  }
  const RenderCurves& curves() const { return curves_; }

 private:
  const anim::Skeleton* skeleton_ = nullptr;
  double fps_ = 30.0;
  std::vector<int32_t> joints_;
  int32_t head_ = -1;
  glm::quat headRest_ = glm::identity<glm::quat>();
  std::vector<glm::mat4> model_;
  std::vector<glm::quat> previous_;
  RenderCurves curves_;
};

std::vector<float> velocity(std::span<const float> degrees, double fps) {
  std::vector<float> v = anim::differences(degrees);
  for (float& x : v) x *= float(fps);
  if (v.size() > 1) v[0] = v[1];
  return v;
}

}  // namespace

struct Review::Impl {
  ReviewRequest request;
  VideoReader reader;
  uint32_t renderW, renderH, actorW, actorH, stripH, width, height;
  uint32_t actorX = 0, actorY = 0, renderX = 0, renderY = 0, stripY = 0;
  double fps;
  std::vector<uint8_t> canvas, stripBase;
  uint32_t frameCount = 0;
  double audioSeconds = 0.0;
  std::vector<anim::PerformanceEvent> events;
  std::vector<float> envelope, semitones, actor, loudness;
  RenderMotion motion;             // the render's motion and head angles, from the render loop's poses
  std::vector<float> renderMouth;  // the lip sync's aperture per frame
  std::vector<float> renderBrow;   // the brow weight per frame
  std::vector<double> renderBrowRaises;  // the brow events' apexes, seconds
  std::vector<uint8_t> voiced;
  std::optional<ActorTrack> track;  // the actor's face at the render's frame times
  std::string trackNote;
  std::vector<uint8_t> pauses, previousProbe;
  uint64_t lastNumber = 0;
  struct Moment {
    uint32_t frame;
    std::string label;
    std::vector<uint8_t> actorThumb, renderThumb;
  };
  std::vector<Moment> moments;
  uint32_t thumbW = 0, thumbH = 0, actorThumbW = 0;

  Impl(const ReviewRequest& r, uint32_t w, uint32_t h, double rate) : request(r), reader(r.reference), renderW(w), renderH(h), fps(rate) {
    const double aspect = double(reader.width()) / double(reader.height());
    stripH = even(std::max(28.0, h / 8.0));
    if (r.stacked) {
      actorW = w;
      actorH = even(w / aspect);
      width = w;
      height = actorH + h + stripH;
      renderY = actorH;
    } else {
      actorH = h;
      actorW = even(h * aspect);
      width = actorW + w;
      height = h + stripH;
      renderX = actorW;
    }
    stripY = height - stripH;
    canvas.assign(size_t(width) * height * 4, 0);
  }

  int stripX(double t) const { return int(std::lround(t / std::max(double(frameCount) / fps, 1e-6) * double(width - 1))); }

  void buildStrip() {
    stripBase.assign(size_t(width) * stripH * 4, 255);
    Canvas s(int(width), int(stripH), stripBase.data());
    s.rect(0, 0, int(width), int(stripH), kStripBack);
    for (size_t i = 0; i < pauses.size(); ++i)
      if (pauses[i]) s.rect(stripX(double(i) / fps), 0, stripX(double(i + 1) / fps) + 1, int(stripH), kPauseShade);
    const float top = std::max(1e-4f, *std::max_element(envelope.begin(), envelope.end()));
    const int base = int(stripH) - 3, span = int(stripH) - 10;
    for (size_t i = 0; i < envelope.size(); ++i) {
      const int x0 = stripX(double(i) / fps), x1 = stripX(double(i + 1) / fps) + 1;
      s.rect(x0, base - int(std::lround(envelope[i] / top * float(span))), x1, base, kEnvelope);
    }
    if (track && trackNote.empty()) {  // the actor's mouth opening over the envelope, and the render's aperture
      const auto y = [&](float v) { return base - int(std::lround(std::clamp(v / 0.5f, 0.0f, 1.0f) * float(span))); };
      for (size_t i = 1; i < track->frames.size(); ++i)
        if (track->frames[i].face && track->frames[i - 1].face)
          s.line(stripX(double(i - 1) / fps), y(track->smoothMouthOpen[i - 1]), stripX(double(i) / fps), y(track->smoothMouthOpen[i]), kActorInk);
      for (size_t i = 1; i < renderMouth.size(); ++i)
        s.line(stripX(double(i - 1) / fps), y(0.5f * renderMouth[i - 1]), stripX(double(i) / fps), y(0.5f * renderMouth[i]), kWhite);
    }
    for (const anim::PerformanceEvent& e : events) {
      if (e.kind == "nod") s.rect(stripX(e.peak) - 1, 0, stripX(e.peak) + 2, 6, kNod);
      if (e.kind == "gesture") s.rect(stripX(e.start), 0, std::max(stripX(e.end), stripX(e.start) + 2), 4, kGesture);
    }
  }

  // Mean absolute change of a 64x48 grey probe of the actor's face and upper body (the middle 60%
  // of the width, the top 90% of the height: talking-head framing), per frame.
  float actorMotion(const std::vector<uint8_t>& frame) {
    const uint32_t x0 = actorW / 5, x1 = actorW - actorW / 5, y1 = std::max(1u, actorH * 9 / 10);
    std::vector<uint8_t> region(size_t(x1 - x0) * y1 * 4);
    for (uint32_t y = 0; y < y1; ++y)
      std::memcpy(&region[size_t(y) * (x1 - x0) * 4], &frame[(size_t(y) * actorW + x0) * 4], size_t(x1 - x0) * 4);
    const std::vector<uint8_t> probe = shrinkRgba8(region.data(), x1 - x0, y1, 64, 48);
    float diff = 0.0f;
    if (!previousProbe.empty())
      for (size_t p = 0; p < probe.size(); p += 4) {
        const float a = 0.299f * probe[p] + 0.587f * probe[p + 1] + 0.114f * probe[p + 2];
        const float b = 0.299f * previousProbe[p] + 0.587f * previousProbe[p + 1] + 0.114f * previousProbe[p + 2];
        diff += std::abs(a - b);
      }
    previousProbe = probe;
    return diff / float(64 * 48);
  }

  void burnIn(uint32_t frame, bool actorEnded) {
    Canvas c(int(width), int(height), canvas.data());
    const int size = std::max(11, int(renderH / 28));
    const std::string label = request.lineId + "  frame " + std::to_string(frame) + "  " + request.start.plus(frame).text();
    c.rect(int(renderX), int(renderY), int(renderX) + int(label.size()) * size * 6 / 10 + 12, int(renderY) + size + 10, {0, 0, 0}, 0.45f);
    c.text(int(renderX) + 6, int(renderY) + size + 3, label, size, kWhite);
    const std::string actorLabel = actorEnded ? "actor (ended, last frame held)" : "actor";
    c.rect(int(actorX), int(actorY), int(actorX) + int(actorLabel.size()) * size * 6 / 10 + 12, int(actorY) + size + 10, {0, 0, 0}, 0.45f);
    c.text(int(actorX) + 6, int(actorY) + size + 3, actorLabel, size, kWhite);
    // The strip: envelope, events, the playhead and what fires under it now.
    std::memcpy(&canvas[size_t(stripY) * width * 4], stripBase.data(), stripBase.size());
    const double t = double(frame) / fps;
    const int x = stripX(t);
    c.rect(x, int(stripY), x + 2, int(height), kPlayhead);
    std::string firing;
    for (const anim::PerformanceEvent& e : events)
      if ((e.kind == "nod" || e.kind == "gesture") && t >= e.start && t <= e.end) firing += (firing.empty() ? "" : " + ") + (e.kind == "nod" ? "nod" : e.name);
    if (!firing.empty()) c.text(std::min(x + 6, int(width) - int(firing.size()) * 7 - 4), int(stripY) + int(stripH) / 2 + 5, firing, 12, kWhite);
  }

  void writeSheet(const ReviewMetrics& m);
  // The review sheet's time axis: seconds across the panels, a panel's frame and its second lines.
  struct SheetAxis {
    Canvas& c;
    double seconds = 0.0, fps = 30.0;
    static constexpr int left = 70, right = kSheetWidth - 20;
    int x(double t) const { return left + int(std::lround(t / std::max(seconds, 1e-6) * (right - left))); }
    int f(size_t frame) const { return x(double(frame) / fps); }
    void panel(int top, int bottom, const char* title) const {
      c.rect(left, top, right, bottom, kPanel);
      for (double t = 0.0; t <= seconds; t += 1.0) c.line(x(t), top, x(t), bottom, kGrid);
      c.text(8, top + 16, title, 13, kInk);
    }
  };
  // The sheet's parts, top to bottom.
  void sheetMoments(Canvas& c) const;
  void sheetSpeech(const SheetAxis& ax) const;
  void sheetMotion(const SheetAxis& ax, const ReviewMetrics& r) const;
  void sheetMouth(const SheetAxis& ax, const FaceComparison& f, int qTop, int qBottom) const;
  void sheetBrows(const SheetAxis& ax, const FaceComparison& f) const;

  // The actor's face against the render over the first n frames (those the reference covers).
  FaceComparison compareFace(size_t n) const {
    const RenderCurves& head = motion.curves();
    FaceComparison f;
    f.note = trackNote;
    if (!track || !trackNote.empty() || head.pitch.empty()) {
      if (f.note.empty()) f.note = head.pitch.empty() ? "the character has no head bone" : "no actor track";
      return f;
    }
    n = std::min({n, track->frames.size(), head.pitch.size(), renderMouth.size()});
    if (n < 8) {
      f.note = "too few frames to compare";
      return f;
    }
    f.tracked = true;
    f.note.clear();
    f.faceShare = track->faceShare();
    std::vector<uint8_t> present;
    std::vector<float> mouth;
    for (size_t i = 0; i < n; ++i) {
      present.push_back(track->frames[i].face);
      mouth.push_back(track->frames[i].mouthOpen);
    }
    const auto filled = [&](const std::vector<float>& v) { return anim::fillGaps(std::span<const float>(v.data(), n), present); };
    const std::vector<float> actorMouth = anim::fillGaps(mouth, present);
    const std::span<const float> renderMouthN(renderMouth.data(), n);
    const int mouthLag = int(std::lround(0.3 * fps)), headLag = int(std::lround(fps));
    const anim::LagCorrelation sync = anim::bestLag(anim::differences(actorMouth), anim::differences(renderMouthN), mouthLag);
    f.lipSyncOffsetMs = 1000.0 * sync.lagFrames / fps;
    f.lipSyncCorrelation = sync.r;
    f.mouthCorrelation = anim::pearson(actorMouth, renderMouthN);
    const std::vector<float> aPitch = filled(track->smoothPitch), aRoll = filled(track->smoothRoll);
    const std::span<const float> rPitch(head.pitch.data(), n), rRoll(head.roll.data(), n);
    const double seconds = double(n) / fps;
    f.actorNodsPer10s = 10.0 * double(anim::findNods(aPitch, fps).size()) / seconds;
    f.renderNodsPer10s = 10.0 * double(anim::findNods(rPitch, fps).size()) / seconds;
    const std::vector<float> avP = velocity(aPitch, fps), avR = velocity(aRoll, fps);
    const std::vector<float> rvP = velocity(rPitch, fps), rvR = velocity(rRoll, fps);
    f.pitchCorrelation = anim::pearson(avP, rvP);
    f.rollCorrelation = anim::pearson(avR, rvR);
    const anim::LagCorrelation bp = anim::bestLag(avP, rvP, headLag), br = anim::bestLag(avR, rvR, headLag);
    f.pitchBestCorrelation = bp.r;
    f.pitchBestLagSeconds = bp.lagFrames / fps;
    f.rollBestCorrelation = br.r;
    f.rollBestLagSeconds = br.lagFrames / fps;
    // Pitch and roll: the generic face's yaw jitters by 2-3 degrees a frame on a still GRID
    // speaker (pitch and roll by under 1), which would read as power above 3 Hz.
    const std::span<const float> actorAxes[2] = {avP, avR}, renderAxes[2] = {rvP, rvR};
    f.actorHighPowerShare = anim::powerShareAbove(actorAxes, fps, 3.0);
    f.renderHighPowerShare = anim::powerShareAbove(renderAxes, fps, 3.0);
    compareBrows(f, n, filled(track->smoothBrowHeight));
    return f;
  }

  void compareBrows(FaceComparison& f, size_t n, const std::vector<float>& actorBrow) const {
    const double seconds = double(n) / fps;
    std::vector<float> faced;
    for (size_t i = 0; i < n; ++i)
      if (track->frames[i].face) faced.push_back(track->smoothBrowHeight[i]);
    f.actorBrowSd = anim::standardDeviation(faced);
    const std::vector<uint32_t> actorRaises = anim::findNods(actorBrow, fps, 0.02f, 0.5);
    size_t renderRaises = 0;
    for (double t : renderBrowRaises) renderRaises += t * fps < double(n);
    f.actorBrowRaisesPer10s = 10.0 * double(actorRaises.size()) / seconds;
    f.renderBrowRaisesPer10s = 10.0 * double(renderRaises) / seconds;
    const std::vector<uint32_t> accents = anim::pitchAccents(std::span<const float>(semitones.data(), n), std::span<const uint8_t>(voiced.data(), n), fps);
    f.pitchAccents = int(accents.size());
    const auto onAccent = [&](double t) {
      return std::any_of(accents.begin(), accents.end(), [&](uint32_t a) { return std::abs(double(a) / fps - t) <= 0.2 + 1e-9; });
    };
    size_t actorOn = 0, renderOn = 0;
    for (uint32_t r : actorRaises) actorOn += onAccent(double(r) / fps);
    for (double t : renderBrowRaises) renderOn += t * fps < double(n) && onAccent(t);
    f.actorBrowRaisesOnAccents = actorRaises.empty() ? 0.0 : double(actorOn) / double(actorRaises.size());
    f.renderBrowRaisesOnAccents = renderRaises ? double(renderOn) / double(renderRaises) : 0.0;
    const std::span<const float> render(renderBrow.data(), std::min(n, renderBrow.size()));
    f.browCorrelation = anim::pearson(actorBrow, render);
    const anim::LagCorrelation best = anim::bestLag(actorBrow, render, int(std::lround(fps)));
    f.browBestCorrelation = best.r;
    f.browBestLagSeconds = best.lagFrames / fps;
  }
};

Review::Review(const ReviewRequest& request, uint32_t renderWidth, uint32_t renderHeight, double fps)
    : impl_(std::make_unique<Impl>(request, renderWidth, renderHeight, fps)) {}
Review::~Review() = default;
double Review::referenceSeconds() const { return impl_->reader.seconds(); }
uint32_t Review::width() const { return impl_->width; }
uint32_t Review::height() const { return impl_->height; }

void Review::begin(const anim::Performance& performance, const audio::FeatureTrack& features, const Character& character,
                   uint32_t frameCount, double audioSeconds) {
  Impl& m = *impl_;
  m.frameCount = frameCount;
  m.audioSeconds = audioSeconds;
  m.events = performance.events();
  for (uint32_t i = 0; i < frameCount; ++i) {
    const bool inside = i < features.frames.size();
    m.envelope.push_back(inside ? features.frames[i].envelope : 0.0f);
    m.loudness.push_back(inside ? features.frames[i].loudness : 0.0f);
    m.semitones.push_back(inside && features.frames[i].voiced ? features.frames[i].semitones : 0.0f);
    m.pauses.push_back(!inside || features.frames[i].pause);
    m.voiced.push_back(inside && features.frames[i].voiced && !features.frames[i].pause);
    m.renderBrow.push_back(i < performance.browWeight().size() ? performance.browWeight()[i] : 0.0f);
  }
  for (const anim::PerformanceEvent& e : performance.events())
    if (e.kind == "brow") m.renderBrowRaises.push_back(e.peak);
  m.motion = RenderMotion(character, performance.rig(), frameCount, m.fps);
  const std::span<const float> aperture = performance.mouthOpen();
  for (uint32_t i = 0; i < frameCount; ++i) m.renderMouth.push_back(i < aperture.size() ? aperture[i] : 0.0f);
  try {
    // The actor's face, tracked at the footage's own rate (its real pictures, no repeats) and
    // interpolated to the render's frame times.
    m.track = m.request.track ? resampleTrack(*m.request.track, m.fps) : resampleTrack(trackActor(m.request.reference), m.fps);
    if (m.track->faceShare() < 0.5) {
      char note[160];
      std::snprintf(note, sizeof note, "a face in %.0f%% of the reference's frames (at least half needed)", 100.0 * m.track->faceShare());
      m.trackNote = note;
    }
  } catch (const Error& e) {
    m.trackNote = e.what();
  }
  m.buildStrip();
  // Sheet moments: the gestures' apexes, else the strongest nods, else evenly spaced; four at most.
  for (const anim::PerformanceEvent& e : m.events)
    if (e.kind == "gesture" && m.moments.size() < 4) m.moments.push_back({uint32_t(std::lround(e.peak * m.fps)), e.name, {}, {}});
  for (const anim::PerformanceEvent& e : m.events)
    if (e.kind == "nod" && m.moments.size() < 4) m.moments.push_back({uint32_t(std::lround(e.peak * m.fps)), "nod", {}, {}});
  for (uint32_t k = uint32_t(m.moments.size()); k < 4; ++k) m.moments.push_back({frameCount * (2 * k + 1) / 8, "", {}, {}});
  for (auto& mo : m.moments) mo.frame = std::min(mo.frame, frameCount - 1);
  std::sort(m.moments.begin(), m.moments.end(), [](const auto& a, const auto& b) { return a.frame < b.frame; });
  // Thumbnails 112 pixels high, or lower where the moments' actor | render pairs would not fit the
  // sheet's width side by side (a wide render beside a 4:3 actor ran off its right edge).
  const double pairAspect = double(m.actorW) / m.actorH + double(m.renderW) / m.renderH;
  const double room = double(kSheetWidth - 40 - 10 * int(m.moments.size() - 1)) / double(m.moments.size()) - 8.0;
  m.thumbH = uint32_t(std::clamp(std::floor(room / pairAspect), 16.0, 112.0)) & ~1u;
  m.thumbW = even(double(m.thumbH) * m.renderW / m.renderH);
  m.actorThumbW = even(double(m.thumbH) * m.actorW / m.actorH);
}

std::span<const std::byte> Review::compose(uint32_t frame, std::span<const std::byte> render) {
  Impl& m = *impl_;
  const double t = double(frame) / m.fps;
  const std::vector<uint8_t>& actor = m.reader.frameAt(t, m.actorW, m.actorH);
  const bool ended = m.reader.ended();
  // Motion is measured per picture the actor's camera took: a video at 25 fps shown at 30 repeats
  // frames, and a repeat is not stillness.
  const bool fresh = m.actor.empty() || m.reader.frameNumber() != m.lastNumber;
  m.actor.push_back(ended ? 0.0f : fresh ? m.actorMotion(actor) : m.actor.back());
  m.lastNumber = m.reader.frameNumber();
  for (uint32_t y = 0; y < m.actorH; ++y)
    std::memcpy(&m.canvas[(size_t(m.actorY + y) * m.width + m.actorX) * 4], &actor[size_t(y) * m.actorW * 4], size_t(m.actorW) * 4);
  if (m.request.overlay && m.track && frame < m.track->frames.size() && m.track->frames[frame].face) {
    Canvas c(int(m.width), int(m.height), m.canvas.data());
    const double sx = double(m.actorW) / m.track->width, sy = double(m.actorH) / m.track->height;
    const int dot = std::max(1, int(m.actorH / 240));
    for (const auto& p : m.track->frames[frame].landmarks) {
      const int x = int(m.actorX) + int(std::lround(p[0] * sx)), y = int(m.actorY) + int(std::lround(p[1] * sy));
      c.rect(x - dot, y - dot, x + dot + 1, y + dot + 1, {0.2f, 1.0f, 0.4f});
    }
  }
  const auto* px = reinterpret_cast<const uint8_t*>(render.data());
  for (uint32_t y = 0; y < m.renderH; ++y)
    std::memcpy(&m.canvas[(size_t(m.renderY + y) * m.width + m.renderX) * 4], &px[size_t(y) * m.renderW * 4], size_t(m.renderW) * 4);
  for (auto& mo : m.moments)
    if (mo.frame == frame) {
      mo.actorThumb = shrinkRgba8(actor.data(), m.actorW, m.actorH, m.actorThumbW, m.thumbH);
      mo.renderThumb = shrinkRgba8(px, m.renderW, m.renderH, m.thumbW, m.thumbH);
    }
  m.burnIn(frame, ended);
  return std::as_bytes(std::span<const uint8_t>(m.canvas));
}

void Review::posed(uint32_t frame, std::span<const anim::Transform> local) { impl_->motion.add(frame, local); }

ReviewMetrics Review::finish() {
  Impl& m = *impl_;
  m.motion.finish();
  const std::vector<float>& renderMotion = m.motion.curves().motion;
  ReviewMetrics r;
  r.audioSeconds = m.audioSeconds;
  r.referenceSeconds = m.reader.seconds();
  r.outputSeconds = double(m.frameCount) / m.fps;
  double speech = 0.0;
  for (uint8_t p : m.pauses) speech += p ? 0.0 : 1.0 / m.fps;
  int gestures = 0, nods = 0;
  for (const anim::PerformanceEvent& e : m.events) {
    gestures += e.kind == "gesture";
    nods += e.kind == "nod";
  }
  r.gesturesPer10s = speech > 0 ? 10.0 * gestures / speech : 0.0;
  r.nodsPer10s = speech > 0 ? 10.0 * nods / speech : 0.0;
  // Compare over the frames both exist: the actor's footage may end before the line.
  const size_t n = std::min(m.actor.size(), size_t(std::ceil(r.referenceSeconds * m.fps)));
  const std::span<const float> actor(m.actor.data(), n), render(renderMotion.data(), std::min(n, renderMotion.size()));
  r.renderStillness = anim::stillness(renderMotion);
  r.actorStillness = anim::stillness(actor);
  r.motionCorrelation = anim::pearson(actor, render);
  const anim::LagCorrelation best = anim::bestLag(actor, render, int(std::lround(m.fps)));
  r.bestLagCorrelation = best.r;
  r.bestLagSeconds = best.lagFrames / m.fps;
  const std::vector<uint32_t> onsets = anim::peakFrames(anim::onsetStrength(m.loudness), 1.0f);
  const uint32_t tolerance = uint32_t(std::lround(0.1 * m.fps));
  r.renderBeatAlignment = anim::beatAlignment(anim::peakFrames(renderMotion), onsets, tolerance);
  r.actorBeatAlignment = anim::beatAlignment(anim::peakFrames(actor), onsets, tolerance);
  r.face = m.compareFace(n);
  if (!m.request.sheet.empty()) m.writeSheet(r);
  return r;
}

// Thumbnails: actor | render at each moment.
void Review::Impl::sheetMoments(Canvas& c) const {
  constexpr int W = kSheetWidth;
  char line[320];
  // Thumbnails: actor | render at each moment.
  const int count = int(moments.size()), pairW = int(actorThumbW + thumbW) + 8;
  const int gap = count > 1 ? std::max(10, (W - 40 - count * pairW) / (count - 1)) : 0;
  for (size_t k = 0; k < moments.size(); ++k) {
    const Moment& mo = moments[k];
    const int x = 20 + int(k) * (pairW + gap), y = 72;
    if (!mo.actorThumb.empty()) c.paste(x, y, mo.actorThumb.data(), int(actorThumbW), int(thumbH));
    if (!mo.renderThumb.empty()) c.paste(x + int(actorThumbW) + 8, y, mo.renderThumb.data(), int(thumbW), int(thumbH));
    std::snprintf(line, sizeof(line), "%.2f s %s", mo.frame / fps, mo.label.c_str());
    c.text(x, y + int(thumbH) + 16, line, 13, kInk);
  }
}

// The speech: envelope, pitch and pauses, with the nods and gestures.
void Review::Impl::sheetSpeech(const SheetAxis& ax) const {
  Canvas& c = ax.c;
  const int fTop = 230, fBottom = 480;
  ax.panel(fTop, fBottom, "speech");
  for (size_t i = 0; i < pauses.size(); ++i)
    if (pauses[i]) c.rect(ax.f(i), fTop, ax.f(i + 1) + 1, fBottom, {0.92f, 0.92f, 0.94f});
  const float top = std::max(1e-4f, *std::max_element(envelope.begin(), envelope.end()));
  for (size_t i = 1; i < envelope.size(); ++i) {
    const int y0 = fBottom - 10 - int(envelope[i - 1] / top * 150.0f), y1 = fBottom - 10 - int(envelope[i] / top * 150.0f);
    c.line(ax.f(i - 1), y0, ax.f(i), y1, kEnvelope);
    if (semitones[i] != 0.0f && semitones[i - 1] != 0.0f)
      c.line(ax.f(i - 1), fTop + 50 - int(semitones[i - 1] * 4.0f), ax.f(i), fTop + 50 - int(semitones[i] * 4.0f), {0.1f, 0.55f, 0.25f});
  }
  for (const anim::PerformanceEvent& e : events) {
    if (e.kind == "nod") c.rect(ax.x(e.peak) - 1, fTop + 2, ax.x(e.peak) + 2, fTop + 14, kNod);
    if (e.kind == "gesture") {
      c.rect(ax.x(e.start), fTop + 16, std::max(ax.x(e.end), ax.x(e.start) + 2), fTop + 22, kGesture);
      c.text(ax.x(e.start), fTop + 36, e.name, 12, kInk);
    }
  }
  c.text(SheetAxis::left + 4, fBottom - 4, "envelope (blue), pitch in semitones (green), nods (orange), gestures (green bars), pauses (shaded)", 12, kInk);
}

// Motion: both curves scaled to their own 95th percentile, and the motion measures.
void Review::Impl::sheetMotion(const SheetAxis& ax, const ReviewMetrics& r) const {
  Canvas& c = ax.c;
  char line[320];
  const int mTop = 510, mBottom = 800;
  ax.panel(mTop, mBottom, "motion");
  auto curve = [&](const std::vector<float>& v, size_t n, Color ink) {
    std::vector<float> copy(v.begin(), v.begin() + long(n));
    const float scale = std::max(1e-6f, audio::quantile(copy, 0.95));
    for (size_t i = 1; i < n; ++i)
      c.line(ax.f(i - 1), mBottom - 8 - int(std::min(v[i - 1] / scale, 1.2f) * 220.0f), ax.f(i),
             mBottom - 8 - int(std::min(v[i] / scale, 1.2f) * 220.0f), ink);
  };
  curve(actor, std::min(actor.size(), size_t(std::ceil(r.referenceSeconds * fps))), kActorInk);
  const std::vector<float>& render = motion.curves().motion;
  curve(render, render.size(), kRenderInk);
  c.text(SheetAxis::left + 4, mTop + 18, "actor: frame difference of the face and upper body (red); render: head, neck, chest and arm speed (blue)", 12, kInk);
  for (double t = 0.0; t <= ax.seconds; t += 1.0) {
    std::snprintf(line, sizeof(line), "%.0f s", t);
    c.text(ax.x(t) - 8, mBottom + 16, line, 12, kInk);
  }
  std::snprintf(line, sizeof(line), "motion correlation r = %.2f at lag 0; best r = %.2f with the render %+.2f s %s", r.motionCorrelation,
                r.bestLagCorrelation, r.bestLagSeconds, r.bestLagSeconds >= 0 ? "late" : "early");
  c.text(20, 850, line, 15, kInk);
  std::snprintf(line, sizeof(line), "beats on speech onsets (within 100 ms): render %.0f%%, actor %.0f%%;  still: render %.0f%%, actor %.0f%% of frames",
                100 * r.renderBeatAlignment, 100 * r.actorBeatAlignment, 100 * r.renderStillness, 100 * r.actorStillness);
  c.text(20, 875, line, 15, kInk);
}

// The actor's mouth opening over the render's aperture, and the face measures.
void Review::Impl::sheetMouth(const SheetAxis& ax, const FaceComparison& f, int qTop, int qBottom) const {
  Canvas& c = ax.c;
  char line[320];
  const auto y = [&](float v) { return qBottom - 6 - int(std::lround(std::clamp(v, 0.0f, 1.0f) * float(qBottom - qTop - 30))); };
  for (size_t i = 1; i < track->frames.size() && i < frameCount; ++i)
    if (track->frames[i].face && track->frames[i - 1].face) c.line(ax.f(i - 1), y(track->smoothMouthOpen[i - 1] / 0.5f), ax.f(i), y(track->smoothMouthOpen[i] / 0.5f), kActorInk);
  for (size_t i = 1; i < renderMouth.size(); ++i) c.line(ax.f(i - 1), y(renderMouth[i - 1]), ax.f(i), y(renderMouth[i]), kRenderInk);
  c.text(SheetAxis::left + 4, qTop + 16, "actor: inner-lip opening / inter-ocular distance, 0..0.5 (red); render: lip-sync aperture, 0..1 (blue)", 12, kInk);
  std::snprintf(line, sizeof(line), "lip sync: the render's mouth %+.0f ms %s the actor's (r = %.2f); mouth r = %.2f at lag 0; face in %.0f%% of frames",
                f.lipSyncOffsetMs, f.lipSyncOffsetMs >= 0 ? "after" : "before", f.lipSyncCorrelation, f.mouthCorrelation, 100 * f.faceShare);
  c.text(20, 1030, line, 15, kInk);
  std::snprintf(line, sizeof(line),
                "nods per 10 s: render %.1f, actor %.1f;  head velocity r: pitch %.2f (best %.2f at %+.2f s), roll %.2f (best %.2f at %+.2f s);  "
                "power above 3 Hz: render %.0f%%, actor %.0f%%",
                f.renderNodsPer10s, f.actorNodsPer10s, f.pitchCorrelation, f.pitchBestCorrelation, f.pitchBestLagSeconds, f.rollCorrelation,
                f.rollBestCorrelation, f.rollBestLagSeconds, 100 * f.renderHighPowerShare, 100 * f.actorHighPowerShare);
  c.text(20, 1055, line, 13, kInk);
}

// Brows: the actor's height about its median, the render's weight, the line's pitch accents.
void Review::Impl::sheetBrows(const SheetAxis& ax, const FaceComparison& f) const {
  Canvas& c = ax.c;
  char line[320];
  const int bTop = 1070, bBottom = 1160;
  ax.panel(bTop, bBottom, "brows");
  std::vector<float> faced;
  for (size_t i = 0; i < track->frames.size() && i < frameCount; ++i)
    if (track->frames[i].face) faced.push_back(track->smoothBrowHeight[i]);
  const float median = faced.empty() ? 0.0f : audio::quantile(faced, 0.5);
  const auto yb = [&](float v) { return bBottom - 6 - int(std::lround(std::clamp(v, 0.0f, 1.0f) * float(bBottom - bTop - 24))); };
  for (size_t i = 1; i < track->frames.size() && i < frameCount; ++i)
    if (track->frames[i].face && track->frames[i - 1].face)
      c.line(ax.f(i - 1), yb(0.5f + (track->smoothBrowHeight[i - 1] - median) / 0.1f), ax.f(i), yb(0.5f + (track->smoothBrowHeight[i] - median) / 0.1f), kActorInk);
  for (size_t i = 1; i < renderBrow.size(); ++i) c.line(ax.f(i - 1), yb(renderBrow[i - 1]), ax.f(i), yb(renderBrow[i]), kRenderInk);
  for (uint32_t a : anim::pitchAccents(semitones, voiced, fps)) c.rect(ax.f(a) - 1, bTop + 2, ax.f(a) + 2, bTop + 10, {0.1f, 0.55f, 0.25f});
  c.text(SheetAxis::left + 4, bTop + 22, "actor: brow height about its median, +-0.05 inter-ocular (red); render: brow weight 0..1 (blue); pitch accents (green)", 12, kInk);
  std::snprintf(line, sizeof(line),
                "brow raises per 10 s: render %.1f, actor %.1f; on a pitch accent (200 ms): render %.0f%%, actor %.0f%% of %d accents; "
                "brow r = %.2f (best %.2f at %+.2f s); actor brow SD %.3f",
                f.renderBrowRaisesPer10s, f.actorBrowRaisesPer10s, 100 * f.renderBrowRaisesOnAccents, 100 * f.actorBrowRaisesOnAccents, f.pitchAccents,
                f.browCorrelation, f.browBestCorrelation, f.browBestLagSeconds, f.actorBrowSd);
  c.text(20, 1185, line, 13, kInk);
}

void Review::Impl::writeSheet(const ReviewMetrics& r) {
  constexpr int W = kSheetWidth, H = 1210;
  Canvas c(W, H, {1.0f, 1.0f, 1.0f});
  char line[320];
  c.text(20, 30, request.lineId + " - review against " + request.reference.filename().string(), 20, kInk);
  std::snprintf(line, sizeof(line), "audio %.2f s, reference %.2f s, output %.2f s; %.1f gestures and %.1f nods per 10 s of speech", r.audioSeconds,
                r.referenceSeconds, r.outputSeconds, r.gesturesPer10s, r.nodsPer10s);
  c.text(20, 54, line, 14, kInk);
  sheetMoments(c);
  const SheetAxis ax{c, double(frameCount) / fps, fps};
  sheetSpeech(ax);
  sheetMotion(ax, r);
  // The actor's face against the render: mouth opening and aperture, then the measures.
  const int qTop = 895, qBottom = 1000;
  ax.panel(qTop, qBottom, "mouth");
  if (r.face.tracked) {
    sheetMouth(ax, r.face, qTop, qBottom);
    sheetBrows(ax, r.face);
  } else {
    c.text(SheetAxis::left + 4, qTop + 40, "no face measured on the actor: " + r.face.note, 13, kInk);
  }
  c.writePng(request.sheet);
}

}  // namespace prosody::jobs
