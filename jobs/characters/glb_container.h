// Checks a GLB container (glTF 2.0 section 4.4) before any parser sees it, so a broken file gets a
// message with a byte offset instead of whatever a JSON parser says about binary garbage.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace prosody::jobs {

struct GlbChunks {
  std::span<const uint8_t> json;
  std::span<const uint8_t> bin;  // empty when the file has no BIN chunk
  std::span<const uint8_t> glb;  // the container to its declared length
  std::vector<std::string> warnings;  // what the validator warns of (GLB_EXTRA_DATA, GLB_UNKNOWN_CHUNK_TYPE)
};

// Throws Error(DataErr) "<name>: byte N: ... [CODE]" for anything the spec forbids, CODE being the
// Khronos validator's issue code (GLB_INVALID_MAGIC, GLB_CHUNK_LENGTH_UNALIGNED, ...). Bytes after
// the declared length are ignored with a warning, as the validator does.
GlbChunks checkGlb(std::span<const uint8_t> bytes, const std::string& name);

bool looksLikeGlb(std::span<const uint8_t> bytes);

}  // namespace prosody::jobs
