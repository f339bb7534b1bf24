// The skeleton that animation poses: every node of the character, parents first.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "animation/transform.h"

namespace prosody::anim {

inline constexpr int32_t kNoParent = -1;

// Joints in parents-first order: parents[i] < i for every joint with a parent, so one forward loop
// resolves the hierarchy (ozz-animation's local-to-model job). Every node of the glTF scene is a
// joint here, including mesh nodes; skins reference a subset through SkinBinding.
struct Skeleton {
  std::vector<std::string> names;
  std::vector<int32_t> parents;
  std::vector<Transform> rest;  // the file's node transforms: the pose nothing has moved

  size_t size() const { return parents.size(); }
  // Index of the first joint with exactly this name, or -1.
  int32_t find(std::string_view name) const;
};

// A glTF skin, already remapped to skeleton indices: palette[i] = model[joints[i]] * inverseBind[i].
struct SkinBinding {
  std::vector<int32_t> joints;
  std::vector<glm::mat4> inverseBind;
};

// Model-space matrices from local transforms. local.size() and model.size() equal skeleton.size().
void localToModel(const Skeleton& skeleton, std::span<const Transform> local, std::span<glm::mat4> model);

// The rotation part of a model matrix, with any scale removed first (rigs exported in centimetres
// carry a 0.01 scale, and quat_cast of a scaled matrix is not the rotation).
glm::quat rotationOf(const glm::mat4& model);

// Joint-matrix palette for one skin. palette.size() equals skin.joints.size().
void skinPalette(const SkinBinding& skin, std::span<const glm::mat4> model, std::span<glm::mat4> palette);

}  // namespace prosody::anim
