// libFuzzer target for the audio decoder (our libav wrapper) and the analysis behind it: any bytes
// as a file must decode to finite samples in -1..1 that both analysis modes turn into finite
// features (voice activity a probability in 0..1 that agrees with its decision), or be refused
// naming the file. Seeds: half-second cuts of the shared clips in every
// container and codec a user brings (tests/fuzz/run_fuzzers.sh makes them with ffmpeg).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/audio/speech_frames.h"
#include "jobs/media/audio_decode.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace prosody;
  const auto file = fuzz::inputFile(data, size, "audio");
  fuzz::refusalsOnly([&] {
    jobs::DecodedAudio audio = jobs::decodeAudio(file, 48000, 2.0);  // a render reads the whole file; 2 s keeps runs fast
    if (audio.mono.empty() || audio.sampleRate <= 0) std::abort();
    for (float s : audio.mono)
      if (!std::isfinite(s) || std::abs(s) > 1.0f) std::abort();
    if (audio.mux.size() % size_t(audio.muxChannels) != 0) std::abort();
    jobs::toWebAudioPcm16(audio);
    const audio::SpeechAnalysis speech = audio::analyzeSpeech(audio.mono, audio.sampleRate);  // once, for both modes
    for (audio::AnalysisMode mode : {audio::AnalysisMode::Robust, audio::AnalysisMode::Faithful}) {
      audio::FeatureSettings settings;
      settings.mode = mode;
      const uint32_t frames = audio::frameCountFor(audio.mono.size(), audio.sampleRate, settings.fps);
      const audio::FeatureTrack track = audio::analyzeFeatures(audio.mono, audio.sampleRate, frames, settings, &speech);
      if (track.frames.size() != frames) std::abort();
      for (const audio::FeatureFrame& f : track.frames)
        if (!std::isfinite(f.rms) || !std::isfinite(f.envelope) || !std::isfinite(f.loudness) ||
            !(f.speechProbability >= 0.0f && f.speechProbability <= 1.0f) || (f.speech && f.speechProbability < 0.5f))
          std::abort();
    }
  });
  return 0;
}
