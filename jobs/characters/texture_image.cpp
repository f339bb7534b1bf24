#include "jobs/characters/texture_image.h"

#include <cstring>

#include <webp/decode.h>

namespace prosody::jobs {

bool isWebp(std::span<const uint8_t> bytes) {
  return bytes.size() >= 12 && std::memcmp(bytes.data(), "RIFF", 4) == 0 && std::memcmp(bytes.data() + 8, "WEBP", 4) == 0;
}

std::optional<RgbaImage> decodeWebp(std::span<const uint8_t> bytes) {
  if (!isWebp(bytes)) return std::nullopt;
  int width = 0, height = 0;
  uint8_t* rgba = WebPDecodeRGBA(bytes.data(), bytes.size(), &width, &height);
  if (!rgba) return std::nullopt;
  RgbaImage image{uint32_t(width), uint32_t(height), {}};
  image.rgba.assign(rgba, rgba + size_t(width) * size_t(height) * 4);
  WebPFree(rgba);
  return image;
}

}  // namespace prosody::jobs
