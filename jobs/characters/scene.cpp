#include "jobs/characters/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "animation/rig.h"

namespace prosody::jobs {

namespace {

glm::quat facingOf(std::span<const glm::mat4> model, const anim::HumanoidRig& rig) {
  using anim::Bone;
  for (auto [l, r] : {std::pair{Bone::LeftUpperArm, Bone::RightUpperArm}, std::pair{Bone::LeftShoulder, Bone::RightShoulder},
                      std::pair{Bone::LeftUpperLeg, Bone::RightUpperLeg}, std::pair{Bone::LeftEye, Bone::RightEye}}) {
    if (!rig.has(l) || !rig.has(r)) continue;
    glm::vec3 left = glm::vec3(model[size_t(rig[l])][3]) - glm::vec3(model[size_t(rig[r])][3]);
    left.y = 0.0f;
    if (glm::length(left) < 1e-6f) continue;
    const glm::vec3 forward = glm::cross(glm::normalize(left), glm::vec3(0, 1, 0));
    return glm::angleAxis(std::atan2(forward.x, forward.z), glm::vec3(0, 1, 0));
  }
  return glm::identity<glm::quat>();
}

std::vector<glm::mat4> restModel(const Character& c) {
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, c.skeleton.rest, model);
  return model;
}

}  // namespace

glm::quat characterFacing(const Character& c) { return characterFacing(c, humanoidRig(c)); }

glm::quat characterFacing(const Character& c, const anim::HumanoidRig& rig) { return facingOf(restModel(c), rig); }

std::vector<glm::vec3> jointCentroids(const Character& c) {
  const std::vector<glm::mat4> model = restModel(c);
  std::vector<glm::dvec3> sum(c.skeleton.size(), glm::dvec3(0.0));
  std::vector<double> count(c.skeleton.size(), 0.0);
  for (const Primitive& p : c.primitives) {
    if (p.skin < 0 || p.joints.size() != p.positions.size() || p.weights.size() != p.positions.size()) continue;
    const anim::SkinBinding& skin = c.skins[size_t(p.skin)];
    for (size_t v = 0; v < p.positions.size(); ++v) {
      glm::vec4 at(0.0f);
      int strongest = 0;
      for (int k = 0; k < 4; ++k) {
        const size_t slot = p.joints[v][k];
        if (slot >= skin.joints.size()) continue;
        at += p.weights[v][k] * (model[size_t(skin.joints[slot])] * skin.inverseBind[slot] * glm::vec4(p.positions[v], 1.0f));
        if (p.weights[v][k] > p.weights[v][strongest]) strongest = k;
      }
      const size_t slot = p.joints[v][strongest];
      if (slot >= skin.joints.size()) continue;
      sum[size_t(skin.joints[slot])] += glm::dvec3(at);
      count[size_t(skin.joints[slot])] += 1.0;
    }
  }
  std::vector<glm::vec3> out(c.skeleton.size(), glm::vec3(std::numeric_limits<float>::quiet_NaN()));
  for (size_t j = 0; j < out.size(); ++j)
    if (count[j] > 0.0) out[j] = glm::vec3(sum[j] / count[j]);
  return out;
}

anim::BasePose basePoseFor(const Character& c, const anim::HumanoidRig& rig, const anim::BasePoseSpec& spec) {
  return anim::computeBasePose(c.skeleton, rig, characterFacing(c, rig), jointCentroids(c), spec);
}

render::Camera frameCamera(const Character& c, CameraPreset preset, float aspect, float azimuthDegrees) {
  // Work in the character's frame turned by the azimuth (unturned: x its left, y up, z its forward,
  // towards the camera): the bounds' corners turned into it give the width the camera sees and how
  // far the figure reaches towards it.
  const std::vector<glm::mat4> model = restModel(c);
  const anim::HumanoidRig rig = humanoidRig(c);
  const glm::quat facing = facingOf(model, rig);
  const glm::vec3 center = (c.boundsMin + c.boundsMax) * 0.5f;
  const glm::quat turn = glm::angleAxis(glm::radians(azimuthDegrees), glm::vec3(0, 1, 0));
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (int k = 0; k < 8; ++k) {
    const glm::vec3 corner((k & 1) ? c.boundsMax.x : c.boundsMin.x, (k & 2) ? c.boundsMax.y : c.boundsMin.y, (k & 4) ? c.boundsMax.z : c.boundsMin.z);
    const glm::vec3 local = glm::inverse(facing * turn) * (corner - center);
    lo = glm::min(lo, local);
    hi = glm::max(hi, local);
  }
  const float bottom = c.boundsMin.y;
  const float height = std::max(c.boundsMax.y - bottom, 1e-3f);
  const float top = c.boundsMax.y;
  // Head height from the skeleton where it has a head; else the top eighth of the figure.
  float headBase = top - 0.13f * height;
  if (rig.has(anim::Bone::Head)) {
    const float y = model[size_t(rig[anim::Bone::Head])][3].y;
    if (y > bottom + 0.5f * height && y < top) headBase = y;
  }
  const float headSize = top - headBase;

  float centerY, span;
  switch (preset) {
    case CameraPreset::Closeup:  // chin-to-crown plus shoulders, eyes in the upper third
      span = headSize * 2.3f;
      centerY = headBase + headSize * 0.30f;
      break;
    case CameraPreset::Medium:  // from the waist up
      span = (top - (bottom + 0.56f * height)) * 1.12f;
      centerY = top + 0.04f * span - span * 0.5f;
      break;
    case CameraPreset::Full:
    default:
      span = height * 1.12f;
      centerY = bottom + height * 0.5f;
      break;
  }
  // Something flat (a prop on the floor, a test plane) is seen from 35 degrees above, sized by its
  // footprint, instead of edge-on.
  const float footprint = std::max(hi.x - lo.x, hi.z - lo.z);
  const bool flat = height < 0.25f * footprint;
  if (flat && preset == CameraPreset::Full) span = std::max(span, footprint * 0.9f);
  const float fovY = glm::radians(28.0f);
  const float halfTan = std::tan(fovY / 2);
  const float width = hi.x - lo.x;
  float distance = (span / 2) / halfTan;
  if (preset == CameraPreset::Full) distance = std::max(distance, (width * 0.6f) / (halfTan * aspect));
  const glm::vec3 target(center.x, centerY, center.z);
  const glm::quat orbit = facing * turn;
  const float elevation = flat && preset == CameraPreset::Full ? glm::radians(35.0f) : std::atan(0.04f * span / distance);
  const glm::vec3 eye = target + orbit * glm::vec3(0.0f, distance * std::sin(elevation), distance * std::cos(elevation) + hi.z);
  render::Camera cam;
  cam.view = glm::lookAt(eye, target, glm::vec3(0, 1, 0));
  // Near and far follow the framing, so a toy is not clipped and a giant not lost.
  cam.projection = glm::perspective(fovY, aspect, std::max(distance * 0.02f, 1e-4f), distance * 20.0f + height * 4.0f);
  return cam;
}

PosedBounds posedBounds(const Character& c, std::span<const anim::Transform> local) {
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, local, model);
  glm::vec3 lo(1e30f), hi(-1e30f);
  std::vector<glm::mat4> palette;
  for (const Primitive& p : c.primitives) {
    if (p.skin >= 0) {
      palette.resize(c.skins[size_t(p.skin)].joints.size());
      anim::skinPalette(c.skins[size_t(p.skin)], model, palette);
    }
    for (size_t i = 0; i < p.positions.size(); ++i) {
      glm::mat4 m(0.0f);
      if (p.skin >= 0) {
        for (int k = 0; k < 4; ++k) m += p.weights[i][k] * palette[p.joints[i][k]];
      } else {
        m = model[size_t(p.node)];
      }
      const glm::vec3 w = glm::vec3(m * glm::vec4(p.positions[i], 1.0f));
      lo = glm::min(lo, w);
      hi = glm::max(hi, w);
    }
  }
  if (lo.x > hi.x) lo = hi = glm::vec3(0.0f);
  return {lo, hi};
}

namespace {

render::Stage stageOf(glm::vec3 lo, glm::vec3 hi) {
  render::Stage s;
  s.floorHeight = lo.y;
  s.contactCenter = glm::vec3((lo.x + hi.x) / 2, lo.y, (lo.z + hi.z) / 2);
  s.contactRadius = std::max(0.25f * (hi.x - lo.x), 0.12f * (hi.y - lo.y));
  return s;
}

}  // namespace

render::Stage stageFor(const Character& c) { return stageOf(c.boundsMin, c.boundsMax); }

render::Stage stageFor(const Character& c, std::span<const anim::Transform> pose) {
  const PosedBounds b = posedBounds(c, pose);
  // The floor stays where the rest pose stands: a pose's lowest vertex may differ by a sway.
  render::Stage s = stageOf(b.min, b.max);
  s.floorHeight = c.boundsMin.y;
  s.contactCenter.y = c.boundsMin.y;
  return s;
}

CharacterInstance::CharacterInstance(const Character& c, render::Renderer& renderer) : character_(&c), renderer_(&renderer) {
  // Each texture the meshes sample, uploaded once however many meshes share it.
  std::vector<render::TextureId> textures(c.textures.size(), render::kNoTexture);
  for (const Primitive& p : c.primitives) {
    render::MeshData m;
    m.positions = p.positions;
    m.normals = p.normals;
    m.uvs = p.uvs;
    m.joints = p.joints;
    m.weights = p.weights;
    m.indices = p.indices;
    m.colors = p.colors;
    m.alphaMode = p.alphaMode;
    m.alphaCutoff = p.alphaCutoff;
    m.unlit = p.unlit;
    m.doubleSided = p.doubleSided;
    m.uvTransform = p.uvTransform;
    m.morphTargetCount = p.morphCount;
    m.morphVertices = p.morphVertices;
    m.morphPositions = p.morphPositions;
    m.morphNormals = p.morphNormals;
    m.baseColor = p.baseColor;
    m.roughness = p.roughness;
    if (p.texture >= 0 && textures[size_t(p.texture)] == render::kNoTexture) textures[size_t(p.texture)] = renderer.addTexture(c.textures[size_t(p.texture)]);
    m.baseColorTexture = p.texture >= 0 ? textures[size_t(p.texture)] : render::kNoTexture;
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

void CharacterInstance::setPlacement(const glm::mat4& modelToWorld) {
  placement_ = modelToWorld;
  placed_ = modelToWorld != glm::mat4(1.0f);
}

void CharacterInstance::showTriangles(const std::vector<std::vector<uint32_t>>& perPrimitive) {
  for (size_t p = 0; p < meshes_.size(); ++p)
    renderer_->setTriangles(meshes_[p], perPrimitive.empty() ? std::span<const uint32_t>(character_->primitives[p].indices) : perPrimitive[p]);
}

std::span<const render::Draw> CharacterInstance::pose(std::span<const anim::Transform> local, std::span<const float> weights) {
  const Character& c = *character_;
  anim::localToModel(c.skeleton, local, model_);
  for (size_t s = 0; s < c.skins.size(); ++s) {
    anim::skinPalette(c.skins[s], model_, palettes_[s]);
    if (placed_)
      for (glm::mat4& m : palettes_[s]) m = placement_ * m;
  }
  for (size_t p = 0; p < c.primitives.size(); ++p) {
    const Primitive& prim = c.primitives[p];
    std::span<const glm::mat4> palette;
    if (prim.skin >= 0) {
      palette = palettes_[size_t(prim.skin)];
    } else {
      palettes_[c.skins.size() + p][0] = placed_ ? placement_ * model_[size_t(prim.node)] : model_[size_t(prim.node)];
      palette = palettes_[c.skins.size() + p];
    }
    for (uint32_t t = 0; t < prim.morphCount; ++t) weights_[p][t] = weights[size_t(prim.morphChannels[t])];
    draws_[p] = render::Draw{meshes_[p], palette, weights_[p]};
  }
  return draws_;
}

}  // namespace prosody::jobs
