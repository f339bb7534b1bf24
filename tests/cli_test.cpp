// End to end through the real binary: render real speech, reopen the MP4 with libavformat and
// libavcodec, read EXR frames back with OpenImageIO, and check failures lose nothing.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <ctime>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include <sched.h>
#include <sys/wait.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <nlohmann/json.hpp>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "jobs/media/audio_decode.h"
#include "jobs/media/image_quality.h"
#include "jobs/media/output.h"
#include "jobs/media/video_decode.h"
#include "jobs/media/video_encoder.h"
#include "tests/support.h"

using namespace prosody;

namespace {

struct Probe {
  int videoStreams = 0, audioStreams = 0;
  std::string videoCodec, audioCodec;
  int64_t videoFrames = 0;
  double videoSeconds = 0.0, audioSeconds = 0.0;
  int width = 0, height = 0;
  AVColorPrimaries primaries = AVCOL_PRI_UNSPECIFIED;
  AVColorSpace colorspace = AVCOL_SPC_UNSPECIFIED;
  std::vector<double> lumaMeans;  // per decoded frame
  std::vector<std::vector<uint8_t>> lumaSamples;  // a coarse grid per frame, to see motion
};

Probe probe(const std::filesystem::path& path) {
  Probe p;
  AVFormatContext* fmt = nullptr;
  if (avformat_open_input(&fmt, path.c_str(), nullptr, nullptr) < 0) return p;
  avformat_find_stream_info(fmt, nullptr);
  int video = -1;
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    const AVStream* s = fmt->streams[i];
    const double seconds = static_cast<double>(s->duration) * av_q2d(s->time_base);
    if (s->codecpar->codec_type == AVMEDIA_TYPE_VIDEO) {
      ++p.videoStreams;
      video = int(i);
      p.videoCodec = avcodec_get_name(s->codecpar->codec_id);
      p.videoSeconds = seconds;
      p.width = s->codecpar->width;
      p.height = s->codecpar->height;
      p.primaries = s->codecpar->color_primaries;
      p.colorspace = s->codecpar->color_space;
    } else if (s->codecpar->codec_type == AVMEDIA_TYPE_AUDIO) {
      ++p.audioStreams;
      p.audioCodec = avcodec_get_name(s->codecpar->codec_id);
      p.audioSeconds = seconds;
    }
  }
  if (video >= 0) {
    const AVCodec* codec = avcodec_find_decoder(fmt->streams[video]->codecpar->codec_id);
    AVCodecContext* dec = avcodec_alloc_context3(codec);
    avcodec_parameters_to_context(dec, fmt->streams[video]->codecpar);
    avcodec_open2(dec, codec, nullptr);
    AVPacket* pkt = av_packet_alloc();
    AVFrame* frame = av_frame_alloc();
    auto drain = [&] {
      while (avcodec_receive_frame(dec, frame) == 0) {
        ++p.videoFrames;
        double sum = 0.0;
        std::vector<uint8_t> grid;
        for (int y = 0; y < frame->height; ++y)
          for (int x = 0; x < frame->width; ++x) {
            const uint8_t v = frame->data[0][y * frame->linesize[0] + x];
            sum += v;
            if (y % 4 == 0 && x % 4 == 0) grid.push_back(v);
          }
        p.lumaMeans.push_back(sum / (frame->width * frame->height));
        p.lumaSamples.push_back(std::move(grid));
      }
    };
    while (av_read_frame(fmt, pkt) >= 0) {
      if (pkt->stream_index == video) {
        avcodec_send_packet(dec, pkt);
        drain();
      }
      av_packet_unref(pkt);
    }
    avcodec_send_packet(dec, nullptr);
    drain();
    av_frame_free(&frame);
    av_packet_free(&pkt);
    avcodec_free_context(&dec);
  }
  avformat_close_input(&fmt);
  return p;
}

// Top-level MP4 boxes in file order.
std::vector<std::string> topLevelBoxes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::string> boxes;
  while (in) {
    unsigned char header[8];
    if (!in.read(reinterpret_cast<char*>(header), 8)) break;
    uint64_t size = (uint64_t(header[0]) << 24) | (uint64_t(header[1]) << 16) | (uint64_t(header[2]) << 8) | header[3];
    boxes.emplace_back(reinterpret_cast<char*>(header + 4), 4);
    if (size == 1) {
      unsigned char big[8];
      in.read(reinterpret_cast<char*>(big), 8);
      size = 0;
      for (unsigned char b : big) size = (size << 8) | b;
      in.seekg(std::streamoff(size - 16), std::ios::cur);
    } else {
      if (size < 8) break;
      in.seekg(std::streamoff(size - 8), std::ios::cur);
    }
  }
  return boxes;
}

bool onlyExpectedFiles(const std::filesystem::path& dir, const std::set<std::string>& expected) {
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (!expected.count(e.path().filename().string())) {
      ADD_FAILURE() << "stray file " << e.path();
      return false;
    }
  return true;
}

}  // namespace

TEST(Cli, HelpOnEverySubcommand) {
  for (const char* sub : {"render", "character", "inspect", "devices", "demo", "bench", "lipsync", "lipsync-report"}) {
    const auto r = test::runProsody({sub, "--help"});
    EXPECT_EQ(r.exitCode, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub << ": " << r.out;
  }
  EXPECT_EQ(test::runProsody({}).exitCode, 64);
  EXPECT_EQ(test::runProsody({"render", "--audio", "x.wav"}).exitCode, 64);  // --out missing
  EXPECT_EQ(test::runProsody({"frobnicate"}).exitCode, 64);
}

// The demo (README's first command) speaks its line with espeak-ng and performs it with the phones
// of the words it spoke: no fallback note, a muxed video, and the event log says the transcript
// drove the mouth although PocketSphinx scores the synthetic voice below the threshold.
TEST(Cli, TheDemoPerformsThePhonesOfWhatItSays) {
  const auto dir = test::scratchDir("demo");
  const auto out = dir / "demo.mp4", events = dir / "events.json";
  const auto r = test::runProsody({"demo", "--out", out.string(), "--width", "96", "--height", "54", "--events", events.string(), "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.err.find("transcript"), std::string::npos) << r.err;
  EXPECT_GT(std::filesystem::file_size(out), 10000u);
  const nlohmann::json doc = nlohmann::json::parse(test::readFile(events));
  ASSERT_TRUE(doc["lipSync"].contains("transcript")) << doc["lipSync"].dump();
  EXPECT_TRUE(doc["lipSync"]["transcript"]["used"].get<bool>());
  EXPECT_TRUE(doc["lipSync"]["transcript"]["trusted"].get<bool>()) << "the log says why a low score was used";
}

// The benchmark's machine-readable report has every stage, each a positive time, and ratios that
// follow from them (a 1 s line at 160x90: the numbers themselves are for the README, not a test).
TEST(Cli, BenchReportsEveryStageAsJson) {
  const auto r = test::runProsody({"bench", "--seconds", "1", "--width", "160", "--height", "90", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* stage : {"render", "readbackHostCopy", "colourConversion", "x264Alone", "encodeAndMux", "exrWrite", "endToEnd"})
    EXPECT_GT(j["msPerFrame"][stage].get<double>(), 0.0) << stage;
  EXPECT_EQ(j["settings"]["frames"], 30);
  const double render = j["msPerFrame"]["render"], x264 = j["msPerFrame"]["x264Alone"], e2e = j["msPerFrame"]["endToEnd"];
  EXPECT_NEAR(j["ratios"]["endToEndOverRenderPlusX264"].get<double>(), e2e / (render + x264), 0.01);
  EXPECT_GT(j["peakRssMiB"].get<double>(), 10.0);
  EXPECT_FALSE(j["bound"].get<std::string>().empty());
  EXPECT_GT(j["shadedShare"].get<double>(), 0.0);
  EXPECT_LE(j["shadedShare"].get<double>(), 1.0);
  // The character and what it draws, the geometry's share, and prosody render in its own process.
  EXPECT_EQ(j["character"]["name"], "built-in mannequin");
  EXPECT_GT(j["character"]["trianglesDrawn"].get<size_t>(), 0u);
  EXPECT_LT(j["character"]["trianglesDrawn"].get<size_t>(), j["character"]["triangles"].get<size_t>()) << "the hidden ends left out";
  EXPECT_GT(j["msPerFrame"]["render64High"].get<double>(), 0.0);
  for (const char* run : {"process", "fixedCost"}) {
    EXPECT_GT(j[run]["wallSeconds"].get<double>(), 0.05) << run;
    // A process of its own: its peak is its own, below the bench's (which renders the line five ways).
    EXPECT_GT(j[run]["peakRssMiB"].get<double>(), 10.0) << run;
    EXPECT_LT(j[run]["peakRssMiB"].get<double>(), j["peakRssMiB"].get<double>()) << run;
  }
  EXPECT_FALSE(j["boundBy"].get<std::string>().empty());
}

// A bake's character from the import cache renders as imported: the same MP4 bytes from a fresh
// cache (imported, then kept), from the kept entry, and from an entry cut short (ignored and written
// anew); with the cache off nothing is kept, and `prosody render` keeps nothing either.
TEST(Cli, ACachedCharacterBakesAsImported) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(valid);
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_character_cache");
  const auto cache = dir / "cache";
  std::filesystem::remove_all(cache);
  const auto line = dir / "line.wav";  // its first second: the frames are not what is tested
  jobs::writeWav(line.string(), jobs::decodeAudio(audio, 48000, 1.0).mono, 48000);
  const nlohmann::json job = {{"version", 1},
                              {"defaults", {{"width", 64}, {"height", 36}, {"outputs", {"mp4"}}, {"character", valid.string()}}},
                              {"lines", {{{"id", "a"}, {"audio", line.string()}}}}};
  std::ofstream(dir / "job.json") << job.dump();
  ::setenv("PROSODY_CACHE_DIR", cache.c_str(), 1);
  auto bake = [&](const std::string& name) {
    const auto r = test::runProsody({"-q", "bake", (dir / "job.json").string(), "--out-dir", (dir / name).string()});
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return test::readFile(dir / name / "a.mp4");
  };
  const std::string first = bake("first");
  ASSERT_EQ(std::distance(std::filesystem::directory_iterator(cache), std::filesystem::directory_iterator()), 1);
  const auto entry = std::filesystem::directory_iterator(cache)->path();
  const uintmax_t size = std::filesystem::file_size(entry);
  EXPECT_GT(size, 16u << 20) << "the texture and the meshes";
  EXPECT_EQ(bake("cached"), first);
  std::filesystem::resize_file(entry, size / 2);
  EXPECT_EQ(bake("cut"), first);
  EXPECT_EQ(std::filesystem::file_size(entry), size) << "written anew";
  std::filesystem::remove_all(cache);
  const auto r = test::runProsody({"-q", "render", "--audio", line.string(), "--character", valid.string(), "--width", "64", "--height", "36",
                                   "--out", (dir / "render.mp4").string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_FALSE(std::filesystem::exists(cache)) << "prosody render starts its device while it imports";
  ::setenv("PROSODY_CACHE_DIR", "off", 1);
  EXPECT_EQ(bake("off"), first);
  EXPECT_FALSE(std::filesystem::exists(cache));
  ::unsetenv("PROSODY_CACHE_DIR");
}

// A table over characters: the built-in mannequin and each file given, at each size, from benches
// in processes of their own; a character file that is not there is named, with 66.
TEST(Cli, BenchTablesEveryCharacterAtEverySize) {
  const auto cesium = test::sharedData("characters/CesiumMan.glb");
  PROSODY_REQUIRE_DATA(cesium);
  const auto r = test::runProsody({"bench", "--characters", cesium.string(), "--sizes", "32x18,48x28", "--seconds", "0.3"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto rows = test::markdownRows(r.out, "| character |");
  ASSERT_EQ(rows.size(), 4u) << r.out;
  EXPECT_EQ(rows[0][0], " built-in mannequin ");
  EXPECT_EQ(rows[1][1], " 48x28 ");
  EXPECT_EQ(rows[2][0], " CesiumMan.glb ");
  EXPECT_EQ(rows[3][2], " 4672 / 4672 ");
  for (const auto& row : rows) EXPECT_NE(row[7].find(" MiB"), std::string::npos) << row[7];
  const auto missing = test::runProsody({"bench", "--characters", "no-such-character.glb", "--sizes", "32x18"});
  EXPECT_EQ(missing.exitCode, 66);
  EXPECT_NE(missing.err.find("no-such-character.glb"), std::string::npos) << missing.err;
  EXPECT_EQ(test::runProsody({"bench", "--characters", cesium.string(), "--sizes", "32by18"}).exitCode, 64);
  EXPECT_EQ(test::runProsody({"bench", "--characters", cesium.string(), "--sizes", "33x18"}).exitCode, 64) << "H.264 needs even sizes";
  EXPECT_EQ(test::runProsody({"bench", "--width", "33", "--height", "18"}).exitCode, 64);
  const auto one = test::runProsody({"bench", "--character", "no-such-character.glb"}, 20);
  EXPECT_EQ(one.exitCode, 66) << "named before the stages run, not after";
  EXPECT_NE(one.err.find("no-such-character.glb"), std::string::npos) << one.err;
}

// The antialiasing comparison at a size smaller than its crop (8x8 pixels, a quarter down): the
// crop is clamped into the frame, and the picture is written.
TEST(Cli, BenchAaQualityAtATinySizeWritesItsCrops) {
  const auto dir = test::scratchDir("cli_bench_aa");
  const auto r = test::runProsody({"bench", "--seconds", "1", "--aa-quality", "--width", "10", "--height", "9", "--aa-crops",
                                   (dir / "crops.png").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("4x MSAA:"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "crops.png"));
}

namespace {

// A PNG's pixels as RGBA8.
std::vector<std::byte> readPngRgba(const std::filesystem::path& path) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) return {};
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<uint8_t> px(size_t(spec.width) * spec.height * spec.nchannels);
  in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, px.data());
  std::vector<std::byte> rgba(size_t(spec.width) * spec.height * 4, std::byte{255});
  for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i)
    for (int c = 0; c < std::min(3, spec.nchannels); ++c) rgba[i * 4 + c] = std::byte(px[i * spec.nchannels + c]);
  return rgba;
}

}  // namespace

// An MP4 is encoded from the Y'CbCr planes the renderer converts on the device; where the RGBA is
// wanted too (here the frame hashes, PROSODY_FRAME_HASHES), from the RGBA, converted by swscale.
// Both are the pictures the line's PNG sequence holds, as H.264 at CRF 18 keeps them, and the same
// as each other to within the two encodes.
TEST(Cli, Mp4FromTheRenderersPlanesShowsTheFrames) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_planes");
  const uint32_t w = 320, h = 180;
  auto render = [&](const std::string& out) {
    return test::runProsody({"render", "--audio", audio.string(), "--width", std::to_string(w), "--height", std::to_string(h), "--validation",
                             "-q", "--out", (dir / out).string()});
  };
  const test::RunResult planes = render("planes.mp4");
  ASSERT_EQ(planes.exitCode, 0) << planes.err;
  ::setenv("PROSODY_FRAME_HASHES", (dir / "hashes").c_str(), 1);
  const test::RunResult rgba = render("rgba.mp4");
  ::unsetenv("PROSODY_FRAME_HASHES");
  ASSERT_EQ(rgba.exitCode, 0) << rgba.err;
  ASSERT_TRUE(std::filesystem::exists(dir / "hashes")) << "the RGBA path was not taken";
  const test::RunResult pngs = render("frames/%05d.png");
  ASSERT_EQ(pngs.exitCode, 0) << pngs.err;
  jobs::VideoReader a(dir / "planes.mp4"), b(dir / "rgba.mp4");
  ASSERT_EQ(a.width(), w);
  for (uint32_t f : {0u, 29u, 60u, 90u, 119u}) {
    SCOPED_TRACE("frame " + std::to_string(f));
    char name[32];
    std::snprintf(name, sizeof(name), "frames/%05u.png", f);
    const std::vector<std::byte> png = readPngRgba(dir / name);
    ASSERT_EQ(png.size(), size_t(w) * h * 4);
    const double t = (f + 0.5) / 30.0;
    const std::span<const std::byte> pa = std::as_bytes(std::span(a.frameAt(t, w, h))), pb = std::as_bytes(std::span(b.frameAt(t, w, h)));
    const double planesDb = jobs::imagePsnr(pa, png, w, h).all, rgbaDb = jobs::imagePsnr(pb, png, w, h).all, between = jobs::imagePsnr(pa, pb, w, h).all;
    std::printf("  frame %u: planes MP4 %.1f dB, RGBA MP4 %.1f dB against the PNG; %.1f dB between\n", f, planesDb, rgbaDb, between);
    EXPECT_GT(planesDb, 38.0);
    EXPECT_GT(planesDb, rgbaDb - 1.0) << "the device's conversion loses more than swscale's";
    EXPECT_GT(between, 40.0);
  }
}

TEST(Cli, RendersJfkToAnMp4InSync) {
  const auto audio = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_mp4");
  const auto out = dir / "jfk.mp4";
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", out.string(), "--width", "192", "--height",
                                   "108", "--fps", "24", "--camera", "closeup", "--validation", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(onlyExpectedFiles(dir, {"jfk.mp4"}));

  const Probe p = probe(out);
  EXPECT_EQ(p.videoStreams, 1);
  EXPECT_EQ(p.audioStreams, 1);
  EXPECT_EQ(p.videoCodec, "h264");
  EXPECT_EQ(p.audioCodec, "aac");
  EXPECT_EQ(p.width, 192);
  EXPECT_EQ(p.height, 108);
  EXPECT_EQ(p.primaries, AVCOL_PRI_BT709);
  EXPECT_EQ(p.colorspace, AVCOL_SPC_BT709);
  EXPECT_EQ(p.videoFrames, 264);  // ceil(11.0 s x 24 fps)
  EXPECT_NEAR(p.audioSeconds, 11.0, 0.03);
  EXPECT_LE(std::abs(p.videoSeconds - p.audioSeconds), 1.0 / 24.0 + 1e-3) << p.videoSeconds << " vs " << p.audioSeconds;

  // +faststart: the index comes before the media data.
  const auto boxes = topLevelBoxes(out);
  const auto moov = std::find(boxes.begin(), boxes.end(), "moov"), mdat = std::find(boxes.begin(), boxes.end(), "mdat");
  ASSERT_NE(moov, boxes.end());
  ASSERT_NE(mdat, boxes.end());
  EXPECT_LT(moov, mdat);

  // The performance moves: most frames differ from the one before during speech.
  ASSERT_EQ(p.lumaSamples.size(), 264u);
  int changed = 0;
  for (size_t i = 1; i < p.lumaSamples.size(); ++i) {
    int diff = 0;
    for (size_t k = 0; k < p.lumaSamples[i].size(); ++k) diff = std::max(diff, std::abs(p.lumaSamples[i][k] - p.lumaSamples[i - 1][k]));
    changed += diff > 6;
  }
  EXPECT_GT(changed, 60) << "frames barely change over time";
}

TEST(Cli, WritesAnExrSequence) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_exr");
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "frames/%05d.exr").string(), "--width",
                                   "64", "--height", "48", "--fps", "10", "--validation", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(onlyExpectedFiles(dir, {"frames"}));
  size_t count = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "frames")) count += e.path().extension() == ".exr";
  EXPECT_EQ(count, 41u);  // ceil(4.02 s x 10 fps)
  auto in = OIIO::ImageInput::open((dir / "frames/00040.exr").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().nchannels, 4);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::HALF);
  EXPECT_EQ(in->spec().width, 64);
  std::vector<float> px(64 * 48 * 4);
  ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::FLOAT, px.data()));
  EXPECT_FLOAT_EQ(px[3], 1.0f);  // opaque
  // No wall clock in the output: capDate is the sound's own date (its modification time), so the
  // same job writes the same bytes tomorrow.
  struct stat st {};
  ASSERT_EQ(::stat(audio.c_str(), &st), 0);
  const std::string stamp = in->spec().get_string_attribute("DateTime");
  ASSERT_EQ(stamp.size(), 19u) << stamp;
  std::tm tm{};
  ASSERT_NE(strptime(stamp.c_str(), "%Y:%m:%d %H:%M:%S", &tm), nullptr) << stamp;
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");  // where the environment sets it, that is the date
  EXPECT_EQ(timegm(&tm), epoch && *epoch ? std::time_t(std::atoll(epoch)) : st.st_mtime) << stamp;
  EXPECT_GT(px[0], 0.0f);
  EXPECT_LT(px[0], 0.5f);  // linear, not sRGB-encoded: the backdrop is a dark linear grey
}

// A frame size is refused only where the codec's chroma subsampling cannot take it, with the
// codec named: H.264 (4:2:0) needs both sides even, ProRes 422 an even width, ProRes 4444 nothing.
TEST(Cli, OddFrameSizesAsEachCodecTakesThem) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_odd_sizes");
  auto render = [&](const char* name, const char* w, const char* h, bool alpha) {
    std::vector<std::string> args{"render", "--audio", audio.string(), "--out", (dir / name).string(), "--width", w, "--height", h,
                                  "--fps", "10", "-q"};
    if (alpha) args.insert(args.end(), {"--background", "none"});
    return test::runProsody(args);
  };
  const auto mp4 = render("a.mp4", "34", "17", false);
  EXPECT_EQ(mp4.exitCode, 64);
  EXPECT_NE(mp4.err.find("H.264 yuv420p needs an even width and height, got 34x17"), std::string::npos) << mp4.err;
  const auto prores422 = render("b.mov", "33", "18", false);
  EXPECT_EQ(prores422.exitCode, 64);
  EXPECT_NE(prores422.err.find("ProRes 422 yuv422p10le needs an even width, got 33x18"), std::string::npos) << prores422.err;
  EXPECT_EQ(render("c.mov", "34", "17", false).exitCode, 0);
  EXPECT_EQ(render("d.mov", "33", "17", true).exitCode, 0);
  EXPECT_TRUE(onlyExpectedFiles(dir, {"c.mov", "d.mov"})) << "a refused size leaves nothing behind";
  for (const char* name : {"c.mov", "d.mov"}) {
    const std::string probe = test::commandOutput(
        "ffprobe -v error -count_frames -select_streams v -show_entries stream=width,height,nb_read_frames -of csv=p=0 '" +
        (dir / name).string() + "'");
    EXPECT_EQ(probe, name[0] == 'c' ? "34,17,41" : "33,17,41") << name;
  }
}

// Without the image module (jobs/media/imaging.h) an image output is one clear line and exit 70 before
// any frame renders, and nothing is left behind; an MP4 never needs the module.
TEST(Cli, AMissingImageModuleIsAClearErrorAndMp4NeedsNone) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_no_module");
  ::setenv("PROSODY_IMAGING_MODULE", (dir / "absent/libprosody_imaging.so").c_str(), 1);
  const auto png = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "frames/%05d.png").string(), "--width", "64",
                                     "--height", "48", "--fps", "10", "-q"});
  const auto mp4 = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "line.mp4").string(), "--width", "64",
                                     "--height", "48", "--fps", "10", "-q"});
  ::unsetenv("PROSODY_IMAGING_MODULE");
  EXPECT_EQ(png.exitCode, 70) << png.err;
  EXPECT_NE(png.err.find("image module"), std::string::npos) << png.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "frames"));
  EXPECT_EQ(mp4.exitCode, 0) << mp4.err;
  EXPECT_TRUE(onlyExpectedFiles(dir, {"line.mp4"}));
}

TEST(Cli, WritesAPngSequenceAndTheCharacter) {
  const auto dir = test::scratchDir("cli_png");
  ASSERT_EQ(test::runProsody({"character", "--out", (dir / "mannequin.glb").string()}).exitCode, 0);
  const auto inspect = test::runProsody({"inspect", (dir / "mannequin.glb").string()});
  EXPECT_EQ(inspect.exitCode, 0) << inspect.err;
  EXPECT_NE(inspect.out.find("viseme_aa"), std::string::npos);
  EXPECT_NE(inspect.out.find("head=head"), std::string::npos);
  const auto audio = test::sharedData("audio/aishell1_BAC009S0724W0121_zh.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "png/f%03d.png").string(), "--character",
                                   (dir / "mannequin.glb").string(), "--width", "32", "--height", "32", "--fps", "5", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "png/f000.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "png/f021.png"));  // ceil(4.281 x 5) = 22 frames
  EXPECT_FALSE(std::filesystem::exists(dir / "png/f022.png"));
}

TEST(Cli, AnalyzeWritesTablesAndATimeline) {
  const auto audio = test::sharedData("audio/nonspeech_music_kevin_macleod_cc0.mp3");  // with a cover-art stream
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_analyze");
  const double seconds = jobs::decodeAudio(audio).seconds();  // 30.00 s once the decoder drops the encoder padding
  auto framesAt = [&](double fps) { return static_cast<long>(std::ceil(seconds * fps - 1e-6)); };
  for (const char* mode : {"robust", "faithful"}) {
    const auto json = dir / (std::string(mode) + ".json"), png = dir / (std::string(mode) + ".png");
    const auto r = test::runProsody({"analyze", "--audio", audio.string(), "--out", json.string(), "--plot", png.string(),
                                     "--mode", mode, "--fps", "25"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string text = test::readFile(json);
    EXPECT_NE(text.find(std::string("\"mode\": \"") + mode + "\""), std::string::npos);
    // Header, window, voice activity, thresholds and one per frame; faithful adds its poll timing and
    // each frame's band bytes.
    const bool faithful = std::string(mode) == "faithful";
    EXPECT_EQ(std::count(text.begin(), text.end(), '{'), (faithful ? 5 : 4) + framesAt(25.0) * (faithful ? 2 : 1));
    // The music is not speech: under 5% of its frames in both modes; only the robust mode is gated by it.
    const nlohmann::json doc = nlohmann::json::parse(text);
    EXPECT_EQ(doc["voiceActivity"]["gates"], !faithful);
    EXPECT_LT(doc["voiceActivity"]["speechSeconds"].get<double>(), 0.05 * seconds);
    size_t speech = 0;
    for (const auto& f : doc["frames"]) speech += f["speech"].get<bool>();
    EXPECT_NEAR(double(speech) / 25.0, doc["voiceActivity"]["speechSeconds"].get<double>(), 1e-6);
    auto img = OIIO::ImageInput::open(png.string());
    ASSERT_TRUE(img) << png;
    EXPECT_GE(img->spec().width, 900);
    EXPECT_EQ(img->spec().height, 880);
  }
  const auto csv = dir / "robust.csv";
  ASSERT_EQ(test::runProsody({"analyze", "--audio", audio.string(), "--out", csv.string()}).exitCode, 0);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("frame,time,rms,loudness,rmsAverage,", 0), 0u) << header;
  EXPECT_NE(header.find(",pause,phraseBreak,speechProbability,speech"), std::string::npos) << header;
  long rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, framesAt(30.0));

  EXPECT_EQ(test::runProsody({"analyze", "--audio", audio.string(), "--out", (dir / "x.txt").string()}).exitCode, 64);
  EXPECT_EQ(test::runProsody({"analyze", "--audio", audio.string(), "--out", csv.string(), "--mode", "browser"}).exitCode, 64);
  EXPECT_EQ(test::runProsody({"analyze", "--audio", (dir / "none.wav").string(), "--out", csv.string()}).exitCode, 66);
}

namespace {

nlohmann::json glbJson(const std::filesystem::path& path) {
  const std::string bytes = test::readFile(path);
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + length);
}

nlohmann::json readJson(const std::filesystem::path& path) { return nlohmann::json::parse(test::readFile(path)); }

// The first rotation key an animation gives a node in a GLB (x, y, z, w), read from its BIN chunk.
std::optional<glm::quat> firstRotationKey(const std::filesystem::path& path, int node) {
  const std::string bytes = test::readFile(path);
  const nlohmann::json doc = glbJson(path);
  uint32_t jsonLength = 0;
  std::memcpy(&jsonLength, bytes.data() + 12, 4);
  const size_t bin = 20 + jsonLength + 8;
  for (const auto& channel : doc["animations"][0]["channels"]) {
    if (channel["target"]["node"] != node || channel["target"]["path"] != "rotation") continue;
    const auto& accessor = doc["accessors"][channel.contains("sampler") ? doc["animations"][0]["samplers"][channel["sampler"].get<int>()]["output"].get<int>() : 0];
    const auto& view = doc["bufferViews"][accessor["bufferView"].get<int>()];
    float q[4];
    std::memcpy(q, bytes.data() + bin + view.value("byteOffset", size_t(0)) + accessor.value("byteOffset", size_t(0)), sizeof(q));
    return glm::quat(q[3], q[0], q[1], q[2]);
  }
  return std::nullopt;
}

}  // namespace

TEST(Cli, RenderWithEventsMeetsTheMethodsTargets) {
  const auto audio = test::sharedData("audio/ljspeech_LJ001-0001_female_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_events");
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "lj.mp4").string(), "--events",
                                   (dir / "events.json").string(), "--width", "64", "--height", "36", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json doc = readJson(dir / "events.json");
  std::vector<double> nods, gestures;
  std::string previousGesture;
  for (const auto& e : doc["events"]) {
    if (e["kind"] == "nod") nods.push_back(e["start"].get<double>());
    if (e["kind"] == "gesture") {
      gestures.push_back(e["start"].get<double>());
      EXPECT_NE(e["name"].get<std::string>(), previousGesture);
      previousGesture = e["name"].get<std::string>();
    }
    EXPECT_TRUE(e.contains("trigger"));
  }
  // 9.7 s of read speech: 2 or 3 gestures (the method: two to three per 10 s, never more than five).
  EXPECT_GE(gestures.size(), 2u);
  EXPECT_LE(gestures.size(), 4u);
  for (size_t i = 1; i < gestures.size(); ++i) EXPECT_GE(gestures[i] - gestures[i - 1], 2.0);
  ASSERT_GE(nods.size(), 3u);
  for (size_t i = 1; i < nods.size(); ++i) EXPECT_GE(nods[i] - nods[i - 1], 0.5 - 1e-9);
  EXPECT_LT(double(nods.size()) / 9.655, 2.0);  // not on every syllable
  EXPECT_GE(doc["counts"]["pause"].get<int>(), 1);
  // Voice activity per frame, and its speech segments: every nod and gesture inside one.
  const auto& voice = doc["voiceActivity"];
  EXPECT_TRUE(voice["gates"].get<bool>());
  ASSERT_EQ(voice["probability"].size(), doc["frames"].get<size_t>());
  ASSERT_GE(voice["segments"].size(), 1u);
  EXPECT_GT(voice["speechSeconds"].get<double>(), 0.7 * 9.655);
  auto inSpeech = [&](double t) {
    for (const auto& seg : voice["segments"])
      if (t >= seg[0].get<double>() - 0.02 && t <= seg[1].get<double>() + 0.02) return true;
    return false;
  };
  for (const auto& e : doc["events"]) {
    if (e["kind"] == "nod" || e["kind"] == "gesture") {
      EXPECT_TRUE(inSpeech(e["peak"].get<double>())) << e.dump();
    }
  }
}

TEST(Cli, BakesThePerformanceIntoAGlb) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_glb");
  const auto glb = dir / "line.glb";
  ASSERT_EQ(test::runProsody({"render", "--audio", audio.string(), "--out", glb.string(), "--style", "animated"}).exitCode, 0);
  EXPECT_TRUE(onlyExpectedFiles(dir, {"line.glb"}));
  const nlohmann::json doc = glbJson(glb);
  ASSERT_EQ(doc["animations"].size(), 1u);
  const auto& anim = doc["animations"][0];
  EXPECT_EQ(anim["name"], "prosody");
  std::set<std::string> paths;
  for (const auto& c : anim["channels"]) paths.insert(c["target"]["path"].get<std::string>());
  EXPECT_EQ(paths, (std::set<std::string>{"rotation", "scale", "weights"}));
  const int input = anim["samplers"][0]["input"].get<int>();
  EXPECT_EQ(doc["accessors"][input]["count"].get<int>(), 121);  // ceil(4.02 s x 30 fps) keys
  EXPECT_NEAR(doc["accessors"][input]["max"][0].get<double>(), 4.0, 1e-6);
  // It is still a character Prosody (and anything else) can read.
  const auto inspect = test::runProsody({"inspect", glb.string()});
  EXPECT_EQ(inspect.exitCode, 0) << inspect.err;
  EXPECT_NE(inspect.out.find("1 animation(s) ignored"), std::string::npos);

  // The Khronos glTF validator passes the export and the built-in character without a warning.
  ASSERT_EQ(test::runProsody({"character", "--out", (dir / "mannequin.glb").string()}).exitCode, 0);
  for (const auto& file : {glb, dir / "mannequin.glb"}) {
    const nlohmann::json report = test::validateGltf(file);
    EXPECT_EQ(report["errors"].get<int>(), 0) << report.dump();
    EXPECT_EQ(report["warnings"].get<int>(), 0) << report.dump();
  }
}

TEST(Cli, ThirdPartyRigsPerformWithNotesForMissingBones) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_rigs");
  for (const char* character : {"CesiumMan.glb", "RobotExpressive.glb", "vrm/cryptovoxels_vrm0x.vrm"}) {
    const auto r = test::runProsody({"render", "--audio", audio.string(), "--character", test::sharedData(std::string("characters/") + character).string(),
                                     "--out", (dir / "x.mp4").string(), "--width", "64", "--height", "64", "--camera", "closeup",
                                     "--gaze", "0.5", "1.5", "2", "--events", (dir / "e.json").string(), "--validation"});
    EXPECT_EQ(r.exitCode, 0) << character << ": " << r.err;
    EXPECT_NE(r.err.find("note: no leftEye joint"), std::string::npos) << character << ": " << r.err;
    EXPECT_GE(readJson(dir / "e.json")["counts"]["nod"].get<int>(), 1) << character;
  }
}

TEST(Cli, TheSameJobWritesTheSameBytes) {
  const auto audio = test::sharedData("audio/aishell1_BAC009S0724W0121_zh.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_determinism");
  for (const char* name : {"a.mp4", "b.mp4"})
    ASSERT_EQ(test::runProsody({"render", "--audio", audio.string(), "--out", (dir / name).string(), "--width", "64", "--height", "36",
                                "--seed", "9", "-q"}).exitCode, 0);
  EXPECT_EQ(test::readFile(dir / "a.mp4"), test::readFile(dir / "b.mp4"));
  ASSERT_EQ(test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "c.mp4").string(), "--width", "64", "--height", "36",
                              "--seed", "10", "-q"}).exitCode, 0);
  EXPECT_NE(test::readFile(dir / "a.mp4"), test::readFile(dir / "c.mp4"));  // another seed, another performance
}

// The encoders' bytes must not follow the machine: a line rendered on one core (a CPU-limited
// container, a Slurm task bound to a core) and on every core this test may use gives the same MP4
// and MOV. x264 on "auto" threads took 1.5 x the cores, which changed its bitstream.
TEST(Cli, TheBytesDoNotDependOnTheCoreCount) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  cpu_set_t all;
  ASSERT_EQ(sched_getaffinity(0, sizeof(all), &all), 0);
  if (CPU_COUNT(&all) < 2) GTEST_SKIP() << "this machine lets the test use one core only, so there is no other core count to compare";
  const auto dir = test::scratchDir("cli_core_count");
  const auto render = [&](const std::string& name) {
    return test::runProsody({"render", "--audio", audio.string(), "--out", (dir / name).string(), "--width", "320", "--height", "180", "-q"});
  };
  for (const char* kind : {"mp4", "mov"}) {
    ASSERT_EQ(render(std::string("every.") + kind).exitCode, 0);
    // posix_spawn's child inherits this thread's affinity: the first core this test may use.
    cpu_set_t one;
    CPU_ZERO(&one);
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &all)) {
        CPU_SET(c, &one);
        break;
      }
    ASSERT_EQ(sched_setaffinity(0, sizeof(one), &one), 0);
    const int code = render(std::string("one.") + kind).exitCode;
    ASSERT_EQ(sched_setaffinity(0, sizeof(all), &all), 0);
    ASSERT_EQ(code, 0);
    const std::string every = test::readFile(dir / (std::string("every.") + kind)), single = test::readFile(dir / (std::string("one.") + kind));
    EXPECT_FALSE(every.empty());
    EXPECT_TRUE(every == single) << kind << ": the file rendered on one core differs from the one rendered on " << CPU_COUNT(&all);
  }
  // x264 writes its settings into the stream: the fixed thread count, whatever the cores.
  EXPECT_NE(test::readFile(dir / "every.mp4").find(" threads=" + std::to_string(jobs::kX264Threads) + " "), std::string::npos);
}

// Two devices taking turns on a line's frames (RenderRequest::renderers) write the bytes one does,
// with the validation layer on both and nothing to say; the choice is a usage error outside 0..2.
TEST(Cli, TwoRenderersTakingTurnsWriteTheBytesOfOne) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_two_renderers");
  const auto render = [&](const std::string& name, const char* renderers) {
    return test::runProsody({"render", "--audio", audio.string(), "--out", (dir / name).string(), "--width", "320", "--height", "180",
                             "--renderers", renderers, "--validation"});
  };
  const test::RunResult one = render("one.mp4", "1"), two = render("two.mp4", "2");
  ASSERT_EQ(one.exitCode, 0) << one.err;
  ASSERT_EQ(two.exitCode, 0) << two.err;
  EXPECT_EQ(one.err.find("two devices of"), std::string::npos) << one.err;
  EXPECT_NE(two.err.find("two devices of"), std::string::npos) << two.err;
  const std::string a = test::readFile(dir / "one.mp4"), b = test::readFile(dir / "two.mp4");
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "the frames two renderers took turns on differ from one renderer's";
  const test::RunResult bad = render("three.mp4", "3");
  EXPECT_EQ(bad.exitCode, 64) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "three.mp4"));
}

TEST(Cli, BadParametersAreClearErrors) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_params");
  std::ofstream(dir / "wrong_type.json") << R"({"nodMaxDegrees": "big"})";
  std::ofstream(dir / "unknown.json") << R"({"nodDepth": 3})";
  std::ofstream(dir / "range.json") << R"({"gestureCooldownSeconds": [4, 2]})";
  for (const char* file : {"wrong_type.json", "unknown.json", "range.json"}) {
    const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "x.glb").string(), "--params", (dir / file).string()});
    EXPECT_EQ(r.exitCode, 65) << file << ": " << r.err;
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  }
  std::ofstream(dir / "ok.json") << R"({"nodMaxDegrees": 3.5, "gestureWeights": [1, 0, 1, 1, 2]})";
  EXPECT_EQ(test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "ok.glb").string(), "--params", (dir / "ok.json").string()}).exitCode, 0);
  EXPECT_EQ(test::runProsody({"render", "--audio", audio.string(), "--out", (dir / "x.glb").string(), "--style", "frantic"}).exitCode, 64);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

TEST(Cli, InterruptedRenderLeavesNothingBehind) {
  const auto audio = test::sharedData("audio/gb0_bush_radio_address_2008_male_en_full.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_interrupt");
  // SIGTERM once the render has begun (its temporary MP4 exists), not after a fixed delay that a
  // slow start (a sanitizer build, a loaded machine) could outlast: it stops between frames, exit 75.
  const std::string cmd = "'" PROSODY_BINARY "' render --audio '" + audio.string() + "' --out '" + (dir / "long.mp4").string() +
                          "' --width 64 --height 48 -q & pid=$!; n=0; while ! ls -a '" + dir.string() +
                          "' | grep -q partial && [ $n -lt 600 ]; do sleep 0.1; n=$((n+1)); done; kill -TERM $pid; wait $pid";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 75);
  EXPECT_TRUE(onlyExpectedFiles(dir, {}));
}

TEST(Cli, BadInputGetsOneLineAndTheRightCodeAndLeavesNothing) {
  const auto dir = test::scratchDir("cli_bad");
  std::ofstream(dir / "notaudio.wav") << "hello\n";
  struct Case {
    std::vector<std::string> args;
    int code;
  };
  const std::string out = (dir / "out.mp4").string();
  const std::vector<Case> cases = {
      {{"render", "--audio", (dir / "missing.wav").string(), "--out", out}, 66},
      {{"render", "--audio", (dir / "notaudio.wav").string(), "--out", out}, 65},
      {{"render", "--audio", (dir / "notaudio.wav").string(), "--out", (dir / "out.avi").string()}, 64},
      {{"render", "--audio", (dir / "notaudio.wav").string(), "--out", out, "--camera", "drone"}, 64},
      {{"render", "--audio", (dir / "notaudio.wav").string(), "--out", out, "--width", "-5"}, 64},
      {{"render", "--audio", (dir / "notaudio.wav").string(), "--out", out, "--camera-turn", "270"}, 64},
      {{"inspect", (dir / "missing.glb").string()}, 66},
  };
  for (const Case& c : cases) {
    const auto r = test::runProsody(c.args);
    EXPECT_EQ(r.exitCode, c.code) << c.args[2] << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_TRUE(onlyExpectedFiles(dir, {"notaudio.wav"}));

  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  const auto broken = test::sharedData("characters/edge_cases/glb/truncated_chunk_data.glb");
  PROSODY_REQUIRE_DATA(broken);
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--out", out, "--character", broken.string()});
  EXPECT_EQ(r.exitCode, 65);
  EXPECT_NE(r.err.find("truncated_chunk_data.glb"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_TRUE(onlyExpectedFiles(dir, {"notaudio.wav"}));
}

TEST(Cli, EveryMalformedCharacterExitsNonZeroWithoutCrashing) {
  const auto dir = test::sharedData("characters/edge_cases");
  PROSODY_REQUIRE_DATA(dir);
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    const auto r = test::runProsody({"inspect", e.path().string()}, 60);
    EXPECT_EQ(r.signal, 0) << e.path() << " crashed";
    EXPECT_EQ(r.exitCode, 65) << e.path() << ": " << r.err;
    EXPECT_EQ(r.err.rfind("prosody: " + e.path().string(), 0), 0u) << r.err;
  }
}

// A valid file with nothing to draw (a skin and its joints, no mesh) loads for inspection but does
// not render an empty stage: exit 65, one line, nothing written.
TEST(Cli, ACharacterWithNothingToDrawIsRefused) {
  const auto file = test::sharedData("characters/validator_ok/skin_valid.gltf");
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(file);
  const auto dir = test::scratchDir("nothing_to_draw");
  EXPECT_EQ(test::runProsody({"inspect", file.string()}).exitCode, 0);
  for (const char* out : {"line.mp4", "line.glb", "frames/%05d.png"}) {
    const auto r = test::runProsody({"render", "--audio", audio.string(), "--character", file.string(), "--out", (dir / out).string(), "-q"});
    EXPECT_EQ(r.exitCode, 65) << out << ": " << r.err;
    EXPECT_NE(r.err.find("nothing to draw"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

TEST(Cli, LipsyncWritesVisemesAndRhubarbCues) {
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("lipsync");
  const auto r = test::runProsody({"lipsync", "--audio", video.string(), "--transcript", "set white with p two soon", "--out",
                                   (dir / "v.json").string(), "--cues", (dir / "cues.tsv").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(test::readFile(dir / "v.json"));
  EXPECT_EQ(doc["source"], "transcript");
  EXPECT_EQ(doc["visemes"].size(), 15u);
  EXPECT_EQ(doc["words"].size(), 6u);
  EXPECT_EQ(doc["words"][5]["word"], "soon");
  EXPECT_GE(doc["metrics"]["closedInPauses"].get<double>(), 0.95);
  for (const auto& row : doc["frames"]) ASSERT_EQ(row.size(), 15u);
  // Rhubarb TSV: increasing times, shapes from A-H and X, starting and ending at rest.
  std::istringstream tsv(test::readFile(dir / "cues.tsv"));
  std::string line, last;
  double previous = -1.0;
  int rows = 0;
  while (std::getline(tsv, line)) {
    const size_t tab = line.find('\t');
    ASSERT_NE(tab, std::string::npos) << line;
    const double t = std::stod(line.substr(0, tab));
    EXPECT_GT(t, previous);
    previous = t;
    last = line.substr(tab + 1);
    EXPECT_NE(std::string("ABCDEFGHX").find(last), std::string::npos) << line;
    if (rows++ == 0) {
      EXPECT_EQ(last, "X");
    }
  }
  EXPECT_GT(rows, 5);
  EXPECT_EQ(last, "X");

  // JSON cues and the audio-only path; an unreadable transcript file is a missing input.
  ASSERT_EQ(test::runProsody({"lipsync", "--audio", video.string(), "--cues", (dir / "cues.json").string()}).exitCode, 0);
  EXPECT_FALSE(nlohmann::json::parse(test::readFile(dir / "cues.json"))["mouthCues"].empty());
  EXPECT_EQ(test::runProsody({"lipsync", "--audio", video.string(), "--transcript-file", (dir / "none.txt").string(), "--out",
                              (dir / "x.json").string()}).exitCode, 66);
  EXPECT_EQ(test::runProsody({"lipsync", "--audio", video.string()}).exitCode, 64);
}

TEST(Cli, RenderWithATranscriptAndABadVisemeMap) {
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("render_transcript");
  const auto map = dir / "map.json";
  std::ofstream(map) << R"({"aa": "noSuchMorph"})";
  const auto bad = test::runProsody({"render", "--audio", video.string(), "--viseme-map", map.string(), "--width", "64", "--height", "48",
                                     "--out", (dir / "bad.mp4").string(), "-q"});
  EXPECT_EQ(bad.exitCode, 65);
  EXPECT_NE(bad.err.find("noSuchMorph"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.mp4"));
  const auto ok = test::runProsody({"render", "--audio", video.string(), "--transcript", "set white with p two soon", "--width", "64",
                                    "--height", "48", "--out", (dir / "ok.mp4").string(), "-q"});
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "ok.mp4"));
}

// A transcript that is not what the audio says: `prosody lipsync` refuses it (65, one line, no
// output) unless --min-alignment 0; a render warns, records the judgment in the event log and
// falls back to the audio alone; the right transcript is recorded as used.
TEST(Cli, AWrongTranscriptIsRefusedByLipsyncAndNotPerformedByARender) {
  const auto jfk = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(jfk);
  const auto dir = test::scratchDir("wrong_transcript");
  const auto refused = test::runProsody({"lipsync", "--audio", jfk.string(), "--transcript", "completely unrelated words", "--out", (dir / "v.json").string()});
  EXPECT_EQ(refused.exitCode, 65);
  EXPECT_EQ(std::count(refused.err.begin(), refused.err.end(), '\n'), 1) << refused.err;
  EXPECT_NE(refused.err.find(jfk.string() + ": transcript: does not match the audio (alignment score"), std::string::npos) << refused.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "v.json"));
  const auto forced = test::runProsody({"lipsync", "--audio", jfk.string(), "--transcript", "completely unrelated words", "--min-alignment", "0",
                                        "--out", (dir / "v.json").string()});
  EXPECT_EQ(forced.exitCode, 0) << forced.err;
  EXPECT_LT(nlohmann::json::parse(test::readFile(dir / "v.json"))["alignment"]["score"].get<double>(), 0.5);

  auto render = [&](const std::string& transcript, const std::string& name) {
    const auto r = test::runProsody({"render", "--audio", jfk.string(), "--transcript", transcript, "--out", (dir / (name + ".glb")).string(),
                                     "--events", (dir / (name + ".json")).string(), "-q"});
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return std::pair{r.err, nlohmann::json::parse(test::readFile(dir / (name + ".json")))};
  };
  const auto [wrongErr, wrong] = render("completely unrelated words", "wrong");
  EXPECT_NE(wrongErr.find("transcript: does not match the audio"), std::string::npos) << wrongErr;
  EXPECT_EQ(wrong["lipSync"]["source"], "audio");
  EXPECT_EQ(wrong["lipSync"]["transcript"]["used"], false);
  EXPECT_LT(wrong["lipSync"]["transcript"]["score"].get<double>(), 0.5);
  EXPECT_NE(wrong["warnings"].dump().find("does not match the audio"), std::string::npos);
  const auto [rightErr, right] =
      render("And so, my fellow Americans, ask not what your country can do for you, ask what you can do for your country.", "right");
  EXPECT_EQ(rightErr.find("does not match"), std::string::npos) << rightErr;
  EXPECT_EQ(right["lipSync"]["source"], "transcript");
  EXPECT_EQ(right["lipSync"]["transcript"]["used"], true);
  EXPECT_GE(right["lipSync"]["transcript"]["score"].get<double>(), 0.5);
}

TEST(Cli, EveryHumanoidCharacterPerformsALine) {
  // The GRID line with its transcript on every humanoid in the shared data: the head moves on the
  // nods and, where there is a face, the mouth takes the visemes.
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(video);
  struct Case {
    std::string character;  // "" for the built-in mannequin
    std::string scheme;
  };
  const std::vector<Case> cases = {{"", "oculus"},
                                   {"characters/VALID_Black_M_1_Default.glb", "rocketbox"},
                                   {"characters/CesiumMan.glb", "none"},
                                   {"characters/RiggedFigure.glb", "none"},
                                   {"characters/RobotExpressive.glb", "none"},
                                   {"characters/vrm/cryptovoxels_vrm0x.vrm", "none"}};
  for (const Case& c : cases) {
    const std::string name = c.character.empty() ? "mannequin" : std::filesystem::path(c.character).stem().string();
    const auto dir = test::scratchDir("perform_" + name);
    std::vector<std::string> args = {"render", "--audio", video.string(), "--transcript", "set white with p two soon", "--camera", "closeup",
                                     "--width", "96", "--height", "72", "--out", (dir / "%04d.png").string(), "--events",
                                     (dir / "events.json").string(), "-q"};
    if (!c.character.empty()) args.insert(args.end(), {"--character", test::sharedData(c.character).string()});
    const auto r = test::runProsody(args);
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    const nlohmann::json events = nlohmann::json::parse(test::readFile(dir / "events.json"));
    EXPECT_GE(events["counts"].value("nod", 0), 1) << name;
    EXPECT_EQ(events["lipSync"]["faceScheme"], c.scheme) << name;
    EXPECT_EQ(events["lipSync"]["source"], "transcript") << name;
    // Brows: a character with brow shapes raises them; one without says so in its warnings.
    const bool brows = c.scheme == "oculus" || c.scheme == "rocketbox";
    const std::string warnings = events["warnings"].dump();
    EXPECT_EQ(warnings.find("the brow layer is skipped") == std::string::npos, brows) << name << ": " << warnings;
    if (brows) {
      EXPECT_GE(events["counts"].value("brow", 0), 1) << name;
    }
    // Frames in the pause before the speech and on it differ: the figure moves.
    auto pixels = [&](int frame) {
      char file[16];
      std::snprintf(file, sizeof(file), "%04d.png", frame);
      auto in = OIIO::ImageInput::open((dir / file).string());
      EXPECT_TRUE(in) << name << " " << file;
      std::vector<uint8_t> px(96 * 72 * 4);
      if (in) in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, px.data());
      return px;
    };
    const std::vector<uint8_t> still = pixels(8);
    size_t most = 0;
    for (int f : {30, 36, 42, 48, 54}) {
      const std::vector<uint8_t> moving = pixels(f);
      size_t n = 0;
      for (size_t p = 0; p < still.size(); p += 4) n += std::abs(int(still[p]) - int(moving[p])) > 12;
      most = std::max(most, n);
    }
    EXPECT_GT(most, 40u) << name << ": the performance shows";
  }
}

// The animation export of every shared character, the meshopt-compressed VALID avatar included: a
// GLB the Khronos validator passes without errors, whose first key holds the base pose (the T-posed
// arms hang), and that Prosody reads back.
TEST(Cli, EverySharedCharacterExportsAValidGlbInItsBasePose) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("cli_glb_characters");
  for (const char* file : {"characters/VALID_Black_M_1_Default.glb", "characters/vrm/cryptovoxels_vrm0x.vrm", "characters/CesiumMan.glb",
                           "characters/RiggedFigure.glb", "characters/RobotExpressive.glb"}) {
    const auto character = test::sharedData(file);
    PROSODY_REQUIRE_DATA(character);
    const auto glb = dir / (character.stem().string() + ".glb");
    const auto r = test::runProsody({"render", "--audio", audio.string(), "--character", character.string(), "--out", glb.string(), "-q"});
    ASSERT_EQ(r.exitCode, 0) << file << ": " << r.err;
    const auto inspect = test::runProsody({"inspect", glb.string()});
    ASSERT_EQ(inspect.exitCode, 0) << inspect.err;
    EXPECT_NE(inspect.out.find("1 animation(s) ignored"), std::string::npos) << file;
    EXPECT_EQ(inspect.out.find("EXT_meshopt_compression"), std::string::npos) << file << ": the export carries its meshes decoded";
    const nlohmann::json doc = glbJson(glb);
    EXPECT_EQ(doc["buffers"].size(), 1u) << file << ": everything in the BIN chunk";
    // The first key is the base pose: a T-posed upper arm starts some 80 degrees from its rest.
    for (const char* arm : {"LeftArm", "Left arm"}) {
      for (size_t n = 0; n < doc["nodes"].size(); ++n) {
        if (doc["nodes"][n].value("name", "") != arm) continue;
        const auto rest = doc["nodes"][n].value("rotation", std::vector<float>{0, 0, 0, 1});
        const auto key = firstRotationKey(glb, int(n));
        ASSERT_TRUE(key) << file << ": no rotation curve for " << arm;
        const float turn = glm::degrees(2.0f * std::acos(std::min(1.0f, std::abs(glm::dot(*key, glm::quat(rest[3], rest[0], rest[1], rest[2]))))));
        EXPECT_GT(turn, 60.0f) << file << ": " << arm;
      }
    }
    // No error the source does not have: RobotExpressive's own weights are not normalised (752
    // errors in the file as published), and the export keeps its meshes as they are.
    const nlohmann::json source = test::validateGltf(character), exported = test::validateGltf(glb);
    EXPECT_LE(exported["errors"].get<int>(), source["errors"].get<int>()) << file << ": " << exported.dump() << "\nsource: " << source.dump();
    if (source["errors"].get<int>() == 0) {
      EXPECT_EQ(exported["errors"].get<int>(), 0) << file << ": " << exported.dump();
    }
  }
}

TEST(Cli, InspectPrintsTheMapsAndRendersAContactSheet) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(valid);
  const auto dir = test::scratchDir("inspect");
  const auto r = test::runProsody({"inspect", valid.string(), "--sheet", (dir / "sheet.png").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* expect : {"face: rocketbox", "PP  h_expressions.MPB_Up_h", "extensions used: EXT_texture_webp", "skeleton (* deforms",
                             "Head * [head]", "humanoid (21 of 22 roles)", "missing: jaw",
                             "brows (rocketbox) h_expressions.LbrowUp_h, h_expressions.RbrowUp_h, h_expressions.LLbrowUp_h 0.6"})
    EXPECT_NE(r.out.find(expect), std::string::npos) << expect << "\n" << r.out.substr(0, 3000);
  auto in = OIIO::ImageInput::open((dir / "sheet.png").string());
  ASSERT_TRUE(in);
  // The T-posed avatar: its rest-pose class and the arms' base pose, with their measures.
  for (const char* expect : {"rest pose: T-pose; base pose: natural", "leftUpperArm: 94 deg from the spine -> 12", "20 finger joints curled",
                             "left arm: 14 deg from the spine, elbow 15 deg"})
    EXPECT_NE(r.out.find(expect), std::string::npos) << expect << "\n" << r.out.substr(r.out.find("rest pose:"));
  EXPECT_EQ(in->spec().width, 1280);
  EXPECT_EQ(in->spec().height, 696);
  // 4 x 2 tiles of 320 under a 56-pixel header: front rest, front base, three-quarter rest and base;
  // aa, O, PP, blink. The sheet is not blank: the aa and PP tiles differ where the mouth is, and the
  // rest and base tiles where the arms are.
  std::vector<uint8_t> px(size_t(1280) * 696 * size_t(in->spec().nchannels));
  in->read_image(0, 0, 0, -1, OIIO::TypeDesc::UINT8, px.data());
  const int ch = in->spec().nchannels;
  const auto differing = [&](int ax, int ay, int bx, int by) {
    size_t n = 0;
    for (int y = 40; y < 300; ++y)
      for (int x = 0; x < 320; ++x) {
        const size_t a = (size_t(ay + y) * 1280 + size_t(ax + x)) * size_t(ch), b = (size_t(by + y) * 1280 + size_t(bx + x)) * size_t(ch);
        n += std::abs(int(px[a]) - int(px[b])) > 20;
      }
    return n;
  };
  EXPECT_GT(differing(0, 56 + 320, 640, 56 + 320), 200u) << "aa and PP";
  EXPECT_GT(differing(0, 56, 320, 56), 1000u) << "the rest pose and the base pose";

  // A VRM 0.x avatar without a face: inspect says so and the sheet still renders.
  const auto vrm = test::sharedData("characters/vrm/cryptovoxels_vrm0x.vrm");
  const auto v = test::runProsody({"inspect", vrm.string(), "--sheet", (dir / "vrm.png").string()});
  ASSERT_EQ(v.exitCode, 0) << v.err;
  EXPECT_NE(v.out.find("facing (-0.00, 0.00, -1.00)"), std::string::npos) << v.out.substr(0, 600);
  EXPECT_NE(v.out.find("face: none"), std::string::npos);
  EXPECT_NE(v.out.find("brows: nothing can raise them"), std::string::npos) << v.out.substr(0, 3000);
  EXPECT_TRUE(std::filesystem::exists(dir / "vrm.png"));
  EXPECT_EQ(test::runProsody({"inspect", (dir / "missing.glb").string()}).exitCode, 66);
}

TEST(Cli, ReviewPutsTheActorBesideTheRender) {
  for (const char* clip : {"video/grid/grid_id2_vcd_swwp2s.mpg", "video/grid/grid_bbaf2n.mpg"}) {
    const auto video = test::sharedData(clip);
    PROSODY_REQUIRE_DATA(video);
    const auto dir = test::scratchDir(std::string("review_") + video.stem().string());
    const auto r = test::runProsody({"render", "--reference", video.string(), "--width", "160", "--height", "120", "--camera", "closeup",
                                     "--out", (dir / "review.mp4").string(), "--review-sheet", (dir / "sheet.png").string(), "--events",
                                     (dir / "events.json").string(), "-q"});
    ASSERT_EQ(r.exitCode, 0) << clip << ": " << r.err;
    // GRID is 360x288 (5:4): scaled to the render's 120 px it is 150 px wide; a 28 px strip below.
    const Probe p = probe(dir / "review.mp4");
    EXPECT_EQ(p.width, 150 + 160) << clip;
    EXPECT_EQ(p.height, 120 + 28) << clip;
    EXPECT_EQ(p.audioStreams, 1) << "the reference's own audio";
    EXPECT_EQ(p.videoFrames, 90) << "3.0 s at 30 fps: the longer of video (3.00 s) and audio (2.95 s)";
    EXPECT_NEAR(p.audioSeconds, 3.0, 0.05);
    auto in = OIIO::ImageInput::open((dir / "sheet.png").string());
    ASSERT_TRUE(in) << clip;
    EXPECT_EQ(in->spec().width, 1280);
    const nlohmann::json events = nlohmann::json::parse(test::readFile(dir / "events.json"));
    const auto& review = events["review"];
    EXPECT_NEAR(review["referenceSeconds"].get<double>(), 3.0, 0.01);
    for (const char* key : {"motionCorrelation"}) EXPECT_LE(std::abs(review[key].get<double>()), 1.0) << key;
    EXPECT_LE(std::abs(review["bestLag"]["seconds"].get<double>()), 1.0);
    for (const char* who : {"render", "actor"}) {
      EXPECT_GE(review["beatAlignment"][who].get<double>(), 0.0);
      EXPECT_LE(review["stillness"][who].get<double>(), 1.0);
    }
  }
  // A wide render beside the 5:4 actor: the sheet's four actor | render thumbnail pairs still fit
  // inside its right margin (they ran off the edge), and reach close to it.
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  {
    const auto dir = test::scratchDir("review_wide");
    ASSERT_EQ(test::runProsody({"render", "--reference", video.string(), "--width", "400", "--height", "120", "--out",
                                (dir / "review.mp4").string(), "--review-sheet", (dir / "sheet.png").string(), "-q"}).exitCode, 0);
    auto in = OIIO::ImageInput::open((dir / "sheet.png").string());
    ASSERT_TRUE(in);
    const int w = in->spec().width, h = in->spec().height;
    std::vector<uint8_t> px(size_t(w) * h * 3);
    ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
    size_t beyond = 0, near = 0;
    for (int y = 72; y < 72 + 112; ++y)
      for (int x = 1200; x < w; ++x) {
        const uint8_t* p = &px[(size_t(y) * w + x) * 3];
        const bool ink = p[0] < 245 || p[1] < 245 || p[2] < 245;
        (x >= w - 20 ? beyond : near) += ink;
      }
    EXPECT_EQ(beyond, 0u) << "thumbnails inside the 20 px margin";
    EXPECT_GT(near, 500u) << "the last thumbnail ends near the margin";
  }
  // Stacked: the actor above, scaled to the render's width.
  const auto dir = test::scratchDir("review_stacked");
  ASSERT_EQ(test::runProsody({"render", "--reference", video.string(), "--stacked", "--width", "160", "--height", "120", "--out",
                              (dir / "review.mp4").string(), "-q"}).exitCode, 0);
  const Probe p = probe(dir / "review.mp4");
  EXPECT_EQ(p.width, 160);
  EXPECT_EQ(p.height, 128 + 120 + 28);
}

TEST(Cli, ReviewHandlesOtherLengthsMissingAudioAndBadReferences) {
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  const auto longer = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");  // 4.02 s
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("review_edges");
  const std::vector<std::string> small = {"--width", "96", "--height", "72", "-q"};
  auto render = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "render");
    args.insert(args.end(), small.begin(), small.end());
    return test::runProsody(args);
  };
  // Audio longer than the reference: nothing is cut, the actor's last frame holds.
  auto r = render({"--reference", video.string(), "--audio", longer.string(), "--out", (dir / "long.mp4").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("actor's last frame holds"), std::string::npos) << r.err;
  Probe p = probe(dir / "long.mp4");
  EXPECT_EQ(p.videoFrames, 121);
  EXPECT_NEAR(p.audioSeconds, 4.02, 0.05);
  // Audio shorter: the video runs to the reference's end, the audio padded with silence.
  std::vector<float> tone(size_t(1.5 * 16000));
  for (size_t i = 0; i < tone.size(); ++i) tone[i] = 0.3f * float(std::sin(2.0 * 3.14159265 * 180.0 * double(i) / 16000.0));
  jobs::writeWav((dir / "short.wav").string(), tone, 16000);
  r = render({"--reference", video.string(), "--audio", (dir / "short.wav").string(), "--out", (dir / "short.mp4").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("padded with silence"), std::string::npos) << r.err;
  p = probe(dir / "short.mp4");
  EXPECT_EQ(p.videoFrames, 90);
  EXPECT_NEAR(p.audioSeconds, 3.0, 0.05);
  // A reference without audio (a still): a clear error, unless the line's audio is given.
  {
    std::vector<uint8_t> grey(64 * 48 * 3, 128);
    auto out = OIIO::ImageOutput::create((dir / "still.png").string());
    ASSERT_TRUE(out);
    out->open((dir / "still.png").string(), OIIO::ImageSpec(64, 48, 3, OIIO::TypeDesc::UINT8));
    out->write_image(OIIO::TypeDesc::UINT8, grey.data());
    out->close();
  }
  r = render({"--reference", (dir / "still.png").string(), "--out", (dir / "still.mp4").string()});
  EXPECT_EQ(r.exitCode, 65);
  EXPECT_NE(r.err.find("still.png: the reference has no usable audio track"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "still.mp4"));
  r = render({"--reference", (dir / "still.png").string(), "--audio", longer.string(), "--out", (dir / "still.mp4").string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  // Unreadable and missing references: one line, nothing written.
  std::ofstream(dir / "garbage.mp4") << "this is not a video";
  r = render({"--reference", (dir / "garbage.mp4").string(), "--out", (dir / "g.mp4").string()});
  EXPECT_EQ(r.exitCode, 65);
  EXPECT_NE(r.err.find("garbage.mp4"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "g.mp4"));
  EXPECT_EQ(render({"--reference", (dir / "none.mp4").string(), "--out", (dir / "n.mp4").string()}).exitCode, 66);
  EXPECT_EQ(render({"--review-sheet", (dir / "s.png").string(), "--audio", longer.string(), "--out", (dir / "s.mp4").string()}).exitCode, 64);
  // ProRes 422 for editorial: 10-bit 4:2:2 with PCM audio in a MOV.
  r = render({"--reference", video.string(), "--out", (dir / "review.mov").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  p = probe(dir / "review.mov");
  EXPECT_EQ(p.videoCodec, "prores");
  EXPECT_EQ(p.audioCodec, "pcm_s16le");
  EXPECT_EQ(p.videoFrames, 90);
}

// Every image path at every size a stranger might ask for: the render at the reference's own width
// or height (where a tight swscale destination once corrupted the heap), odd and tiny sizes, 4K,
// stacked and side by side, with a review sheet, into MP4, MOV, PNG and EXR, against references of
// odd size, rotated, with non-square pixels or tiny. glibc's checking allocator runs in every child
// (GLIBC_TUNABLES=glibc.malloc.check=3 with libc_malloc_debug), so a stray write aborts the run.
// Each case works, or fails with one clear line and a usage or data exit code; none crashes.
TEST(Cli, EveryImagePathSurvivesEverySize) {
  const auto grid = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");  // 360x288, 25 fps, 3 s
  PROSODY_REQUIRE_DATA(grid);
  const auto dir = test::scratchDir("size_sweep");
  // References made from the real clip: odd-sized, rotated by its display matrix, anamorphic, tiny.
  const std::pair<const char*, const char*> made[] = {
      {"odd.mkv", "-vf scale=333:187 -c:v ffv1 -pix_fmt yuv444p"},
      {"rotated.mp4", "-c:v libx264 -preset ultrafast -metadata:s:v:0 rotate=90"},
      {"anamorphic.mp4", "-vf scale=352:288,setsar=12/11 -c:v libx264 -preset ultrafast"},
      {"tiny.mkv", "-vf scale=16:12 -c:v ffv1"}};
  for (const auto& [name, args] : made) {
    const std::string cmd = "ffmpeg -v error -y -i '" + grid.string() + "' -t 1 " + args + " -c:a aac '" + (dir / name).string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  struct Case {
    std::string reference;
    uint32_t width, height;
    std::string out;
    std::vector<std::string> extra;
  };
  const std::string g = grid.string(), odd = (dir / "odd.mkv").string(), rotated = (dir / "rotated.mp4").string(),
                    anamorphic = (dir / "anamorphic.mp4").string(), tiny = (dir / "tiny.mkv").string();
  const std::vector<Case> cases = {
      {g, 360, 288, "a.mp4", {}},                   // the reference's own size
      {g, 480, 288, "b.mp4", {}},                   // its height
      {g, 1280, 288, "c.mov", {}},                  // its height, ProRes
      {g, 360, 720, "d.mp4", {"--stacked"}},        // its width, stacked
      {g, 360, 200, "e.mp4", {"--stacked", "--review-sheet", (dir / "e.png").string()}},
      {g, 17, 9, "f/%05d.png", {}},                 // odd and tiny
      {g, 2, 2, "g.mp4", {}},
      {g, 1, 1, "p/%05d.png", {"--review-sheet", (dir / "p.png").string()}},  // one pixel (fuzz_composition)
      {g, 5, 1, "q.mp4", {"--stacked"}},
      {g, 3840, 2160, "h.mp4", {"--review-sheet", (dir / "h.png").string()}},  // 4K
      {g, 64, 64, "i/%05d.exr", {}},                // EXR keeps the render alone
      {odd, 333, 187, "j/%05d.png", {}},
      {odd, 334, 188, "k.mp4", {"--stacked"}},
      {rotated, 288, 360, "l.mp4", {"--review-sheet", (dir / "l.png").string()}},
      {anamorphic, 384, 288, "m.mp4", {}},
      {tiny, 16, 12, "n.mp4", {}},
      {tiny, 640, 360, "o.mov", {"--stacked"}},
  };
  // Under AddressSanitizer its own allocator checks (and must come first), so no preload there.
#if defined(__SANITIZE_ADDRESS__)
  const std::string preload;
#else
  const std::string preload = "/lib/x86_64-linux-gnu/libc_malloc_debug.so.0";
#endif
  if (!preload.empty() && std::filesystem::exists(preload)) {
    setenv("GLIBC_TUNABLES", "glibc.malloc.check=3", 1);
    setenv("LD_PRELOAD", preload.c_str(), 1);
  }
  for (const Case& c : cases) {
    std::vector<std::string> args = {"render", "--reference", c.reference, "--out", (dir / c.out).string(), "--width", std::to_string(c.width),
                                     "--height", std::to_string(c.height), "--fps", "5", "--samples", "1", "-q"};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    std::filesystem::create_directories((dir / c.out).parent_path());
    const auto r = test::runProsody(args, 240);
    const std::string what = c.reference + " at " + std::to_string(c.width) + "x" + std::to_string(c.height) + " -> " + c.out;
    EXPECT_EQ(r.signal, 0) << what;
    if (r.exitCode == 0) continue;
    EXPECT_TRUE(r.exitCode == 64 || r.exitCode == 65) << what << ": exit " << r.exitCode << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": one line\n" << r.err;
    EXPECT_EQ(r.err.rfind("prosody: ", 0), 0u) << what << "\n" << r.err;
    std::printf("%s: %s", what.c_str(), r.err.c_str());
  }
  unsetenv("LD_PRELOAD");
  unsetenv("GLIBC_TUNABLES");
}

// A full disk (a 16 KiB tmpfs in a private mount namespace) and a read-only output folder give exit
// 74 with one line naming the output and the system's reason, and leave nothing in the folder, for
// every output kind; thin inputs get one clear line each.
TEST(Cli, AFullDiskOrAReadOnlyFolderIsAnIoErrorAndLeavesNothing) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("full_disk");
  const auto mnt = dir / "mnt";
  std::filesystem::create_directories(mnt);
  // unshare -m as root, -rm (a user namespace) otherwise: the mount is private to the child.
  const std::string unshare = test::privateMountNamespace();
  if (unshare.empty()) GTEST_SKIP() << "no private mount namespace here (a chroot?): the full-disk cases need one";
  auto run = [&](const std::string& mountOptions, const std::string& args) {
    const std::string script = "mount -t tmpfs -o " + mountOptions + " tmpfs '" + mnt.string() + "' && '" PROSODY_BINARY "' render --audio '" +
                               audio.string() + "' --width 64 --height 64 --samples 1 -q " + args + "; rc=\\$?; find '" + mnt.string() +
                               "' -mindepth 1 > '" + (dir / "left.txt").string() + "'; exit \\$rc";
    const int status = std::system((unshare + " sh -c \"" + script + "\" 2> '" + (dir / "err.txt").string() + "'").c_str());
    return std::pair{WIFEXITED(status) ? WEXITSTATUS(status) : -1, test::readFile(dir / "err.txt")};
  };
  const std::string m = mnt.string();
  for (const std::string& args : {"--out " + m + "/a.mp4", "--out " + m + "/a.mov", "--out " + m + "/f/%05d.png", "--out " + m + "/f/%05d.exr",
                                  "--out " + m + "/a.glb", "--out " + m + "/a.glb --events " + m + "/a.events.json"}) {
    for (const char* options : {"size=16k", "ro"}) {
      const auto [code, err] = run(options, args);
      EXPECT_EQ(code, 74) << args << " on a " << options << " tmpfs: " << err;
      EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
      EXPECT_EQ(err.rfind("prosody: " + m, 0), 0u) << err;
      if (std::string(options) != "ro") {
        EXPECT_NE(err.find("No space left on device"), std::string::npos) << err;
      }
      EXPECT_EQ(test::readFile(dir / "left.txt"), "") << args << " left files behind on a " << options << " tmpfs";
    }
  }
  // Thin inputs: an empty file and a WAV header with no samples are data errors of one line; a
  // reference that ends early holds its last frame and says so.
  std::ofstream(dir / "empty.wav").close();
  {
    std::ofstream wav(dir / "header.wav", std::ios::binary);
    const unsigned char header[44] = {'R', 'I', 'F', 'F', 36, 0, 0, 0, 'W', 'A', 'V', 'E', 'f', 'm', 't', ' ', 16, 0, 0, 0, 1, 0, 1, 0,
                                      0x80, 0x3e, 0, 0, 0, 0x7d, 0, 0, 2, 0, 16, 0, 'd', 'a', 't', 'a', 0, 0, 0, 0};
    wav.write(reinterpret_cast<const char*>(header), sizeof(header));
  }
  for (const char* file : {"empty.wav", "header.wav"}) {
    const auto r = test::runProsody({"render", "--audio", (dir / file).string(), "--out", (dir / "x.mp4").string(), "-q"});
    EXPECT_EQ(r.exitCode, 65) << file << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("prosody: " + (dir / file).string() + ": ", 0), 0u) << r.err;
  }
  const auto grid = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + grid.string() + "' -t 1 -c:v libx264 -preset ultrafast -an '" + (dir / "short.mp4").string() + "'").c_str()), 0);
  const auto r = test::runProsody({"render", "--audio", audio.string(), "--reference", (dir / "short.mp4").string(), "--out", (dir / "r.mp4").string(),
                                   "--width", "160", "--height", "120", "-q"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("the actor's last frame holds"), std::string::npos) << r.err;
}

// The head layers on every shared speech recording and the GRID clips' sound: every pause longer
// than 300 ms has the head neutral within a second, and under 15% of the head's angular-velocity
// power lies above 3 Hz (the head does not follow syllables; it read 18-27% before the nod's
// smoothing and the head's steadying over gestures).
TEST(Cli, MotionReportHeadLayersMeetTheirTargetsOnEveryClip) {
  const auto dir = test::sharedData("audio");
  PROSODY_REQUIRE_DATA(dir);
  std::vector<std::string> args = {"motion-report"};
  for (const char* clip : {"aishell1_BAC009S0724W0121_zh.wav", "cmu_arctic_aew_a0002_male_en.wav", "jfk_inaugural_1961_male_en.wav",
                           "librispeech_1995-1837-0001_female_en.wav", "ljspeech_LJ001-0001_female_en.wav",
                           "derived/gb0_excerpt_0-28.7s_16k_mono.wav", "gb0_bush_radio_address_2008_male_en_full.wav"})
    args.push_back((dir / clip).string());
  for (const char* clip : {"grid_id2_vcd_swwp2s", "grid_bbaf2n", "grid_brbk7n", "grid_lbax4n", "grid_lbbc2a", "grid_lwbsza"})
    args.push_back(test::sharedData(std::string("video/grid/") + clip + ".mpg").string());
  const auto r = test::runProsody(args);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  int rows = 0;
  for (const std::vector<std::string>& cells : test::markdownRows(r.out, "| clip | length")) {
    const std::string line = cells.front();
    ASSERT_GE(cells.size(), 12u) << line;
    int neutral = -1, pauses = -1;
    ASSERT_EQ(std::sscanf(cells[9].c_str(), " %d/%d", &neutral, &pauses), 2) << line;
    EXPECT_EQ(neutral, pauses) << line;
    EXPECT_LT(std::stod(cells[10]), 15.0) << line;
    EXPECT_GT(std::stoi(cells[6]), 0) << line << ": still nods";
    ++rows;
  }
  EXPECT_EQ(rows, 13);
}

// The motion report's second table (the statistics `prosody track` gives for footage) on the same
// clips, in every style. Brows: 1-5 raises per 10 s of speech on every speech recording, at least
// 70% of all raises within 200 ms of a pitch accent, none starting in a pause. Weight shifts: one
// in every pause of 0.7 s or more after speech, no shifting frame in speech. Head carriage: animated
// inside two expressive speakers' measured range (pitch SD 3.5-4.0 degrees, roll 3.3-4.7) and calm
// inside GRID's readers' (0.7-0.8, 0.5-1.1) on every clip, default between them.
TEST(Cli, MotionReportStylesBrowsAndWeightShiftsOnEveryClip) {
  const auto dir = test::sharedData("audio");
  PROSODY_REQUIRE_DATA(dir);
  std::vector<std::string> clips;
  for (const char* clip : {"aishell1_BAC009S0724W0121_zh.wav", "cmu_arctic_aew_a0002_male_en.wav", "jfk_inaugural_1961_male_en.wav",
                           "librispeech_1995-1837-0001_female_en.wav", "ljspeech_LJ001-0001_female_en.wav",
                           "derived/gb0_excerpt_0-28.7s_16k_mono.wav", "gb0_bush_radio_address_2008_male_en_full.wav"})
    clips.push_back((dir / clip).string());
  for (const char* clip : {"grid_id2_vcd_swwp2s", "grid_bbaf2n", "grid_brbk7n", "grid_lbax4n", "grid_lbbc2a", "grid_lwbsza"})
    clips.push_back(test::sharedData(std::string("video/grid/") + clip + ".mpg").string());
  struct Row {
    double pitch = 0, roll = 0, raisesPer10s = 0;
    int near = 0, raises = 0, inPauses = 0, shiftedPauses = 0, longPauses = 0, shiftingInSpeech = 0;
  };
  std::map<std::string, std::map<std::string, Row>> byStyle;
  for (const std::string style : {"calm", "default", "animated"}) {
    std::vector<std::string> args = {"motion-report", "--style", style};
    args.insert(args.end(), clips.begin(), clips.end());
    const auto r = test::runProsody(args);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ASSERT_NE(r.out.find("| clip | head pitch SD"), std::string::npos) << r.out;
    for (const std::vector<std::string>& cells : test::markdownRows(r.out, "| clip | head pitch SD")) {
      const std::string line = cells.front();
      ASSERT_GE(cells.size(), 12u) << line;
      Row row;
      row.pitch = std::stod(cells[1]);
      row.roll = std::stod(cells[3]);
      row.raisesPer10s = std::stod(cells[5]);
      ASSERT_EQ(std::sscanf(cells[6].c_str(), " %d/%d", &row.near, &row.raises), 2) << line;
      row.inPauses = std::stoi(cells[7]);
      ASSERT_EQ(std::sscanf(cells[10].c_str(), " %d/%d", &row.shiftedPauses, &row.longPauses), 2) << line;
      row.shiftingInSpeech = std::stoi(cells[11]);
      byStyle[style][cells[0]] = row;
    }
    EXPECT_EQ(byStyle[style].size(), clips.size()) << style;
  }
  int near = 0, raises = 0;
  for (const auto& [clip, row] : byStyle["default"]) {
    const bool grid = clip.find("grid_") != std::string::npos;
    if (!grid) {  // GRID's 1.5 s of speech hold one raise at most: its rate says nothing
      EXPECT_GE(row.raisesPer10s, 1.0) << clip;
      EXPECT_LE(row.raisesPer10s, 5.0) << clip;
    }
    near += row.near;
    raises += row.raises;
  }
  EXPECT_GE(double(near), 0.7 * raises) << near << " of " << raises << " raises near a pitch accent";
  for (const auto& [style, rows] : byStyle)
    for (const auto& [clip, row] : rows) {
      const std::string what = style + " " + clip;
      EXPECT_EQ(row.inPauses, 0) << what;
      EXPECT_EQ(row.shiftedPauses, row.longPauses) << what;
      EXPECT_EQ(row.shiftingInSpeech, 0) << what;
      const Row& calm = byStyle["calm"].at(clip);
      const Row& animated = byStyle["animated"].at(clip);
      if (style == "animated") {
        EXPECT_GE(row.pitch, 3.5) << what;
        EXPECT_LE(row.pitch, 4.0) << what;
        EXPECT_GE(row.roll, 3.3) << what;
        EXPECT_LE(row.roll, 4.7) << what;
      } else if (style == "calm") {
        EXPECT_GE(row.pitch, 0.7) << what;
        EXPECT_LE(row.pitch, 0.8) << what;
        EXPECT_GE(row.roll, 0.5) << what;
        EXPECT_LE(row.roll, 1.1) << what;
      } else if (style == "default") {
        EXPECT_GT(row.pitch, calm.pitch) << what;
        EXPECT_LT(row.pitch, animated.pitch) << what;
        EXPECT_GT(row.roll, calm.roll) << what;
        EXPECT_LT(row.roll, animated.roll) << what;
      }
    }
}
