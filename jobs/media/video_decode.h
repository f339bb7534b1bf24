// The actor's reference footage: any video ffmpeg reads, decoded in order and sampled at the
// render's frame times, for review side by side with the character.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

namespace prosody::jobs {

class VideoReader {
 public:
  // Throws Error: NoInput when missing, DataErr when it is not media or has no video stream.
  explicit VideoReader(const std::filesystem::path& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  uint32_t width() const;   // display size (sample aspect ratio applied)
  uint32_t height() const;
  double seconds() const;   // video stream duration; the last frame's end
  double fps() const;

  // The frame shown at `t` seconds after the first frame, scaled to width x height RGBA (sRGB, as
  // decoded). Calls must not go back in time. Past the end the last frame holds. Never fails
  // mid-file: a decode error ends the stream there, and the last good frame holds.
  const std::vector<uint8_t>& frameAt(double t, uint32_t width, uint32_t height);
  bool ended() const;  // frameAt has run past the last frame
  uint64_t frameNumber() const;  // which decoded frame frameAt returned last (0 = the first)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prosody::jobs
