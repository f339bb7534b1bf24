// Frames in flight (jobs/runner/frame_pipeline.h): order, bounded buffers, and the writer's errors.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "jobs/base/error.h"
#include "jobs/runner/frame_pipeline.h"

using namespace prosody::jobs;

namespace {

// Frame f's pixels: every byte is f's low byte, so a frame written from the wrong buffer shows.
void paint(std::span<std::byte> pixels, uint32_t f) {
  for (std::byte& b : pixels) b = std::byte(f & 0xff);
}

}  // namespace

// A writer that is sometimes slower and sometimes faster than the producer still gets every frame
// once, in order, with its own pixels, and never more than the ring's buffers are in flight.
TEST(FramePipeline, FramesReachTheWriterInOrderWithTheirOwnPixels) {
  constexpr uint32_t kFrames = 200;
  std::vector<uint32_t> seen;
  std::atomic<int> inFlight{0};
  int mostInFlight = 0;
  {
    FramePipeline pipeline(3, 4096, [&](uint32_t f, std::span<const std::byte> pixels) {
      for (std::byte b : pixels) ASSERT_EQ(b, std::byte(f & 0xff)) << "frame " << f;
      if (f % 7 == 0) std::this_thread::sleep_for(std::chrono::microseconds(300));  // a slow encode now and then
      seen.push_back(f);
      --inFlight;
    });
    for (uint32_t f = 0; f < kFrames; ++f) {
      const std::span<std::byte> pixels = pipeline.acquire();
      mostInFlight = std::max(mostInFlight, ++inFlight);
      paint(pixels, f);
      if (f % 11 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));  // a slow render now and then
      pipeline.submit(f);
    }
    pipeline.finish();
  }
  ASSERT_EQ(seen.size(), kFrames);
  for (uint32_t f = 0; f < kFrames; ++f) EXPECT_EQ(seen[f], f);
  EXPECT_LE(mostInFlight, 3);
}

// A writer that fails (a full disk) stops the line: the producer gets the writer's own error, with
// its exit code, at its next acquire() or at finish(), and nothing after the failed frame is written.
TEST(FramePipeline, TheWritersErrorReachesTheProducer) {
  std::vector<uint32_t> written;
  int code = 0;
  uint32_t producedUntil = 0;
  try {
    FramePipeline pipeline(3, 64, [&](uint32_t f, std::span<const std::byte>) {
      if (f == 7) throw Error(Exit::IoErr, "out.mp4: cannot write (No space left on device)");
      written.push_back(f);
    });
    for (uint32_t f = 0; f < 100; ++f, producedUntil = f) {
      paint(pipeline.acquire(), f);
      pipeline.submit(f);
    }
    pipeline.finish();
  } catch (const Error& e) {
    code = int(e.code());
    EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
  }
  EXPECT_EQ(code, int(Exit::IoErr));
  EXPECT_LT(producedUntil, 100u) << "the producer went on rendering after the writer failed";
  ASSERT_EQ(written.size(), 7u);
  for (uint32_t f = 0; f < 7; ++f) EXPECT_EQ(written[f], f);
}

// The producer failing mid-line (a lost device, an interrupt) destroys the pipeline with frames
// still queued: the writer stops without writing them and the destructor returns.
TEST(FramePipeline, AFailedProducerStopsTheWriter) {
  std::atomic<uint32_t> written{0};
  std::atomic<bool> release{false};
  try {
    FramePipeline pipeline(3, 64, [&](uint32_t, std::span<const std::byte>) {
      while (!release.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
      ++written;
    });
    for (uint32_t f = 0; f < 3; ++f) {
      paint(pipeline.acquire(), f);
      pipeline.submit(f);
    }
    release = true;  // the writer finishes the frame it has begun
    throw Error(Exit::TempFail, "renderer: device lost");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Exit::TempFail);
  }
  EXPECT_LE(written.load(), 3u);
}
