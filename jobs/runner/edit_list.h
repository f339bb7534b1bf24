// A bake as editorial opens it: the job's lines in order on one timeline, as an OpenTimelineIO
// document (the JSON its schema serialises: Timeline.1, Stack.1, Track.1, Clip.1, ExternalReference.1,
// TimeRange.1, RationalTime.1) and as a CMX 3600 EDL.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "jobs/base/timecode.h"

namespace prosody::jobs {

struct EditClip {
  std::string name;   // the line id
  std::string media;  // the video's file name, relative to the edit list (both live in the bake's folder)
  int64_t frames = 0;
  Timecode start;     // the video's own first timecode (its tmcd track), at its rate
  int audioChannels = 2;  // of the video's sound: the EDL's channel field (V, B = A1 + V, AA/V)
  int64_t sourceIn = 0;     // the first frame used, counted from the media's first (a scene cut's shots)
  int64_t mediaFrames = 0;  // the whole media's length (0: `frames`, the clip is all of it)
};

// Clips back to back from `recordStart` (01:00:00:00 by convention) at the timeline's rate, the
// first clip's. A clip of another rate keeps its own rational times in the OTIO and is conformed
// to the record rate (rounded to whole frames) in the EDL.
std::string otioTimeline(const std::string& name, std::span<const EditClip> clips, const Timecode& recordStart);
std::string cmx3600Edl(const std::string& title, std::span<const EditClip> clips, const Timecode& recordStart);

}  // namespace prosody::jobs
