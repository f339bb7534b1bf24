// glTF 2.0 import: validation of what tinygltf does not check, then the split into skeleton,
// skins and meshes. Every reference is checked before use; nothing here may crash on bad input.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>
#include <optional>
#include <regex>

#include <glm/gtx/matrix_decompose.hpp>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "jobs/base/error.h"
#include "jobs/base/inputs.h"
#include "jobs/characters/character.h"
#include "jobs/characters/character_cache.h"
#include "jobs/characters/glb_container.h"
#include "jobs/characters/gltf_accessors.h"
#include "jobs/characters/gltf_meshopt.h"
#include "jobs/characters/scene.h"
#include "jobs/characters/texture_image.h"

namespace prosody::jobs {
namespace {

// Extensions a file may require. Others are refused by name before loading.
const std::vector<std::string> kSupportedRequired = {"KHR_mesh_quantization", "EXT_meshopt_compression", "EXT_texture_webp",
                                                     "KHR_texture_transform", "KHR_materials_unlit"};

// Images for tinygltf: kept encoded (as_is), and decoded by the importer only when a drawn
// material samples them as its base colour (decodeImage): a character's normal, roughness and
// occlusion maps, which Prosody does not draw, cost neither the decode nor the memory.
bool keepEncoded(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes, int size, void*) {
  image->as_is = true;
  image->width = image->height = image->component = image->bits = 0;
  image->image.assign(bytes, bytes + size);
  return true;
}

// An image kept encoded, decoded: WebP (EXT_texture_webp) through libwebp, everything else through
// tinygltf's own stb_image loader. A failure leaves it empty; the importer then draws the material
// untextured with a note rather than refusing the character.
tinygltf::Image decodeImage(const tinygltf::Image& encoded, int index) {
  tinygltf::Image image;
  const unsigned char* bytes = encoded.image.data();
  const int size = static_cast<int>(encoded.image.size());
  if (const std::span<const uint8_t> file(bytes, size_t(size)); isWebp(file)) {
    std::optional<RgbaImage> webp = decodeWebp(file);
    if (!webp) return image;
    image.width = int(webp->width);
    image.height = int(webp->height);
    image.component = 4;
    image.bits = 8;
    image.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
    image.image = std::move(webp->rgba);
    return image;
  }
  std::string err, warn;
  if (size == 0 || !tinygltf::LoadImageData(&image, index, &err, &warn, 0, 0, bytes, size, nullptr)) return tinygltf::Image{};
  return image;
}

std::string firstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

// JSON-level checks with byte offsets, before tinygltf: BOM, syntax, root type, required extensions.
// Returns the parsed document for the steps that rewrite the file before tinygltf reads it.
nlohmann::json checkJson(std::span<const uint8_t> json, const std::string& file) {
  if (json.size() >= 3 && json[0] == 0xEF && json[1] == 0xBB && json[2] == 0xBF)
    badData(file, "byte 0: JSON starts with a UTF-8 byte order mark, which glTF forbids [INVALID_JSON]");
  // Before any parser: tinygltf converts JSON values recursively (a crash at 20,000 levels).
  checkJsonDepth(std::string_view(reinterpret_cast<const char*>(json.data()), json.size()), file);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json.begin(), json.end());
  } catch (const nlohmann::json::parse_error& e) {
    badData(file, "byte " + std::to_string(e.byte > 0 ? e.byte - 1 : 0) + ": invalid JSON, expected a glTF object [INVALID_JSON]");
  } catch (const nlohmann::json::exception& e) {  // e.g. a number too large for a double (found by fuzzing)
    badData(file, std::string("invalid JSON: ") + e.what() + (e.id == 406 ? " [VALUE_NOT_IN_RANGE]" : " [INVALID_JSON]"));
  }
  if (!doc.is_object()) badData(file, "/: the JSON root is " + std::string(doc.type_name()) + ", expected an object [TYPE_MISMATCH]");
  // Buffer views' lengths and strides (glTF 2.0 5.11), before tinygltf, whose messages name no code.
  if (auto views = doc.find("bufferViews"); views != doc.end() && views->is_array())
    for (size_t i = 0; i < views->size(); ++i) {
      const nlohmann::json& v = (*views)[i];
      const std::string where = "/bufferViews/" + std::to_string(i);
      if (!v.is_object()) continue;
      if (v.contains("byteLength") && v["byteLength"].is_number() && !(v["byteLength"].get<double>() >= 1))
        badData(file, where + "/byteLength: " + v["byteLength"].dump() + ", expected at least 1 [VALUE_NOT_IN_RANGE]");
      if (!v.contains("byteStride") || !v["byteStride"].is_number()) continue;
      const double stride = v["byteStride"].get<double>();
      if (!(stride >= 4 && stride <= 252)) badData(file, where + "/byteStride: " + v["byteStride"].dump() + ", expected 4..252 [VALUE_NOT_IN_RANGE]");
      if (std::fmod(stride, 4.0) != 0.0) badData(file, where + "/byteStride: " + v["byteStride"].dump() + ", expected a multiple of 4 [VALUE_MULTIPLE_OF]");
      if (v.contains("byteLength") && v["byteLength"].is_number() && stride > v["byteLength"].get<double>())
        badData(file, where + "/byteStride: " + v["byteStride"].dump() + " is more than the view's byteLength " + v["byteLength"].dump() +
                          " [BUFFER_VIEW_TOO_BIG_BYTE_STRIDE]");
      if (v.contains("target") && v["target"] == 34963)
        badData(file, where + "/byteStride: an index buffer view (target 34963) has no stride; only vertex data does [BUFFER_VIEW_INVALID_BYTE_STRIDE]");
    }
  // Arrays the schema gives at least one item (EMPTY_ENTITY), which tinygltf reads as absent.
  for (const auto& [list, field] : {std::pair{"nodes", "children"}, std::pair{"scenes", "nodes"}, std::pair{"meshes", "primitives"}, std::pair{"skins", "joints"}})
    if (auto items = doc.find(list); items != doc.end() && items->is_array())
      for (size_t i = 0; i < items->size(); ++i)
        if (const nlohmann::json& item = (*items)[i]; item.is_object() && item.contains(field) && item[field].is_array() && item[field].empty())
          badData(file, std::string("/") + list + "/" + std::to_string(i) + "/" + field + ": an empty array; leave it out, or give at least one [EMPTY_ENTITY]");
  // Nodes with a matrix and TRS (NODE_MATRIX_TRS): tinygltf would keep the matrix silently.
  if (auto nodes = doc.find("nodes"); nodes != doc.end() && nodes->is_array())
    for (size_t i = 0; i < nodes->size(); ++i) {
      const nlohmann::json& n = (*nodes)[i];
      if (n.is_object() && n.contains("matrix") && (n.contains("translation") || n.contains("rotation") || n.contains("scale")))
        badData(file, "/nodes/" + std::to_string(i) + ": a matrix and translation/rotation/scale together; glTF allows one or the other [NODE_MATRIX_TRS]");
    }
  // Images, before tinygltf (whose message names no JSON pointer): exactly one of uri and
  // bufferView, an existing bufferView, and a mimeType beside it.
  if (auto images = doc.find("images"); images != doc.end() && images->is_array()) {
    const auto views = doc.find("bufferViews");
    const size_t viewCount = views != doc.end() && views->is_array() ? views->size() : 0;
    for (size_t i = 0; i < images->size(); ++i) {
      const nlohmann::json& image = (*images)[i];
      const std::string where = "/images/" + std::to_string(i);
      if (!image.is_object()) badData(file, where + ": expected an object");
      const bool uri = image.contains("uri"), view = image.contains("bufferView");
      if (uri == view) badData(file, where + ": expected exactly one of uri and bufferView [ONE_OF_MISMATCH]");
      if (view) {
        const nlohmann::json& v = image["bufferView"];
        if (!v.is_number_integer() || v.get<int64_t>() < 0 || size_t(v.get<int64_t>()) >= viewCount)
          badData(file, where + "/bufferView: bufferView " + v.dump() + " does not exist (file has " + std::to_string(viewCount) + ") [UNRESOLVED_REFERENCE]");
        if (!image.contains("mimeType")) badData(file, where + "/mimeType: required with a bufferView [UNSATISFIED_DEPENDENCY]");
      }
    }
  }
  if (auto it = doc.find("extensionsRequired"); it != doc.end() && it->is_array()) {
    std::string unsupported;
    bool compressed = false;
    for (const auto& ext : *it) {
      if (!ext.is_string()) continue;
      const std::string name = ext.get<std::string>();
      if (std::find(kSupportedRequired.begin(), kSupportedRequired.end(), name) != kSupportedRequired.end()) continue;
      unsupported += (unsupported.empty() ? "" : ", ") + name;
      compressed = compressed || name == "KHR_draco_mesh_compression";
    }
    if (!unsupported.empty())
      badData(file, "/extensionsRequired: requires " + unsupported + ", which Prosody does not support" +
                        (compressed ? " (decompress the file first, e.g. with gltf-transform copy)" : ""));
  }
  return doc;
}

// glTF's attribute semantics (3.7.2.1): POSITION, NORMAL, TANGENT, TEXCOORD_n, COLOR_n, JOINTS_n,
// WEIGHTS_n (n without leading zeros), or application-specific names starting with '_'. Morph
// targets take the first five. No std::regex: its recursive matcher overflows the stack on the
// megabyte-long names a hostile file can carry.
bool isAttributeName(std::string_view name, bool target) {
  if (!name.empty() && name[0] == '_') return true;
  if (name == "POSITION" || name == "NORMAL" || name == "TANGENT") return true;
  for (std::string_view prefix : {"TEXCOORD_", "COLOR_", "JOINTS_", "WEIGHTS_"}) {
    if (target && (prefix == "JOINTS_" || prefix == "WEIGHTS_")) continue;
    if (name.substr(0, prefix.size()) != prefix) continue;
    const std::string_view n = name.substr(prefix.size());
    return !n.empty() && n.size() <= 9 && std::all_of(n.begin(), n.end(), [](char c) { return c >= '0' && c <= '9'; }) && (n == "0" || n[0] != '0');
  }
  return false;
}

std::string ptr(const char* kind, size_t i) { return std::string("/") + kind + "/" + std::to_string(i); }

anim::Transform nodeTransform(const tinygltf::Node& n) {
  anim::Transform t;
  if (n.matrix.size() == 16) {
    glm::mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = static_cast<float>(n.matrix[size_t(c * 4 + r)]);
    glm::vec3 skew;
    glm::vec4 perspective;
    glm::decompose(m, t.scale, t.rotation, t.translation, skew, perspective);
    return t;
  }
  if (n.translation.size() == 3) t.translation = glm::vec3(n.translation[0], n.translation[1], n.translation[2]);
  if (n.rotation.size() == 4)
    t.rotation = glm::normalize(anim::quatFromGltf(n.rotation[0], n.rotation[1], n.rotation[2], n.rotation[3]));
  if (n.scale.size() == 3) t.scale = glm::vec3(n.scale[0], n.scale[1], n.scale[2]);
  return t;
}

// What the importer repaired, one note per validator code for the whole file: the first place it
// was found and how many primitives more have it, however many vertices share it.
class Repairs {
 public:
  // Whether `code` has no note yet for this primitive: callers build the text only then.
  bool first(const char* code) const { return std::find(current_.begin(), current_.end(), code) == current_.end(); }
  void note(const char* code, const std::string& text) {
    if (!first(code)) return;
    current_.push_back(code);
    auto [it, added] = found_.try_emplace(code, text, 0);
    if (!added) ++it->second.second;
  }
  void nextPrimitive() { current_.clear(); }
  void addTo(std::vector<std::string>& warnings) const {
    for (const auto& [code, place] : found_)
      warnings.push_back(place.first + (place.second ? " (and in " + std::to_string(place.second) + " more primitives)" : "") + " [" + code + "]");
  }

 private:
  std::vector<std::string> current_;
  std::map<std::string, std::pair<std::string, int>> found_;
};

class Importer {
 public:
  Importer(const tinygltf::Model& model, const std::string& file) : m_(model), file_(file), reader_(model, file) {}

  Character run() {
    Character c;
    c.source = file_;
    checkBufferViews();
    checkReferences();
    buildSkeleton(c);
    checkScenes(c);
    buildSkins(c);
    buildMeshes(c);
    checkAnimations();
    readVrmHumanoid(c);
    readVrmExpressions(c);
    readMaterials(c);
    computeBounds(c);
    repairs_.addTo(c.warnings);
    if (!m_.animations.empty()) c.warnings.push_back(std::to_string(m_.animations.size()) + " animation(s) ignored");
    return c;
  }

 private:
  // Every buffer view must fit its buffer, used or not (glTF 2.0 5.11).
  void checkBufferViews() const {
    for (size_t i = 0; i < m_.bufferViews.size(); ++i) {
      const tinygltf::BufferView& v = m_.bufferViews[i];
      if (v.buffer < 0 || size_t(v.buffer) >= m_.buffers.size())
        badData(file_, ptr("bufferViews", i) + "/buffer: buffer " + std::to_string(v.buffer) + " does not exist [UNRESOLVED_REFERENCE]");
      const size_t size = m_.buffers[size_t(v.buffer)].data.size();
      if (v.byteOffset > size || v.byteLength > size - v.byteOffset)
        badData(file_, ptr("bufferViews", i) + "/byteLength: bytes " + std::to_string(v.byteOffset) + ".." +
                           std::to_string(v.byteOffset + v.byteLength) + " do not fit buffer " + std::to_string(v.buffer) + " of " +
                           std::to_string(size) + " bytes [BUFFER_VIEW_TOO_LONG]");
    }
  }

  // Every object's references and every accessor's bounds, used by the scene or not: a file that
  // carries broken data is broken (the glTF validator reports these as errors wherever they are).
  void checkReferences() const {
    for (size_t i = 0; i < m_.accessors.size(); ++i) reader_.validate(int(i), ptr("accessors", i));
    const auto index = [&](int value, size_t size, const std::string& where, const char* what) {
      if (value >= 0 && size_t(value) >= size)
        badData(file_, where + ": " + what + " " + std::to_string(value) + " does not exist (file has " + std::to_string(size) + ") [UNRESOLVED_REFERENCE]");
    };
    // Default morph weights, one per target (of the mesh's first primitive: all have as many).
    const auto targetsOf = [&](int mesh) {
      return mesh >= 0 && size_t(mesh) < m_.meshes.size() && !m_.meshes[size_t(mesh)].primitives.empty()
                 ? m_.meshes[size_t(mesh)].primitives[0].targets.size()
                 : size_t(0);
    };
    for (size_t i = 0; i < m_.meshes.size(); ++i)
      if (!m_.meshes[i].weights.empty() && m_.meshes[i].weights.size() != targetsOf(int(i)))
        badData(file_, ptr("meshes", i) + "/weights: " + std::to_string(m_.meshes[i].weights.size()) + " weights for " +
                           std::to_string(targetsOf(int(i))) + " morph targets [MESH_INVALID_WEIGHTS_COUNT]");
    for (size_t i = 0; i < m_.nodes.size(); ++i) {
      const tinygltf::Node& n = m_.nodes[i];
      if (n.matrix.size() == 16) {  // a matrix glTF allows is a TRS: affine (last row 0 0 0 1), every axis scaled by more than 0
        const auto& e = n.matrix;
        const double sx = std::hypot(e[0], e[1], e[2]), sy = std::hypot(e[4], e[5], e[6]), sz = std::hypot(e[8], e[9], e[10]);
        if (e[3] != 0.0 || e[7] != 0.0 || e[11] != 0.0 || e[15] != 1.0 || !(sx > 0.0 && sy > 0.0 && sz > 0.0))
          badData(file_, ptr("nodes", i) + "/matrix: not a translation, rotation and scale (a projection or a zero scale) [NODE_MATRIX_NON_TRS]");
      }
      if (!n.weights.empty() && n.mesh >= 0 && size_t(n.mesh) < m_.meshes.size() && n.weights.size() != targetsOf(n.mesh))
        badData(file_, ptr("nodes", i) + "/weights: " + std::to_string(n.weights.size()) + " weights for mesh " + std::to_string(n.mesh) + "'s " +
                           std::to_string(targetsOf(n.mesh)) + " morph targets [NODE_WEIGHTS_INVALID]");
      index(n.mesh, m_.meshes.size(), ptr("nodes", i) + "/mesh", "mesh");
      index(n.skin, m_.skins.size(), ptr("nodes", i) + "/skin", "skin");
      index(n.camera, m_.cameras.size(), ptr("nodes", i) + "/camera", "camera");
      if (n.skin >= 0 && n.mesh < 0) badData(file_, ptr("nodes", i) + "/skin: a skin on a node without a mesh [UNSATISFIED_DEPENDENCY]");
      if (!n.weights.empty() && n.mesh < 0) badData(file_, ptr("nodes", i) + "/weights: morph weights on a node without a mesh [UNSATISFIED_DEPENDENCY]");
      if (n.rotation.size() == 4) {
        const double len = std::sqrt(n.rotation[0] * n.rotation[0] + n.rotation[1] * n.rotation[1] + n.rotation[2] * n.rotation[2] +
                                     n.rotation[3] * n.rotation[3]);
        if (std::abs(len - 1.0) > 5e-4) badData(file_, ptr("nodes", i) + "/rotation: not a unit quaternion (length " + std::to_string(len) + ") [ROTATION_NON_UNIT]");
      }
    }
    index(m_.defaultScene, m_.scenes.size(), "/scene", "scene");
    for (size_t i = 0; i < m_.textures.size(); ++i) {
      index(m_.textures[i].source, m_.images.size(), ptr("textures", i) + "/source", "image");
      index(m_.textures[i].sampler, m_.samplers.size(), ptr("textures", i) + "/sampler", "sampler");
    }
    for (size_t i = 0; i < m_.materials.size(); ++i) {
      const tinygltf::Material& mat = m_.materials[i];
      const std::string where = ptr("materials", i);
      index(mat.pbrMetallicRoughness.baseColorTexture.index, m_.textures.size(), where + "/pbrMetallicRoughness/baseColorTexture/index", "texture");
      index(mat.pbrMetallicRoughness.metallicRoughnessTexture.index, m_.textures.size(),
            where + "/pbrMetallicRoughness/metallicRoughnessTexture/index", "texture");
      index(mat.normalTexture.index, m_.textures.size(), where + "/normalTexture/index", "texture");
      index(mat.occlusionTexture.index, m_.textures.size(), where + "/occlusionTexture/index", "texture");
      index(mat.emissiveTexture.index, m_.textures.size(), where + "/emissiveTexture/index", "texture");
    }
    for (size_t mi = 0; mi < m_.meshes.size(); ++mi)
      for (size_t p = 0; p < m_.meshes[mi].primitives.size(); ++p) {
        const tinygltf::Primitive& prim = m_.meshes[mi].primitives[p];
        const std::string where = ptr("meshes", mi) + "/primitives/" + std::to_string(p);
        for (const auto& [name, accessor] : prim.attributes)
          if (!isAttributeName(name, false)) badData(file_, where + "/attributes/" + name.substr(0, 60) + ": not a glTF attribute name [MESH_PRIMITIVE_INVALID_ATTRIBUTE]");
        for (size_t t = 0; t < prim.targets.size(); ++t)
          for (const auto& [name, accessor] : prim.targets[t])
            if (!isAttributeName(name, true))
              badData(file_, where + "/targets/" + std::to_string(t) + "/" + name.substr(0, 60) + ": not a morph target attribute name [MESH_PRIMITIVE_INVALID_ATTRIBUTE]");
      }
    for (size_t mi = 0; mi < m_.meshes.size(); ++mi)
      for (size_t p = 0; p < m_.meshes[mi].primitives.size(); ++p)
        index(m_.meshes[mi].primitives[p].material, m_.materials.size(), ptr("meshes", mi) + "/primitives/" + std::to_string(p) + "/material",
              "material");
    for (size_t a = 0; a < m_.animations.size(); ++a)
      for (size_t k = 0; k < m_.animations[a].samplers.size(); ++k) {
        const tinygltf::AnimationSampler& sampler = m_.animations[a].samplers[k];
        const std::string where = ptr("animations", a) + "/samplers/" + std::to_string(k);
        for (auto [value, name] : {std::pair{sampler.input, "/input"}, std::pair{sampler.output, "/output"}})
          if (value < 0 || size_t(value) >= m_.accessors.size())
            badData(file_, where + name + ": accessor " + std::to_string(value) + " does not exist (file has " + std::to_string(m_.accessors.size()) + ") [UNRESOLVED_REFERENCE]");
      }
  }

  // Every scene lists existing root nodes (SCENE_NON_ROOT_NODE, UNRESOLVED_REFERENCE).
  void checkScenes(const Character& c) const {
    for (size_t s = 0; s < m_.scenes.size(); ++s)
      for (size_t k = 0; k < m_.scenes[s].nodes.size(); ++k) {
        const int n = m_.scenes[s].nodes[k];
        const std::string where = ptr("scenes", s) + "/nodes/" + std::to_string(k);
        if (n < 0 || size_t(n) >= m_.nodes.size()) badData(file_, where + ": node " + std::to_string(n) + " does not exist [UNRESOLVED_REFERENCE]");
        if (c.skeleton.parents[size_t(nodeToJoint_[size_t(n)])] != anim::kNoParent)
          badData(file_, where + ": node " + std::to_string(n) + " is not a root node; a scene lists roots only [SCENE_NON_ROOT_NODE]");
      }
    // A skinned mesh a scene draws has its skeleton in that scene: at least one of its joints.
    for (size_t s = 0; s < m_.scenes.size(); ++s) {
      std::vector<uint8_t> in(m_.nodes.size(), 0);
      std::vector<int> stack(m_.scenes[s].nodes.begin(), m_.scenes[s].nodes.end());
      while (!stack.empty()) {
        const int n = stack.back();
        stack.pop_back();
        if (in[size_t(n)]) continue;
        in[size_t(n)] = 1;
        stack.insert(stack.end(), m_.nodes[size_t(n)].children.begin(), m_.nodes[size_t(n)].children.end());
      }
      for (size_t n = 0; n < m_.nodes.size(); ++n) {
        const int skin = m_.nodes[n].skin;
        if (!in[n] || m_.nodes[n].mesh < 0 || skin < 0 || size_t(skin) >= m_.skins.size()) continue;
        const std::vector<int>& joints = m_.skins[size_t(skin)].joints;
        if (!joints.empty() && std::none_of(joints.begin(), joints.end(), [&](int j) { return j >= 0 && size_t(j) < m_.nodes.size() && in[size_t(j)]; }))
          badData(file_, ptr("nodes", n) + "/skin: scene " + std::to_string(s) + " draws this skinned mesh but none of skin " +
                             std::to_string(skin) + "'s joints [NODE_SKIN_NO_SCENE]");
      }
    }
  }

  // Every node, parents first. Roots are nodes nobody lists as a child.
  void buildSkeleton(Character& c) {
    const size_t n = m_.nodes.size();
    std::vector<int> parent(n, -1);
    for (size_t i = 0; i < n; ++i) {
      for (size_t k = 0; k < m_.nodes[i].children.size(); ++k) {
        const int child = m_.nodes[i].children[k];
        const std::string where = ptr("nodes", i) + "/children/" + std::to_string(k);
        if (child < 0 || size_t(child) >= n) badData(file_, where + ": node " + std::to_string(child) + " does not exist [UNRESOLVED_REFERENCE]");
        if (size_t(child) == i) badData(file_, where + ": a node cannot be its own child [NODE_LOOP]");
        if (parent[size_t(child)] >= 0) badData(file_, where + ": node " + std::to_string(child) + " has more than one parent [NODE_PARENT_OVERRIDE]");
        parent[size_t(child)] = static_cast<int>(i);
      }
    }
    nodeToJoint_.assign(n, -1);
    std::vector<int> order;
    for (size_t i = 0; i < n; ++i)
      if (parent[i] < 0) order.push_back(static_cast<int>(i));
    for (size_t head = 0; head < order.size(); ++head) {
      for (int child : m_.nodes[size_t(order[head])].children) order.push_back(child);
    }
    if (order.size() != n) badData(file_, "/nodes: the node hierarchy has a cycle [NODE_LOOP]");
    for (size_t j = 0; j < order.size(); ++j) nodeToJoint_[size_t(order[j])] = static_cast<int32_t>(j);
    c.jointNode.assign(order.begin(), order.end());
    for (int node : order) {
      const tinygltf::Node& nd = m_.nodes[size_t(node)];
      c.skeleton.names.push_back(nd.name.empty() ? "node" + std::to_string(node) : nd.name);
      c.skeleton.parents.push_back(parent[size_t(node)] < 0 ? anim::kNoParent : nodeToJoint_[size_t(parent[size_t(node)])]);
      c.skeleton.rest.push_back(nodeTransform(nd));
    }
    c.isSkinJoint.assign(n, 0);
  }

  void buildSkins(Character& c) {
    for (size_t s = 0; s < m_.skins.size(); ++s) {
      const tinygltf::Skin& skin = m_.skins[s];
      const std::string where = ptr("skins", s);
      if (skin.joints.empty()) badData(file_, where + "/joints: a skin needs at least one joint [EMPTY_ENTITY]");
      std::vector<int32_t> joints;
      for (size_t k = 0; k < skin.joints.size(); ++k) {
        const int node = skin.joints[k];
        if (node < 0 || size_t(node) >= m_.nodes.size())
          badData(file_, where + "/joints/" + std::to_string(k) + ": node " + std::to_string(node) + " does not exist [UNRESOLVED_REFERENCE]");
        joints.push_back(nodeToJoint_[size_t(node)]);
      }
      // The joints hang from one root (a skeleton is one tree), whether or not `skeleton` names it.
      const auto rootOf = [&](int32_t j) {
        while (c.skeleton.parents[size_t(j)] != anim::kNoParent) j = c.skeleton.parents[size_t(j)];
        return j;
      };
      for (size_t k = 1; k < joints.size(); ++k)
        if (rootOf(joints[k]) != rootOf(joints[0]))
          badData(file_, where + "/joints: nodes " + std::to_string(skin.joints[0]) + " and " + std::to_string(skin.joints[k]) +
                             " have no common root [SKIN_NO_COMMON_ROOT]");
      std::vector<glm::mat4> ibm(joints.size(), glm::mat4(1.0f));
      if (skin.inverseBindMatrices >= 0) {
        const std::string ibmWhere = where + "/inverseBindMatrices";
        const std::vector<float> v = reader_.floats(skin.inverseBindMatrices, ibmWhere, 16);
        const tinygltf::Accessor& a = m_.accessors[size_t(skin.inverseBindMatrices)];
        const bool hasData = a.bufferView >= 0 || a.sparse.isSparse;
        if (v.size() / 16 < joints.size())
          badData(file_, ibmWhere + ": " + std::to_string(v.size() / 16) + " matrices for " + std::to_string(joints.size()) +
                             " joints, expected at least one per joint [INVALID_IBM_ACCESSOR_COUNT]");
        if (!hasData) c.warnings.push_back(ibmWhere + ": accessor has no data (all zeros); identity used instead");
        for (size_t k = 0; k < joints.size() && hasData; ++k) {
          const float* e = &v[k * 16];
          // Inverse bind matrices are affine: the last row must be 0 0 0 1 (column-major 3, 7, 11, 15).
          if (std::abs(e[3]) > 1e-5f || std::abs(e[7]) > 1e-5f || std::abs(e[11]) > 1e-5f || std::abs(e[15] - 1.0f) > 1e-5f)
            badData(file_, ibmWhere + ": matrix " + std::to_string(k) + " is not affine (last row must be 0 0 0 1) [ACCESSOR_INVALID_IBM]");
          std::memcpy(&ibm[k][0][0], e, 16 * sizeof(float));
        }
      }
      if (skin.skeleton >= 0) {
        if (size_t(skin.skeleton) >= m_.nodes.size()) badData(file_, where + "/skeleton: node does not exist [UNRESOLVED_REFERENCE]");
        const int32_t root = nodeToJoint_[size_t(skin.skeleton)];
        for (int32_t j : joints) {
          int32_t a = j;
          while (a != anim::kNoParent && a != root) a = c.skeleton.parents[size_t(a)];
          if (a != root) badData(file_, where + "/skeleton: node " + std::to_string(skin.skeleton) + " is not a common root of the joints [SKIN_SKELETON_INVALID]");
        }
      }
      // Parents-first joint order; JOINTS_0 is remapped through remap_[s] with the same permutation.
      std::vector<size_t> perm(joints.size());
      std::iota(perm.begin(), perm.end(), size_t{0});
      std::stable_sort(perm.begin(), perm.end(), [&](size_t a, size_t b) { return joints[a] < joints[b]; });
      anim::SkinBinding binding;
      std::vector<uint16_t> remap(joints.size());
      for (size_t k = 0; k < perm.size(); ++k) {
        binding.joints.push_back(joints[perm[k]]);
        binding.inverseBind.push_back(ibm[perm[k]]);
        remap[perm[k]] = static_cast<uint16_t>(k);
        c.isSkinJoint[size_t(joints[perm[k]])] = 1;
      }
      if (joints.size() > 65535) badData(file_, where + "/joints: more than 65535 joints");
      c.skins.push_back(std::move(binding));
      remap_.push_back(std::move(remap));
    }
  }

  // Nodes of the default scene (or of every scene root if the file names none) that carry meshes.
  std::vector<int> sceneMeshNodes() const {
    std::vector<int> roots;
    if (!m_.scenes.empty()) {
      const size_t s = m_.defaultScene >= 0 && size_t(m_.defaultScene) < m_.scenes.size() ? size_t(m_.defaultScene) : 0;
      for (int r : m_.scenes[s].nodes) {
        if (r < 0 || size_t(r) >= m_.nodes.size()) badData(file_, ptr("scenes", s) + "/nodes: node " + std::to_string(r) + " does not exist [UNRESOLVED_REFERENCE]");
        roots.push_back(r);
      }
    } else {
      for (size_t i = 0; i < m_.nodes.size(); ++i)
        if (nodeToJoint_[i] >= 0) roots.push_back(static_cast<int>(i));
    }
    std::vector<int> out, stack(roots.rbegin(), roots.rend());
    std::vector<uint8_t> seen(m_.nodes.size(), 0);
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      if (seen[size_t(n)]) continue;
      seen[size_t(n)] = 1;
      if (m_.nodes[size_t(n)].mesh >= 0) out.push_back(n);
      for (auto it = m_.nodes[size_t(n)].children.rbegin(); it != m_.nodes[size_t(n)].children.rend(); ++it) stack.push_back(*it);
    }
    return out;
  }

  // A morph channel's name: the mesh's extras.targetNames entry (the Blender/three.js convention),
  // else "<mesh name>.target<t>". Meshes sharing names share a channel.
  std::string targetName(size_t mesh, size_t t) const {
    const tinygltf::Mesh& m = m_.meshes[mesh];
    if (m.extras.Has("targetNames") && m.extras.Get("targetNames").IsArray()) {
      const tinygltf::Value& names = m.extras.Get("targetNames");
      if (t < names.ArrayLen() && names.Get(int(t)).IsString() && !names.Get(int(t)).Get<std::string>().empty())
        return names.Get(int(t)).Get<std::string>();
    }
    return (m.name.empty() ? "mesh" + std::to_string(mesh) : m.name) + ".target" + std::to_string(t);
  }

  int32_t channelFor(Character& c, const std::string& name) {
    auto it = std::find(c.morphChannels.begin(), c.morphChannels.end(), name);
    if (it != c.morphChannels.end()) return static_cast<int32_t>(it - c.morphChannels.begin());
    c.morphChannels.push_back(name);
    return static_cast<int32_t>(c.morphChannels.size() - 1);
  }

  int32_t textureFor(Character& c, int textureIndex) {
    if (textureIndex < 0 || size_t(textureIndex) >= m_.textures.size()) return -1;
    const tinygltf::Texture& texture = m_.textures[size_t(textureIndex)];
    int source = texture.source;
    if (auto webp = texture.extensions.find("EXT_texture_webp"); webp != texture.extensions.end() && webp->second.Has("source") &&
                                                                   webp->second.Get("source").IsInt())
      source = webp->second.Get("source").Get<int>();
    if (source < 0 || size_t(source) >= m_.images.size()) return -1;
    if (auto it = textureCache_.find(source); it != textureCache_.end()) return it->second;
    const tinygltf::Image img = decodeImage(m_.images[size_t(source)], source);
    int32_t result = -1;
    if (img.width > 0 && img.height > 0 && (img.bits == 8 || img.bits == 16) && img.component >= 1 && img.component <= 4 &&
        img.image.size() == size_t(img.width) * size_t(img.height) * size_t(img.component) * size_t(img.bits / 8)) {
      render::TextureData t;
      t.width = static_cast<uint32_t>(img.width);
      t.height = static_cast<uint32_t>(img.height);
      t.rgba.resize(size_t(t.width) * t.height * 4);
      const size_t pixels = size_t(t.width) * t.height;
      const size_t bytes = size_t(img.bits / 8);
      for (size_t p = 0; p < pixels; ++p) {
        uint8_t v[4] = {0, 0, 0, 255};
        for (int k = 0; k < img.component; ++k) v[k] = img.image[(p * size_t(img.component) + size_t(k)) * bytes + (bytes - 1)];
        if (img.component == 1 || img.component == 2) {  // grey (+alpha)
          v[3] = img.component == 2 ? v[1] : 255;
          v[1] = v[2] = v[0];
        }
        std::memcpy(&t.rgba[p * 4], v, 4);
      }
      c.textures.push_back(std::move(t));
      result = static_cast<int32_t>(c.textures.size() - 1);
    } else {
      c.warnings.push_back("image " + std::to_string(source) + " could not be decoded; drawn untextured");
    }
    textureCache_[source] = result;
    return result;
  }

  // A primitive glTF allows without POSITION (an extension may supply it) has nothing Prosody can draw.
  static bool hasPosition(const tinygltf::Primitive& prim) { return prim.attributes.count("POSITION") > 0; }

  // What the scene does not draw is still checked, so a file that carries broken data is refused
  // wherever it is: meshes no node uses (without a skin), and meshes of nodes outside the scene
  // (with their node's skin, as the validator checks them).
  void checkUndrawnMeshes(Character& c, const std::vector<int>& drawn) {
    std::vector<uint8_t> used(m_.meshes.size(), 0), inScene(m_.nodes.size(), 0);
    for (const tinygltf::Node& n : m_.nodes)
      if (n.mesh >= 0 && size_t(n.mesh) < used.size()) used[size_t(n.mesh)] = 1;
    for (int node : drawn) inScene[size_t(node)] = 1;
    const auto check = [&](size_t mi, const tinygltf::Node& nd, int node) {
      for (size_t p = 0; p < m_.meshes[mi].primitives.size(); ++p) {
        const std::string where = ptr("meshes", mi) + "/primitives/" + std::to_string(p);
        if (m_.meshes[mi].primitives[p].targets.size() != m_.meshes[mi].primitives[0].targets.size())
          badData(file_, where + "/targets: all primitives of a mesh need the same number of morph targets [MESH_PRIMITIVES_UNEQUAL_TARGETS_COUNT]");
        if (hasPosition(m_.meshes[mi].primitives[p])) buildPrimitive(c, nd, m_.meshes[mi].primitives[p], where, node, false);
      }
    };
    for (size_t mi = 0; mi < m_.meshes.size(); ++mi) {
      if (used[mi]) continue;
      tinygltf::Node unused;
      unused.mesh = static_cast<int>(mi);
      check(mi, unused, -1);
      c.warnings.push_back(ptr("meshes", mi) + ": no node uses this mesh");
    }
    size_t outside = 0;
    for (size_t n = 0; n < m_.nodes.size(); ++n) {
      const tinygltf::Node& nd = m_.nodes[n];
      if (nd.mesh < 0 || size_t(nd.mesh) >= m_.meshes.size() || inScene[n]) continue;
      if (nd.skin >= 0 && size_t(nd.skin) >= m_.skins.size()) badData(file_, ptr("nodes", n) + "/skin: skin " + std::to_string(nd.skin) + " does not exist [UNRESOLVED_REFERENCE]");
      check(size_t(nd.mesh), nd, int(n));
      ++outside;
    }
    if (outside > 0) c.warnings.push_back(std::to_string(outside) + " node(s) with a mesh outside the scene: checked, not drawn");
  }

  void buildMeshes(Character& c) {
    const std::vector<int> drawn = sceneMeshNodes();
    checkUndrawnMeshes(c, drawn);
    for (int node : drawn) {
      const tinygltf::Node& nd = m_.nodes[size_t(node)];
      const std::string nodeWhere = ptr("nodes", size_t(node));
      if (size_t(nd.mesh) >= m_.meshes.size()) badData(file_, nodeWhere + "/mesh: mesh " + std::to_string(nd.mesh) + " does not exist [UNRESOLVED_REFERENCE]");
      if (nd.skin >= 0 && size_t(nd.skin) >= m_.skins.size()) badData(file_, nodeWhere + "/skin: skin " + std::to_string(nd.skin) + " does not exist [UNRESOLVED_REFERENCE]");
      const tinygltf::Mesh& mesh = m_.meshes[size_t(nd.mesh)];
      const std::string meshWhere = ptr("meshes", size_t(nd.mesh));
      for (size_t p = 0; p < mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& prim = mesh.primitives[p];
        const std::string where = meshWhere + "/primitives/" + std::to_string(p);
        if (prim.targets.size() != mesh.primitives[0].targets.size())
          badData(file_, where + "/targets: " + std::to_string(prim.targets.size()) + " morph targets, but primitive 0 has " +
                             std::to_string(mesh.primitives[0].targets.size()) + "; all primitives need the same number [MESH_PRIMITIVES_UNEQUAL_TARGETS_COUNT]");
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP && prim.mode != TINYGLTF_MODE_TRIANGLE_FAN &&
            prim.mode != -1) {
          c.warnings.push_back(where + ": points/lines primitive ignored");
          continue;
        }
        if (!hasPosition(prim)) {
          c.warnings.push_back(where + "/attributes: no POSITION, not drawn [MESH_PRIMITIVE_NO_POSITION]");
          continue;
        }
        Primitive out = buildPrimitive(c, nd, prim, where, node, true);
        out.name = (mesh.name.empty() ? "mesh" + std::to_string(nd.mesh) : mesh.name) + "/" + std::to_string(p);
        for (size_t t = 0; t < out.morphCount; ++t) {
          out.morphChannels.push_back(channelFor(c, targetName(size_t(nd.mesh), t)));
        }
        c.primitives.push_back(std::move(out));
      }
    }
  }

  // The index of a primitive's attribute accessor, -1 when it has none.
  static int attributeOf(const tinygltf::Primitive& prim, const std::string& name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  }

  // One primitive, every accessor it names checked; `drawn` false checks it only (its material's
  // texture is not decoded).
  Primitive buildPrimitive(Character& c, const tinygltf::Node& nd, const tinygltf::Primitive& prim, const std::string& where,
                           int node, bool drawn) {
    Primitive out;
    out.node = node >= 0 ? nodeToJoint_[size_t(node)] : -1;
    readVertices(out, prim, where + "/attributes");
    readTriangles(out, prim, where);
    if (out.normals.empty()) computeNormals(out);
    readSkinning(out, nd, prim, where + "/attributes", node);
    readMorphTargets(out, prim, where);
    if (drawn && prim.material >= 0 && size_t(prim.material) < m_.materials.size()) readMaterial(c, out, m_.materials[size_t(prim.material)]);
    return out;
  }

  // POSITION, and NORMAL, TEXCOORD_0 and COLOR_0 where present, each as many as the positions.
  void readVertices(Primitive& out, const tinygltf::Primitive& prim, const std::string& attrWhere) {
    auto attr = [&](const char* name) { return attributeOf(prim, name); };
    if (attr("POSITION") < 0) badData(file_, attrWhere + ": POSITION is required");
    const std::vector<float> pos = reader_.floats(attr("POSITION"), attrWhere + "/POSITION", 3);
    const size_t v = pos.size() / 3;
    if (v == 0) badData(file_, attrWhere + "/POSITION: no vertices");
    out.positions.resize(v);
    std::memcpy(out.positions.data(), pos.data(), pos.size() * sizeof(float));

    auto sameCount = [&](const std::vector<float>& data, int comps, const std::string& name) {
      if (data.size() != v * size_t(comps))
        badData(file_, attrWhere + "/" + name + ": " + std::to_string(data.size() / size_t(comps)) + " elements, expected " +
                           std::to_string(v) + " like POSITION [MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT]");
    };
    if (attr("NORMAL") >= 0) {
      const std::vector<float> n = reader_.floats(attr("NORMAL"), attrWhere + "/NORMAL", 3);
      sameCount(n, 3, "NORMAL");
      out.normals.resize(v);
      std::memcpy(out.normals.data(), n.data(), n.size() * sizeof(float));
    }
    if (attr("TEXCOORD_0") >= 0) {
      const std::vector<float> uv = reader_.floats(attr("TEXCOORD_0"), attrWhere + "/TEXCOORD_0", 2);
      sameCount(uv, 2, "TEXCOORD_0");
      out.uvs.resize(v);
      std::memcpy(out.uvs.data(), uv.data(), uv.size() * sizeof(float));
    }
    if (attr("COLOR_0") >= 0) {  // VEC3 or VEC4, float or normalized integers, linear
      const auto& a = m_.accessors[size_t(attr("COLOR_0"))];
      const int components = a.type == TINYGLTF_TYPE_VEC3 ? 3 : 4;
      const std::vector<float> col = reader_.floats(attr("COLOR_0"), attrWhere + "/COLOR_0", components);
      sameCount(col, components, "COLOR_0");
      out.colors.resize(v);
      for (size_t i = 0; i < v; ++i)
        out.colors[i] = glm::vec4(col[i * size_t(components)], col[i * size_t(components) + 1], col[i * size_t(components) + 2],
                                  components == 4 ? col[i * 4 + 3] : 1.0f);
    }
  }

  // The indices (or 0..n-1 without them), checked against the vertices and made a triangle list.
  void readTriangles(Primitive& out, const tinygltf::Primitive& prim, const std::string& where) {
    const size_t v = out.positions.size();
    std::vector<uint32_t> idx;
    if (prim.indices >= 0) {
      idx = reader_.uints(prim.indices, where + "/indices", 1);
    } else {
      idx.resize(v);
      std::iota(idx.begin(), idx.end(), 0u);
    }
    for (size_t i = 0; i < idx.size(); ++i)
      if (idx[i] >= v) badData(file_, where + "/indices: index " + std::to_string(idx[i]) + " at " + std::to_string(i) +
                                          " is past the vertex count " + std::to_string(v) + " [ACCESSOR_INDEX_OOB]");
    if (prim.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (size_t i = 2; i < idx.size(); ++i) {
        const bool odd = (i % 2) != 0;
        out.indices.insert(out.indices.end(), {idx[i - 2], idx[odd ? i : i - 1], idx[odd ? i - 1 : i]});
      }
    } else if (prim.mode == TINYGLTF_MODE_TRIANGLE_FAN) {
      for (size_t i = 2; i < idx.size(); ++i) out.indices.insert(out.indices.end(), {idx[0], idx[i - 1], idx[i]});
    } else {
      out.indices.assign(idx.begin(), idx.end() - static_cast<std::ptrdiff_t>(idx.size() % 3));
    }
    if (out.indices.empty()) badData(file_, where + ": no triangles");
  }

  // Skinning: up to two sets of four influences, reduced to the strongest four, remapped to the
  // skin's joints in parents-first order; a joint past the skin with zero weight, a joint listed
  // twice and weights that do not sum to 1 are repaired with a note.
  void readSkinning(Primitive& out, const tinygltf::Node& nd, const tinygltf::Primitive& prim, const std::string& attrWhere, int node) {
    auto attr = [&](const char* name) { return attributeOf(prim, name); };
    const size_t v = out.positions.size();
    int sets = 0;
    while (attr(("JOINTS_" + std::to_string(sets)).c_str()) >= 0) ++sets;
    int weightSets = 0;
    while (attr(("WEIGHTS_" + std::to_string(weightSets)).c_str()) >= 0) ++weightSets;
    if (sets != weightSets)
      badData(file_, attrWhere + ": " + std::to_string(sets) + " JOINTS_n attribute(s) but " + std::to_string(weightSets) +
                         " WEIGHTS_n; they must pair up [MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH]");
    if (nd.skin >= 0 && sets == 0) badData(file_, ptr("nodes", size_t(std::max(node, 0))) + ": node has a skin, but its mesh has no JOINTS_0/WEIGHTS_0 [NODE_SKIN_WITH_NON_SKINNED_MESH]");
    if (nd.skin >= 0) {
      Repairs& repairs = repairs_;
      repairs.nextPrimitive();
      out.skin = nd.skin;
      const std::vector<uint16_t>& remap = remap_[size_t(nd.skin)];
      std::vector<std::pair<float, uint32_t>> influences(v * size_t(sets) * 4);
      for (int s = 0; s < sets; ++s) {
        const std::string jn = "JOINTS_" + std::to_string(s), wn = "WEIGHTS_" + std::to_string(s);
        const std::vector<uint32_t> j = reader_.uints(attr(jn.c_str()), attrWhere + "/" + jn, 4);
        const std::vector<float> w = reader_.floats(attr(wn.c_str()), attrWhere + "/" + wn, 4);
        if (j.size() != v * 4 || w.size() != v * 4) badData(file_, attrWhere + "/" + jn + ": element count differs from POSITION [MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT]");
        for (size_t i = 0; i < v; ++i)
          for (size_t k = 0; k < 4; ++k) {
            const uint32_t joint = j[i * 4 + k];
            const float weight = w[i * 4 + k];
            if (weight > 0.0f && joint >= remap.size())
              badData(file_, attrWhere + "/" + jn + ": vertex " + std::to_string(i) + " uses joint " + std::to_string(joint) +
                                 " but the skin has " + std::to_string(remap.size()) + " [ACCESSOR_JOINTS_INDEX_OOB]");
            if (weight < 0.0f) badData(file_, attrWhere + "/" + wn + ": vertex " + std::to_string(i) + " has a negative weight [ACCESSOR_WEIGHTS_NEGATIVE]");
            if (joint >= remap.size() && repairs.first("ACCESSOR_JOINTS_INDEX_OOB"))
              repairs.note("ACCESSOR_JOINTS_INDEX_OOB", attrWhere + "/" + jn + ": joint indices past the skin's " + std::to_string(remap.size()) +
                                                            " joints with zero weight (first at vertex " + std::to_string(i) + "), ignored");
            influences[(i * size_t(sets) + size_t(s)) * 4 + k] = {weight, joint < remap.size() ? remap[joint] : 0u};
          }
      }
      out.joints.resize(v);
      out.weights.resize(v);
      for (size_t i = 0; i < v; ++i) {
        auto first = influences.begin() + static_cast<std::ptrdiff_t>(i * size_t(sets) * 4);
        auto last = first + sets * 4;
        // Published files carry these two; skinning adds a repeated joint's weights and the four
        // kept are renormalised, so they are repaired with a note rather than refused.
        float total = 0.0f;
        for (auto a = first; a != last; ++a) {
          total += a->first;
          for (auto b = first; b != a; ++b)
            if (a->first > 0.0f && b->first > 0.0f && a->second == b->second && repairs.first("ACCESSOR_JOINTS_INDEX_DUPLICATE"))
              repairs.note("ACCESSOR_JOINTS_INDEX_DUPLICATE",
                           attrWhere + ": a joint listed twice for one vertex (first at vertex " + std::to_string(i) + "), its weights added");
        }
        if (std::abs(total - 1.0f) > 2e-3f && repairs.first("ACCESSOR_WEIGHTS_NON_NORMALIZED"))
          repairs.note("ACCESSOR_WEIGHTS_NON_NORMALIZED", attrWhere + ": weights that do not sum to 1 (first at vertex " + std::to_string(i) + ", " +
                                                              std::to_string(total) + "), renormalised");
        std::partial_sort(first, first + 4, last, [](const auto& a, const auto& b) { return a.first > b.first; });
        float sum = 0.0f;
        for (int k = 0; k < 4; ++k) sum += first[k].first;
        for (int k = 0; k < 4; ++k) {
          out.joints[i][k] = static_cast<uint16_t>(first[k].second);
          out.weights[i][k] = sum > 0.0f ? first[k].first / sum : (k == 0 ? 1.0f : 0.0f);
        }
      }
    }
  }

  // Morph targets: POSITION and NORMAL deltas, kept for the vertices some target moves (Primitive::
  // morphVertices). Two passes over the targets, one buffer each: which vertices move, then theirs.
  void readMorphTargets(Primitive& out, const tinygltf::Primitive& prim, const std::string& where) {
    const size_t v = out.positions.size();
    out.morphCount = static_cast<uint32_t>(prim.targets.size());
    auto eachDelta = [&](auto&& use) {
      for (size_t t = 0; t < prim.targets.size(); ++t) {
        const std::string tw = where + "/targets/" + std::to_string(t);
        for (const auto& [name, accessor] : prim.targets[t]) {
          if (name != "POSITION" && name != "NORMAL") continue;
          const std::vector<float> d = reader_.floats(accessor, tw + "/" + name, 3);
          if (d.size() != v * 3)
            badData(file_, tw + "/" + name + ": " + std::to_string(d.size() / 3) + " elements, expected " + std::to_string(v) +
                               " like the base POSITION [MESH_PRIMITIVE_MORPH_TARGET_INVALID_ATTRIBUTE_COUNT]");
          use(t, name == "NORMAL", d.data());
        }
      }
    };
    std::vector<uint8_t> moved(v, 0);
    bool anyNormals = false;
    eachDelta([&](size_t, bool normal, const float* d) {
      anyNormals = anyNormals || normal;
      for (size_t i = 0; i < v; ++i) moved[i] |= d[3 * i] != 0.0f || d[3 * i + 1] != 0.0f || d[3 * i + 2] != 0.0f;
    });
    for (uint32_t i = 0; i < v; ++i)
      if (moved[i]) out.morphVertices.push_back(i);
    const size_t rows = out.morphVertices.size();
    out.morphPositions.assign(rows * out.morphCount, glm::vec3(0.0f));
    if (anyNormals) out.morphNormals.assign(rows * out.morphCount, glm::vec3(0.0f));
    eachDelta([&](size_t t, bool normal, const float* d) {
      glm::vec3* dst = (normal ? out.morphNormals.data() : out.morphPositions.data()) + t * rows;
      for (size_t r = 0; r < rows; ++r) dst[r] = glm::vec3(d[3 * out.morphVertices[r]], d[3 * out.morphVertices[r] + 1], d[3 * out.morphVertices[r] + 2]);
    });
  }

  // The material: base colour factor and texture, roughness, alpha, unlit, sides, texture transform.
  void readMaterial(Character& c, Primitive& out, const tinygltf::Material& mat) {
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4) out.baseColor = glm::vec4(f[0], f[1], f[2], f[3]);
    out.roughness = static_cast<float>(mat.pbrMetallicRoughness.roughnessFactor);
    out.texture = textureFor(c, mat.pbrMetallicRoughness.baseColorTexture.index);
    if (out.texture >= 0 && out.uvs.empty()) out.texture = -1;
    out.alphaMode = mat.alphaMode == "MASK" ? render::AlphaMode::Mask : mat.alphaMode == "BLEND" ? render::AlphaMode::Blend : render::AlphaMode::Opaque;
    out.alphaCutoff = static_cast<float>(mat.alphaCutoff);
    out.unlit = mat.extensions.count("KHR_materials_unlit") > 0;
    out.doubleSided = mat.doubleSided;
    out.uvTransform = textureTransform(mat.pbrMetallicRoughness.baseColorTexture.extensions);
  }

  static void computeNormals(Primitive& p) {
    p.normals.assign(p.positions.size(), glm::vec3(0.0f));
    for (size_t i = 0; i + 2 < p.indices.size(); i += 3) {
      const glm::vec3 a = p.positions[p.indices[i]], b = p.positions[p.indices[i + 1]], cc = p.positions[p.indices[i + 2]];
      const glm::vec3 n = glm::cross(b - a, cc - a);  // area-weighted
      for (int k = 0; k < 3; ++k) p.normals[p.indices[i + size_t(k)]] += n;
    }
    for (glm::vec3& n : p.normals) n = glm::length(n) > 0.0f ? glm::normalize(n) : glm::vec3(0, 1, 0);
  }

  // VRM 0.x: extensions.VRM.humanoid.humanBones = [{bone, node}]; 1.0: extensions.VRMC_vrm.humanoid.
  // humanBones = {bone: {node}}. Bad entries are skipped with a warning: the names still work.
  void readVrmHumanoid(Character& c) const {
    auto add = [&](const std::string& bone, const tinygltf::Value& node) {
      if (!node.IsInt() || node.Get<int>() < 0 || size_t(node.Get<int>()) >= m_.nodes.size()) {
        c.warnings.push_back("VRM humanoid bone " + bone + ": invalid node, ignored");
        return;
      }
      c.declaredHumanoid.emplace_back(bone, nodeToJoint_[size_t(node.Get<int>())]);
    };
    if (auto it = m_.extensions.find("VRM"); it != m_.extensions.end() && it->second.Has("humanoid")) {
      const tinygltf::Value& bones = it->second.Get("humanoid").Get("humanBones");
      for (size_t i = 0; bones.IsArray() && i < bones.ArrayLen(); ++i) {
        const tinygltf::Value& b = bones.Get(static_cast<int>(i));
        if (b.Has("bone") && b.Get("bone").IsString()) add(b.Get("bone").Get<std::string>(), b.Get("node"));
      }
    }
    if (auto it = m_.extensions.find("VRMC_vrm"); it != m_.extensions.end() && it->second.Has("humanoid")) {
      const tinygltf::Value& bones = it->second.Get("humanoid").Get("humanBones");
      if (bones.IsObject())
        for (const std::string& key : bones.Keys()) add(key, bones.Get(key).Get("node"));
    }
  }

  // VRM expressions, bound to morph channels. 0.x: extensions.VRM.blendShapeMaster.blendShapeGroups
  // [{presetName, binds: [{mesh, index, weight 0..100}]}]; 1.0: extensions.VRMC_vrm.expressions.preset
  // .<name>.morphTargetBinds [{node, index, weight 0..1}]. Binds to meshes no node draws, or to
  // targets that do not exist, are skipped with a warning.
  void readVrmExpressions(Character& c) const {
    auto bind = [&](anim::Expression& e, size_t mesh, const tinygltf::Value& index, double weight, const std::string& where) {
      if (!index.IsInt() || index.Get<int>() < 0 || m_.meshes[mesh].primitives.empty() ||
          size_t(index.Get<int>()) >= m_.meshes[mesh].primitives[0].targets.size()) {
        c.warnings.push_back(where + ": no such morph target, ignored");
        return;
      }
      const std::string name = targetName(mesh, size_t(index.Get<int>()));
      const auto it = std::find(c.morphChannels.begin(), c.morphChannels.end(), name);
      if (it == c.morphChannels.end()) {
        c.warnings.push_back(where + ": the mesh is not drawn, ignored");
        return;
      }
      e.binds.push_back({int32_t(it - c.morphChannels.begin()), float(std::clamp(weight, 0.0, 1.0))});
    };
    auto number = [](const tinygltf::Value& v, double fallback) { return v.IsNumber() ? v.GetNumberAsDouble() : fallback; };
    if (auto it = m_.extensions.find("VRM"); it != m_.extensions.end() && it->second.Has("blendShapeMaster")) {
      const tinygltf::Value& groups = it->second.Get("blendShapeMaster").Get("blendShapeGroups");
      for (size_t g = 0; groups.IsArray() && g < groups.ArrayLen(); ++g) {
        const tinygltf::Value& group = groups.Get(int(g));
        anim::Expression e;
        const tinygltf::Value& preset = group.Get("presetName");
        e.name = preset.IsString() && preset.Get<std::string>() != "unknown" ? preset.Get<std::string>()
                 : group.Get("name").IsString()                                  ? group.Get("name").Get<std::string>()
                                                                                 : "";
        const tinygltf::Value& binds = group.Get("binds");
        for (size_t b = 0; binds.IsArray() && b < binds.ArrayLen(); ++b) {
          const tinygltf::Value& bd = binds.Get(int(b));
          const std::string where = "/extensions/VRM/blendShapeMaster/blendShapeGroups/" + std::to_string(g) + "/binds/" + std::to_string(b);
          const tinygltf::Value& mesh = bd.Get("mesh");
          if (!mesh.IsInt() || mesh.Get<int>() < 0 || size_t(mesh.Get<int>()) >= m_.meshes.size()) {
            c.warnings.push_back(where + ": no such mesh, ignored");
            continue;
          }
          bind(e, size_t(mesh.Get<int>()), bd.Get("index"), number(bd.Get("weight"), 100.0) / 100.0, where);
        }
        if (!e.name.empty()) c.expressions.push_back(std::move(e));
      }
    }
    // lookAt range maps: 1.0 VRMC_vrm.lookAt.rangeMap{HorizontalOuter, VerticalUp, VerticalDown}
    // .inputMaxValue; 0.x VRM.firstPerson.lookAt{HorizontalOuter, VerticalUp, VerticalDown}.xRange.
    auto range = [&](const tinygltf::Value& map, const char* key, size_t slot) {
      if (map.IsObject() && map.Get(key).IsNumber() && map.Get(key).GetNumberAsDouble() > 0.0) c.lookRangeDegrees[slot] = float(map.Get(key).GetNumberAsDouble());
    };
    struct RangeSource {
      const char *extension, *parent, *up, *down, *side, *field;
    };
    for (const RangeSource& src : {RangeSource{"VRMC_vrm", "lookAt", "rangeMapVerticalUp", "rangeMapVerticalDown", "rangeMapHorizontalOuter", "inputMaxValue"},
                                   RangeSource{"VRM", "firstPerson", "lookAtVerticalUp", "lookAtVerticalDown", "lookAtHorizontalOuter", "xRange"}}) {
      const auto it = m_.extensions.find(src.extension);
      if (it == m_.extensions.end() || !it->second.Has(src.parent)) continue;
      const tinygltf::Value& look = it->second.Get(src.parent);
      range(look.Get(src.up), src.field, 0);
      range(look.Get(src.down), src.field, 1);
      range(look.Get(src.side), src.field, 2);  // outer range for both sides: the eyes turn alike
      range(look.Get(src.side), src.field, 3);
    }
    if (auto it = m_.extensions.find("VRMC_vrm"); it != m_.extensions.end() && it->second.Has("expressions")) {
      for (const char* kind : {"preset", "custom"}) {
        const tinygltf::Value& set = it->second.Get("expressions").Get(kind);
        if (!set.IsObject()) continue;
        for (const std::string& key : set.Keys()) {
          anim::Expression e;
          e.name = key;
          const tinygltf::Value& binds = set.Get(key).Get("morphTargetBinds");
          for (size_t b = 0; binds.IsArray() && b < binds.ArrayLen(); ++b) {
            const tinygltf::Value& bd = binds.Get(int(b));
            const std::string where = "/extensions/VRMC_vrm/expressions/" + std::string(kind) + "/" + key + "/morphTargetBinds/" + std::to_string(b);
            const tinygltf::Value& node = bd.Get("node");
            if (!node.IsInt() || node.Get<int>() < 0 || size_t(node.Get<int>()) >= m_.nodes.size() || m_.nodes[size_t(node.Get<int>())].mesh < 0 ||
                size_t(m_.nodes[size_t(node.Get<int>())].mesh) >= m_.meshes.size()) {
              c.warnings.push_back(where + ": no mesh node, ignored");
              continue;
            }
            bind(e, size_t(m_.nodes[size_t(node.Get<int>())].mesh), bd.Get("index"), number(bd.Get("weight"), 1.0), where);
          }
          c.expressions.push_back(std::move(e));
        }
      }
    }
  }

  // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, as the extension defines it.
  static glm::mat3 textureTransform(const tinygltf::ExtensionMap& extensions) {
    const auto it = extensions.find("KHR_texture_transform");
    if (it == extensions.end() || !it->second.IsObject()) return glm::mat3(1.0f);
    auto pair = [&](const char* key, glm::vec2 fallback) {
      const tinygltf::Value& v = it->second.Get(key);
      if (!v.IsArray() || v.ArrayLen() != 2 || !v.Get(0).IsNumber() || !v.Get(1).IsNumber()) return fallback;
      return glm::vec2(float(v.Get(0).GetNumberAsDouble()), float(v.Get(1).GetNumberAsDouble()));
    };
    const glm::vec2 offset = pair("offset", glm::vec2(0.0f)), scale = pair("scale", glm::vec2(1.0f));
    const tinygltf::Value& r = it->second.Get("rotation");
    const float rotation = r.IsNumber() ? float(r.GetNumberAsDouble()) : 0.0f;
    const float cs = std::cos(rotation), sn = std::sin(rotation);
    // Column-major: columns are the images of u, v and the offset.
    return glm::mat3(glm::vec3(cs * scale.x, -sn * scale.x, 0.0f), glm::vec3(sn * scale.y, cs * scale.y, 0.0f), glm::vec3(offset, 1.0f));
  }

  void readMaterials(Character& c) const {
    for (size_t i = 0; i < m_.materials.size(); ++i) {
      const tinygltf::Material& mat = m_.materials[i];
      MaterialInfo info;
      info.name = mat.name.empty() ? "material " + std::to_string(i) : mat.name;
      info.alphaMode = mat.alphaMode.empty() ? "OPAQUE" : mat.alphaMode;
      info.doubleSided = mat.doubleSided;
      info.textured = mat.pbrMetallicRoughness.baseColorTexture.index >= 0;
      for (const auto& [ext, value] : mat.extensions) info.extensions.push_back(ext);
      for (const auto& [ext, value] : mat.pbrMetallicRoughness.baseColorTexture.extensions) info.extensions.push_back(ext);
      c.materials.push_back(std::move(info));
    }
  }

  void checkAnimations() const {
    for (size_t a = 0; a < m_.animations.size(); ++a) {
      const tinygltf::Animation& anim = m_.animations[a];
      for (size_t ch = 0; ch < anim.channels.size(); ++ch) {
        const tinygltf::AnimationChannel& channel = anim.channels[ch];
        const std::string where = ptr("animations", a) + "/channels/" + std::to_string(ch);
        if (channel.sampler < 0 || size_t(channel.sampler) >= anim.samplers.size())
          badData(file_, where + "/sampler: sampler " + std::to_string(channel.sampler) + " does not exist [UNRESOLVED_REFERENCE]");
        if (channel.target_node < 0) continue;  // channels may target extensions only
        if (size_t(channel.target_node) >= m_.nodes.size())
          badData(file_, where + "/target/node: node " + std::to_string(channel.target_node) + " does not exist [UNRESOLVED_REFERENCE]");
        if (channel.target_path == "weights") {
          const tinygltf::Node& nd = m_.nodes[size_t(channel.target_node)];
          const bool morphs = nd.mesh >= 0 && size_t(nd.mesh) < m_.meshes.size() && !m_.meshes[size_t(nd.mesh)].primitives.empty() &&
                              !m_.meshes[size_t(nd.mesh)].primitives[0].targets.empty();
          if (!morphs) badData(file_, where + "/target: targets weights, but node " + std::to_string(channel.target_node) + " has no morph targets [ANIMATION_CHANNEL_TARGET_NODE_WEIGHTS_NO_MORPHS]");
        }
      }
    }
  }

  static void computeBounds(Character& c) {
    const PosedBounds b = posedBounds(c, c.skeleton.rest);
    c.boundsMin = b.min;
    c.boundsMax = b.max;
  }

  const tinygltf::Model& m_;
  const std::string& file_;
  AccessorReader reader_;
  Repairs repairs_;
  std::vector<int32_t> nodeToJoint_;
  std::vector<std::vector<uint16_t>> remap_;
  std::map<int, int32_t> textureCache_;
};

std::string percentDecoded(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// External buffer and image URIs stay inside the asset root (the character's folder unless a job
// names a shared texture tree): a file from outside must not read "../../etc/passwd" or whatever a
// URI names. Data URIs are fine; other schemes and absolute paths are refused.
void checkUris(const nlohmann::json& doc, const std::string& file, const std::string& baseDir, const std::filesystem::path& assetRoot) {
  static const std::regex scheme("^[A-Za-z][A-Za-z0-9+.-]*:");
  for (const char* kind : {"buffers", "images"}) {
    const auto list = doc.find(kind);
    if (list == doc.end() || !list->is_array()) continue;
    for (size_t i = 0; i < list->size(); ++i) {
      const nlohmann::json& item = (*list)[i];
      if (!item.is_object() || !item.contains("uri")) continue;
      const std::string where = std::string("/") + kind + "/" + std::to_string(i) + "/uri";
      if (!item["uri"].is_string()) badData(file, where + ": expected a string");
      const std::string uri = item["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      if (std::regex_search(uri, scheme)) badData(file, where + ": \"" + uri.substr(0, 80) + "\" is not a relative path (only data: URIs and files beside the character are read)");
      const std::filesystem::path relative(percentDecoded(uri));
      if (relative.is_absolute() || uri.rfind("\\", 0) == 0) badData(file, where + ": \"" + uri.substr(0, 80) + "\" is an absolute path; expected one relative to the character");
      if (baseDir.empty()) badData(file, where + ": \"" + uri.substr(0, 80) + "\" names a file, but the character was given from memory");
      std::error_code ec;
      const std::filesystem::path root = std::filesystem::weakly_canonical(assetRoot.empty() ? std::filesystem::path(baseDir) : assetRoot, ec);
      const std::filesystem::path target = std::filesystem::weakly_canonical(std::filesystem::path(baseDir) / relative, ec);
      const auto [r, t] = std::mismatch(root.begin(), root.end(), target.begin(), target.end());
      if (r != root.end())
        badData(file, where + ": \"" + uri.substr(0, 80) + "\" leads outside " + root.string() +
                          (assetRoot.empty() ? " (give --asset-root DIR, or assetRoot in the job, for a shared texture tree)" : " (the asset root)"));
      // A FIFO or device there would block tinygltf's read or never end; a missing file is tinygltf's to name.
      if (std::filesystem::exists(target, ec) && !std::filesystem::is_regular_file(target, ec))
        badData(file, where + ": \"" + uri.substr(0, 80) + "\" is not a regular file");
    }
  }
}

// glTF JSON may declare a buffer without a uri that nothing reads (the validator passes it);
// tinygltf refuses any. Such buffers get their bytes as zeros in a data URI, and the document is
// given back rewritten; nullopt when there is nothing to fill (a buffer a view reads stays as it
// is, for tinygltf to name).
std::optional<std::string> withUnusedBuffersFilled(nlohmann::json doc, const std::string& file) {
  const auto buffers = doc.find("buffers");
  if (buffers == doc.end() || !buffers->is_array()) return std::nullopt;
  std::vector<uint8_t> read(buffers->size(), 0);
  if (const auto views = doc.find("bufferViews"); views != doc.end() && views->is_array())
    for (const auto& v : *views)
      if (v.is_object() && v.contains("buffer") && v["buffer"].is_number_unsigned() && v["buffer"].get<size_t>() < read.size()) read[v["buffer"].get<size_t>()] = 1;
  bool filled = false;
  for (size_t i = 0; i < buffers->size(); ++i) {
    nlohmann::json& b = (*buffers)[i];
    if (!b.is_object() || b.contains("uri") || read[i]) continue;
    const uint64_t length = b.contains("byteLength") && b["byteLength"].is_number_unsigned() ? b["byteLength"].get<uint64_t>() : 0;
    if (length == 0 || length > (16u << 20))
      badData(file, ptr("buffers", i) + "/byteLength: " + std::to_string(length) + " for a buffer without data, expected 1..16 MiB [VALUE_NOT_IN_RANGE]");
    std::string zeros(size_t(length / 3) * 4, 'A');  // base64 of zero bytes
    zeros += length % 3 == 1 ? "AA==" : length % 3 == 2 ? "AAA=" : "";
    b["uri"] = "data:application/octet-stream;base64," + zeros;
    filled = true;
  }
  if (!filled) return std::nullopt;
  return doc.dump();
}

// Whether the file reads anything beside it: a buffer or an image by URI, other than data: URIs.
bool namesExternalFiles(const nlohmann::json& doc) {
  for (const char* list : {"buffers", "images"}) {
    const auto it = doc.find(list);
    if (it == doc.end() || !it->is_array()) continue;
    for (const auto& item : *it)
      if (item.is_object() && item.contains("uri") && item["uri"].is_string() && item["uri"].get<std::string>().rfind("data:", 0) != 0)
        return true;
  }
  return false;
}

Character load(std::span<const uint8_t> bytes, const std::string& name, const std::string& baseDir, bool binary,
               const std::filesystem::path& assetRoot = {}, bool* external = nullptr) {
  if (bytes.empty())
    badData(name, std::string("byte 0: the file is empty, expected glTF JSON or a GLB container") + (binary ? " [GLB_UNEXPECTED_END_OF_HEADER]" : " [INVALID_JSON]"));
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keepEncoded, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok;
  nlohmann::json doc;
  std::vector<std::string> containerWarnings;
  if (binary || looksLikeGlb(bytes)) {
    const GlbChunks chunks = checkGlb(bytes, name);
    doc = checkJson(chunks.json, name);
    // Buffer 0 without a uri is the BIN chunk's (glTF 2.0, 4.4.3.3).
    if (const auto buffers = doc.find("buffers"); chunks.bin.empty() && buffers != doc.end() && buffers->is_array() && !buffers->empty() &&
                                                  (*buffers)[0].is_object() && !(*buffers)[0].contains("uri"))
      badData(name, "/buffers/0: the GLB has no BIN chunk to hold this buffer [BUFFER_MISSING_GLB_DATA]");
    checkUris(doc, name, baseDir, assetRoot);
    const std::vector<uint8_t> plain = decompressMeshopt(chunks, doc, name);
    const std::span<const uint8_t> glb = plain.empty() ? chunks.glb : std::span<const uint8_t>(plain);
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), static_cast<unsigned>(glb.size()), baseDir);
    containerWarnings = chunks.warnings;
  } else {
    doc = checkJson(bytes, name);
    checkUris(doc, name, baseDir, assetRoot);
    if (const std::optional<std::string> filled = withUnusedBuffersFilled(doc, name)) {
      ok = loader.LoadASCIIFromString(&model, &err, &warn, filled->data(), static_cast<unsigned>(filled->size()), baseDir);
    } else {
      ok = loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(bytes.data()), static_cast<unsigned>(bytes.size()), baseDir);
    }
  }
  if (!ok) badData(name, firstLine(err.empty() ? "tinygltf could not load the file" : err));
  if (external) *external = namesExternalFiles(doc);
  Character c = Importer(model, name).run();
  c.warnings.insert(c.warnings.begin(), containerWarnings.begin(), containerWarnings.end());
  // From the file as written: the meshopt step removes its own extension before tinygltf reads it.
  for (const auto& [key, list] : {std::pair{"extensionsUsed", &c.extensionsUsed}, std::pair{"extensionsRequired", &c.extensionsRequired}})
    if (auto it = doc.find(key); it != doc.end() && it->is_array())
      for (const auto& e : *it)
        if (e.is_string()) list->push_back(e.get<std::string>());
  return c;
}

}  // namespace

anim::HumanoidRig humanoidRig(const Character& c, const std::vector<std::pair<std::string, std::string>>& overrides) {
  anim::HumanoidRig rig = anim::resolveHumanoid(c.skeleton, c.isSkinJoint);
  anim::Bone bone;
  for (const auto& [name, joint] : c.declaredHumanoid)
    if (anim::boneFromName(name, bone)) rig[bone] = joint;
  for (const auto& [role, jointName] : overrides) {
    if (!anim::boneFromName(role, bone)) badData(c.source, "bone map: " + role + ": not a humanoid role (hips, spine, chest, neck, head, jaw, leftEye, leftUpperArm, ...)");
    const int32_t j = c.skeleton.find(jointName);
    if (j < 0) badData(c.source, "bone map: " + role + ": no joint named '" + jointName + "'");
    rig[bone] = j;
  }
  return rig;
}

Character importCharacter(const std::filesystem::path& path, const std::filesystem::path& assetRoot, bool useCache) {
  const std::string name = path.string();
  requireRegularFile(path, "character file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(Exit::NoInput, name + ": cannot open for reading");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(Exit::IoErr, name + ": read error");
  std::string base = path.parent_path().string();
  std::string ext = path.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const bool binary = ext == ".glb" || ext == ".vrm";
  // Imported before by this build from these very bytes (character_cache.h): the same character.
  if (binary && useCache)
    if (std::optional<Character> cached = cachedCharacter(bytes)) {
      cached->source = name;
      return std::move(*cached);
    }
  bool external = true;
  Character c = load(bytes, name, base.empty() ? "." : base, binary, assetRoot, &external);
  if (binary && useCache && !external) cacheCharacter(bytes, c);
  return c;
}

Character importCharacterFromMemory(std::span<const uint8_t> bytes, const std::string& name, bool binary) {
  return load(bytes, name, "", binary);
}

}  // namespace prosody::jobs
