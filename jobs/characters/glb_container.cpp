#include "jobs/characters/glb_container.h"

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
  auto fail = [&](size_t offset, const std::string& what) {
    badData(name, "byte " + std::to_string(offset) + ": " + what);
  };
  if (bytes.size() < 12) fail(bytes.size(), "file ends inside the 12-byte GLB header");
  if (readU32(bytes, 0) != kMagic) fail(0, "expected the GLB magic \"glTF\"");
  if (readU32(bytes, 4) != 2) fail(4, "GLB version " + std::to_string(readU32(bytes, 4)) + ", expected 2");
  const uint32_t length = readU32(bytes, 8);
  if (length <= 12) fail(8, "declared GLB length " + std::to_string(length) + " leaves no room for a JSON chunk");
  if (length != bytes.size())
    fail(8, "declared GLB length " + std::to_string(length) + " differs from the file size " + std::to_string(bytes.size()));

  GlbChunks chunks;
  size_t offset = 12;
  for (int index = 0; offset < bytes.size(); ++index) {
    if (bytes.size() - offset < 8) fail(offset, "file ends inside a chunk header");
    const uint32_t chunkLength = readU32(bytes, offset);
    const uint32_t type = readU32(bytes, offset + 4);
    const size_t data = offset + 8;
    if (chunkLength > bytes.size() - data)
      fail(offset, "chunk length " + std::to_string(chunkLength) + " runs past the end of the file");
    if (index == 0 && type != kChunkJson) fail(offset + 4, "the first chunk must be JSON");
    const std::span<const uint8_t> payload = bytes.subspan(data, chunkLength);
    if (type == kChunkJson && index == 0) chunks.json = payload;
    if (type == kChunkBin && index == 1) chunks.bin = payload;
    offset = data + chunkLength;
  }
  if (chunks.json.empty()) fail(12, "the JSON chunk is empty");
  return chunks;
}

}  // namespace prosody::jobs
