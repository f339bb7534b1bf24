#include "jobs/characters/gltf_meshopt.h"

#include <cstring>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "jobs/base/error.h"

namespace prosody::jobs {
namespace {

constexpr const char* kExtension = "EXT_meshopt_compression";

void appendU32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

void eraseName(nlohmann::json& doc, const char* list) {
  if (!doc.contains(list) || !doc[list].is_array()) return;
  nlohmann::json kept = nlohmann::json::array();
  for (const auto& e : doc[list])
    if (e != kExtension) kept.push_back(e);
  if (kept.empty()) doc.erase(list);
  else doc[list] = kept;
}

}  // namespace

std::vector<uint8_t> decompressMeshopt(const GlbChunks& chunks, nlohmann::json doc, const std::string& name) {
  const auto used = doc.value("extensionsUsed", nlohmann::json::array());
  if (!used.is_array() || std::find(used.begin(), used.end(), kExtension) == used.end()) return {};

  auto& views = doc["bufferViews"];
  // The decoded views' room, reserved at once: grown view by view, the buffer was copied each time
  // it doubled (tens of megabytes for a face's morph targets).
  size_t decoded = chunks.bin.size();
  for (size_t i = 0; views.is_array() && i < views.size(); ++i) {
    const nlohmann::json* ext = views[i].contains("extensions") ? &views[i]["extensions"] : nullptr;
    if (!ext || !ext->contains(kExtension)) continue;
    const nlohmann::json& e = (*ext)[kExtension];
    const auto number = [&](const char* key) { return e.contains(key) && e[key].is_number_unsigned() ? e[key].get<size_t>() : size_t(0); };
    decoded += 16 + std::min<size_t>(number("count"), 1u << 26) * std::min<size_t>(number("byteStride"), 256);
  }
  std::vector<uint8_t> bin;
  bin.reserve(decoded + 4);
  bin.assign(chunks.bin.begin(), chunks.bin.end());
  for (size_t i = 0; views.is_array() && i < views.size(); ++i) {
    auto& view = views[i];
    if (!view.contains("extensions") || !view["extensions"].contains(kExtension)) continue;
    const std::string where = "/bufferViews/" + std::to_string(i) + "/extensions/" + kExtension;
    const auto& ext = view["extensions"][kExtension];
    auto number = [&](const char* key, size_t fallback) -> size_t {
      if (!ext.contains(key)) return fallback;
      if (!ext[key].is_number_unsigned()) badData(name, where + "/" + key + ": expected a non-negative integer");
      return ext[key].get<size_t>();
    };
    const size_t source = number("buffer", 1u << 30), offset = number("byteOffset", 0), length = number("byteLength", 1u << 30);
    const size_t stride = number("byteStride", 0), count = number("count", 0);
    const std::string mode = ext.value("mode", std::string()), filter = ext.value("filter", std::string("NONE"));
    if (source != 0) badData(name, where + "/buffer: only the GLB's own BIN chunk (buffer 0) is supported as compressed source");
    if (offset > chunks.bin.size() || length > chunks.bin.size() - offset)
      badData(name, where + ": compressed bytes " + std::to_string(offset) + "+" + std::to_string(length) + " run past the BIN chunk");
    if (stride == 0 || count == 0 || stride > 256 || count > (1u << 26)) badData(name, where + ": bad count or byteStride");
    while (bin.size() % 16) bin.push_back(0);
    const size_t at = bin.size();
    bin.resize(at + count * stride);
    uint8_t* dst = bin.data() + at;
    const uint8_t* src = chunks.bin.data() + offset;
    int rc = -1;
    if (mode == "ATTRIBUTES") {
      rc = meshopt_decodeVertexBuffer(dst, count, stride, src, length);
      if (rc == 0 && filter == "OCTAHEDRAL") meshopt_decodeFilterOct(dst, count, stride);
      else if (rc == 0 && filter == "QUATERNION") meshopt_decodeFilterQuat(dst, count, stride);
      else if (rc == 0 && filter == "EXPONENTIAL") meshopt_decodeFilterExp(dst, count, stride);
      else if (filter != "NONE") badData(name, where + "/filter: unknown filter " + filter);
    } else if ((mode == "TRIANGLES" || mode == "INDICES") && (stride == 2 || stride == 4)) {
      rc = mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(dst, count, stride, src, length)
                               : meshopt_decodeIndexSequence(dst, count, stride, src, length);
    } else {
      badData(name, where + "/mode: expected ATTRIBUTES, TRIANGLES or INDICES with a matching byteStride");
    }
    if (rc != 0) badData(name, where + ": the compressed data does not decode (meshopt error " + std::to_string(rc) + ")");
    view["buffer"] = 0;
    view["byteOffset"] = at;
    view["byteLength"] = count * stride;
    view["extensions"].erase(kExtension);
    if (view["extensions"].empty()) view.erase("extensions");
  }
  // The fallback buffers no view refers to any more: an empty data URI keeps every index valid.
  auto& buffers = doc["buffers"];
  for (size_t b = 1; buffers.is_array() && b < buffers.size(); ++b) {
    if (buffers[b].contains("extensions") && buffers[b]["extensions"].contains(kExtension)) {
      buffers[b] = {{"byteLength", 1}, {"uri", "data:application/octet-stream;base64,AA=="}};
    }
  }
  while (bin.size() % 4) bin.push_back(0);
  if (buffers.is_array() && !buffers.empty()) buffers[0]["byteLength"] = bin.size();
  eraseName(doc, "extensionsUsed");
  eraseName(doc, "extensionsRequired");

  std::string json = doc.dump();
  while (json.size() % 4) json.push_back(' ');
  std::vector<uint8_t> out;
  appendU32(out, 0x46546C67);
  appendU32(out, 2);
  appendU32(out, static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  appendU32(out, static_cast<uint32_t>(json.size()));
  appendU32(out, 0x4E4F534A);
  out.insert(out.end(), json.begin(), json.end());
  appendU32(out, static_cast<uint32_t>(bin.size()));
  appendU32(out, 0x004E4942);
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

}  // namespace prosody::jobs
