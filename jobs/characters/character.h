// A character as Prosody uses it: a skeleton for animation, meshes for the renderer, both in plain
// data, split out of one glTF asset once (Filament's gltfio idea). Built-in and user characters
// both arrive here through importCharacter().
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "animation/face_map.h"
#include "animation/rig.h"
#include "animation/skeleton.h"
#include "renderer/renderer.h"

namespace prosody::jobs {

struct Primitive {
  std::string name;          // "<mesh name>/<primitive index>", for messages
  int32_t node = -1;         // skeleton index of the mesh node
  int32_t skin = -1;         // index into Character::skins, or -1: rigid, follows the node
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
  std::vector<glm::vec2> uvs;        // empty when the primitive has no TEXCOORD_0
  std::vector<glm::u16vec4> joints;  // indices into the skin's palette; empty when rigid
  std::vector<glm::vec4> weights;
  std::vector<uint32_t> indices;     // triangle list
  uint32_t morphCount = 0;
  // Morph deltas, sparse by vertex: the vertices some target moves (ascending), and per target a
  // delta for each of them (morphCount * morphVertices.size(), target-major). A face's targets move
  // its head, a few thousand vertices of a body mesh ten times that; the rest would be zeros.
  std::vector<uint32_t> morphVertices;
  std::vector<glm::vec3> morphPositions;
  std::vector<glm::vec3> morphNormals;    // same size or empty
  std::vector<int32_t> morphChannels;     // per target: index into Character::morphChannels
  std::vector<glm::vec4> colors;     // COLOR_0, linear; empty when the primitive has none
  glm::vec4 baseColor{1.0f};
  float roughness = 0.6f;
  int32_t texture = -1;  // index into Character::textures
  render::AlphaMode alphaMode = render::AlphaMode::Opaque;
  float alphaCutoff = 0.5f;
  bool unlit = false;                 // KHR_materials_unlit
  bool doubleSided = false;           // glTF material.doubleSided: otherwise back faces are culled
  glm::mat3 uvTransform{1.0f};        // KHR_texture_transform of the base colour texture
};

// A material as the file declares it, for `prosody inspect`.
struct MaterialInfo {
  std::string name;
  std::string alphaMode = "OPAQUE";  // OPAQUE, MASK, BLEND
  bool doubleSided = false;
  bool textured = false;
  std::vector<std::string> extensions;  // e.g. KHR_materials_unlit, KHR_texture_transform (on its textures)
};

struct Character {
  std::string source;  // file name, for messages
  anim::Skeleton skeleton;
  std::vector<uint8_t> isSkinJoint;  // per skeleton joint: 1 if some skin deforms with it
  std::vector<int32_t> jointNode;    // per skeleton joint: its node index in the glTF file
  std::vector<anim::SkinBinding> skins;
  std::vector<Primitive> primitives;
  std::vector<render::TextureData> textures;
  std::vector<std::string> morphChannels;  // unique target names over all meshes
  glm::vec3 boundsMin{0.0f}, boundsMax{0.0f};  // world-space box of the rest pose (m)
  std::vector<std::string> warnings;       // things ignored, e.g. animations, point primitives
  // Humanoid roles the file declares (VRM 0.x "VRM" or 1.0 "VRMC_vrm" humanoid), by VRM bone name.
  std::vector<std::pair<std::string, int32_t>> declaredHumanoid;
  // Expressions the file declares (VRM 1.0 "VRMC_vrm" expressions, 0.x blend-shape groups), by preset
  // name, bound to morph channels: lip sync and blinks use them before any name match.
  std::vector<anim::Expression> expressions;
  std::vector<MaterialInfo> materials;
  // VRM lookAt range maps: degrees at which the look expressions are full (up, down, left, right).
  std::array<float, 4> lookRangeDegrees{90.0f, 90.0f, 90.0f, 90.0f};
  std::vector<std::string> extensionsUsed, extensionsRequired;  // as the file lists them
};

// The character's humanoid roles: matched by joint name, then the file's own VRM humanoid map, then
// `overrides` (role name -> joint name, from a job or --bone-map) on top. Throws Error(DataErr) for
// an override naming an unknown role or joint.
anim::HumanoidRig humanoidRig(const Character& character,
                              const std::vector<std::pair<std::string, std::string>>& overrides = {});

// What a file without one triangle in its scene is told, by `prosody render` (which refuses it) and
// by `prosody inspect` (which describes it): the file may be valid glTF, just not a character.
inline constexpr const char* kNothingToDraw = "nothing to draw: the scene has no mesh with triangles (expected a character)";

// Loads .glb / .gltf / .vrm. Throws Error: NoInput when the file cannot be read, DataErr naming the
// file, the JSON pointer or byte offset, what was expected and the Khronos validator's code for it
// ("[SKIN_NO_COMMON_ROOT]") when it is malformed, or the extension Prosody does not support. What
// published files carry and Prosody repairs (non-normalised weights, a joint listed twice) is
// named with its code in Character::warnings.
// External buffer and image URIs must lead inside `assetRoot` (default: the file's own folder);
// absolute paths and schemes other than data: are refused with the URI named.
// useCache: read and keep the import in the character cache (character_cache.h), for a bake, where
// the import is on the way to the first frame; `prosody render` starts its device meanwhile.
Character importCharacter(const std::filesystem::path& path, const std::filesystem::path& assetRoot = {}, bool useCache = false);
// From memory: a GLB (binary) or glTF JSON with embedded (data URI) buffers.
Character importCharacterFromMemory(std::span<const uint8_t> bytes, const std::string& name, bool binary = true);

}  // namespace prosody::jobs
