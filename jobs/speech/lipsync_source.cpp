#include "jobs/speech/lipsync_source.h"

#include "jobs/base/error.h"

namespace prosody::jobs {

LipSyncSource chooseLipSync(std::span<const float> mono, double sampleRate, const audio::SpeechAnalysis& speech, double fps,
                            uint32_t frameCount, const LipSyncChoice& choice) {
  LipSyncSource out;
  if (!choice.transcript.empty()) {
    try {
      Alignment alignment = alignTranscript(mono, sampleRate, choice.transcript);
      for (const std::string& w : alignment.guessed) out.warnings.push_back("transcript: \"" + w + "\" is not in the dictionary; spelled by letter rules");
      if (alignment.judged.score >= choice.minAlignment) {
        out.visemes = anim::lipSyncFromPhones(alignment.phones, speech, fps, frameCount, choice.settings);
        out.transcriptUsed = true;
      } else if (choice.onMismatch == OnMismatch::Refuse) {
        throw Error(Exit::DataErr, choice.file + ": " + transcriptMismatch(alignment.judged) + "; --min-alignment 0 accepts it");
      } else {
        out.warnings.push_back(transcriptMismatch(alignment.judged) + "; lip sync falls back to the audio alone");
      }
      out.alignment = std::move(alignment);
    } catch (const Error& e) {
      if (e.code() != Exit::DataErr || choice.onMismatch == OnMismatch::Refuse) throw;
      out.warnings.push_back(std::string(e.what()) + "; lip sync falls back to the audio alone");
    }
  }
  if (out.visemes.frames.empty()) out.visemes = anim::lipSyncFromAudio(speech, fps, frameCount, choice.settings);
  return out;
}

}  // namespace prosody::jobs
