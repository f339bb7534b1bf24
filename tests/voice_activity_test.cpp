// Voice activity on real recordings: speech is found where people speak, noise and music get a
// listening character, and speech over a background performs as it does clean.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/audio/speech_frames.h"
#include "animation/audio/voice_activity.h"
#include "jobs/media/audio_decode.h"
#include "jobs/runner/render_line.h"
#include "jobs/speech/phoneme_align.h"
#include "tests/support.h"

namespace prosody {
namespace {

constexpr double kFps = 30.0;

struct Performed {
  double seconds = 0.0;
  size_t speechFrames = 0, closedFrames = 0;
  std::vector<double> gestures, nods;  // event times
  std::vector<float> aperture;         // the mouth, per frame
  std::vector<uint8_t> speech;
  std::vector<float> probability;
  size_t tilts = 0;                    // tilts away from neutral
  float minBreath = 1.0f;              // breathing amplitude: 1 at rest, 0.5 in speech
  size_t blinkFrames = 0;              // frames with the eyes closing
};

Performed perform(const jobs::DecodedAudio& audio, audio::AnalysisMode mode = audio::AnalysisMode::Robust) {
  static const jobs::Character mannequin = jobs::loadCharacter(std::nullopt);
  jobs::PlanOptions o;
  o.fps = kFps;
  o.analysis = mode;
  const jobs::LinePlan plan = jobs::planLine(mannequin, audio, o);
  Performed p;
  p.seconds = audio.seconds();
  for (const audio::FeatureFrame& f : plan.features.frames) {
    p.speechFrames += f.speech;
    p.speech.push_back(f.speech);
    p.probability.push_back(f.speechProbability);
  }
  for (const anim::PerformanceEvent& e : plan.performance->events()) {
    if (e.kind == "gesture") p.gestures.push_back(e.peak);
    if (e.kind == "nod") p.nods.push_back(e.peak);
    if (e.kind == "tilt" && e.name != "neutral") ++p.tilts;
  }
  for (float b : plan.performance->breathAmplitude()) p.minBreath = std::min(p.minBreath, b);
  for (uint32_t f = 0; f < plan.performance->frameCount(); ++f) p.blinkFrames += plan.performance->blinkClosure(f) > 0.5f;
  const std::span<const float> mouth = plan.performance->mouthOpen();
  p.aperture.assign(mouth.begin(), mouth.end());
  for (float a : p.aperture) p.closedFrames += a < 0.05f;
  return p;
}

jobs::DecodedAudio decoded(const std::string& relative) { return jobs::decodeAudio(test::sharedData(relative)); }

double pearson(std::span<const float> a, std::span<const float> b) {
  const size_t n = std::min(a.size(), b.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= double(n), mb /= double(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

double rms(std::span<const float> x) {
  double s = 0;
  for (float v : x) s += double(v) * v;
  return std::sqrt(s / double(std::max<size_t>(1, x.size())));
}

}  // namespace

// Targets of issue 15: 95 s of washing-up and 30 s of music alone are not speech; the character
// listens (breathes, sways, looks about) and neither gestures, nods nor talks.
TEST(VoiceActivity, NoiseAndMusicGetAListeningCharacter) {
  for (const char* clip : {"audio/nonspeech_noise_doing_the_dishes.wav", "audio/nonspeech_music_kevin_macleod_cc0.mp3"}) {
    PROSODY_REQUIRE_DATA(test::sharedData(clip));
    const Performed p = perform(decoded(clip));
    const double frames = double(p.aperture.size());
    EXPECT_LT(double(p.speechFrames) / frames, 0.05) << clip;
    EXPECT_EQ(p.gestures.size(), 0u) << clip;
    EXPECT_LE(p.nods.size(), 1u) << clip;
    EXPECT_GE(double(p.closedFrames) / frames, 0.95) << clip;
    // Listening: no tilts driven by the sound, breathing at full amplitude outside the odd speech
    // frame, and the eyes still blink (the gaze layer does not depend on the sound).
    EXPECT_EQ(p.tilts, 0u) << clip;
    if (p.speechFrames == 0) {
      EXPECT_FLOAT_EQ(p.minBreath, 1.0f) << clip;
    }
    EXPECT_GE(double(p.blinkFrames), 1.0 * p.seconds / 10.0) << clip;
  }
}

// The faithful mode keeps the method's plain RMS semantics: it still reacts to any sound, and only
// reports the detector.
TEST(VoiceActivity, TheFaithfulModeStillPerformsAnySound) {
  const char* clip = "audio/nonspeech_music_kevin_macleod_cc0.mp3";
  PROSODY_REQUIRE_DATA(test::sharedData(clip));
  const Performed p = perform(decoded(clip), audio::AnalysisMode::Faithful);
  EXPECT_GE(p.nods.size(), 5u);
  EXPECT_LT(double(p.speechFrames) / double(p.aperture.size()), 0.05);  // reported all the same
}

// Speech is detected on at least 95% of the frames inside GRID's hand-checked word timings.
TEST(VoiceActivity, SpeechCoversGridsAlignedWords) {
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(video);
  const jobs::DecodedAudio a = jobs::decodeAudio(video);
  const Performed p = perform(a);
  // grid_swwp2s.align, in 1/1000 of a 25 fps frame: set white with p two soon.
  const std::vector<std::pair<double, double>> words = {{12250, 19250}, {19250, 27250}, {27250, 30500},
                                                        {30500, 36000}, {36000, 43250}, {43250, 55250}};
  size_t inside = 0, found = 0;
  for (size_t i = 0; i < p.speech.size(); ++i) {
    const double t = double(i) / kFps * 25000.0;
    if (std::none_of(words.begin(), words.end(), [&](const auto& w) { return t >= w.first && t < w.second; })) continue;
    ++inside;
    found += p.speech[i];
  }
  ASSERT_GT(inside, 40u);
  EXPECT_GE(double(found) / double(inside), 0.95) << found << " of " << inside;
  std::printf("GRID swwp2s: speech on %zu of %zu frames inside the aligned words\n", found, inside);
}

// And on at least 95% of the frames the transcript aligner puts in words, on every shared English
// recording with a transcript: frames of its phones (not its silences) that are loud enough to be
// speech at all. The aligner stretches words over pauses (JFK's "Americans" spans a 1.3 s pause), and
// those silent frames are no speech. The aligner's dictionary is English; the Mandarin clip is checked
// on its loud frames instead.
TEST(VoiceActivity, SpeechCoversTheAlignedPhonesOfEveryRecording) {
  const std::vector<std::pair<const char*, const char*>> clips = {
      {"audio/jfk_inaugural_1961_male_en.wav",
       "And so, my fellow Americans, ask not what your country can do for you, ask what you can do for your country."},
      {"audio/ljspeech_LJ001-0001_female_en.wav",
       "Printing, in the only sense with which we are at present concerned, differs from most if not from all the arts and crafts "
       "represented in the Exhibition"},
      {"audio/librispeech_1995-1837-0001_female_en.wav",
       "it was the first great sorrow of his life it was not so much the loss of the cotton itself but the fantasy the hopes the "
       "dreams built around it"},
      {"audio/cmu_arctic_aew_a0002_male_en.wav", "Not at this particular case, Tom, apologized Whittemore."}};
  for (const auto& [clip, text] : clips) {
    PROSODY_REQUIRE_DATA(test::sharedData(clip));
    const jobs::DecodedAudio a = decoded(clip);
    const jobs::Alignment al = jobs::alignTranscript(a.mono, a.sampleRate, text);
    ASSERT_GE(al.judged.score, jobs::kAlignmentThreshold) << clip;
    const audio::SpeechAnalysis s = audio::analyzeSpeech(a.mono, a.sampleRate);
    const float audible = audio::activityThresholdDb(s);
    size_t inside = 0, found = 0, all = 0, allFound = 0;
    for (const anim::PhoneTiming& phone : al.phones) {
      if (phone.phone == "SIL") continue;
      const auto end = std::min(s.frames.size(), size_t(std::lround(phone.end / audio::SpeechAnalysis::kHopSeconds)));
      for (auto k = size_t(std::lround(phone.start / audio::SpeechAnalysis::kHopSeconds)); k < end; ++k) {
        ++all;
        allFound += s.speech[k];
        if (s.frames[k].db <= audible) continue;
        ++inside;
        found += s.speech[k];
      }
    }
    ASSERT_GT(inside, 200u) << clip;
    EXPECT_GE(double(found) / double(inside), 0.95) << clip << ": " << found << " of " << inside;
    std::printf("%s: speech on %zu of %zu audible phone frames, %zu of %zu phone frames\n", clip, found, inside, allFound, all);
  }
  const jobs::DecodedAudio zh = decoded("audio/aishell1_BAC009S0724W0121_zh.wav");
  const audio::SpeechAnalysis s = audio::analyzeSpeech(zh.mono, zh.sampleRate);
  size_t loud = 0, found = 0;
  for (size_t k = 0; k < s.frames.size(); ++k)
    if (s.frames[k].db > s.speechDb - 20.0f) {
      ++loud;
      found += s.speech[k];
    }
  EXPECT_GE(double(found) / double(loud), 0.95);
}

// Speech over the washing-up and over the music bed at 20, 10 and 5 dB, with 3 s of the background
// alone before and after: the performance stays that of the clean line, and nothing fires where only
// the background plays.
TEST(VoiceActivity, SpeechOverNoiseAndMusicPerformsAsClean) {
  const char* speechClip = "audio/jfk_inaugural_1961_male_en.wav";
  PROSODY_REQUIRE_DATA(test::sharedData(speechClip));
  const jobs::DecodedAudio speech = decoded(speechClip);
  const Performed clean = perform(speech);
  ASSERT_GE(clean.nods.size(), 4u);
  const size_t lead = size_t(3 * speech.sampleRate);
  const double leadSeconds = 3.0;
  for (const char* background : {"audio/nonspeech_noise_doing_the_dishes.wav", "audio/nonspeech_music_kevin_macleod_cc0.mp3"}) {
    const jobs::DecodedAudio bed = decoded(background);
    ASSERT_EQ(bed.sampleRate, speech.sampleRate);
    const size_t n = speech.mono.size() + 2 * lead;
    ASSERT_GE(bed.mono.size(), n + size_t(5 * bed.sampleRate));
    const std::span<const float> part(bed.mono.data() + 5 * bed.sampleRate, n);  // from 5 s in: past any fade-in
    for (double snr : {20.0, 10.0, 5.0}) {
      jobs::DecodedAudio mix;
      mix.sampleRate = speech.sampleRate;
      mix.mono.resize(n);
      const double gain = rms(speech.mono) / rms(part) / std::pow(10.0, snr / 20.0);
      for (size_t i = 0; i < n; ++i) mix.mono[i] = float(part[i] * gain);
      for (size_t i = 0; i < speech.mono.size(); ++i) mix.mono[lead + i] += speech.mono[i];
      const Performed m = perform(mix);
      const std::string what = std::string(background) + " at " + std::to_string(int(snr)) + " dB";
      // The background alone: no speech, no gesture, no nod, the mouth shut.
      const auto leadFrames = size_t(leadSeconds * kFps), tailFrom = m.speech.size() - leadFrames;
      size_t fired = 0, open = 0;
      for (size_t i = 0; i < m.speech.size(); ++i)
        if (i < leadFrames || i >= tailFrom) {
          fired += m.speech[i];
          open += m.aperture[i] >= 0.05f;
        }
      EXPECT_EQ(fired, 0u) << what;
      EXPECT_EQ(open, 0u) << what;
      for (double t : m.gestures) EXPECT_TRUE(t >= leadSeconds && t < leadSeconds + speech.seconds()) << what << ": gesture at " << t;
      for (double t : m.nods) EXPECT_TRUE(t >= leadSeconds && t < leadSeconds + speech.seconds()) << what << ": nod at " << t;
      // The line itself: gestures within 1 per 10 s, nods within 25%, the mouth following the clean one.
      EXPECT_LE(std::abs(double(m.gestures.size()) - double(clean.gestures.size())), std::max(1.0, speech.seconds() / 10.0)) << what;
      EXPECT_LE(std::abs(double(m.nods.size()) - double(clean.nods.size())), 0.25 * double(clean.nods.size()) + 1e-9) << what;
      const std::span<const float> line(m.aperture.data() + leadFrames, clean.aperture.size());
      const double r = pearson(line, clean.aperture);
      if (snr >= 10.0) {
        EXPECT_GE(r, 0.8) << what;
      }
      std::printf("%s: speech frames %zu (clean %zu), gestures %zu (%zu), nods %zu (%zu), mouth r = %.3f\n", what.c_str(), m.speechFrames,
                  clean.speechFrames, m.gestures.size(), clean.gestures.size(), m.nods.size(), clean.nods.size(), r);
    }
  }
}

// The detector is a pure function of the samples: the same clip gives the same probabilities.
TEST(VoiceActivity, IsDeterministicAndBounded) {
  const char* clip = "audio/librispeech_1995-1837-0001_female_en.wav";
  PROSODY_REQUIRE_DATA(test::sharedData(clip));
  const jobs::DecodedAudio a = decoded(clip);
  const audio::SpeechAnalysis s1 = audio::analyzeSpeech(a.mono, a.sampleRate), s2 = audio::analyzeSpeech(a.mono, a.sampleRate);
  ASSERT_EQ(s1.speechProbability.size(), s1.frames.size());
  EXPECT_EQ(s1.speechProbability, s2.speechProbability);
  for (size_t k = 0; k < s1.frames.size(); ++k) {
    EXPECT_GE(s1.speechProbability[k], 0.0f);
    EXPECT_LE(s1.speechProbability[k], 1.0f);
    EXPECT_EQ(s1.speech[k] != 0, s1.speechProbability[k] >= 0.5f);
  }
  // Digital silence and a steady tone are not speech.
  std::vector<float> tone(size_t(2 * a.sampleRate));
  for (size_t i = 0; i < tone.size(); ++i) tone[i] = 0.3f * float(std::sin(2.0 * 3.14159265358979 * 150.0 * double(i) / a.sampleRate));
  const audio::SpeechAnalysis t = audio::analyzeSpeech(tone, a.sampleRate);
  EXPECT_EQ(std::count(t.speech.begin(), t.speech.end(), uint8_t(1)), 0);
  const audio::SpeechAnalysis quiet = audio::analyzeSpeech(std::vector<float>(size_t(a.sampleRate), 0.0f), a.sampleRate);
  EXPECT_EQ(std::count(quiet.speech.begin(), quiet.speech.end(), uint8_t(1)), 0);
}

}  // namespace prosody
