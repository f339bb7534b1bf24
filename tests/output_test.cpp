#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <vector>

#include <gtest/gtest.h>

#include "jobs/base/error.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/output.h"
#include "tests/support.h"

using namespace prosody::jobs;
namespace test = prosody::test;

TEST(OutputPath, KindFollowsThePath) {
  EXPECT_EQ(parseOutput("line.mp4").kind, OutputKind::Mp4);
  EXPECT_EQ(parseOutput("frames/%05d.exr").kind, OutputKind::Exr);
  EXPECT_EQ(parseOutput("frames/f_%d.png").kind, OutputKind::Png);
  const OutputTarget folder = parseOutput("frames/");
  EXPECT_EQ(folder.kind, OutputKind::Exr);
  EXPECT_EQ(folder.path.filename(), "%05d.exr");
}

TEST(OutputPath, RejectsAmbiguousOrUnknownPaths) {
  for (const char* bad : {"", "frames/x.exr", "frames/%05d_%05d.png", "%d/x.mp4", "out.avi", "f/%s.png"}) {
    try {
      parseOutput(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), Exit::Usage) << bad;
    }
  }
}

// The renderer's frames reach the encoder from wherever their buffer was allocated: the same
// pixels, at any alignment and whatever lies around them, encode to the same file (swscale picks
// its SIMD paths by alignment).
TEST(Output, TheSamePixelsEncodeToTheSameBytesWhereverTheyLie) {
  const auto dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "aligned_encode";
  std::filesystem::create_directories(dir);
  for (const bool prores : {false, true})
    for (const auto& [w, h] : {std::pair<uint32_t, uint32_t>{96, 54}, {34, 18}}) {
      DecodedAudio audio;
      audio.mono.assign(48000 / 5, 0.0f);
      audio.mux = audio.mono;
      VideoSettings video;
      video.width = w;
      video.height = h;
      video.fps = 10.0;
      video.prores = prores;
      const size_t bytes = size_t(w) * h * 4;
      std::string first;
      int run = 0;
      for (const size_t offset : {0, 4, 8, 16, 32, 48})
        for (const int around : {0x00, 0xff, 0x5a}) {
          std::vector<std::byte> storage(bytes + 64 + 4096, std::byte(uint8_t(around)));
          // Start 64-aligned, then `offset` bytes on; before and after it, `around`.
          const size_t base = (64 - reinterpret_cast<uintptr_t>(storage.data()) % 64) % 64 + offset;
          const std::span<std::byte> pixels(storage.data() + base, bytes);
          const auto out = dir / ((prores ? "p" : "h") + std::to_string(w) + "_" + std::to_string(run++) + (prores ? ".mov" : ".mp4"));
          auto sink = openMp4(out, video, audio);
          uint32_t state = 12345;  // a seeded texture with gradients: every rounding shows
          for (uint32_t f = 0; f < 2; ++f) {
            for (size_t i = 0; i < bytes; ++i) {
              state = state * 1664525u + 1013904223u;
              const uint32_t x = uint32_t(i / 4 % w), y = uint32_t(i / 4 / w);
              pixels[i] = i % 4 == 3 ? std::byte{255} : std::byte(uint8_t((x * 7 + y * 5 + f * 3 + (state >> 29)) & 0xff));
            }
            sink->write(f, pixels);
          }
          sink->finish();
          std::ifstream in(out, std::ios::binary);
          const std::string encoded((std::istreambuf_iterator<char>(in)), {});
          if (first.empty()) first = encoded;
          EXPECT_TRUE(encoded == first) << (prores ? "ProRes " : "H.264 ") << w << "x" << h << ": the frame " << offset
                                        << " bytes past a 64-byte boundary, with bytes of " << around << " around it";
        }
    }
}

// A scene's cameras, encoded one after another in one process, came out in other bytes than each
// camera encoded alone: with frame threads, x264 read rows it had not written yet, and what was
// there was whatever the heap held from the encode before (fresh memory in a new process). The
// same frames encoded before and after other encodes in the same process: the same file.
TEST(Output, AnEncodeDoesNotDependOnTheEncodesBeforeIt) {
  const auto a = test::sharedData("video/grid/grid_bbaf2n.mpg");
  const auto b = test::sharedData("video/grid/grid_lbax4n.mpg");
  PROSODY_REQUIRE_DATA(a);
  PROSODY_REQUIRE_DATA(b);
  const auto dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "encode_history";
  std::filesystem::create_directories(dir);
  for (const auto& [w, h] : {std::pair<uint32_t, uint32_t>{96, 54}, {128, 72}, {160, 90}, {192, 108}, {256, 144}}) {
    auto frames = [&](const std::filesystem::path& video) {  // the clip's pictures, small, 10 fps
      const auto raw = dir / (video.stem().string() + "_" + std::to_string(w) + ".rgba");
      const std::string cmd = "ffmpeg -v error -y -i '" + video.string() + "' -vf fps=10,scale=" + std::to_string(w) + ":" + std::to_string(h) +
                              " -f rawvideo -pix_fmt rgba '" + raw.string() + "'";
      EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
      std::ifstream in(raw, std::ios::binary);
      return std::string((std::istreambuf_iterator<char>(in)), {});
    };
    const std::string clipA = frames(a), clipB = frames(b);
    auto encode = [&](const std::string& clip, const std::string& name) {
      DecodedAudio audio;
      audio.mono.assign(48000 * 3, 0.0f);
      audio.mux = audio.mono;
      VideoSettings video;
      video.width = w;
      video.height = h;
      video.fps = 10.0;
      const auto out = dir / name;
      auto sink = openMp4(out, video, audio);
      const size_t bytes = size_t(w) * h * 4;
      std::vector<std::byte> px(bytes);
      for (uint32_t f = 0; size_t(f + 1) * bytes <= clip.size(); ++f) {
        std::memcpy(px.data(), clip.data() + f * bytes, bytes);
        sink->write(f, px);
      }
      sink->finish();
      std::ifstream in(out, std::ios::binary);
      return std::string((std::istreambuf_iterator<char>(in)), {});
    };
    const std::string first = encode(clipB, "b0.mp4");
    ASSERT_GT(first.size(), 1000u);
    for (int k = 1; k <= 3; ++k) {
      encode(clipA, "a.mp4");
      EXPECT_TRUE(encode(clipB, "b" + std::to_string(k) + ".mp4") == first) << w << "x" << h << ": the clip's encode after " << k
                                                                           << " others differs from its first";
    }
  }
}
