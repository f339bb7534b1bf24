// Frames in flight: the caller renders frame N+1 while a writer thread composes and encodes frame
// N. A ring of pixel buffers bounds the memory (it does not grow with the line), and frames reach
// the writer, so every sink, in order, so the bytes are those of a plain loop.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

namespace prosody::jobs {

class FramePipeline {
 public:
  using Write = std::function<void(uint32_t frame, std::span<const std::byte> pixels)>;
  // `slots` buffers of `bytes` each; `write` runs on the writer thread, one frame at a time.
  FramePipeline(size_t slots, size_t bytes, Write write);
  ~FramePipeline();  // stops the writer (frames not yet written are dropped) and joins it
  FramePipeline(const FramePipeline&) = delete;
  FramePipeline& operator=(const FramePipeline&) = delete;

  // A free buffer for the next frame; waits while every buffer is in flight. Rethrows what the
  // writer threw, once it has.
  std::span<std::byte> acquire();
  // Hands the buffer from the last acquire() to the writer as `frame`.
  void submit(uint32_t frame);
  // Waits until every submitted frame is written; rethrows the writer's error.
  void finish();

 private:
  void run();
  void rethrowLocked();

  Write write_;
  std::vector<std::vector<std::byte>> buffers_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<size_t> free_;
  std::deque<std::pair<uint32_t, size_t>> pending_;  // frame, buffer
  size_t acquired_ = SIZE_MAX;
  bool busy_ = false, stopping_ = false;
  std::exception_ptr error_;
  std::thread writer_;
};

}  // namespace prosody::jobs
