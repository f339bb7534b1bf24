#include "jobs/runner/frame_pipeline.h"

#include <utility>

namespace prosody::jobs {

FramePipeline::FramePipeline(size_t slots, size_t bytes, Write write) : write_(std::move(write)), buffers_(slots) {
  for (size_t i = 0; i < slots; ++i) {
    buffers_[i].resize(bytes);
    free_.push_back(i);
  }
  writer_ = std::thread([this] { run(); });
}

FramePipeline::~FramePipeline() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  writer_.join();
}

void FramePipeline::rethrowLocked() {
  if (error_) std::rethrow_exception(error_);
}

std::span<std::byte> FramePipeline::acquire() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !free_.empty() || error_; });
  rethrowLocked();
  acquired_ = free_.front();
  free_.pop_front();
  return buffers_[acquired_];
}

void FramePipeline::submit(uint32_t frame) {
  {
    std::lock_guard lock(mutex_);
    pending_.emplace_back(frame, acquired_);
    acquired_ = SIZE_MAX;
  }
  changed_.notify_all();
}

void FramePipeline::finish() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return (pending_.empty() && !busy_) || error_; });
  rethrowLocked();
}

void FramePipeline::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    changed_.wait(lock, [&] { return !pending_.empty() || stopping_; });
    if (stopping_ || error_) return;
    const auto [frame, buffer] = pending_.front();
    pending_.pop_front();
    busy_ = true;
    lock.unlock();
    std::exception_ptr failed;
    try {
      write_(frame, buffers_[buffer]);
    } catch (...) {
      failed = std::current_exception();
    }
    lock.lock();
    busy_ = false;
    free_.push_back(buffer);
    if (failed) {
      error_ = failed;
      pending_.clear();
    }
    changed_.notify_all();
    if (error_) return;
  }
}

}  // namespace prosody::jobs
