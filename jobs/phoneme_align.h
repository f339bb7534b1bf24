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

struct Alignment {
  std::vector<AlignedWord> words;
  std::vector<anim::PhoneTiming> phones;  // ARPAbet without stress, "SIL" for the gaps
  std::vector<std::string> guessed;       // words not in the dictionary, spelled by letter rules
};

// Lower-case words of a transcript: punctuation dropped, apostrophes kept, numbers 0-999 spelled.
std::vector<std::string> transcriptWords(const std::string& text);

// The dictionary pronunciations of a word (ARPAbet, stress digits removed); empty if unknown.
std::vector<std::vector<std::string>> pronunciations(const std::string& word);

// Aligns `transcript` to the mono signal. Throws Error(DataErr) naming the transcript when it has no
// words or the decoder finds no path through it (the audio does not say it), Error(Software) when
// the acoustic model is missing.
Alignment alignTranscript(std::span<const float> mono, double sampleRate, const std::string& transcript);

}  // namespace prosody::jobs
