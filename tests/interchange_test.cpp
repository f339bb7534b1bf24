// Interchange: what a sequence, a video and a bake tell the tools that open them. Everything is read
// back with OpenImageIO and libav (ffprobe, ffmpeg), never by looking at our own writer's code.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/timecode.h"
#include "jobs/media/image_quality.h"
#include "jobs/runner/edit_list.h"
#include "tests/support.h"

using namespace prosody;
using nlohmann::json;

namespace {

std::string run(const std::string& cmd) { return test::commandOutput(cmd); }

json ffprobe(const std::filesystem::path& file) {
  const std::string out = run("ffprobe -v error -show_streams -show_format -of json '" + file.string() + "'");
  return json::parse(out.empty() ? "{}" : out);
}

const json* stream(const json& probe, const std::string& type, const std::string& tag = "") {
  for (const json& s : probe["streams"])
    if (s["codec_type"] == type && (tag.empty() || s.value("codec_tag_string", "") == tag)) return &s;
  return nullptr;
}

std::string audioClip() { return test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav").string(); }

// The RGBA of one pixel of an image file.
std::array<float, 4> pixel(const std::filesystem::path& file, int x, int y) {
  auto in = OIIO::ImageInput::open(file.string());
  std::array<float, 4> p{0, 0, 0, 1};
  if (!in) return p;
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<float> all(size_t(spec.width) * spec.height * spec.nchannels);
  in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data());
  for (int c = 0; c < std::min(4, spec.nchannels); ++c) p[size_t(c)] = all[(size_t(y) * spec.width + x) * spec.nchannels + c];
  return p;
}

}  // namespace

TEST(FrameRate, EditorialDecimalsMeanTheirThousandAndOneRates) {
  using jobs::FrameRate;
  EXPECT_EQ(jobs::parseFrameRate("29.97"), (FrameRate{30000, 1001}));
  EXPECT_EQ(jobs::parseFrameRate("23.976"), (FrameRate{24000, 1001}));
  EXPECT_EQ(jobs::parseFrameRate("23.98"), (FrameRate{24000, 1001}));
  EXPECT_EQ(jobs::parseFrameRate("59.94"), (FrameRate{60000, 1001}));
  EXPECT_EQ(jobs::parseFrameRate("24000/1001"), (FrameRate{24000, 1001}));
  EXPECT_EQ(jobs::parseFrameRate("25"), (FrameRate{25, 1}));
  EXPECT_EQ(jobs::parseFrameRate("12.5"), (FrameRate{25, 2}));
  // The double a request carries gives its rational back, so frame i is at i * 1001 / 30000 s.
  EXPECT_EQ(jobs::frameRateOf(jobs::parseFrameRate("29.97").value()), (FrameRate{30000, 1001}));
  EXPECT_EQ(jobs::frameRateOf(30.0), (FrameRate{30, 1}));
  EXPECT_TRUE(jobs::parseFrameRate("29.97").dropFrame());
  EXPECT_TRUE(jobs::parseFrameRate("59.94").dropFrame());
  EXPECT_FALSE(jobs::parseFrameRate("23.976").dropFrame());
  EXPECT_FALSE(jobs::parseFrameRate("30").dropFrame());
  for (const char* bad : {"", "abc", "0", "241", "30/0", "-5", "1/2", "29.97fps", "nan"}) {
    try {
      jobs::parseFrameRate(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::Usage) << bad;
    }
  }
}

// Drop-frame labels against SMPTE ST 12-1's arithmetic: the first two labels of every minute but
// each tenth are skipped at 29.97, the first four at 59.94.
TEST(Timecode, DropFrameSkipsTheLabelsTheStandardSkips) {
  const jobs::FrameRate df = jobs::parseFrameRate("29.97"), df60 = jobs::parseFrameRate("59.94"), ndf = jobs::parseFrameRate("23.976");
  const auto frame = [](const char* tc, jobs::FrameRate r) { return jobs::parseTimecode(tc, r).frame; };
  EXPECT_EQ(frame("00:00:59;29", df), 1799);
  EXPECT_EQ(frame("00:01:00;02", df), 1800);  // ;00 and ;01 do not exist
  EXPECT_EQ(frame("00:10:00;00", df), 17982);
  EXPECT_EQ(frame("01:00:00;00", df), 107892);
  EXPECT_EQ(frame("01:00:00:00", df), 108000);  // ':' is non-drop at 29.97 too: one label per frame
  EXPECT_EQ(frame("23:59:59;29", df), 2589407);
  EXPECT_EQ(frame("00:01:00;04", df60), 3600);  // ;00-;03 do not exist
  EXPECT_EQ(frame("00:10:00;00", df60), 35964);
  EXPECT_EQ(frame("01:00:00:00", ndf), 86400);
  // Frame counts back to labels, across a minute and a ten-minute boundary.
  const jobs::Timecode start = jobs::parseTimecode("00:00:59;28", df);
  EXPECT_EQ(start.plus(2).text(), "00:01:00;02");
  EXPECT_EQ(jobs::parseTimecode("00:09:59;29", df).plus(1).text(), "00:10:00;00");
  EXPECT_EQ(jobs::parseTimecode("23:59:59;29", df).plus(1).text(), "00:00:00;00");  // wraps at midnight
  for (int64_t f = 0; f < 40000; f += 7) {
    const jobs::Timecode tc{f, df, true};
    EXPECT_EQ(jobs::parseTimecode(tc.text(), df).frame, f) << tc.text();
  }
  EXPECT_EQ(jobs::parseTimecode("10:00:00:00", ndf).text(), "10:00:00:00");
  // The SMPTE word: BCD digits, bit 6 for drop-frame.
  EXPECT_EQ(jobs::parseTimecode("01:23:45;29", df).smpteTimeAndFlags(), 0x01234529u | 0x40u);
  EXPECT_EQ(jobs::parseTimecode("12:34:56:07", jobs::parseFrameRate("25")).smpteTimeAndFlags(), 0x12345607u);
}

// SMPTE's separators say which count a code is in, at 29.97 and 59.94 alike: what the user wrote
// comes back as written, and a line without a start gets the rate's usual count.
TEST(Timecode, TheSeparatorSaysDropFrameOrNonDrop) {
  for (const char* fps : {"29.97", "59.94"}) {
    const jobs::FrameRate rate = jobs::parseFrameRate(fps);
    const jobs::Timecode ndf = jobs::parseTimecode("01:00:00:00", rate), df = jobs::parseTimecode("01:00:00;00", rate);
    EXPECT_FALSE(ndf.dropFrame) << fps;
    EXPECT_TRUE(df.dropFrame) << fps;
    EXPECT_EQ(ndf.frame, int64_t(rate.nominal()) * 3600) << fps;
    EXPECT_LT(df.frame, ndf.frame) << fps;  // an hour of drop-frame labels is 3.6 s fewer frames
    EXPECT_EQ(ndf.text(), "01:00:00:00") << fps;
    EXPECT_EQ(df.text(), "01:00:00;00") << fps;
    EXPECT_EQ(ndf.plus(rate.nominal() * 60).text(), "01:01:00:00") << fps;  // non-drop skips nothing
    EXPECT_EQ(jobs::parseTimecode("00:01:00:00", rate).frame, rate.nominal() * 60) << fps;  // a label drop-frame skips exists here
    EXPECT_EQ(ndf.smpteTimeAndFlags() & 0x40u, 0u) << fps;
    EXPECT_EQ(df.smpteTimeAndFlags() & 0x40u, 0x40u) << fps;
    EXPECT_TRUE(jobs::midnight(rate).dropFrame) << fps;
  }
  EXPECT_FALSE(jobs::midnight(jobs::parseFrameRate("23.976")).dropFrame);
  EXPECT_FALSE(jobs::midnight(jobs::parseFrameRate("25")).dropFrame);
}

TEST(Timecode, BadCodesAreUsageErrors) {
  const jobs::FrameRate pal = jobs::parseFrameRate("25"), df = jobs::parseFrameRate("29.97");
  const std::vector<std::pair<const char*, jobs::FrameRate>> bad = {
      {"25:00:00:00", pal}, {"01:60:00:00", pal}, {"01:00:00:25", pal}, {"01:00:00;00", pal},  // drop-frame at 25 fps
      {"00:01:00;00", df},  {"00:01:00;01", df},  {"1:00:00:00", pal},   {"01:00:00", pal},     {"aa:bb:cc:dd", pal}};
  for (const auto& [text, rate] : bad) {
    try {
      jobs::parseTimecode(text, rate);
      ADD_FAILURE() << text << " was accepted at " << rate.text();
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::Usage) << text;
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  }
}

// An EXR sequence at 29.97 from 01:00:00;00: every frame's header carries the rate, its own
// timecode, the primaries and who made it, and the WAV beside it is the sequence's length.
TEST(Interchange, AnExrSequenceCarriesItsRateTimecodeColourAndSound) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_exr");
  const auto r = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / "shot/line.%04d.exr").string(), "--width", "48", "--height",
                                   "32", "--fps", "29.97", "--start-timecode", "01:00:00;00", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  size_t frames = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "shot")) frames += e.path().extension() == ".exr";
  ASSERT_GT(frames, 30u);
  for (const size_t f : {size_t(0), size_t(1), frames - 1}) {
    char name[32];
    std::snprintf(name, sizeof name, "line.%04zu.exr", f);
    auto in = OIIO::ImageInput::open((dir / "shot" / name).string());
    ASSERT_TRUE(in) << name;
    const OIIO::ImageSpec& spec = in->spec();
    int rate[2] = {0, 0};
    ASSERT_TRUE(spec.getattribute("framesPerSecond", OIIO::TypeRational, rate)) << name;
    EXPECT_EQ(rate[0], 30000);
    EXPECT_EQ(rate[1], 1001);
    unsigned int tc[2] = {0, 0};
    ASSERT_TRUE(spec.getattribute("smpte:TimeCode", OIIO::TypeTimeCode, tc)) << name;
    EXPECT_EQ(tc[0], jobs::parseTimecode("01:00:00;00", jobs::parseFrameRate("29.97")).plus(int64_t(f)).smpteTimeAndFlags()) << name;
    EXPECT_TRUE(tc[0] & 0x40u) << "drop-frame flag";
    float chroma[8] = {};
    ASSERT_TRUE(spec.getattribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), chroma)) << name;
    EXPECT_NEAR(chroma[0], 0.64f, 1e-6f);  // Rec.709 red x
    EXPECT_NEAR(chroma[7], 0.3290f, 1e-6f);  // D65 y
    EXPECT_EQ(spec.get_string_attribute("Copyright"), "Prosody 0.1.0");  // EXR owner
    EXPECT_NE(spec.get_string_attribute("ImageDescription").find("cmu_arctic_aew_a0002_male_en"), std::string::npos);  // EXR comments
  }
  // The sound: 48 kHz, 24-bit PCM, the sequence's length to the sample, placed at 01:00:00;00.
  const json probe = ffprobe(dir / "shot/line.wav");
  const json* a = stream(probe, "audio");
  ASSERT_TRUE(a) << probe.dump();
  EXPECT_EQ((*a)["codec_name"], "pcm_s24le");
  EXPECT_EQ((*a)["sample_rate"], "48000");
  const int64_t samples = (*a)["duration_ts"].get<int64_t>();
  EXPECT_NEAR(double(samples), double(frames) * 1001.0 / 30000.0 * 48000.0, 1.0);
  EXPECT_EQ(probe["format"]["tags"]["time_reference"], std::to_string(std::llround(107892.0 * 1001.0 / 30000.0 * 48000.0)));
  // Broadcast WAV as EBU Tech 3285 defines it: a plain PCM fmt chunk (format tag 1, not
  // WAVE_FORMAT_EXTENSIBLE), and bext's fields filled: the date and time are the source sound's
  // (its modification time, UTC), the same as each EXR's capDate, the reference the line's id.
  const std::string wav = test::readFile(dir / "shot/line.wav");
  ASSERT_GT(wav.size(), 44u + 602u);
  ASSERT_EQ(wav.substr(12, 4), "fmt ");
  EXPECT_EQ(uint8_t(wav[16]), 16u) << "fmt chunk size";
  EXPECT_EQ(uint8_t(wav[20]) | uint8_t(wav[21]) << 8, 1) << "format tag";
  const json& tags = probe["format"]["tags"];
  struct stat st {};
  ASSERT_EQ(::stat(audioClip().c_str(), &st), 0);
  // Where the environment sets SOURCE_DATE_EPOCH (some build farms do), that is the date instead.
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
  const std::time_t mtime = epoch && *epoch ? std::time_t(std::atoll(epoch)) : st.st_mtime;
  char date[16], time[16];
  std::strftime(date, sizeof date, "%Y-%m-%d", std::gmtime(&mtime));
  std::strftime(time, sizeof time, "%H:%M:%S", std::gmtime(&mtime));
  EXPECT_EQ(tags.value("date", ""), date);           // bext OriginationDate, as libav names it
  EXPECT_EQ(tags.value("creation_time", ""), time);  // OriginationTime
  EXPECT_EQ(tags.value("encoded_by", ""), "Prosody 0.1.0");  // Originator
  EXPECT_EQ(tags.value("originator_reference", ""), "cmu_arctic_aew_a0002_male_en");
  EXPECT_EQ(tags.value("coding_history", ""), "A=PCM,F=48000,W=24,M=mono,T=Prosody 0.1.0\r\n");
  EXPECT_NE(tags.value("comment", "").find("01:00:00;00"), std::string::npos) << tags.dump();  // Description
  auto first = OIIO::ImageInput::open((dir / "shot/line.0000.exr").string());
  ASSERT_TRUE(first);
  std::string capDate = first->spec().get_string_attribute("DateTime");  // "YYYY:MM:DD HH:MM:SS"
  std::replace(capDate.begin(), capDate.begin() + std::min<std::ptrdiff_t>(10, std::ssize(capDate)), ':', '-');
  EXPECT_EQ(capDate, std::string(date) + " " + time) << "EXR capDate";
}

// MP4 and MOV name their rate as editorial does and carry the start as a tmcd track.
TEST(Interchange, VideosCarryTheirStartTimecodeAndExactRate) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_video");
  struct Case {
    const char* file;
    const char* fps;
    const char* start;
    const char* rate;
    const char* shown;
  };
  for (const Case& c : {Case{"a.mp4", "23.976", "10:00:00:00", "24000/1001", "10:00:00:00"}, Case{"b.mov", "59.94", "00:59:50;00", "60000/1001", "00:59:50;00"},
                        Case{"c.mp4", "24000/1001", "", "24000/1001", "00:00:00:00"}, Case{"d.mov", "29.97", "01:00:00:00", "30000/1001", "01:00:00:00"},
                        Case{"e.mp4", "29.97", "01:00:00;00", "30000/1001", "01:00:00;00"}, Case{"f.mov", "29.97", "", "30000/1001", "00:00:00;00"}}) {
    std::vector<std::string> args = {"render", "--audio", audioClip(), "--out", (dir / c.file).string(), "--width", "64", "--height", "48", "--fps", c.fps, "-q"};
    if (*c.start) args.insert(args.end(), {"--start-timecode", c.start});
    const auto r = test::runProsody(args);
    ASSERT_EQ(r.exitCode, 0) << c.file << ": " << r.err;
    const json probe = ffprobe(dir / c.file);
    const json* v = stream(probe, "video");
    const json* tmcd = stream(probe, "data", "tmcd");
    ASSERT_TRUE(v && tmcd) << c.file << ": " << probe.dump();
    EXPECT_EQ((*v)["r_frame_rate"], c.rate) << c.file;
    EXPECT_EQ((*tmcd)["tags"]["timecode"], c.shown) << c.file;
  }
}

// --background none: the character over transparent black. PNG keeps straight alpha, EXR
// premultiplied half RGBA, MOV ProRes 4444 with its alpha; MP4 cannot and says so.
TEST(Interchange, AnAlphaPassHasTransparentBackgroundAndAnOpaqueCharacter) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_alpha");
  const auto r = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / "a.mov").string(), "--width", "96", "--height", "64",
                                   "--background", "none", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* out : {"p/%04d.png", "e/%04d.exr"}) {
    const auto s = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / out).string(), "--width", "96", "--height", "64",
                                     "--background", "none", "-q"});
    ASSERT_EQ(s.exitCode, 0) << out << ": " << s.err;
  }
  const json probe = ffprobe(dir / "a.mov");
  const json* v = stream(probe, "video");
  ASSERT_TRUE(v) << probe.dump();
  EXPECT_EQ((*v)["codec_name"], "prores");
  EXPECT_EQ((*v)["profile"], "4444");
  EXPECT_NE((*v)["pix_fmt"].get<std::string>().find("yuva444"), std::string::npos) << (*v)["pix_fmt"];
  ASSERT_EQ(run("ffmpeg -v error -y -i '" + (dir / "a.mov").string() + "' -vf 'select=eq(n\\,10)' -frames:v 1 -pix_fmt rgba '" +
                (dir / "mov10.png").string() + "' && echo ok"),
            "ok");
  for (const auto& file : {dir / "mov10.png", dir / "p/0010.png", dir / "e/0010.exr"}) {
    auto in = OIIO::ImageInput::open(file.string());
    ASSERT_TRUE(in) << file;
    ASSERT_EQ(in->spec().nchannels, 4) << file;
    EXPECT_FLOAT_EQ(pixel(file, 1, 1)[3], 0.0f) << file << ": the corner is transparent";
    EXPECT_FLOAT_EQ(pixel(file, 1, 1)[0], 0.0f) << file << ": and black";
    EXPECT_GT(pixel(file, 48, 20)[3], 0.99f) << file << ": the chest is opaque";
  }
  const auto mp4 = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / "x.mp4").string(), "--background", "none"});
  EXPECT_EQ(mp4.exitCode, 64);
  EXPECT_NE(mp4.err.find("cannot carry alpha"), std::string::npos) << mp4.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.mp4"));
}

// --colorspace acescg: the same render's pixels through the Rec.709 -> AP1 matrix (Bradford D65 ->
// D60), and the chromaticities saying so.
// ProRes carries its colour in every frame's header as well as in the MOV's colr atom, and
// ffmpeg's remux and transcode read the frames': each frame of a 422 and of a 4444 MOV says BT.709
// after a `-c copy` remux, and a transcode keeps it.
TEST(Interchange, ProResFramesSayBt709AfterARemux) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_prores_colour");
  for (const char* background : {"", "none"}) {
    const auto mov = dir / (std::string(*background ? "alpha" : "opaque") + ".mov");
    std::vector<std::string> args = {"render", "--audio", audioClip(), "--out", mov.string(), "--width", "64", "--height", "48", "-q"};
    if (*background) args.insert(args.end(), {"--background", background});
    const auto r = test::runProsody(args);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto remuxed = dir / ("remuxed_" + mov.filename().string()), transcoded = dir / ("transcoded_" + mov.stem().string() + ".mkv");
    run("ffmpeg -v error -y -i '" + mov.string() + "' -c copy '" + remuxed.string() + "'");
    run("ffmpeg -v error -y -i '" + mov.string() + "' -an -c:v ffv1 '" + transcoded.string() + "'");
    for (const auto& file : {mov, remuxed, transcoded}) {
      // The first frames as the decoder reports them (their headers), and the stream as a player reads it.
      const std::string frames = run("ffprobe -v error -read_intervals %+#3 -select_streams v:0 -show_entries "
                                     "frame=color_primaries,color_transfer,color_space -of csv=p=0 '" + file.string() + "'");
      EXPECT_EQ(frames, "bt709,bt709,bt709\nbt709,bt709,bt709\nbt709,bt709,bt709") << file.filename();
      const json probe = ffprobe(file);
      const json* v = stream(probe, "video");
      ASSERT_TRUE(v) << file;
      EXPECT_EQ(v->value("color_primaries", ""), "bt709") << file.filename();
      EXPECT_EQ(v->value("color_transfer", ""), "bt709") << file.filename();
      EXPECT_EQ(v->value("color_space", ""), "bt709") << file.filename();
    }
  }
}

TEST(Interchange, AcesCgFramesAreTheLinearFramesInAp1) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_aces");
  for (const char* space : {"linear-rec709", "acescg", "srgb"}) {
    const auto r = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / space / "%04d.exr").string(), "--width", "64", "--height",
                                     "48", "--colorspace", space, "-q"});
    ASSERT_EQ(r.exitCode, 0) << space << ": " << r.err;
  }
  // Each encoding named in the file by the Color Interop Forum's colorInteropID (OpenImageIO 2.4's
  // reader calls every EXR "Linear" whatever it says, so its oiio:ColorSpace cannot carry this).
  for (const auto& [space, id] : {std::pair{"linear-rec709", "lin_rec709_scene"}, std::pair{"acescg", "lin_ap1_scene"}, std::pair{"srgb", "srgb_rec709_scene"}}) {
    auto frame = OIIO::ImageInput::open((dir / space / "0000.exr").string());
    ASSERT_TRUE(frame) << space;
    EXPECT_EQ(frame->spec().get_string_attribute("colorInteropID"), id) << space;
    EXPECT_NE(frame->spec().get_string_attribute("ImageDescription").find(space), std::string::npos) << space;
    for (const OIIO::ParamValue& p : frame->spec().extra_attribs)  // no empty attribute (capDate was one)
      if (p.type() == OIIO::TypeString) {
        EXPECT_NE(p.get_string(), "") << space << ": " << p.name();
      }
  }
  auto in = OIIO::ImageInput::open((dir / "acescg/0005.exr").string());
  ASSERT_TRUE(in);
  float chroma[8] = {};
  ASSERT_TRUE(in->spec().getattribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), chroma));
  EXPECT_NEAR(chroma[0], 0.713f, 1e-6f);
  EXPECT_NEAR(chroma[6], 0.32168f, 1e-6f);
  const double m[3][3] = {{0.6131, 0.3395, 0.0474}, {0.0702, 0.9164, 0.0134}, {0.0206, 0.1096, 0.8698}};  // Rec.709 -> AP1
  int checked = 0;
  for (const auto& [x, y] : {std::pair{32, 20}, std::pair{5, 5}, std::pair{30, 40}, std::pair{40, 12}}) {
    const auto lin = pixel(dir / "linear-rec709/0005.exr", x, y), aces = pixel(dir / "acescg/0005.exr", x, y);
    const auto srgb = pixel(dir / "srgb/0005.exr", x, y);
    for (int c = 0; c < 3; ++c) {
      const double want = m[c][0] * lin[0] + m[c][1] * lin[1] + m[c][2] * lin[2];
      EXPECT_NEAR(aces[size_t(c)], want, 0.002 + 0.005 * want) << x << "," << y << " channel " << c;
      EXPECT_NEAR(srgb[size_t(c)], jobs::linearToSrgb(lin[size_t(c)]), 0.003) << x << "," << y << " channel " << c;
    }
    EXPECT_FLOAT_EQ(aces[3], lin[3]);  // alpha untouched
    checked += lin[0] > 0.005f;
  }
  EXPECT_GT(checked, 1) << "the probes should land on lit pixels";
  const auto bad = test::runProsody({"render", "--audio", audioClip(), "--out", (dir / "bad/%04d.exr").string(), "--colorspace", "p3"});
  EXPECT_EQ(bad.exitCode, 64);
  EXPECT_NE(bad.err.find("--colorspace"), std::string::npos) << bad.err;
}

TEST(Interchange, BadTimecodesAndRatesAreOneLineUsageErrors) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_bad");
  const std::vector<std::vector<std::string>> cases = {{"--start-timecode", "25:00:00:00"},
                                                       {"--fps", "25", "--start-timecode", "01:00:00;00"},
                                                       {"--fps", "29.97", "--start-timecode", "00:01:00;00"},
                                                       {"--fps", "30/0"},
                                                       {"--background", "green"}};
  for (const auto& extra : cases) {
    std::vector<std::string> args = {"render", "--audio", audioClip(), "--out", (dir / "x.mov").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto r = test::runProsody(args);
    EXPECT_EQ(r.exitCode, 64) << extra.back() << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(extra.back()), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.mov"));
  }
}

// The edit lists on their own: OTIO's structure as its serialiser writes it, CMX 3600's columns.
TEST(EditList, TimelineAndEdlPlaceTheClipsBackToBack) {
  const jobs::FrameRate df = jobs::parseFrameRate("29.97");
  const std::vector<jobs::EditClip> clips = {{"a", "a.mov", 121, jobs::parseTimecode("01:00:10;00", df)},
                                             {"b b", "b b.mov", 300, jobs::parseTimecode("02:00:00;00", df)}};
  const jobs::Timecode record = jobs::parseTimecode("01:00:00;00", df);
  const json otio = json::parse(jobs::otioTimeline("job", clips, record));
  EXPECT_EQ(otio["OTIO_SCHEMA"], "Timeline.1");
  EXPECT_EQ(otio["global_start_time"]["value"], 107892.0);
  const json& tracks = otio["tracks"];
  EXPECT_EQ(tracks["OTIO_SCHEMA"], "Stack.1");
  ASSERT_EQ(tracks["children"].size(), 2u);
  EXPECT_EQ(tracks["children"][0]["kind"], "Video");
  EXPECT_EQ(tracks["children"][1]["kind"], "Audio");
  const json& v = tracks["children"][0]["children"];
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1]["OTIO_SCHEMA"], "Clip.1");
  EXPECT_EQ(v[1]["media_reference"]["target_url"], "b%20b.mov");
  EXPECT_EQ(v[1]["source_range"]["duration"]["value"], 300.0);
  EXPECT_DOUBLE_EQ(v[1]["source_range"]["duration"]["rate"].get<double>(), 30000.0 / 1001.0);
  EXPECT_EQ(v[1]["source_range"]["start_time"]["value"], double(jobs::parseTimecode("02:00:00;00", df).frame));

  std::vector<jobs::EditClip> mono = clips;
  mono[0].audioChannels = 1;
  mono[1].audioChannels = 0;
  const std::string monoEdl = jobs::cmx3600Edl("job", mono, record);  // CMX 3600: B is A1 and video, V video alone
  EXPECT_NE(monoEdl.find("001  AX       B     C        01:00:10;00"), std::string::npos) << monoEdl;
  EXPECT_NE(monoEdl.find("002  AX       V     C        02:00:00;00"), std::string::npos) << monoEdl;

  const std::string edl = jobs::cmx3600Edl("job", clips, record);
  EXPECT_EQ(edl.rfind("TITLE: job\nFCM: DROP FRAME\n", 0), 0u) << edl;
  EXPECT_NE(edl.find("001  AX       AA/V  C        01:00:10;00 01:00:14;01 01:00:00;00 01:00:04;01\n* FROM CLIP NAME: a.mov\n"),
            std::string::npos)
      << edl;
  EXPECT_NE(edl.find("002  AX       AA/V  C        02:00:00;00 02:00:10;00 01:00:04;01 01:00:14;01\n"), std::string::npos) << edl;
}

// The keys OpenTimelineIO's own serialiser writes for each schema, as in its sample files
// (tests/sample_data/clip_example.otio and simple_cut.otio in the OpenTimelineIO repository).
const std::map<std::string, std::set<std::string>> kOtioKeys = {
    {"Timeline.1", {"OTIO_SCHEMA", "metadata", "name", "global_start_time", "tracks"}},
    {"Stack.1", {"OTIO_SCHEMA", "children", "effects", "markers", "enabled", "metadata", "name", "source_range"}},
    {"Track.1", {"OTIO_SCHEMA", "children", "effects", "kind", "markers", "enabled", "metadata", "name", "source_range"}},
    {"Clip.1", {"OTIO_SCHEMA", "effects", "markers", "enabled", "media_reference", "metadata", "name", "source_range"}},
    {"ExternalReference.1", {"OTIO_SCHEMA", "available_range", "metadata", "name", "target_url"}},
    {"TimeRange.1", {"OTIO_SCHEMA", "duration", "start_time"}},
    {"RationalTime.1", {"OTIO_SCHEMA", "rate", "value"}}};

// Every object in a document: a known schema with exactly its keys; every RationalTime a number
// rate above 0 and a whole number of frames.
void checkRationalTimes(const json& node, int& count) {
  if (node.is_object()) {
    if (node.contains("OTIO_SCHEMA")) {
      const auto known = kOtioKeys.find(node["OTIO_SCHEMA"].get<std::string>());
      ASSERT_NE(known, kOtioKeys.end()) << node["OTIO_SCHEMA"];
      std::set<std::string> keys;
      for (const auto& [k, v] : node.items()) keys.insert(k);
      EXPECT_EQ(keys, known->second) << node["OTIO_SCHEMA"];
    }
    if (node.value("OTIO_SCHEMA", "") == "RationalTime.1") {
      ASSERT_TRUE(node["rate"].is_number() && node["rate"].get<double>() > 0) << node.dump();
      ASSERT_TRUE(node["value"].is_number()) << node.dump();
      EXPECT_EQ(node["value"].get<double>(), std::floor(node["value"].get<double>())) << node.dump();
      ++count;
    }
    for (const auto& [k, v] : node.items()) checkRationalTimes(v, count);
  } else if (node.is_array()) {
    for (const json& v : node) checkRationalTimes(v, count);
  }
}

// A bake writes <job>.otio and <job>.edl: its lines in order, each clip as long as the video
// libav counts, starting at the video's own tmcd.
TEST(EditList, ABakeOpensAsOneTimeline) {
  PROSODY_REQUIRE_DATA(audioClip());
  const auto dir = test::scratchDir("interchange_bake");
  const json job = {{"outDir", "out"},
                    {"defaults", {{"width", 48}, {"height", 32}, {"fps", "24000/1001"}, {"outputs", {"mp4", "exr"}}, {"startTimecode", "01:00:00:00"}}},
                    {"lines", {{{"id", "one"}, {"audio", audioClip()}},
                               {{"id", "two"}, {"audio", test::sharedData("audio/ljspeech_LJ001-0001_female_en.wav").string()}, {"startTimecode", "02:00:00:00"}, {"outputs", {"mov"}}},
                               {{"id", "three"}, {"audio", (dir / "stereo.wav").string()}, {"startTimecode", "03:00:00:00"}}}}};
  run("ffmpeg -v error -y -i '" + audioClip() + "' -t 1 -ac 2 '" + (dir / "stereo.wav").string() + "'");
  std::ofstream(dir / "scene.json") << job.dump(2);
  const auto r = test::runProsody({"bake", (dir / "scene.json").string(), "-q"}, 600);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto out = dir / "out";
  EXPECT_TRUE(std::filesystem::is_regular_file(out / "one_exr/one.wav"));
  const json otio = json::parse(test::readFile(out / "scene.otio"));
  int times = 0;
  checkRationalTimes(otio, times);
  EXPECT_GT(times, 10);
  const json& clips = otio["tracks"]["children"][0]["children"];
  ASSERT_EQ(clips.size(), 3u);
  const char* files[] = {"one.mp4", "two.mov"};
  const char* starts[] = {"01:00:00:00", "02:00:00:00"};
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(clips[i]["media_reference"]["target_url"], files[i]);
    const json probe = ffprobe(out / files[i]);
    const json* v = stream(probe, "video");
    const json* tmcd = stream(probe, "data", "tmcd");
    ASSERT_TRUE(v && tmcd) << probe.dump();
    const std::string counted = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 '" +
                                    (out / files[i]).string() + "'");
    EXPECT_EQ(clips[i]["source_range"]["duration"]["value"].get<double>(), std::stod(counted)) << files[i];
    EXPECT_EQ((*tmcd)["tags"]["timecode"], starts[i]);
    EXPECT_EQ(clips[i]["source_range"]["start_time"]["value"].get<double>(),
              double(jobs::parseTimecode(starts[i], jobs::parseFrameRate("23.976")).frame));
  }
  const std::string edl = test::readFile(out / "scene.edl");
  EXPECT_EQ(edl.rfind("TITLE: scene\nFCM: NON-DROP FRAME\n", 0), 0u) << edl;
  EXPECT_NE(edl.find("* FROM CLIP NAME: one.mp4"), std::string::npos) << edl;
  EXPECT_NE(edl.find("* FROM CLIP NAME: two.mov"), std::string::npos) << edl;
  // The channel field from each video's own sound: the mono lines as one audio channel and video
  // (B), the stereo line as two (AA/V), which OpenTimelineIO's CMX 3600 reader makes one and two audio tracks.
  EXPECT_NE(edl.find("001  AX       B     C        01:00:00:00"), std::string::npos) << edl;
  EXPECT_NE(edl.find("002  AX       B     C        02:00:00:00"), std::string::npos) << edl;
  EXPECT_NE(edl.find("003  AX       AA/V  C        03:00:00:00"), std::string::npos) << edl;
}
