// Lip sync: the speech analysis, the viseme tracks from audio and from phones, the face maps of each
// naming scheme, the transcript aligner on a GRID clip, and the targets on the shared speech.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>

#include <nlohmann/json.hpp>

#include "animation/face_map.h"
#include "animation/lipsync.h"
#include "jobs/base/error.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "jobs/media/audio_decode.h"
#include "jobs/speech/phoneme_align.h"
#include "tests/support.h"

using namespace prosody;
using anim::Viseme;

namespace {

constexpr double kRate = 16000.0, kFps = 30.0;

// A voiced vowel: a 120 Hz pulse train through two resonators at the formants (Klatt-style
// second-order sections), as a larynx and a vocal tract make one.
std::vector<float> vowel(double seconds, double f1, double f2, float amplitude = 0.3f) {
  const size_t n = size_t(seconds * kRate);
  std::vector<float> x(n, 0.0f);
  for (size_t i = 0; i < n; i += size_t(kRate / 120.0)) x[i] = 1.0f;
  for (double f : {f1, f2}) {
    const double bw = 80.0, r = std::exp(-std::numbers::pi * bw / kRate), c = 2.0 * r * std::cos(2.0 * std::numbers::pi * f / kRate);
    double y1 = 0.0, y2 = 0.0;
    for (float& v : x) {
      const double y = v + c * y1 - r * r * y2;
      y2 = y1;
      y1 = y;
      v = float(y);
    }
  }
  float peak = 0.0f;
  for (float v : x) peak = std::max(peak, std::abs(v));
  for (float& v : x) v *= amplitude / peak;
  return x;
}

std::vector<float> silence(double seconds) { return std::vector<float>(size_t(seconds * kRate), 0.0f); }

void append(std::vector<float>& a, const std::vector<float>& b) { a.insert(a.end(), b.begin(), b.end()); }

uint32_t frames(const std::vector<float>& x) { return uint32_t(std::ceil(double(x.size()) / kRate * kFps)); }

// The synthetic vowels and bursts test the shape rules, not the voice activity detector: a steady
// synthetic tone has no intonation, so to the detector it is not speech (LipSync.OnlySpeechMovesTheMouth).
const anim::LipSyncSettings kRules = [] {
  anim::LipSyncSettings s;
  s.voiceActivity = false;
  return s;
}();

anim::VisemeTrack fromAudio(const std::vector<float>& x) {
  return anim::lipSyncFromAudio(audio::analyzeSpeech(x, kRate), kFps, frames(x), kRules);
}

size_t dominant(const anim::VisemeWeights& w) { return size_t(std::max_element(w.begin() + 1, w.end()) - w.begin()); }

}  // namespace

TEST(Speech, LpcFindsTheFormantsOfASyntheticVowel) {
  const std::vector<float> a = vowel(0.1, 700.0, 1200.0);
  float f1 = 0.0f, f2 = 0.0f;
  audio::lpcFormants(std::span<const float>(a).subspan(400, 400), kRate, 18, f1, f2);
  EXPECT_NEAR(f1, 700.0f, 70.0f);
  EXPECT_NEAR(f2, 1200.0f, 120.0f);
}

TEST(LipSync, SilenceKeepsTheMouthClosed) {
  const anim::VisemeTrack t = fromAudio(silence(2.0));
  ASSERT_EQ(t.frames.size(), 60u);
  for (size_t i = 0; i < t.frames.size(); ++i) {
    EXPECT_EQ(t.openWeight[i], 0.0f) << i;
    EXPECT_EQ(t.frames[i][0], 1.0f) << i;
  }
}

TEST(LipSync, AVowelOpensTheMouthAndItClosesAfter) {
  std::vector<float> x = silence(0.5);
  append(x, vowel(1.0, 700.0, 1200.0));
  append(x, silence(0.8));
  const anim::VisemeTrack t = fromAudio(x);
  for (uint32_t i = 20; i < 42; ++i) {
    EXPECT_GT(t.openWeight[i], 0.5f) << i;
    EXPECT_GE(dominant(t.frames[i]), size_t(Viseme::aa)) << "frame " << i << ": a vowel shape";
  }
  for (uint32_t i = 52; i < t.frames.size(); ++i) EXPECT_LT(t.openWeight[i], 0.05f) << i;
  for (uint32_t i = 0; i < 13; ++i) EXPECT_LT(t.openWeight[i], 0.05f) << i;
}

TEST(LipSync, OpenFrontAndRoundedVowelsGetTheirShapes) {
  // /a/ (F1 750, F2 1250), /i/ (300, 2300), /u/ (320, 870) in turn: the speaker-normalised formants
  // put each on its shape, and /a/ opens the jaw furthest.
  struct Vowel {
    double f1, f2;
    Viseme expected;
  };
  const Vowel vowels[] = {{750.0, 1250.0, Viseme::aa}, {300.0, 2300.0, Viseme::I}, {320.0, 870.0, Viseme::U}};
  std::vector<float> x = silence(0.3);
  for (int k = 0; k < 2; ++k)
    for (const Vowel& v : vowels) {
      append(x, vowel(0.4, v.f1, v.f2));
      append(x, silence(0.15));
    }
  const anim::VisemeTrack t = fromAudio(x);
  std::array<double, 3> aperture{};
  for (int k = 0; k < 2; ++k)
    for (size_t v = 0; v < 3; ++v) {
      const size_t frame = size_t((0.3 + double(k * 3 + int(v)) * 0.55 + 0.2) * kFps);  // the vowel's centre
      EXPECT_EQ(anim::visemeName(Viseme(dominant(t.frames[frame]))), anim::visemeName(vowels[v].expected)) << "frame " << frame;
      aperture[v] += t.aperture[frame];
    }
  EXPECT_GT(aperture[0], 1.5 * aperture[1]);
  EXPECT_GT(aperture[0], 1.5 * aperture[2]);
}

TEST(LipSync, ALowBurstAfterSilenceClosesTheLipsThenOpens) {
  std::vector<float> x = silence(0.6);
  // A "b" release: 20 ms of low-passed noise (a diffuse, low burst), then the vowel.
  uint64_t state = 12345;
  std::vector<float> burst(size_t(0.02 * kRate));
  float lp = 0.0f;
  for (float& v : burst) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const float white = float(int64_t(state >> 33) % 2001 - 1000) / 1000.0f;
    v = lp += 0.15f * (0.6f * white - lp);
  }
  append(x, burst);
  append(x, vowel(0.5, 700.0, 1200.0));
  append(x, silence(0.3));
  const anim::VisemeTrack t = fromAudio(x);
  bool closure = false;
  for (uint32_t i = 15; i <= 18; ++i) closure = closure || dominant(t.frames[i]) == size_t(Viseme::PP);
  EXPECT_TRUE(closure) << "PP in the 100 ms before the burst at 0.6 s";
  EXPECT_GT(t.openWeight[size_t(0.8 * kFps)], 0.5f);
  const std::vector<anim::MouthCue> cues = anim::rhubarbCues(t);
  ASSERT_GE(cues.size(), 3u);
  EXPECT_EQ(cues[0].shape, 'X');
  EXPECT_EQ(cues[1].shape, 'A');  // closed, then open
}

TEST(LipSync, PhonesBecomeVisemesWithDiphthongsAndAnticipation) {
  // "bye": B AY, then a pause, "hah": HH AA.
  const std::vector<anim::PhoneTiming> phones = {{"SIL", 0.0, 0.3, -1}, {"B", 0.3, 0.38, 0},   {"AY", 0.38, 0.78, 0},
                                                 {"SIL", 0.78, 1.3, -1}, {"HH", 1.3, 1.42, 1}, {"AA", 1.42, 1.8, 1}};
  const audio::SpeechAnalysis speech = audio::analyzeSpeech(vowel(2.0, 700, 1200), kRate);
  const anim::VisemeTrack t = anim::lipSyncFromPhones(phones, speech, kFps, 60, kRules);
  std::vector<Viseme> shapes;
  for (const anim::VisemeCue& c : t.cues) shapes.push_back(c.viseme);
  const std::vector<Viseme> expected = {Viseme::Sil, Viseme::PP, Viseme::aa, Viseme::I, Viseme::Sil, Viseme::aa, Viseme::Sil};
  EXPECT_EQ(shapes, expected);
  // The shape leads the sound: at the phone's start the lips are already closing.
  EXPECT_GT(t.frames[9][size_t(Viseme::PP)], 0.3f);
  // A pause over 120 ms closes the mouth in its middle.
  EXPECT_LT(t.openWeight[size_t(1.05 * kFps)], 0.05f);
  Viseme a, b;
  EXPECT_TRUE(anim::visemesForPhone("OW", a, b));
  EXPECT_EQ(a, Viseme::O);
  EXPECT_EQ(b, Viseme::U);
  EXPECT_FALSE(anim::visemesForPhone("XX", a, b));
}

TEST(LipSync, RealSpeechMeetsTheTargets) {
  for (const char* clip : {"cmu_arctic_aew_a0002_male_en.wav", "jfk_inaugural_1961_male_en.wav", "librispeech_1995-1837-0001_female_en.wav",
                           "ljspeech_LJ001-0001_female_en.wav", "aishell1_BAC009S0724W0121_zh.wav"}) {
    const auto path = test::sharedData(std::string("audio/") + clip);
    PROSODY_REQUIRE_DATA(path);
    const jobs::DecodedAudio a = jobs::decodeAudio(path);
    const audio::SpeechAnalysis speech = audio::analyzeSpeech(a.mono, a.sampleRate);
    const uint32_t n = uint32_t(std::ceil(a.seconds() * kFps));
    const anim::VisemeTrack t = anim::lipSyncFromAudio(speech, kFps, n);
    const anim::LipSyncMetrics m = anim::measureLipSync(t, anim::speechEnvelope(speech, kFps, n), anim::pauseFrames(speech, kFps, n));
    EXPECT_GE(m.closedInPauses, 0.95) << clip;
    EXPECT_GE(m.envelopeCorrelation, 0.6) << clip;
    EXPECT_LE(m.flickerShare, 0.1) << clip;
    // Nothing snaps: no shape goes from off to more than 0.8 between two frames.
    for (size_t i = 1; i < t.frames.size(); ++i)
      for (size_t v = 1; v < anim::kVisemeCount; ++v)
        EXPECT_LT(t.frames[i][v] - t.frames[i - 1][v], 0.8f) << clip << " frame " << i << " " << anim::visemeName(Viseme(v));
  }
}

TEST(LipSync, MetricsDefinitions) {
  anim::VisemeTrack t;
  t.fps = 30.0;
  t.frames.assign(6, anim::VisemeWeights{1.0f});
  t.openWeight = {0.0f, 0.5f, 0.0f, 0.0f, 0.0f, 0.0f};
  t.aperture = t.openWeight;
  t.frames[1] = anim::VisemeWeights{0.5f};
  t.frames[1][size_t(Viseme::aa)] = 0.5f;
  const std::vector<uint8_t> pauses = {0, 0, 1, 1, 1, 0};
  const std::vector<float> envelope = {0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  const anim::LipSyncMetrics m = anim::measureLipSync(t, envelope, pauses);
  EXPECT_EQ(m.pauseFrames, 1u);  // frame 3: 2 and 4 are the pause's edges
  EXPECT_DOUBLE_EQ(m.closedInPauses, 1.0);
  EXPECT_NEAR(m.envelopeCorrelation, 1.0, 1e-9);
  EXPECT_EQ(m.shapeRuns, 3u);           // sil, aa, sil
  EXPECT_NEAR(m.flickerShare, 1.0 / 3.0, 1e-9);  // aa held one frame (33 ms)
}

TEST(FaceMap, BuiltInCharacterUsesOculusNames) {
  const jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  const anim::FaceMap m = anim::resolveFaceMap(c.morphChannels);
  EXPECT_EQ(m.scheme, "oculus");
  for (size_t v = 1; v < anim::kVisemeCount; ++v) {
    ASSERT_EQ(m.visemes[v].size(), 1u) << anim::visemeName(Viseme(v));
    EXPECT_EQ(c.morphChannels[size_t(m.visemes[v][0].channel)], "viseme_" + std::string(anim::visemeName(Viseme(v))));
  }
  EXPECT_FALSE(m.blinkLeft.empty());
  EXPECT_FALSE(m.blinkRight.empty());
}

TEST(FaceMap, ValidAvatarUsesTheRocketboxTableWithTeeth) {
  const auto path = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(path);
  const jobs::Character c = jobs::importCharacter(path);
  const anim::FaceMap m = anim::resolveFaceMap(c.morphChannels);
  EXPECT_EQ(m.scheme, "rocketbox");
  auto names = [&](Viseme v) {
    std::vector<std::string> out;
    for (const anim::MorphBind& b : m.visemes[size_t(v)]) out.push_back(c.morphChannels[size_t(b.channel)]);
    return out;
  };
  auto has = [](const std::vector<std::string>& list, const std::string& name) { return std::find(list.begin(), list.end(), name) != list.end(); };
  EXPECT_TRUE(has(names(Viseme::PP), "h_expressions.MPB_Up_h"));
  EXPECT_TRUE(has(names(Viseme::PP), "h_expressions.MPB_Down_h"));
  EXPECT_TRUE(has(names(Viseme::PP), "h_teeth.t_MPB_h"));
  EXPECT_TRUE(has(names(Viseme::aa), "h_expressions.AE_AA_h"));
  EXPECT_TRUE(has(names(Viseme::aa), "h_teeth.t_AE_AA_h"));
  EXPECT_TRUE(has(names(Viseme::FF), "h_expressions.FV_h"));
  EXPECT_TRUE(has(names(Viseme::U), "h_expressions.UW_U_h"));
  for (size_t v = 1; v < anim::kVisemeCount; ++v) EXPECT_FALSE(m.visemes[v].empty()) << anim::visemeName(Viseme(v));
  EXPECT_FALSE(m.blinkLeft.empty());
}

TEST(FaceMap, ArkitVrmCustomJawAndNone) {
  const std::vector<std::string> arkit = {"eyeBlinkLeft", "eyeBlinkRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker",
                                          "mouthStretchLeft", "mouthStretchRight", "mouthSmileLeft", "mouthSmileRight"};
  const anim::FaceMap a = anim::resolveFaceMap(arkit);
  EXPECT_EQ(a.scheme, "arkit");
  ASSERT_EQ(a.visemes[size_t(Viseme::aa)].size(), 1u);
  EXPECT_EQ(a.visemes[size_t(Viseme::aa)][0].channel, 2);
  EXPECT_FLOAT_EQ(a.visemes[size_t(Viseme::aa)][0].weight, 0.65f);
  std::vector<float> w(arkit.size(), 0.0f);
  anim::VisemeWeights u{};
  u[size_t(Viseme::U)] = 1.0f;
  anim::applyVisemes(a, u, w);
  EXPECT_FLOAT_EQ(w[5], 0.8f);   // mouthPucker
  EXPECT_FLOAT_EQ(w[2], 0.15f);  // jawOpen

  // VRM 0.x presets bind through expressions, not names.
  const std::vector<std::string> channels = {"Face.M_F00_000_Fcl_MTH_A", "Face.M_F00_000_Fcl_MTH_I", "Face.M_F00_000_Fcl_EYE_Close"};
  const std::vector<anim::Expression> expressions = {{"a", {{0, 1.0f}}}, {"i", {{1, 1.0f}}}, {"blink", {{2, 1.0f}}}};
  const anim::FaceMap v = anim::resolveFaceMap(channels, expressions);
  EXPECT_EQ(v.scheme, "vrm");
  EXPECT_EQ(v.visemes[size_t(Viseme::aa)][0].channel, 0);
  ASSERT_EQ(v.visemes[size_t(Viseme::SS)].size(), 1u);
  EXPECT_FLOAT_EQ(v.visemes[size_t(Viseme::SS)][0].weight, 0.5f);  // SS borrows half an "i"
  EXPECT_TRUE(v.visemes[size_t(Viseme::PP)].empty());             // VRM closes by letting go
  EXPECT_EQ(v.blinkLeft.size(), 1u);
  EXPECT_TRUE(v.blinkRight.empty());  // one "blink" for both eyes, applied once

  const anim::FaceMap c = anim::resolveFaceMap(channels, {}, {{"aa", {{"Face.M_F00_000_Fcl_MTH_A", 0.7f}}}});
  EXPECT_EQ(c.scheme, "map");
  EXPECT_FLOAT_EQ(c.visemes[size_t(Viseme::aa)][0].weight, 0.7f);
  EXPECT_THROW(anim::resolveFaceMap(channels, {}, {{"ah", {{"x", 1.0f}}}}), std::invalid_argument);
  EXPECT_THROW(anim::resolveFaceMap(channels, {}, {{"aa", {{"missing", 1.0f}}}}), std::invalid_argument);

  EXPECT_EQ(anim::resolveFaceMap(std::vector<std::string>{"Angry"}, {}, {}, true).scheme, "jaw");
  const anim::FaceMap none = anim::resolveFaceMap(std::vector<std::string>{"Angry"});
  EXPECT_EQ(none.scheme, "none");
  EXPECT_FALSE(none.hasMouth());
}

TEST(Align, GridWordOnsetsLandWithin80Ms) {
  const auto path = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(path);
  const jobs::DecodedAudio a = jobs::decodeAudio(path);
  const jobs::Alignment al = jobs::alignTranscript(a.mono, a.sampleRate, "Set white with P two soon.");
  // grid_swwp2s.align, in 1/1000 of a 25 fps frame.
  const std::vector<std::pair<std::string, double>> reference = {{"set", 12250}, {"white", 19250}, {"with", 27250},
                                                                  {"p", 30500},   {"two", 36000},   {"soon", 43250}};
  ASSERT_EQ(al.words.size(), reference.size());
  for (size_t i = 0; i < reference.size(); ++i) {
    EXPECT_EQ(al.words[i].word, reference[i].first);
    EXPECT_NEAR(al.words[i].start, reference[i].second * 0.04 / 1000.0, 0.08) << reference[i].first;
  }
  for (size_t i = 1; i < al.phones.size(); ++i) EXPECT_GE(al.phones[i].start, al.phones[i - 1].start);
  EXPECT_TRUE(al.guessed.empty());
}

TEST(Align, TranscriptEdgeCases) {
  EXPECT_EQ(jobs::transcriptWords("It's 42, \"Tom\"!"), (std::vector<std::string>{"it's", "forty", "two", "tom"}));
  EXPECT_FALSE(jobs::pronunciations("white").empty());
  EXPECT_TRUE(jobs::pronunciations("zzyzxq").empty());
  try {
    jobs::alignTranscript(vowel(1.0, 700.0, 1200.0), kRate, " ... ");
    FAIL() << "no words";
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
  }
  // A word no dictionary has is spelled by letter rules, and the words around it still land.
  const auto path = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(path);
  const jobs::DecodedAudio a = jobs::decodeAudio(path);
  const jobs::Alignment al = jobs::alignTranscript(a.mono, a.sampleRate, "set white with zorbak two soon");
  EXPECT_EQ(al.guessed, std::vector<std::string>{"zorbak"});
  ASSERT_EQ(al.words.size(), 6u);
  EXPECT_NEAR(al.words[5].start, 43250 * 0.04 / 1000.0, 0.08);  // "soon"
}

TEST(Import, VrmExpressionsBindMorphTargets) {
  // The built-in mannequin with a VRM 0.x extension whose blend-shape groups point at its targets.
  int mesh = -1, aa = -1, blink = -1;
  const std::vector<uint8_t> out = test::editGlbJson(jobs::mannequinGlb(), [&](nlohmann::json& doc) {
    for (size_t m = 0; m < doc["meshes"].size() && mesh < 0; ++m) {
      const auto& names = doc["meshes"][m]["extras"]["targetNames"];
      for (size_t t = 0; t < names.size(); ++t) {
        if (names[t] == "viseme_aa") aa = int(t), mesh = int(m);
        if (names[t] == "eyeBlinkLeft") blink = int(t);
      }
    }
    doc["extensionsUsed"].push_back("VRM");
    doc["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"] = {
        {{"name", "A"}, {"presetName", "a"}, {"binds", {{{"mesh", mesh}, {"index", aa}, {"weight", 100}}}}},
        {{"name", "Blink"}, {"presetName", "blink"}, {"binds", {{{"mesh", mesh}, {"index", blink}, {"weight", 50}}}}},
        {{"name", "Broken"}, {"presetName", "o"}, {"binds", {{{"mesh", 99}, {"index", 0}, {"weight", 100}}}}}};
    doc["extensions"]["VRM"]["firstPerson"]["lookAtHorizontalOuter"] = {{"xRange", 30}, {"yRange", 1}};
    doc["extensions"]["VRM"]["firstPerson"]["lookAtVerticalUp"] = {{"xRange", 12}, {"yRange", 1}};
  });
  ASSERT_GE(aa, 0);
  const jobs::Character c = jobs::importCharacterFromMemory(out, "vrm0.vrm");
  ASSERT_GE(c.expressions.size(), 2u);
  EXPECT_EQ(c.expressions[0].name, "a");
  ASSERT_EQ(c.expressions[0].binds.size(), 1u);
  EXPECT_EQ(c.morphChannels[size_t(c.expressions[0].binds[0].channel)], "viseme_aa");
  EXPECT_FLOAT_EQ(c.expressions[1].binds[0].weight, 0.5f);
  EXPECT_NE(std::find_if(c.warnings.begin(), c.warnings.end(), [](const std::string& w) { return w.find("no such mesh") != std::string::npos; }),
            c.warnings.end());
  const anim::FaceMap m = anim::resolveFaceMap(c.morphChannels, c.expressions);
  EXPECT_EQ(m.scheme, "vrm");  // the extension wins over the names
  // Look-at range maps: up 12 degrees, down the default 90, left and right 30.
  EXPECT_EQ(c.lookRangeDegrees, (std::array<float, 4>{12.0f, 90.0f, 30.0f, 30.0f}));
}

TEST(FaceMap, AMapReplacesOnlyTheVisemesItNames) {
  const jobs::Character c = jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin");
  const anim::FaceMap m = anim::resolveFaceMap(c.morphChannels, {}, {{"aa", {{"jawOpen", 0.5f}}}});
  EXPECT_EQ(m.scheme, "map");
  ASSERT_EQ(m.visemes[size_t(Viseme::aa)].size(), 1u);
  EXPECT_EQ(c.morphChannels[size_t(m.visemes[size_t(Viseme::aa)][0].channel)], "jawOpen");
  ASSERT_EQ(m.visemes[size_t(Viseme::O)].size(), 1u);
  EXPECT_EQ(c.morphChannels[size_t(m.visemes[size_t(Viseme::O)][0].channel)], "viseme_O");  // still detected
}

TEST(LipSync, ConsonantsAnticipateTheNextVowel) {
  // "saw": S AO. The S frames already lean toward the O shape; a "p" before the vowel would not.
  const std::vector<anim::PhoneTiming> phones = {{"SIL", 0.0, 0.3, -1}, {"S", 0.3, 0.5, 0}, {"AO", 0.5, 0.9, 0}, {"SIL", 0.9, 1.5, -1}};
  const audio::SpeechAnalysis speech = audio::analyzeSpeech(vowel(1.5, 700, 1200), kRate);
  const anim::VisemeTrack t = anim::lipSyncFromPhones(phones, speech, kFps, 45, kRules);
  const size_t mid = size_t(0.42 * kFps);  // inside the S, before the vowel
  EXPECT_EQ(dominant(t.frames[mid]), size_t(Viseme::SS));
  EXPECT_GT(t.frames[mid][size_t(Viseme::O)], 0.15f) << "the lips round before the vowel";
  const std::vector<anim::PhoneTiming> pa = {{"SIL", 0.0, 0.3, -1}, {"P", 0.3, 0.5, 0}, {"AO", 0.5, 0.9, 0}, {"SIL", 0.9, 1.5, -1}};
  const anim::VisemeTrack q = anim::lipSyncFromPhones(pa, speech, kFps, 45, kRules);
  EXPECT_LT(q.frames[mid][size_t(Viseme::O)], 0.05f) << "a closure keeps the lips shut";
}

// Every shared clip with a transcript, aligned to its own words and to every other clip's: its own
// pass the judgment, every other is refused (scores below the threshold, or finds no path at all).
TEST(Align, ATranscriptOfAnotherClipIsJudgedNotWhatTheAudioSays) {
  const std::vector<std::pair<std::string, std::string>> clips = {
      {"audio/jfk_inaugural_1961_male_en.wav", "And so, my fellow Americans, ask not what your country can do for you, ask what you can do for your country."},
      {"audio/ljspeech_LJ001-0001_female_en.wav",
       "Printing, in the only sense with which we are at present concerned, differs from most if not from all the arts and crafts represented in the Exhibition"},
      {"audio/librispeech_1995-1837-0001_female_en.wav",
       "it was the first great sorrow of his life it was not so much the loss of the cotton itself but the fantasy the hopes the dreams built around it"},
      {"audio/cmu_arctic_aew_a0002_male_en.wav", "Not at this particular case, Tom, apologized Whittemore."},
      {"video/grid/grid_id2_vcd_swwp2s.mpg", "Set white with P two soon."}};
  std::vector<std::string> others;
  for (const auto& [file, text] : clips) others.push_back(text);
  others.push_back("completely unrelated words");
  for (const auto& [file, own] : clips) {
    const auto path = test::sharedData(file);
    PROSODY_REQUIRE_DATA(path);
    const jobs::DecodedAudio a = jobs::decodeAudio(path);
    for (const std::string& text : others) {
      double score = -1.0;
      try {
        score = jobs::alignTranscript(a.mono, a.sampleRate, text).judged.score;
      } catch (const jobs::Error& e) {
        EXPECT_EQ(e.code(), jobs::Exit::DataErr) << e.what();
        EXPECT_NE(text, own) << file << ": its own transcript found no path";
        continue;
      }
      if (text == own) EXPECT_GE(score, jobs::kAlignmentThreshold) << file << " with its own transcript";
      else EXPECT_LT(score, jobs::kAlignmentThreshold) << file << " with \"" << text.substr(0, 40) << "\"";
    }
  }
  // The score is graded: one wrong word in six ("zorbak" for "p") scores between the right words and
  // unrelated ones (measured 0.34: below the threshold, as a sixth of the line is not what it says).
  const jobs::DecodedAudio grid = jobs::decodeAudio(test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg"));
  auto score = [&](const char* text) { return jobs::alignTranscript(grid.mono, grid.sampleRate, text).judged.score; };
  const double right = score("set white with p two soon"), typo = score("set white with zorbak two soon"), unrelated = score("completely unrelated words");
  EXPECT_GT(right, typo);
  EXPECT_GT(typo, unrelated);
}

// Found by fuzz_transcript: "49e" was one word that the letter rules spelled as nothing (a silent
// final e), and the empty pronunciation broke the grammar (an internal error, 70). Digits and
// letters run together are separate words now, and a word that cannot be pronounced is bad data.
TEST(Align, DigitsRunIntoLettersAreSeparateWords) {
  EXPECT_EQ(jobs::transcriptWords("49e p2 w6a"), (std::vector<std::string>{"forty", "nine", "e", "p", "two", "w", "six", "a"}));
  const auto path = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(path);
  const jobs::DecodedAudio a = jobs::decodeAudio(path);
  for (const char* text : {"49e~", "Ask nowhwhat yourcoS w6a0p1can do foh  it? 49e~ white with  it? 99ST) "}) {
    try {
      jobs::alignTranscript(a.mono, a.sampleRate, text);
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::DataErr) << text << ": " << e.what();
    }
  }
}
