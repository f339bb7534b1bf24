// Checks a GLB container (glTF 2.0 section 4.4) before any parser sees it, so a broken file gets a
// message with a byte offset instead of whatever a JSON parser says about binary garbage.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace prosody::jobs {

struct GlbChunks {
  std::span<const uint8_t> json;
  std::span<const uint8_t> bin;  // empty when the file has no BIN chunk
};

// Throws Error(DataErr) "<name>: byte N: ..." for anything the spec forbids.
GlbChunks checkGlb(std::span<const uint8_t> bytes, const std::string& name);

bool looksLikeGlb(std::span<const uint8_t> bytes);

}  // namespace prosody::jobs
