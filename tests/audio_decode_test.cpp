#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "jobs/base/error.h"
#include "jobs/media/audio_decode.h"
#include "tests/support.h"

using namespace prosody;

namespace {

// Real encoders make the test files: ffmpeg's CLI, from the real JFK recording.
std::filesystem::path transcode(const std::string& name, const std::string& args) {
  const std::filesystem::path dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "audio";
  std::filesystem::create_directories(dir);
  const std::filesystem::path out = dir / name;
  const std::string cmd = "ffmpeg -v error -y -i '" + test::sharedData("audio/jfk_inaugural_1961_male_en.wav").string() + "' " +
                          args + " '" + out.string() + "'";
  if (std::system(cmd.c_str()) != 0) return {};
  return out;
}

jobs::Exit codeOf(const std::filesystem::path& p) {
  try {
    jobs::decodeAudio(p);
  } catch (const jobs::Error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    return e.code();
  }
  return jobs::Exit::Ok;
}

}  // namespace

TEST(AudioDecode, WavToMonoAtTheAnalysisRate) {
  const auto path = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(path);
  const jobs::DecodedAudio a = jobs::decodeAudio(path, 48000);
  EXPECT_EQ(a.sampleRate, 48000);
  EXPECT_NEAR(a.seconds(), 11.0, 0.01);
  EXPECT_EQ(a.sourceRate, 16000);
  EXPECT_EQ(a.muxChannels, 1);
  float peak = 0.0f;
  for (float s : a.mono) peak = std::max(peak, std::abs(s));
  EXPECT_GT(peak, 0.1f);
  EXPECT_LE(peak, 1.0f);
}

TEST(AudioDecode, Mp3WithCoverArtStream) {
  const auto path = test::sharedData("audio/nonspeech_music_kevin_macleod_cc0.mp3");
  PROSODY_REQUIRE_DATA(path);
  const jobs::DecodedAudio a = jobs::decodeAudio(path);
  EXPECT_NEAR(a.seconds(), 30.04, 0.1);
  EXPECT_EQ(a.muxChannels, 2);
}

TEST(AudioDecode, EveryCommonFormat) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio/jfk_inaugural_1961_male_en.wav"));
  const std::vector<std::pair<std::string, std::string>> formats = {
      {"jfk.flac", "-c:a flac"},
      {"jfk.ogg", "-c:a libvorbis"},
      {"jfk.opus", "-c:a libopus"},
      {"jfk.m4a", "-c:a aac"},
      {"jfk.webm", "-c:a libopus"},
      {"jfk.mp3", "-c:a libmp3lame"},
      {"jfk_6ch.wav", "-af 'pan=5.1|FL=c0|FR=c0|FC=c0|LFE=c0|BL=c0|BR=c0'"},
  };
  for (const auto& [name, args] : formats) {
    const auto file = transcode(name, args);
    ASSERT_FALSE(file.empty()) << "ffmpeg could not make " << name;
    const jobs::DecodedAudio a = jobs::decodeAudio(file);
    EXPECT_NEAR(a.seconds(), 11.0, 0.08) << name;  // encoders pad by up to a frame
    EXPECT_LE(a.muxChannels, 2) << name;
  }
}

TEST(AudioDecode, StereoDownmixIsTheMeanOfTheChannelsAsInWebAudio) {
  const auto dir = test::scratchDir("downmix");
  const auto file = dir / "stereo.wav";
  // The same 440 Hz sine, amplitude 1/8, in both channels: the mono mix must keep amplitude 1/8.
  ASSERT_EQ(std::system(("ffmpeg -v error -y -f lavfi -i sine=frequency=440:sample_rate=48000:duration=1 -af 'pan=stereo|c0=c0|c1=c0' '" +
                         file.string() + "'").c_str()), 0);
  const jobs::DecodedAudio a = jobs::decodeAudio(file);
  EXPECT_EQ(a.sourceChannels, 2);
  float peak = 0.0f;
  for (float s : a.mono) peak = std::max(peak, std::abs(s));
  EXPECT_NEAR(peak, 0.125f, 0.005f);
}

TEST(AudioDecode, BadFilesGetClearErrors) {
  const auto dir = test::scratchDir("bad_audio");
  EXPECT_EQ(codeOf(dir / "missing.wav"), jobs::Exit::NoInput);
  std::ofstream(dir / "empty.wav").close();
  EXPECT_EQ(codeOf(dir / "empty.wav"), jobs::Exit::DataErr);
  std::ofstream(dir / "text.wav") << "this is not audio, just text pretending to be a wav file\n";
  EXPECT_EQ(codeOf(dir / "text.wav"), jobs::Exit::DataErr);
  ASSERT_EQ(std::system(("ffmpeg -v error -y -f lavfi -i testsrc=size=64x64:rate=10 -t 1 '" + (dir / "video.mp4").string() + "'").c_str()), 0);
  EXPECT_EQ(codeOf(dir / "video.mp4"), jobs::Exit::DataErr);
  // A WAV cut in the middle of its data still decodes what is there.
  const auto path = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(path);
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes(100000);
  in.read(bytes.data(), std::streamsize(bytes.size()));
  std::ofstream(dir / "cut.wav", std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  EXPECT_NEAR(jobs::decodeAudio(dir / "cut.wav").seconds(), (100000 - 44) / 32000.0, 0.01);
}

namespace {

// A WAV file of 32-bit float samples, as a DAW writes one (format 3, IEEE float).
void writeFloatWav(const std::filesystem::path& path, const std::vector<float>& samples, uint32_t rate) {
  std::ofstream out(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { out.write(reinterpret_cast<const char*>(&v), 2); };
  const auto bytes = uint32_t(samples.size() * 4);
  out.write("RIFF", 4), u32(36 + bytes), out.write("WAVEfmt ", 8), u32(16), u16(3), u16(1), u32(rate), u32(rate * 4), u16(4), u16(32);
  out.write("data", 4), u32(bytes), out.write(reinterpret_cast<const char*>(samples.data()), bytes);
}

}  // namespace

// Found by fuzz_audio: float sources may hold overs and, corrupt, NaN or infinity; each would reach
// the analysis (NaN features, an undefined float-to-int conversion). Non-finite samples are silence,
// the rest is clipped to full scale.
TEST(AudioDecode, FloatOversAndNonFiniteSamplesBecomeFullScaleAndSilence) {
  const auto dir = test::scratchDir("float_audio");
  std::vector<float> samples(48000, 0.25f);
  samples[100] = 3.0f, samples[200] = -2.5f, samples[300] = std::nanf(""), samples[400] = INFINITY, samples[500] = -INFINITY;
  writeFloatWav(dir / "overs.wav", samples, 48000);
  const jobs::DecodedAudio audio = jobs::decodeAudio(dir / "overs.wav");
  ASSERT_EQ(audio.mono.size(), samples.size());
  EXPECT_EQ(audio.mono[100], 1.0f);
  EXPECT_EQ(audio.mono[200], -1.0f);
  EXPECT_EQ(audio.mono[300], 0.0f);
  EXPECT_EQ(audio.mono[400], 0.0f);
  EXPECT_EQ(audio.mono[500], 0.0f);
  EXPECT_FLOAT_EQ(audio.mono[1000], 0.25f);
  for (float x : audio.mux) ASSERT_TRUE(std::isfinite(x) && std::abs(x) <= 1.0f);
}

// A WAV whose header is complete but which holds no samples is refused in one line naming it.
TEST(AudioDecode, AWavWithAHeaderAndNoSamplesIsRefused) {
  const auto dir = test::scratchDir("empty_wav");
  writeFloatWav(dir / "header_only.wav", {}, 48000);
  EXPECT_EQ(codeOf(dir / "header_only.wav"), jobs::Exit::DataErr);
  try {
    jobs::decodeAudio(dir / "header_only.wav");
  } catch (const jobs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no decodable audio samples"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

// Found by fuzz_audio: a WAV header claiming a gigahertz sample rate took over 30 s to resample.
// Rates outside 1 kHz..768 kHz are refused, naming the rate.
TEST(AudioDecode, ASampleRateNoRecordingHasIsRefused) {
  const auto dir = test::scratchDir("absurd_rate");
  for (uint32_t rate : {1073757824u, 999u}) {
    writeFloatWav(dir / "rate.wav", std::vector<float>(4000, 0.1f), rate);
    EXPECT_EQ(codeOf(dir / "rate.wav"), jobs::Exit::DataErr) << rate;
    try {
      jobs::decodeAudio(dir / "rate.wav");
    } catch (const jobs::Error& e) {
      EXPECT_NE(std::string(e.what()).find("sample rate " + std::to_string(rate) + " Hz"), std::string::npos) << e.what();
    }
  }
  writeFloatWav(dir / "ok.wav", std::vector<float>(8000, 0.1f), 8000);
  EXPECT_NEAR(jobs::decodeAudio(dir / "ok.wav").seconds(), 1.0, 1e-3);
}
