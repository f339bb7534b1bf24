#include "jobs/characters/glb_container.h"

#include <algorithm>
#include <cstring>

#include "jobs/base/error.h"

namespace prosody::jobs {
namespace {

constexpr uint32_t kMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

uint32_t readU32(std::span<const uint8_t> bytes, size_t offset) {
  uint32_t v;
  std::memcpy(&v, bytes.data() + offset, 4);
  return v;  // GLB is little-endian, as is every platform Prosody builds for
}

}  // namespace

bool looksLikeGlb(std::span<const uint8_t> bytes) { return bytes.size() >= 4 && readU32(bytes, 0) == kMagic; }

GlbChunks checkGlb(std::span<const uint8_t> bytes, const std::string& name) {
  auto fail = [&](size_t offset, const std::string& what, const char* code) {
    badData(name, "byte " + std::to_string(offset) + ": " + what + " [" + code + "]");
  };
  if (bytes.size() < 12) fail(bytes.size(), "file ends inside the 12-byte GLB header", "GLB_UNEXPECTED_END_OF_HEADER");
  if (readU32(bytes, 0) != kMagic) fail(0, "expected the GLB magic \"glTF\"", "GLB_INVALID_MAGIC");
  if (readU32(bytes, 4) != 2) fail(4, "GLB version " + std::to_string(readU32(bytes, 4)) + ", expected 2", "GLB_INVALID_VERSION");
  const uint32_t length = readU32(bytes, 8);
  if (length <= 12) fail(8, "declared GLB length " + std::to_string(length) + " leaves no room for a JSON chunk", "GLB_LENGTH_TOO_SMALL");
  GlbChunks chunks;
  if (length < bytes.size())
    chunks.warnings.push_back("byte " + std::to_string(length) + ": " + std::to_string(bytes.size() - length) +
                              " bytes after the GLB's declared length, ignored [GLB_EXTRA_DATA]");
  // The chunks first, as far as the file goes (a cut file is named where it ends), then the length.
  const std::span<const uint8_t> glb = chunks.glb = bytes.first(std::min<size_t>(length, bytes.size()));
  size_t offset = 12;
  bool json = false, bin = false;
  for (int index = 0; offset < glb.size(); ++index) {
    if (bytes.size() - offset < 8) fail(offset, "file ends inside a chunk header", "GLB_UNEXPECTED_END_OF_CHUNK_HEADER");
    const uint32_t chunkLength = readU32(bytes, offset);
    const uint32_t type = readU32(bytes, offset + 4);
    const size_t data = offset + 8;
    if (data > length || chunkLength > length - data)
      fail(offset, "chunk length " + std::to_string(chunkLength) + " runs past the GLB's declared length " + std::to_string(length), "GLB_CHUNK_TOO_BIG");
    if (chunkLength > glb.size() - data)
      fail(offset, "chunk length " + std::to_string(chunkLength) + " runs past the end of the file", "GLB_UNEXPECTED_END_OF_CHUNK_DATA");
    if (chunkLength % 4 != 0)
      fail(offset, "chunk length " + std::to_string(chunkLength) + " is not a multiple of 4 (chunks are padded to 4 bytes)", "GLB_CHUNK_LENGTH_UNALIGNED");
    if (index == 0 && type != kChunkJson) fail(offset + 4, "the first chunk must be JSON", "GLB_UNEXPECTED_FIRST_CHUNK");
    const std::span<const uint8_t> payload = glb.subspan(data, chunkLength);
    if (type == kChunkJson) {
      if (json) fail(offset + 4, "a second JSON chunk", "GLB_DUPLICATE_CHUNK");
      if (chunkLength == 0) fail(offset, "the JSON chunk is empty", "GLB_EMPTY_CHUNK");
      chunks.json = payload;
      json = true;
    } else if (type == kChunkBin) {
      if (bin) fail(offset + 4, "a second BIN chunk", "GLB_DUPLICATE_CHUNK");
      if (index != 1) fail(offset + 4, "the BIN chunk must be the second chunk", "GLB_UNEXPECTED_BIN_CHUNK");
      chunks.bin = payload;
      bin = true;
    } else {
      chunks.warnings.push_back("byte " + std::to_string(offset + 4) + ": a chunk of unknown type, ignored [GLB_UNKNOWN_CHUNK_TYPE]");
    }
    offset = data + chunkLength;
  }
  if (length > bytes.size())
    fail(8, "declared GLB length " + std::to_string(length) + " is more than the file's " + std::to_string(bytes.size()) + " bytes",
         "GLB_LENGTH_MISMATCH");
  return chunks;
}

}  // namespace prosody::jobs
