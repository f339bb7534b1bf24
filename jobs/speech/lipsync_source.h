// Where a line's mouth comes from: the transcript's aligned phones where one is given and fits the
// audio, else the audio's own cues. The one place that decides it, for renders and `prosody lipsync`.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "animation/lipsync.h"
#include "jobs/speech/phoneme_align.h"

namespace prosody::jobs {

// What a transcript that does not fit the audio (or that no path through the audio says) does:
// a render falls back to the audio with a warning, so a job's line still completes; `prosody
// lipsync`, asked for that transcript's track, refuses with Error(DataErr).
enum class OnMismatch { FallBackToAudio, Refuse };

struct LipSyncChoice {
  std::string transcript;                     // empty: the audio alone
  double minAlignment = kAlignmentThreshold;  // the judgment's score a transcript needs
  OnMismatch onMismatch = OnMismatch::FallBackToAudio;
  std::string file;                           // names the audio in a refusal
  anim::LipSyncSettings settings;
};

struct LipSyncSource {
  anim::VisemeTrack visemes;
  std::optional<Alignment> alignment;  // the transcript's, when it aligned (used or not)
  bool transcriptUsed = false;         // its phones drive the mouth
  std::vector<std::string> warnings;   // words spelled by rules, a transcript that fell back
};

// The viseme track of `frameCount` frames at `fps` for the mono signal and its speech analysis.
LipSyncSource chooseLipSync(std::span<const float> mono, double sampleRate, const audio::SpeechAnalysis& speech, double fps,
                            uint32_t frameCount, const LipSyncChoice& choice);

}  // namespace prosody::jobs
