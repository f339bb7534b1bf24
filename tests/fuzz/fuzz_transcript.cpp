// libFuzzer target for transcripts (`--transcript-file`): any bytes must give words, their
// dictionary or letter-rule pronunciations and a forced alignment to a second of real speech, or a
// refusal naming the transcript. Inputs over 512 bytes skip the alignment (the decoder's cost grows
// with the grammar; the word split and the dictionary still see them).
#include <cstddef>
#include <cstdint>
#include <string>

#include "jobs/media/audio_decode.h"
#include "jobs/speech/phoneme_align.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

const prosody::jobs::DecodedAudio& speech() {
  static const prosody::jobs::DecodedAudio audio =
      prosody::jobs::decodeAudio(prosody::fuzz::sharedData() / "audio/cmu_arctic_aew_a0002_male_en.wav", 16000, 1.0);
  return audio;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string file = prosody::fuzz::inputFile(data, size, "transcript.txt").string();
  prosody::fuzz::refusalsOnly([&] {
    const std::string text = prosody::jobs::readTranscriptFile(file);
    for (const std::string& word : prosody::jobs::transcriptWords(text)) (void)prosody::jobs::pronunciations(word);
    if (size <= 512) (void)prosody::jobs::alignTranscript(speech().mono, speech().sampleRate, text);
  });
  return 0;
}
