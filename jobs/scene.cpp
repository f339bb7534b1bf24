#include "jobs/scene.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "animation/rig.h"

namespace prosody::jobs {

render::Camera frameCamera(const Character& c, CameraPreset preset, float aspect) {
  const glm::vec3 lo = c.boundsMin, hi = c.boundsMax;
  const float height = std::max(hi.y - lo.y, 1e-3f);
  const float top = hi.y;
  // Head height from the skeleton where it has a head; else the top eighth of the figure.
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, c.skeleton.rest, model);
  const anim::HumanoidRig rig = humanoidRig(c);
  float headBase = top - 0.13f * height;
  if (rig.has(anim::Bone::Head)) {
    const float y = model[size_t(rig[anim::Bone::Head])][3].y;
    if (y > lo.y + 0.5f * height && y < top) headBase = y;
  }
  const float headSize = top - headBase;

  float centerY, span;
  switch (preset) {
    case CameraPreset::Closeup:  // chin-to-crown plus shoulders, eyes in the upper third
      span = headSize * 2.3f;
      centerY = headBase + headSize * 0.30f;
      break;
    case CameraPreset::Medium:  // from the waist up
      span = (top - (lo.y + 0.56f * height)) * 1.12f;
      centerY = top + 0.04f * span - span * 0.5f;
      break;
    case CameraPreset::Full:
    default:
      span = height * 1.12f;
      centerY = lo.y + height * 0.5f;
      break;
  }
  const float fovY = glm::radians(28.0f);
  const float halfTan = std::tan(fovY / 2);
  const float width = hi.x - lo.x;
  float distance = (span / 2) / halfTan;
  if (preset == CameraPreset::Full) distance = std::max(distance, (width * 0.6f) / (halfTan * aspect));
  const glm::vec3 target((lo.x + hi.x) / 2, centerY, (lo.z + hi.z) / 2);
  const glm::vec3 eye = target + glm::vec3(0.0f, span * 0.04f, distance + (hi.z - target.z));
  render::Camera cam;
  cam.view = glm::lookAt(eye, target, glm::vec3(0, 1, 0));
  cam.projection = glm::perspective(fovY, aspect, std::max(distance * 0.02f, 0.01f), distance * 20.0f + height * 4.0f);
  return cam;
}

render::Stage stageFor(const Character& c) {
  render::Stage s;
  s.floorHeight = c.boundsMin.y;
  s.contactCenter = glm::vec3((c.boundsMin.x + c.boundsMax.x) / 2, c.boundsMin.y, (c.boundsMin.z + c.boundsMax.z) / 2);
  s.contactRadius = std::max(0.25f * (c.boundsMax.x - c.boundsMin.x), 0.12f * (c.boundsMax.y - c.boundsMin.y));
  return s;
}

CharacterInstance::CharacterInstance(const Character& c, render::Renderer& renderer) : character_(&c) {
  for (const Primitive& p : c.primitives) {
    render::MeshData m;
    m.positions = p.positions;
    m.normals = p.normals;
    m.uvs = p.uvs;
    m.joints = p.joints;
    m.weights = p.weights;
    m.indices = p.indices;
    m.morphTargetCount = p.morphCount;
    m.morphPositions = p.morphPositions;
    m.morphNormals = p.morphNormals;
    m.baseColor = p.baseColor;
    m.roughness = p.roughness;
    m.baseColorTexture = p.texture >= 0 ? &c.textures[size_t(p.texture)] : nullptr;
    meshes_.push_back(renderer.addMesh(m));
  }
  model_.resize(c.skeleton.size());
  palettes_.resize(c.skins.size() + c.primitives.size());
  for (size_t s = 0; s < c.skins.size(); ++s) palettes_[s].resize(c.skins[s].joints.size());
  for (size_t p = 0; p < c.primitives.size(); ++p) {
    palettes_[c.skins.size() + p].resize(1);
    weights_.emplace_back(c.primitives[p].morphCount, 0.0f);
  }
  draws_.resize(c.primitives.size());
}

std::span<const render::Draw> CharacterInstance::pose(std::span<const anim::Transform> local, std::span<const float> weights) {
  const Character& c = *character_;
  anim::localToModel(c.skeleton, local, model_);
  for (size_t s = 0; s < c.skins.size(); ++s) anim::skinPalette(c.skins[s], model_, palettes_[s]);
  for (size_t p = 0; p < c.primitives.size(); ++p) {
    const Primitive& prim = c.primitives[p];
    std::span<const glm::mat4> palette;
    if (prim.skin >= 0) {
      palette = palettes_[size_t(prim.skin)];
    } else {
      palettes_[c.skins.size() + p][0] = model_[size_t(prim.node)];
      palette = palettes_[c.skins.size() + p];
    }
    for (uint32_t t = 0; t < prim.morphCount; ++t) weights_[p][t] = weights[size_t(prim.morphChannels[t])];
    draws_[p] = render::Draw{meshes_[p], palette, weights_[p]};
  }
  return draws_;
}

}  // namespace prosody::jobs
