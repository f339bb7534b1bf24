// A character uploaded to a renderer, and the per-frame step from pose to draws: model matrices,
// one joint-matrix palette per skin, morph weights per mesh from the character's channels.
#pragma once

#include <span>
#include <vector>

#include "animation/base_pose.h"
#include "animation/skeleton.h"
#include "jobs/characters/character.h"
#include "renderer/renderer.h"

namespace prosody::jobs {

enum class CameraPreset { Closeup, Medium, Full };

// Which way the character faces, as a turn about the vertical (model space): from its left/right
// pairs (upper arms, shoulders, upper legs, eyes), forward = left x up. glTF says +Z, but VRM 0.x
// faces -Z and exporters vary. Identity when the rig has no pair. `rig`: the roles to use (with any
// bone-map overrides); by default the character's own.
glm::quat characterFacing(const Character& character);
glm::quat characterFacing(const Character& character, const anim::HumanoidRig& rig);

// Per joint: the rest model-space centroid of the skinned vertices it deforms most; NaN for joints
// that deform none. Stands in for a missing hand joint when the base pose aims a forearm.
std::vector<glm::vec3> jointCentroids(const Character& character);
// The pose the performance starts from (animation/base_pose.h), for these roles.
anim::BasePose basePoseFor(const Character& character, const anim::HumanoidRig& rig, const anim::BasePoseSpec& spec);

// Camera framing the character's rest pose: close-up (head and shoulders), medium (waist up) or full
// body, for an image of the given aspect ratio (width / height). Sizes come from the bounds and the
// head joint, so a 20 cm toy and a 2 m figure fill the frame alike; the camera looks at the
// character's front (characterFacing), turned `azimuthDegrees` about it (positive: towards its left).
render::Camera frameCamera(const Character& character, CameraPreset preset, float aspect, float azimuthDegrees = 0.0f);
// The world-space box of the skinned vertices in a pose (one transform per joint); zero without any.
struct PosedBounds {
  glm::vec3 min{0.0f}, max{0.0f};
};
PosedBounds posedBounds(const Character& character, std::span<const anim::Transform> local);

// Floor and contact shadow under the character: sized from the rest pose's bounds, or from the
// pose it performs in (a T-posed rig's arms hang in its base pose, and so does its shadow).
render::Stage stageFor(const Character& character);
render::Stage stageFor(const Character& character, std::span<const anim::Transform> pose);

class CharacterInstance {
 public:
  CharacterInstance(const Character& character, render::Renderer& renderer);

  // local: one transform per skeleton joint. weights: one per Character::morphChannels entry.
  // The returned draws stay valid until the next call.
  std::span<const render::Draw> pose(std::span<const anim::Transform> local, std::span<const float> weights);

  // Where the character stands in the world (jobs/characters/staging.h): every palette is this
  // times the model's. Identity (the default) leaves the character where its file put it.
  void setPlacement(const glm::mat4& modelToWorld);

  // Per primitive, the triangles to draw from now on (HiddenTriangles::visibleIndices); empty:
  // every triangle, as imported.
  void showTriangles(const std::vector<std::vector<uint32_t>>& perPrimitive);

 private:
  const Character* character_;
  render::Renderer* renderer_;
  std::vector<render::MeshId> meshes_;
  std::vector<glm::mat4> model_;
  std::vector<std::vector<glm::mat4>> palettes_;  // per skin, plus one rigid palette per primitive
  std::vector<std::vector<float>> weights_;       // per primitive
  std::vector<render::Draw> draws_;
  glm::mat4 placement_{1.0f};
  bool placed_ = false;
};

}  // namespace prosody::jobs
