// Face tracking after dlib's own face_landmark_detection_ex (detector, then the shape predictor in
// the detector's box) and OpenCV's solvePnP head-pose recipe with a six-point generic face. Between
// detections the predictor is given the box the last frame's landmarks imply (the detector's box
// bears a fixed relation to the landmarks it was fitted from), which is what keeps a long 1080p
// reference at a few milliseconds a frame.
#include "jobs/review/actor_track.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "animation/audio/speech_frames.h"
#include "animation/lipsync.h"
#include "animation/audio/loudness.h"
#include "animation/review_metrics.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/output.h"
#include "jobs/media/video_decode.h"
#include "jobs/review/canvas.h"

namespace prosody::jobs {
namespace {

constexpr uint32_t kMaxWidth = 640;

// The landmark model is ~100 MB: loaded once per process and shared (prediction is const).
std::shared_ptr<const dlib::shape_predictor> landmarkModel() {
  static std::mutex mutex;
  static std::shared_ptr<const dlib::shape_predictor> model;
  std::lock_guard lock(mutex);
  if (model) return model;
  const std::filesystem::path path = faceLandmarkModel();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error(Exit::Unavailable, path.string() + ": dlib's 68-point face landmark model is missing (Debian: libdlib-data; or set PROSODY_FACE_LANDMARKS)");
  auto sp = std::make_shared<dlib::shape_predictor>();
  try {
    dlib::deserialize(path.string()) >> *sp;
  } catch (const std::exception& e) {
    throw Error(Exit::Unavailable, path.string() + ": not a dlib shape predictor (" + e.what() + ")");
  }
  model = sp;
  return model;
}

struct Point {
  float x = 0, y = 0;
};
float dist(Point a, Point b) { return std::hypot(a.x - b.x, a.y - b.y); }
Point mid(std::span<const Point> p) {
  Point m;
  for (const Point& q : p) m.x += q.x / float(p.size()), m.y += q.y / float(p.size());
  return m;
}

// The generic face in the camera's axes (x right, y down, z away from the camera), millimetres-ish,
// nose tip at the origin: chin, eye outer corners (landmarks 36, 45), mouth corners (48, 54).
const std::vector<cv::Point3d> kFaceModel = {{0.0, 0.0, 0.0},      {0.0, 330.0, 65.0},   {-225.0, -170.0, 135.0},
                                             {225.0, -170.0, 135.0}, {-150.0, 150.0, 125.0}, {150.0, 150.0, 125.0}};
constexpr int kModelLandmarks[6] = {30, 8, 36, 45, 48, 54};

void measure(FaceFrame& f, uint32_t width, uint32_t height) {
  std::array<Point, 68> p;
  for (size_t i = 0; i < 68; ++i) p[i] = {f.landmarks[i][0], f.landmarks[i][1]};
  const Point rightEye = mid(std::span<const Point>(&p[36], 6)), leftEye = mid(std::span<const Point>(&p[42], 6));
  const float iod = std::max(1e-3f, dist(rightEye, leftEye));
  f.mouthOpen = (dist(p[61], p[67]) + dist(p[62], p[66]) + dist(p[63], p[65])) / 3.0f / iod;
  f.mouthWidth = dist(p[48], p[54]) / iod;
  // Up the face: perpendicular to the line between the eyes' corners (36, 39 and 42, 45: the lids'
  // points would carry every blink into the brows), towards the brows.
  const Point rightCorners{(p[36].x + p[39].x) / 2.0f, (p[36].y + p[39].y) / 2.0f}, leftCorners{(p[42].x + p[45].x) / 2.0f, (p[42].y + p[45].y) / 2.0f};
  const float span = std::max(1e-3f, dist(rightCorners, leftCorners));
  Point up{-(leftCorners.y - rightCorners.y) / span, (leftCorners.x - rightCorners.x) / span};
  const Point centre{(leftCorners.x + rightCorners.x) / 2.0f, (leftCorners.y + rightCorners.y) / 2.0f};
  const Point brows = mid(std::span<const Point>(&p[17], 10));
  if ((brows.x - centre.x) * up.x + (brows.y - centre.y) * up.y < 0.0f) up = {-up.x, -up.y};
  float above = 0.0f;
  for (size_t k = 17; k <= 26; ++k) above += ((p[k].x - centre.x) * up.x + (p[k].y - centre.y) * up.y) / 10.0f;
  f.browHeight = above / span;
  std::vector<cv::Point2d> image;
  for (int k : kModelLandmarks) image.emplace_back(p[size_t(k)].x, p[size_t(k)].y);
  const double focal = width;
  const cv::Matx33d camera(focal, 0, width / 2.0, 0, focal, height / 2.0, 0, 0, 1);
  cv::Vec3d rvec, tvec;
  if (!cv::solvePnP(kFaceModel, image, camera, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) return;
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  f.pitch = float(std::atan2(r(2, 1), r(2, 2)) * 180.0 / std::numbers::pi);
  f.yaw = float(std::atan2(-r(2, 0), std::hypot(r(2, 1), r(2, 2))) * 180.0 / std::numbers::pi);
  f.roll = float(std::atan2(r(1, 0), r(0, 0)) * 180.0 / std::numbers::pi);
}

std::vector<float> binomial5(const ActorTrack& t, float FaceFrame::*field) {
  static constexpr float kTaps[5] = {1, 4, 6, 4, 1};
  std::vector<float> out(t.frames.size(), 0.0f);
  for (size_t i = 0; i < t.frames.size(); ++i) {
    if (!t.frames[i].face) continue;
    float sum = 0, weight = 0;
    for (int k = -2; k <= 2; ++k) {
      const long j = long(i) + k;
      if (j < 0 || j >= long(t.frames.size()) || !t.frames[size_t(j)].face) continue;
      sum += kTaps[k + 2] * t.frames[size_t(j)].*field;
      weight += kTaps[k + 2];
    }
    out[i] = sum / weight;
  }
  return out;
}

void smooth(ActorTrack& t) {
  t.smoothPitch = binomial5(t, &FaceFrame::pitch);
  t.smoothYaw = binomial5(t, &FaceFrame::yaw);
  t.smoothRoll = binomial5(t, &FaceFrame::roll);
  t.smoothMouthOpen = binomial5(t, &FaceFrame::mouthOpen);
  t.smoothBrowHeight = binomial5(t, &FaceFrame::browHeight);
}

}  // namespace

double ActorTrack::faceShare() const {
  if (frames.empty()) return 0.0;
  return double(std::count_if(frames.begin(), frames.end(), [](const FaceFrame& f) { return f.face; })) / double(frames.size());
}

std::filesystem::path faceLandmarkModel() {
  if (const char* env = std::getenv("PROSODY_FACE_LANDMARKS"); env && *env) return env;
  return PROSODY_FACE_LANDMARKS;
}

struct FaceTracker::Impl {
  uint32_t redetectEvery;
  std::shared_ptr<const dlib::shape_predictor> model = landmarkModel();
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::array2d<unsigned char> gray;
  std::vector<uint8_t> small;
  bool tracking = false;
  uint32_t sinceDetection = 0, detections = 0;
  float lastIod = 0;
  // The last detector box relative to its landmarks' bounds: offset and scale, to follow the face.
  float boxDx = 0, boxDy = 0, boxScaleW = 1, boxScaleH = 1;
  dlib::rectangle last;

  static dlib::rectangle bounds(const dlib::full_object_detection& s) {
    long x0 = s.part(0).x(), x1 = x0, y0 = s.part(0).y(), y1 = y0;
    for (unsigned i = 1; i < s.num_parts(); ++i) {
      x0 = std::min(x0, s.part(i).x()), x1 = std::max(x1, s.part(i).x());
      y0 = std::min(y0, s.part(i).y()), y1 = std::max(y1, s.part(i).y());
    }
    return dlib::rectangle(x0, y0, x1, y1);
  }
};

FaceTracker::FaceTracker(uint32_t redetectEvery) : impl_(std::make_unique<Impl>()) { impl_->redetectEvery = std::max(1u, redetectEvery); }
FaceTracker::~FaceTracker() = default;
uint32_t FaceTracker::detections() const { return impl_->detections; }

FaceFrame FaceTracker::next(const uint8_t* rgba, uint32_t width, uint32_t height) {
  Impl& m = *impl_;
  if (width > kMaxWidth) {
    const uint32_t h = std::max<uint32_t>(1, uint32_t(std::lround(double(height) * kMaxWidth / width)));
    m.small = shrinkRgba8(rgba, width, height, kMaxWidth, h);
    rgba = m.small.data();
    width = kMaxWidth;
    height = h;
  }
  m.gray.set_size(long(height), long(width));
  for (uint32_t y = 0; y < height; ++y)
    for (uint32_t x = 0; x < width; ++x) {
      const uint8_t* p = rgba + (size_t(y) * width + x) * 4;
      m.gray[long(y)][long(x)] = uint8_t((299 * p[0] + 587 * p[1] + 114 * p[2] + 500) / 1000);
    }
  FaceFrame f;
  dlib::rectangle box;
  const bool detect = !m.tracking || m.sinceDetection >= m.redetectEvery;
  if (detect) {
    const std::vector<dlib::rectangle> faces = m.detector(m.gray);
    ++m.detections;
    m.sinceDetection = 0;
    if (faces.empty()) {
      m.tracking = false;
      return f;
    }
    // The face being followed, when there is one (nearest the last box's centre); else the largest.
    const auto distance = [&](const dlib::rectangle& r) { return (dlib::center(r) - dlib::center(m.last)).length_squared(); };
    box = m.tracking ? *std::min_element(faces.begin(), faces.end(), [&](const auto& a, const auto& b) { return distance(a) < distance(b); })
                     : *std::max_element(faces.begin(), faces.end(), [](const auto& a, const auto& b) { return a.area() < b.area(); });
    f.detected = true;
  } else {
    box = m.last;
  }
  const dlib::full_object_detection shape = (*m.model)(m.gray, box);
  for (unsigned i = 0; i < 68 && i < shape.num_parts(); ++i) f.landmarks[i] = {float(shape.part(i).x()), float(shape.part(i).y())};
  const dlib::rectangle lm = Impl::bounds(shape);
  f.face = true;
  f.box = {float(box.left()), float(box.top()), float(box.width()), float(box.height())};
  measure(f, width, height);
  const Point re{(f.landmarks[36][0] + f.landmarks[39][0]) / 2, (f.landmarks[36][1] + f.landmarks[39][1]) / 2};
  const Point le{(f.landmarks[42][0] + f.landmarks[45][0]) / 2, (f.landmarks[42][1] + f.landmarks[45][1]) / 2};
  const float iod = dist(re, le);
  // Lost: the landmarks leave the frame or the face's scale jumps; detect again on the next frame.
  const long lw = long(lm.width()), lh = long(lm.height());
  const bool inside = lm.left() >= -lw / 4 && lm.top() >= -lh / 4 && lm.right() < long(width) + lw / 4 && lm.bottom() < long(height) + lh / 4;
  if (!f.detected && (!inside || iod < 0.7f * m.lastIod || iod > 1.4f * m.lastIod || iod < 4.0f)) {
    m.tracking = false;  // this frame's fit is not trusted: find the face afresh
    return next(rgba, width, height);
  }
  if (f.detected) {
    m.boxDx = float(box.left() - lm.left()) / float(std::max(1L, long(lm.width())));
    m.boxDy = float(box.top() - lm.top()) / float(std::max(1L, long(lm.height())));
    m.boxScaleW = float(box.width()) / float(std::max(1L, long(lm.width())));
    m.boxScaleH = float(box.height()) / float(std::max(1L, long(lm.height())));
    m.lastIod = iod;
  }
  const float w = float(lm.width()) * m.boxScaleW, h = float(lm.height()) * m.boxScaleH;
  const float x = float(lm.left()) + m.boxDx * float(lm.width()), y = float(lm.top()) + m.boxDy * float(lm.height());
  m.last = dlib::rectangle(long(std::lround(x)), long(std::lround(y)), long(std::lround(x + w)), long(std::lround(y + h)));
  m.tracking = true;
  ++m.sinceDetection;
  return f;
}

ActorTrack trackActor(const std::filesystem::path& video, const std::function<void(uint32_t, uint32_t)>& progress) {
  VideoReader reader(video);
  ActorTrack t;
  t.source = video;
  t.fps = reader.fps();
  if (!(t.fps > 0.0 && t.fps <= 1000.0)) t.fps = 25.0;
  t.width = reader.width();
  t.height = reader.height();
  FaceTracker tracker;
  const auto frames = uint32_t(std::max(1.0, std::ceil(reader.seconds() * t.fps - 1e-6)));
  for (uint32_t i = 0; i < frames; ++i) {
    const double time = double(i) / t.fps;
    const std::vector<uint8_t>& rgba = reader.frameAt(time, t.width, t.height);
    if (reader.ended() && i > 0) break;
    FaceFrame f = tracker.next(rgba.data(), t.width, t.height);
    f.time = time;
    t.frames.push_back(f);
    if (progress) progress(i + 1, frames);
  }
  if (t.width > kMaxWidth) {  // the landmarks are in the analysed frame's pixels
    t.height = std::max<uint32_t>(1, uint32_t(std::lround(double(t.height) * kMaxWidth / t.width)));
    t.width = kMaxWidth;
  }
  t.detections = tracker.detections();
  smooth(t);
  return t;
}

ActorTrack resampleTrack(const ActorTrack& track, double fps) {
  if (track.frames.empty() || !(fps > 0.0) || std::abs(fps - track.fps) < 1e-9) return track;
  ActorTrack t;
  t.source = track.source;
  t.width = track.width;
  t.height = track.height;
  t.fps = fps;
  t.detections = track.detections;
  const size_t last = track.frames.size() - 1;
  const auto frames = uint32_t(std::max(1.0, std::ceil(double(track.frames.size()) / track.fps * fps - 1e-6)));
  for (uint32_t i = 0; i < frames; ++i) {
    const double x = double(i) * track.fps / fps;  // in the track's frames
    const auto k = size_t(std::min(double(last), std::floor(x + 1e-9)));
    const double a = std::clamp(x - double(k), 0.0, 1.0);
    FaceFrame f = track.frames[k];
    const FaceFrame& next = track.frames[std::min(last, k + 1)];
    if (f.face && next.face && a > 1e-9) {
      const auto lerp = [&](float FaceFrame::*v) { f.*v = static_cast<float>(double(f.*v) + a * double(next.*v - f.*v)); };
      for (float FaceFrame::*v : {&FaceFrame::pitch, &FaceFrame::yaw, &FaceFrame::roll, &FaceFrame::mouthOpen, &FaceFrame::mouthWidth, &FaceFrame::browHeight}) lerp(v);
    }
    f.time = double(i) / fps;
    t.frames.push_back(f);
  }
  smooth(t);
  return t;
}

std::vector<float> footageEnvelope(const ActorTrack& t) {
  DecodedAudio audio;
  try {
    audio = decodeAudio(t.source);
  } catch (const Error& e) {
    if (e.code() == Exit::DataErr) return {};  // no audio track: nothing to sync against
    throw;
  }
  const audio::SpeechAnalysis speech = audio::analyzeSpeech(audio.mono, audio.sampleRate);
  return anim::speechEnvelope(speech, t.fps, uint32_t(t.frames.size()));
}

AudioSync audioSync(const ActorTrack& t, std::span<const float> envelope) {
  AudioSync s;
  if (envelope.empty() || t.frames.empty() || t.faceShare() < 0.5) return s;
  std::vector<uint8_t> present;
  std::vector<float> mouth;
  for (const FaceFrame& f : t.frames) {
    present.push_back(f.face);
    mouth.push_back(f.mouthOpen);  // raw
  }
  // Changes, not levels: lips part before the sound and often rest apart in a silence (GRID's
  // speakers breathe in open-mouthed), which would pull a correlation of levels towards the
  // silences; how the opening changes follows the envelope's syllables.
  const std::vector<float> opening = anim::differences(anim::fillGaps(mouth, present)), sound = anim::differences(envelope);
  const size_t n = std::min(opening.size(), sound.size());
  const std::span<const float> a(sound.data(), n), b(opening.data(), n);
  const anim::LagCorrelation best = anim::bestLag(a, b, int(std::lround(0.3 * t.fps)));
  s.measured = true;
  s.offsetMs = 1000.0 * best.lagFrames / t.fps;
  s.r = best.r;
  s.rAtZero = anim::pearson(a, b);
  return s;
}

FaceStatistics faceStatistics(const ActorTrack& t) {
  FaceStatistics s;
  std::vector<float> pitch, yaw, roll, brow, speed;
  for (size_t i = 0; i < t.frames.size(); ++i) {
    if (!t.frames[i].face) continue;
    pitch.push_back(t.smoothPitch[i]);
    yaw.push_back(t.smoothYaw[i]);
    roll.push_back(t.smoothRoll[i]);
    brow.push_back(t.smoothBrowHeight[i]);
    if (i > 0 && t.frames[i - 1].face)
      speed.push_back(static_cast<float>(std::sqrt(std::pow(t.smoothPitch[i] - t.smoothPitch[i - 1], 2.0f) + std::pow(t.smoothYaw[i] - t.smoothYaw[i - 1], 2.0f) +
                                                   std::pow(t.smoothRoll[i] - t.smoothRoll[i - 1], 2.0f)) * t.fps));
  }
  s.frames = pitch.size();
  s.seconds = t.fps > 0.0 ? double(t.frames.size()) / t.fps : 0.0;
  s.pitchSd = anim::standardDeviation(pitch);
  s.yawSd = anim::standardDeviation(yaw);
  s.rollSd = anim::standardDeviation(roll);
  s.browSd = anim::standardDeviation(brow);
  if (!speed.empty()) {
    s.speedMedian = audio::quantile(speed, 0.5);
    s.speed90 = audio::quantile(speed, 0.9);
  }
  const double faceSeconds = t.fps > 0.0 ? double(s.frames) / t.fps : 0.0;
  if (faceSeconds > 0.0) s.browRaisesPer10s = 10.0 * double(anim::findNods(brow, t.fps, 0.02f, 0.5).size()) / faceSeconds;
  return s;
}

void writeActorTrack(const std::filesystem::path& path, const ActorTrack& t, const AudioSync& sync) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  std::string text;
  const auto r4 = [](double v) { return std::round(v * 10000.0) / 10000.0; };
  if (ext == ".csv") {
    std::ostringstream o;
    o << "frame,time,face,detected,box_x,box_y,box_w,box_h,pitch,yaw,roll,mouth_open,mouth_width,pitch_smooth,yaw_smooth,roll_smooth,mouth_open_smooth,brow_height,brow_height_smooth";
    for (int i = 0; i < 68; ++i) o << ",x" << i << ",y" << i;
    o << "\n";
    for (size_t i = 0; i < t.frames.size(); ++i) {
      const FaceFrame& f = t.frames[i];
      o << i << "," << r4(f.time) << "," << int(f.face) << "," << int(f.detected) << "," << f.box[0] << "," << f.box[1] << "," << f.box[2] << ","
        << f.box[3] << "," << r4(f.pitch) << "," << r4(f.yaw) << "," << r4(f.roll) << "," << r4(f.mouthOpen) << "," << r4(f.mouthWidth) << ","
        << r4(t.smoothPitch[i]) << "," << r4(t.smoothYaw[i]) << "," << r4(t.smoothRoll[i]) << "," << r4(t.smoothMouthOpen[i]) << ","
        << r4(f.browHeight) << "," << r4(t.smoothBrowHeight[i]);
      for (const auto& p : f.landmarks) o << "," << p[0] << "," << p[1];
      o << "\n";
    }
    text = o.str();
  } else if (ext == ".json") {
    nlohmann::json frames = nlohmann::json::array();
    for (size_t i = 0; i < t.frames.size(); ++i) {
      const FaceFrame& f = t.frames[i];
      nlohmann::json j = {{"frame", i}, {"time", r4(f.time)}, {"face", f.face}};
      if (f.face) {
        nlohmann::json lm = nlohmann::json::array();
        for (const auto& p : f.landmarks) lm.push_back({p[0], p[1]});
        j.update({{"detected", f.detected}, {"box", f.box}, {"pitch", r4(f.pitch)}, {"yaw", r4(f.yaw)}, {"roll", r4(f.roll)},
                  {"mouthOpen", r4(f.mouthOpen)}, {"mouthWidth", r4(f.mouthWidth)}, {"browHeight", r4(f.browHeight)},
                  {"smooth", {{"pitch", r4(t.smoothPitch[i])}, {"yaw", r4(t.smoothYaw[i])}, {"roll", r4(t.smoothRoll[i])}, {"mouthOpen", r4(t.smoothMouthOpen[i])},
                              {"browHeight", r4(t.smoothBrowHeight[i])}}},
                  {"landmarks", lm}});
      }
      frames.push_back(j);
    }
    const nlohmann::json doc = {
        {"source", t.source.string()},
        {"width", t.width},
        {"height", t.height},
        {"fps", t.fps},
        {"faceShare", r4(t.faceShare())},
        {"detections", t.detections},
        {"statistics", [&] {
           const FaceStatistics st = faceStatistics(t);
           return nlohmann::json{{"framesWithFace", st.frames}, {"headPitchSd", r4(st.pitchSd)}, {"headYawSd", r4(st.yawSd)}, {"headRollSd", r4(st.rollSd)},
                                 {"headSpeedMedian", r4(st.speedMedian)}, {"headSpeed90", r4(st.speed90)}, {"browHeightSd", r4(st.browSd)},
                                 {"browRaisesPer10s", r4(st.browRaisesPer10s)}};
         }()},
        {"audioSync", sync.measured ? nlohmann::json{{"offsetMs", r4(sync.offsetMs)}, {"r", r4(sync.r)}, {"rAtZero", r4(sync.rAtZero)},
                                                     {"meaning", "lag within +-300 ms at which the mouth opening best follows the footage's speech envelope; > 0: the mouth moves after the sound"}}
                                    : nlohmann::json()},
        {"model", {{"detector", "dlib HOG frontal face detector"}, {"landmarks", "dlib shape predictor, iBUG 300-W 68 points"},
                   {"pose", "OpenCV solvePnP (iterative), six-point generic face; focal length = frame width, centred, no distortion"},
                   {"units", "degrees; pitch > 0 looks down, yaw > 0 turns toward the image's left, roll > 0 clockwise; mouth and brow height / inter-ocular distance"},
                   {"smoothing", "centred 5-tap binomial (1 4 6 4 1)/16 over frames with a face"}}},
        {"frames", frames}};
    writeJsonAtomically(path, doc);
    return;
  } else {
    throw Error(Exit::Usage, "--out " + path.string() + ": expected a .json or .csv file");
  }
  writeFileAtomically(path, text.data(), text.size());
}

void plotActorTrack(const std::filesystem::path& path, const ActorTrack& t) {
  constexpr int W = 1200, H = 520, left = 70, right = W - 20;
  Canvas c(W, H, {1.0f, 1.0f, 1.0f});
  const Color ink{0.15f, 0.15f, 0.18f}, mouth{0.80f, 0.30f, 0.25f}, pitch{0.20f, 0.40f, 0.80f}, roll{0.10f, 0.60f, 0.30f},
      yaw{0.55f, 0.35f, 0.75f}, none{0.88f, 0.88f, 0.90f}, grid{0.85f, 0.85f, 0.87f};
  char line[256];
  std::snprintf(line, sizeof line, "%s - face in %.0f%% of %zu frames at %.2f fps, %u detections", t.source.filename().string().c_str(), 100 * t.faceShare(),
                t.frames.size(), t.fps, t.detections);
  c.text(20, 28, line, 16, ink);
  const size_t n = std::max<size_t>(t.frames.size(), 1);
  auto x = [&](size_t i) { return left + int(std::lround(double(i) / double(n) * (right - left))); };
  auto panel = [&](int top, int bottom, const char* title) {
    c.rect(left, top, right, bottom, {0.965f, 0.965f, 0.97f});
    for (size_t i = 0; i < t.frames.size(); ++i)
      if (!t.frames[i].face) c.rect(x(i), top, x(i + 1) + 1, bottom, none);
    for (double s = 0; s * t.fps < double(n); s += 1.0) c.line(x(size_t(s * t.fps)), top, x(size_t(s * t.fps)), bottom, grid);
    c.text(8, top + 16, title, 13, ink);
  };
  auto curve = [&](std::span<const float> v, int top, int bottom, float lo, float hi, Color colour) {
    for (size_t i = 1; i < v.size(); ++i) {
      if (!t.frames[i].face || !t.frames[i - 1].face) continue;
      const auto y = [&](float value) { return bottom - int(std::lround((std::clamp(value, lo, hi) - lo) / (hi - lo) * float(bottom - top))); };
      c.line(x(i - 1), y(v[i - 1]), x(i), y(v[i]), colour);
    }
  };
  panel(50, 250, "mouth");
  curve(t.smoothMouthOpen, 50, 250, 0.0f, 0.6f, mouth);
  c.text(left + 6, 66, "inner-lip opening / inter-ocular distance (0 .. 0.6), smoothed; no face: shaded", 12, ink);
  panel(280, 480, "head");
  curve(t.smoothPitch, 280, 480, -20.0f, 20.0f, pitch);
  curve(t.smoothRoll, 280, 480, -20.0f, 20.0f, roll);
  curve(t.smoothYaw, 280, 480, -20.0f, 20.0f, yaw);
  c.text(left + 6, 296, "degrees (-20 .. 20): pitch, > 0 down (blue); roll (green); yaw (purple)", 12, ink);
  for (double s = 0; s * t.fps < double(n); s += 1.0) {
    std::snprintf(line, sizeof line, "%.0f s", s);
    c.text(x(size_t(s * t.fps)) - 8, 500, line, 12, ink);
  }
  c.writePng(path);
}

}  // namespace prosody::jobs
