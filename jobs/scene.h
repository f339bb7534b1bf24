// A character uploaded to a renderer, and the per-frame step from pose to draws: model matrices,
// one joint-matrix palette per skin, morph weights per mesh from the character's channels.
#pragma once

#include <span>
#include <vector>

#include "animation/skeleton.h"
#include "jobs/character.h"
#include "renderer/renderer.h"

namespace prosody::jobs {

enum class CameraPreset { Closeup, Medium, Full };

// Camera framing the character's rest pose: close-up (head and shoulders), medium (waist up) or full
// body, for an image of the given aspect ratio (width / height). Looks at the character's front (+Z).
render::Camera frameCamera(const Character& character, CameraPreset preset, float aspect);
// Floor and contact shadow under the character.
render::Stage stageFor(const Character& character);

class CharacterInstance {
 public:
  CharacterInstance(const Character& character, render::Renderer& renderer);

  // local: one transform per skeleton joint. weights: one per Character::morphChannels entry.
  // The returned draws stay valid until the next call.
  std::span<const render::Draw> pose(std::span<const anim::Transform> local, std::span<const float> weights);

 private:
  const Character* character_;
  std::vector<render::MeshId> meshes_;
  std::vector<glm::mat4> model_;
  std::vector<std::vector<glm::mat4>> palettes_;  // per skin, plus one rigid palette per primitive
  std::vector<std::vector<float>> weights_;       // per primitive
  std::vector<render::Draw> draws_;
};

}  // namespace prosody::jobs
