// Texture images Prosody decodes itself: WebP (EXT_texture_webp), which tinygltf's stb_image
// cannot read. Used by the importer (a base colour to draw) and by the baked GLB's export (WebP
// rewritten as PNG, which every glTF importer takes).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace prosody::jobs {

struct RgbaImage {
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width x height x 4, rows top to bottom
};

// RIFF....WEBP: the container's signature, whatever the file's MIME type says.
bool isWebp(std::span<const uint8_t> bytes);
// libwebp's decode to straight-alpha RGBA8; nullopt when the bytes are not a WebP it can decode.
std::optional<RgbaImage> decodeWebp(std::span<const uint8_t> bytes);

}  // namespace prosody::jobs
