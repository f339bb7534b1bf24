// The actor measured from their footage: per video frame the face box, dlib's 68 landmarks (its HOG
// frontal face detector and the iBUG 300-W shape predictor Debian ships in libdlib-data), head pose
// from the landmarks with OpenCV's solvePnP against a generic face, and the mouth's opening and
// width over the inter-ocular distance. See jobs/review/README.md.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace prosody::jobs {

struct FaceFrame {
  double time = 0.0;      // seconds from the first frame
  bool face = false;      // false: no face in this frame; every value below is 0, never invented
  bool detected = false;  // the detector ran and found it (else tracked from the last frame's landmarks)
  std::array<float, 4> box{};                // x, y, width, height in the frame's pixels
  std::array<std::array<float, 2>, 68> landmarks{};  // iBUG 68-point order, pixels
  // Degrees, camera's view: pitch > 0 looks down, yaw > 0 turns the face toward the image's left,
  // roll > 0 tilts the head clockwise on screen. Camera assumed: focal length = frame width,
  // principal point at the centre, no lens distortion. The generic face gives absolute angles a
  // bias of its own (GRID's speakers, facing the camera, read 17-29 degrees of yaw and -7 to -10 of
  // pitch); changes of pose, which the comparisons use, do not carry it.
  float pitch = 0.0f, yaw = 0.0f, roll = 0.0f;
  float mouthOpen = 0.0f;   // inner lips apart (mean of the three inner pairs) / inter-ocular distance
  float mouthWidth = 0.0f;  // mouth corners apart / inter-ocular distance
  // The brows over the eyes: the mean height of landmarks 17-26 above the line through the eyes'
  // corners (36, 39 and 42, 45; the lids move in a blink), perpendicular to it, over the distance
  // between the eyes (about 0.3-0.5 on a face at rest).
  float browHeight = 0.0f;
};

struct ActorTrack {
  std::filesystem::path source;
  uint32_t width = 0, height = 0;  // the frames the landmarks are in
  double fps = 0.0;                // frames per second of the track
  std::vector<FaceFrame> frames;   // raw values
  // The stated filter, over frames with a face: a centred 5-tap binomial (1 4 6 4 1)/16, taps
  // without a face left out and the rest renormalised; 0 where there is no face.
  std::vector<float> smoothPitch, smoothYaw, smoothRoll, smoothMouthOpen, smoothBrowHeight;
  uint32_t detections = 0;         // frames the detector ran on
  double faceShare() const;        // frames with a face / all frames
};

// Where the landmark model is (libdlib-data), from the build; PROSODY_FACE_LANDMARKS overrides it.
std::filesystem::path faceLandmarkModel();

// Tracks the face frame by frame: detects on the first frame, every `redetectEvery` frames and
// whenever tracking is lost (no face, a box leaving the frame, the inter-ocular distance jumping);
// between, the landmarks are fitted in a box following the last frame's landmarks. Frames wider
// than 640 pixels are analysed at 640 wide (landmarks reported at that size).
class FaceTracker {
 public:
  explicit FaceTracker(uint32_t redetectEvery = 10);  // throws Error(Unavailable) without the model
  ~FaceTracker();
  FaceTracker(const FaceTracker&) = delete;
  FaceTracker& operator=(const FaceTracker&) = delete;
  FaceFrame next(const uint8_t* rgba, uint32_t width, uint32_t height);
  uint32_t detections() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The actor's track from any video ffmpeg reads, at the video's own rate (its pictures, none
// repeated; 25 fps where the file states no usable rate); resampleTrack for any other rate.
// Throws Error NoInput / DataErr naming the file.
ActorTrack trackActor(const std::filesystem::path& video, const std::function<void(uint32_t done, uint32_t total)>& progress = {});
// A track made at one rate, sampled at another over the same duration: frame i is the track's frame
// at or before i / fps (the picture a player shows then: its face box and landmarks), with its pose
// and mouth measures interpolated linearly towards the next frame where both have a face (nearest-
// frame sampling would repeat every fifth sample of 25 fps footage at 30 fps, and a repeat reads
// as a stop in the mouth's motion). The smoothing is redone at the new rate. The same track at its
// own rate is returned as it is.
ActorTrack resampleTrack(const ActorTrack& track, double fps);

// How the actor's mouth follows the footage's own sound: the lag within +-300 ms at which the change
// of the mouth opening (faceless frames interpolated) best correlates with the change of the speech
// envelope; > 0: the mouth moves after the sound. GRID was recorded in sync, so on it this is the
// measure's own error.
struct AudioSync {
  bool measured = false;
  double offsetMs = 0.0, r = 0.0, rAtZero = 0.0;
};
AudioSync audioSync(const ActorTrack& track, std::span<const float> envelope);
// The speech envelope of the footage's own audio at the track's frames; empty without audio.
std::vector<float> footageEnvelope(const ActorTrack& track);

// How much a face moves, the same statistics for an actor's footage and a tracked render (and, from
// its own poses, `prosody motion-report`): over the frames with a face, the standard deviations of
// the smoothed head pitch, yaw and roll (degrees) and brow height (inter-ocular distances), the
// head's angular speed from frame to frame (median and 90th percentile, degrees per second), and
// brow raises per 10 s (anim::findNods on the brow height: a rise of at least 0.02 inter-ocular
// distances that falls back within 0.5 s).
struct FaceStatistics {
  size_t frames = 0;  // with a face
  double seconds = 0.0;
  double pitchSd = 0.0, yawSd = 0.0, rollSd = 0.0, speedMedian = 0.0, speed90 = 0.0, browSd = 0.0, browRaisesPer10s = 0.0;
};
FaceStatistics faceStatistics(const ActorTrack& track);

// The track as JSON or CSV (by extension), raw and smoothed values per frame; atomic.
void writeActorTrack(const std::filesystem::path& path, const ActorTrack& track, const AudioSync& sync = {});
// Mouth opening and pose against time, faceless frames shaded: a PNG.
void plotActorTrack(const std::filesystem::path& path, const ActorTrack& track);

}  // namespace prosody::jobs
