// A transcript aligned to its audio: phones from the CMU pronouncing dictionary (Debian's
// pocketsphinx-en-us), then a forced alignment with PocketSphinx (BSD) on a grammar that is exactly
// the transcript's phone sequence, optional silences between words. One pass gives word and phone
// boundaries at 10 ms. English only: the acoustic model is US English.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "animation/lipsync.h"

namespace prosody::jobs {

struct AlignedWord {
  std::string word;               // as normalised for the dictionary (lower case)
  double start = 0.0, end = 0.0;  // seconds
};

// How well the transcript fits the audio. A forced alignment always finds some path, even through
// words the audio does not say, so it is judged two ways:
// - acoustic: per 10 ms frame, how far the forced path's acoustic log-likelihood falls below the
//   best path of a free phone loop over the same audio (what the audio alone says); and
// - timing: the share of words squeezed or stretched beyond speech rates (phones averaging under
//   kMinPhoneSeconds or over kMaxPhoneSeconds).
//
// Measured on the five shared clips with transcripts (jobs/speech/README.md): each with its own
// transcript the gap is -0.57 to -1.21 nats (the words' triphones beat the context-free loop); with
// another clip's, 0.63 to 3.62, or no path at all. The score maps a gap of 0 (and no implausible
// words) to the threshold: score = clamp(0.5 - gap / 2 - implausibleShare / 2, 0, 1).
struct AlignmentScore {
  double acousticGap = 0.0;       // nats per speech frame the forced path falls below the free loop (< 0: above it)
  double implausibleShare = 0.0;  // share of words squeezed or stretched beyond speech rates
  double score = 1.0;             // 0..1; below kAlignmentThreshold the transcript is not what the audio says
};
inline constexpr double kAlignmentThreshold = 0.5;
inline constexpr double kMinPhoneSeconds = 0.035, kMaxPhoneSeconds = 0.4;

struct Alignment {
  std::vector<AlignedWord> words;
  std::vector<anim::PhoneTiming> phones;  // ARPAbet without stress, "SIL" for the gaps
  std::vector<std::string> guessed;       // words not in the dictionary, spelled by letter rules
  AlignmentScore judged;
};

// Lower-case words of a transcript: punctuation dropped, apostrophes kept, numbers 0-999 spelled
// (longer ones digit by digit), digits and letters run together split ("49ers": forty nine, ers).
std::vector<std::string> transcriptWords(const std::string& text);

// The dictionary pronunciations of a word (ARPAbet, stress digits removed); empty if unknown.
std::vector<std::vector<std::string>> pronunciations(const std::string& word);

// Aligns `transcript` to the mono signal. Throws Error(DataErr) naming the transcript when it has no
// words or the decoder finds no path through it (the audio does not say it), Error(Software) when
// the acoustic model is missing.
Alignment alignTranscript(std::span<const float> mono, double sampleRate, const std::string& transcript);

// "transcript: does not match the audio (alignment score 0.19 < 0.5: ...)" for a failed judgment.
std::string transcriptMismatch(const AlignmentScore& judged);

// The words of a GRID corpus .align file ("<start> <end> <word>" in 1/1000 of a 25 fps frame),
// silences ("sil", "sp") left out. Throws Error NoInput / DataErr naming the file and line.
std::vector<AlignedWord> readGridAlign(const std::string& file);

// The text of a transcript file; Error(NoInput) when it cannot be read.
std::string readTranscriptFile(const std::string& file);

}  // namespace prosody::jobs
