// Audio features against hand-computed answers on synthetic signals, and against real speech.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "animation/audio/analyser_node.h"
#include "animation/audio/features.h"
#include "animation/audio/loudness.h"
#include "animation/audio/pitch.h"
#include "jobs/media/audio_decode.h"
#include "tests/support.h"

using namespace prosody;
using audio::AnalysisMode;

namespace {

constexpr double kRate = 48000.0;
constexpr double kPi = std::numbers::pi;

std::vector<float> sine(double hz, double amplitude, double seconds) {
  std::vector<float> s(static_cast<size_t>(seconds * kRate));
  for (size_t i = 0; i < s.size(); ++i) s[i] = static_cast<float>(amplitude * std::sin(2 * kPi * hz * double(i) / kRate));
  return s;
}

// A voice-like tone: ten harmonics of f0 with falling amplitude. syllables: spoken in 250 ms
// bursts with 150 ms gaps, as speech comes, rather than held like an organ note.
std::vector<float> harmonic(double f0, double seconds, bool syllables = false) {
  std::vector<float> s(static_cast<size_t>(seconds * kRate));
  for (size_t i = 0; i < s.size(); ++i) {
    double v = 0.0;
    for (int h = 1; h <= 10; ++h) v += std::sin(2 * kPi * f0 * h * double(i) / kRate) / h;
    const bool on = !syllables || std::fmod(double(i) / kRate, 0.4) < 0.25;
    s[i] = on ? static_cast<float>(0.2 * v) : 0.0f;
  }
  return s;
}

bool insideSyllable(size_t frame, double fps) {
  const double t = std::fmod(double(frame) / fps, 0.4);
  return t > 0.06 && t < 0.19;  // clear of the burst edges by more than half a window
}

// Synthetic tones, bursts and clicks test the method's rules, not the voice activity detector (to
// which a steady tone or a click is not speech): the gate is off here and tested on recordings.
audio::FeatureTrack analyze(const std::vector<float>& s, AnalysisMode mode, double fps = 30.0) {
  audio::FeatureSettings settings;
  settings.mode = mode;
  settings.fps = fps;
  settings.voiceActivity = false;
  return audio::analyzeFeatures(s, kRate, audio::frameCountFor(s.size(), kRate, fps), settings);
}

int voicedFrames(const audio::FeatureTrack& t) {
  int n = 0;
  for (const auto& f : t.frames) n += f.voiced;
  return n;
}

}  // namespace

TEST(Features, RobustRmsOfASineIsAmplitudeOverRootTwo) {
  const auto t = analyze(sine(440.0, 0.3, 2.0), AnalysisMode::Robust);
  for (size_t i = 5; i + 5 < t.frames.size(); ++i) EXPECT_NEAR(t.frames[i].rms, 0.3 / std::sqrt(2.0), 2e-3) << i;
}

TEST(Features, FaithfulRmsIsTheMethodsByteRms) {
  const std::vector<float> s = sine(440.0, 0.3, 1.0);
  const auto t = analyze(s, AnalysisMode::Faithful);
  for (uint32_t i : {10u, 17u, 25u}) {
    // The method, written out: the 2048 samples before the frame's poll, as bytes around 128. A
    // browser's poll sees the context at the next 128-sample render-quantum boundary.
    const auto end = static_cast<long>(128 * std::ceil(std::floor(i / 30.0 * kRate + 1e-9) / 128.0));
    double sum = 0.0;
    for (long k = end - 2048; k < end; ++k) {
      const double x = k >= 0 ? s[size_t(k)] : 0.0;
      const double b = std::clamp(std::floor(128.0 * (1.0 + x)), 0.0, 255.0);
      sum += (b - 128.0) * (b - 128.0);
    }
    EXPECT_NEAR(t.frames[i].rms, std::sqrt(sum / 2048.0) / 128.0, 1e-6) << i;
  }
}

TEST(Features, ByteFrequencyDataMatchesTheSpecFormulas) {
  // Two analyser calls on a two-tone signal, against a direct DFT in double following the spec:
  // Blackman window, |X| / N, smoothing with tau = 0.8 from zero, dB, bytes.
  const size_t n = 2048;
  std::vector<float> a(n), b(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = static_cast<float>(0.5 * std::sin(2 * kPi * 1000.0 * double(i) / kRate) + 0.05 * std::sin(2 * kPi * 3000.0 * double(i) / kRate));
    b[i] = static_cast<float>(0.2 * std::sin(2 * kPi * 440.0 * double(i) / kRate));
  }
  audio::AnalyserNode node;
  std::vector<uint8_t> bytes(n / 2);
  node.byteFrequencyData(a, bytes);
  node.byteFrequencyData(b, bytes);
  std::vector<double> smoothed(n / 2, 0.0);
  std::vector<uint8_t> expected(n / 2);
  for (const std::vector<float>* w : {&a, &b}) {
    for (size_t k = 0; k < n / 2; ++k) {
      std::complex<double> x = 0.0;
      for (size_t j = 0; j < n; ++j) {
        const double win = 0.42 - 0.5 * std::cos(2 * kPi * double(j) / double(n)) + 0.08 * std::cos(4 * kPi * double(j) / double(n));
        x += double((*w)[j]) * win * std::polar(1.0, -2 * kPi * double(k) * double(j) / double(n));
      }
      smoothed[k] = 0.8 * smoothed[k] + 0.2 * std::abs(x) / double(n);
      const double db = 20.0 * std::log10(smoothed[k]);
      expected[k] = static_cast<uint8_t>(std::clamp(std::floor(255.0 / 70.0 * (db + 100.0)), 0.0, 255.0));
    }
  }
  int worst = 0;
  for (size_t k = 0; k < n / 2; ++k) worst = std::max(worst, std::abs(int(bytes[k]) - int(expected[k])));
  EXPECT_LE(worst, 1);  // float FFT against double DFT: one step of rounding at most
  EXPECT_GT(bytes[43], 200);  // the 1 kHz component (bin 42.7) is loud
}

TEST(Features, ByteTimeDomainDataFloorsAndClamps) {
  const std::vector<float> x = {-1.5f, -1.0f, -0.0039f, 0.0f, 0.5f, 0.999f, 2.0f};
  std::vector<uint8_t> b(x.size());
  audio::AnalyserNode::byteTimeDomainData(x, b);
  EXPECT_EQ(b, (std::vector<uint8_t>{0, 0, 127, 128, 192, 255, 255}));
}

TEST(Features, HarmonicTonesGiveTheirPitchInBothModes) {
  // Robust voicing also asks for speech rhythm (see features.cpp), so its tone comes in syllables;
  // a held tone is unvoiced there by design, and voiced in faithful mode, which has no such rule.
  for (double f0 : {100.0, 220.0}) {
    for (AnalysisMode mode : {AnalysisMode::Robust, AnalysisMode::Faithful}) {
      const bool robust = mode == AnalysisMode::Robust;
      const auto t = analyze(harmonic(f0, 2.0, robust), mode);
      int checked = 0;
      for (size_t i = 8; i + 3 < t.frames.size(); ++i) {
        if (robust && !insideSyllable(i, 30.0)) continue;
        const auto& f = t.frames[i];
        EXPECT_TRUE(f.voiced) << audio::modeName(mode) << " " << f0 << " Hz, frame " << i;
        EXPECT_NEAR(f.pitchHz, f0, 0.02 * f0) << audio::modeName(mode) << " frame " << i;
        ++checked;
      }
      EXPECT_GT(checked, robust ? 12 : 30);
      EXPECT_NEAR(t.pitchBaselineHz, f0, 0.02 * f0);
    }
  }
}

TEST(Features, LiteralMethodWouldPickTheShortestLag) {
  // Why the faithful estimator starts past the lobe at lag 0: the plain maximum over lags 2..N/2 is
  // at lag 2 for a 100 Hz tone, i.e. fs / 2 = 24 kHz.
  const std::vector<float> s = harmonic(100.0, 0.1, false);
  std::vector<float> w(s.begin(), s.begin() + 2048);
  double best = -1e30;
  size_t bestLag = 0;
  for (size_t lag = 2; lag <= 1024; ++lag) {
    double r = 0.0;
    for (size_t j = 0; j + lag < 2048; ++j) r += double(w[j]) * w[j + lag];
    if (r > best) best = r, bestLag = lag;
  }
  EXPECT_EQ(bestLag, 2u);
  audio::MethodAutocorrelation acf(2048);
  EXPECT_NEAR(acf.estimate(w, kRate).hz, 100.0, 1.0);
}

TEST(Features, SilenceHasNoPeaksAndPausesAfter300Ms) {
  const std::vector<float> s(static_cast<size_t>(2.0 * kRate), 0.0f);
  for (AnalysisMode mode : {AnalysisMode::Robust, AnalysisMode::Faithful}) {
    const auto t = analyze(s, mode);
    for (const auto& f : t.frames) {
      EXPECT_FALSE(f.peak);
      EXPECT_FALSE(f.emphasis);
      EXPECT_FALSE(f.voiced);
    }
    EXPECT_TRUE(t.frames[20].pause);
    EXPECT_TRUE(t.frames.back().pause);
    EXPECT_TRUE(t.frames[20].phraseBreak);
  }
  // Faithful is causal: a live analyser only knows of a pause once 300 ms have passed (9 frames at 30 fps).
  const auto live = analyze(s, AnalysisMode::Faithful);
  EXPECT_FALSE(live.frames[8].pause);
  EXPECT_TRUE(live.frames[9].pause);
  EXPECT_TRUE(analyze(s, AnalysisMode::Robust).frames[0].pause);
}

TEST(Features, ClickTrainPeaksAndEmphasisesAtEachClick) {
  std::vector<float> s(static_cast<size_t>(3.0 * kRate), 0.0f);
  std::vector<double> clicks = {0.5, 1.25, 2.0, 2.6};
  for (double c : clicks)
    for (int k = 0; k < 96; ++k) s[size_t(c * kRate) + size_t(k)] = (k % 2 ? -0.8f : 0.8f) * float(1.0 - k / 96.0);
  for (AnalysisMode mode : {AnalysisMode::Robust, AnalysisMode::Faithful}) {
    const auto t = analyze(s, mode);
    for (double c : clicks) {
      bool peak = false, emphasis = false;
      const auto frame = static_cast<size_t>(std::lround(c * 30.0));
      for (size_t i = frame - 1; i <= frame + 2; ++i) {
        peak = peak || t.frames[i].peak;
        emphasis = emphasis || t.frames[i].emphasis;
      }
      EXPECT_TRUE(peak) << audio::modeName(mode) << " click at " << c;
      EXPECT_TRUE(emphasis) << audio::modeName(mode) << " click at " << c;
    }
    int peaks = 0;
    for (const auto& f : t.frames) peaks += f.peak;
    EXPECT_LE(peaks, 4 * 3) << audio::modeName(mode);  // only around the clicks
  }
}

TEST(Features, AHeldToneIsNotSpeechInRobustMode) {
  EXPECT_LT(voicedFrames(analyze(harmonic(150.0, 2.0), AnalysisMode::Robust)), 3);
}

TEST(Features, WhiteNoiseIsUnvoiced) {
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.2f);
  std::vector<float> s(static_cast<size_t>(2.0 * kRate));
  for (float& v : s) v = noise(rng);
  for (AnalysisMode mode : {AnalysisMode::Robust, AnalysisMode::Faithful}) {
    const auto t = analyze(s, mode);
    EXPECT_LT(voicedFrames(t), int(t.frames.size() / 10)) << audio::modeName(mode);
  }
}

TEST(Features, PitchTrackerAvoidsASingleOctaveJump) {
  // Candidates 200 Hz (clarity 0.9) every frame, except frame 5 where 100 Hz scores a little higher.
  std::vector<std::vector<audio::PitchCandidate>> c(10, {{200.0f, 0.9f}, {100.0f, 0.85f}});
  c[5] = {{100.0f, 0.92f}, {200.0f, 0.9f}};
  const std::vector<uint8_t> voiced(10, 1);
  for (float hz : audio::trackPitch(c, voiced)) EXPECT_FLOAT_EQ(hz, 200.0f);
}

namespace {

audio::FeatureTrack analyzeFile(const std::string& name, AnalysisMode mode = AnalysisMode::Robust) {
  const jobs::DecodedAudio a = jobs::decodeAudio(test::sharedData("audio/" + name));
  audio::FeatureSettings settings;
  settings.mode = mode;
  return audio::analyzeFeatures(a.mono, a.sampleRate, audio::frameCountFor(a.mono.size(), a.sampleRate, 30.0), settings);
}

}  // namespace

TEST(FeaturesOnSpeech, MaleAndFemaleMedianPitch) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  for (const char* male : {"cmu_arctic_aew_a0002_male_en.wav", "derived/gb0_excerpt_0-28.7s_16k_mono.wav"}) {
    const auto t = analyzeFile(male);
    EXPECT_GE(t.pitchBaselineHz, 80.0f) << male;
    EXPECT_LE(t.pitchBaselineHz, 170.0f) << male;
  }
  for (const char* female : {"ljspeech_LJ001-0001_female_en.wav", "librispeech_1995-1837-0001_female_en.wav"}) {
    const auto t = analyzeFile(female);
    EXPECT_GE(t.pitchBaselineHz, 150.0f) << female;
    EXPECT_LE(t.pitchBaselineHz, 300.0f) << female;
  }
}

TEST(FeaturesOnSpeech, PausesInTheLongExcerpt) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto t = analyzeFile("derived/gb0_excerpt_0-28.7s_16k_mono.wav");
  int runs = 0;
  for (size_t i = 1; i < t.frames.size(); ++i) runs += t.frames[i].pause && !t.frames[i - 1].pause;
  EXPECT_GE(runs, 3);
  // The excerpt was cut in a measured pause, 28.40-29.15 s.
  EXPECT_TRUE(t.frames[size_t(28.55 * 30)].pause);
}

TEST(FeaturesOnSpeech, MusicAndNoiseHaveFewVoicedFrames) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto speech = analyzeFile("ljspeech_LJ001-0001_female_en.wav");
  const double speechShare = double(voicedFrames(speech)) / double(speech.frames.size());
  for (const char* name : {"nonspeech_noise_doing_the_dishes.wav", "nonspeech_music_kevin_macleod_cc0.mp3"}) {
    const auto t = analyzeFile(name);
    const double share = double(voicedFrames(t)) / double(t.frames.size());
    EXPECT_LT(share, 0.5 * speechShare) << name << ": " << share << " voiced vs speech " << speechShare;
  }
}

TEST(FeaturesOnSpeech, TheLongAddressAnalysesInBothModes) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  for (AnalysisMode mode : {AnalysisMode::Robust, AnalysisMode::Faithful}) {
    const auto t = analyzeFile("gb0_bush_radio_address_2008_male_en_full.wav", mode);
    EXPECT_EQ(t.frames.size(), 3821u);  // ceil(127.355 s x 30)
    EXPECT_GT(voicedFrames(t), 1000);
  }
}

// Chromium's own AnalyserNode on the same 48 kHz samples (../shared/data/oracle, its README says how
// it was made): the faithful mode's RMS equals it within 1e-6 and each band's byte sum within 1 on
// at least 99% of frames (measured: every frame, bands exact on 329 of 330).
TEST(FeaturesOnSpeech, FaithfulModeMatchesChromiumsAnalyserNode) {
  const auto oracleFile = test::sharedData("oracle/jfk_48k_30fps.json");
  const auto source = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(oracleFile);
  const auto dir = test::scratchDir("oracle");
  const std::string wav = (dir / "jfk_48k.wav").string();
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + source.string() + "' -ar 48000 -ac 1 -c:a pcm_s16le -map_metadata -1 -fflags +bitexact "
                         "-flags:a +bitexact '" + wav + "'").c_str()), 0);
  const auto r = test::runProsody({"analyze", "--audio", wav, "--out", (dir / "f.json").string(), "--mode", "faithful", "--context-rate", "48000"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json oracle = nlohmann::json::parse(test::readFile(oracleFile));
  const nlohmann::json ours = nlohmann::json::parse(test::readFile(dir / "f.json"));
  ASSERT_EQ(ours["frames"].size(), oracle["frames"].size());
  size_t rmsEqual = 0, bandsWithinOne = 0;
  const size_t n = oracle["frames"].size();
  for (size_t i = 0; i < n; ++i) {
    const auto& a = oracle["frames"][i];
    const auto& b = ours["frames"][i];
    rmsEqual += std::abs(a["rms"].get<double>() - b["rms"].get<double>()) <= 1e-6;
    bool within = true;
    for (const char* band : {"low", "mid", "high"}) within = within && std::abs(a[band].get<int>() - b["bandBytes"][band].get<int>()) <= 1;
    bandsWithinOne += within;
  }
  EXPECT_EQ(rmsEqual, n);
  EXPECT_GE(double(bandsWithinOne), 0.99 * double(n));
  // The poll timing the browser showed: frame i reads poll 2i at 60 Hz, on a render-quantum boundary.
  EXPECT_EQ(ours["polls"]["rate"].get<double>(), 60.0);
  EXPECT_EQ(test::runProsody({"analyze", "--audio", wav, "--out", (dir / "g.json").string(), "--context-rate", "22050"}).exitCode, 64);
}
