// Review against the actor: each frame of the render composed beside the actor's footage of the
// same line (aligned on the audio, both starting at 0), with burn-ins (line id, frame, timecode) and
// a strip of the speech envelope with the nods and gestures as they fire; and, at the end, the
// motion metrics and a one-page review sheet. See jobs/review/README.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "animation/audio/features.h"
#include "animation/performance.h"
#include "jobs/base/timecode.h"
#include "jobs/characters/character.h"
#include "jobs/review/actor_track.h"

namespace prosody::jobs {

struct ReviewRequest {
  std::filesystem::path reference;  // the actor's video
  bool stacked = false;             // actor above the render instead of to its left
  std::filesystem::path sheet;      // review sheet PNG, or empty
  std::string lineId;               // burned in; the audio file's stem by default
  bool overlay = false;             // draw the actor's tracked landmarks over the footage
  Timecode start;                   // the first frame's, as the video's tmcd track has it: the burn-in shows the same
  // The actor's track when one is already made (at any rate: resampled to the review's), so footage
  // reviewed again is not tracked again; null: tracked from `reference`.
  std::shared_ptr<const ActorTrack> track;
};

// The actor measured on their face (jobs/review/actor_track.h) against the render, over the frames both
// exist. Velocities are of the head's pitch and roll in degrees per second.
struct FaceComparison {
  bool tracked = false;    // a face in at least half the reference's frames (else only `note`)
  std::string note;        // why there is no comparison
  double faceShare = 0.0;  // frames of the reference with a face
  // Lag within +-300 ms that best aligns the change of the actor's mouth opening with the change of
  // the render's mouth aperture (> 0: the render's mouth moves later), and its correlation.
  double lipSyncOffsetMs = 0.0, lipSyncCorrelation = 0.0;
  double mouthCorrelation = 0.0;  // opening against aperture, lag 0
  double actorNodsPer10s = 0.0, renderNodsPer10s = 0.0;  // anim::findNods on both pitch curves
  double pitchCorrelation = 0.0, rollCorrelation = 0.0;  // head velocity, lag 0
  double pitchBestCorrelation = 0.0, pitchBestLagSeconds = 0.0, rollBestCorrelation = 0.0, rollBestLagSeconds = 0.0;  // within +-1 s
  double actorHighPowerShare = 0.0, renderHighPowerShare = 0.0;  // pitch and roll velocity power above 3 Hz
  // Brows: the actor's brow height (landmarks 17-26 over the eyes, / inter-ocular distance) against
  // the render's brow weight. Raises per 10 s (the actor's by anim::findNods on the height, 0.02
  // rise; the render's its brow events), the share of each one's raises within 200 ms of a pitch
  // accent of the line (anim::pitchAccents), and how the two curves go together (lag 0, best within 1 s).
  double actorBrowSd = 0.0, actorBrowRaisesPer10s = 0.0, renderBrowRaisesPer10s = 0.0;
  double actorBrowRaisesOnAccents = 0.0, renderBrowRaisesOnAccents = 0.0;
  double browCorrelation = 0.0, browBestCorrelation = 0.0, browBestLagSeconds = 0.0;
  int pitchAccents = 0;
};

struct ReviewMetrics {
  double audioSeconds = 0.0, referenceSeconds = 0.0, outputSeconds = 0.0;
  double gesturesPer10s = 0.0, nodsPer10s = 0.0;  // per 10 s of speech (non-pause frames)
  double renderStillness = 0.0, actorStillness = 0.0;
  double motionCorrelation = 0.0;   // render vs actor motion at lag 0
  double bestLagCorrelation = 0.0;  // the best over +-1 s
  double bestLagSeconds = 0.0;      // > 0: the render moves later than the actor
  double renderBeatAlignment = 0.0, actorBeatAlignment = 0.0;
  FaceComparison face;
};

class Review {
 public:
  // Opens the reference (Error NoInput / DataErr naming it). renderWidth x renderHeight is the
  // character's picture; the composed frame is width() x height().
  Review(const ReviewRequest& request, uint32_t renderWidth, uint32_t renderHeight, double fps);
  ~Review();
  Review(const Review&) = delete;
  Review& operator=(const Review&) = delete;

  double referenceSeconds() const;
  uint32_t width() const;
  uint32_t height() const;

  // Before the first frame: the performance's events and tracks for the strip and the sheet, and the
  // actor's track. The render's own motion comes frame by frame through posed().
  void begin(const anim::Performance& performance, const audio::FeatureTrack& features, const Character& character,
             uint32_t frameCount, double audioSeconds);
  // Frame i's pose as the render loop made it (frames in order from 0): the render's motion and head
  // angles are measured on it. May run on another thread than compose(); they share nothing.
  void posed(uint32_t frame, std::span<const anim::Transform> local);
  // Frame i composed from the render's Srgb8 pixels; valid until the next call.
  std::span<const std::byte> compose(uint32_t frame, std::span<const std::byte> render);
  // After the last frame: the metrics, and the sheet written if one was asked for.
  ReviewMetrics finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prosody::jobs
