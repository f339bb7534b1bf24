// EXT_meshopt_compression (glTF extension for meshoptimizer-compressed buffer views): rewrites such a
// GLB into a plain one before tinygltf reads it, decoding with Debian's libmeshoptimizer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "jobs/characters/glb_container.h"

namespace prosody::jobs {

// Given a checked GLB (its chunks and its parsed JSON), returns the GLB with every compressed buffer
// view decoded into the BIN chunk and the extension removed, or an empty vector when the file does
// not use the extension. Throws Error(DataErr) naming the buffer view when the compressed data is
// inconsistent.
std::vector<uint8_t> decompressMeshopt(const GlbChunks& chunks, nlohmann::json doc, const std::string& name);

}  // namespace prosody::jobs
