#include "animation/skeleton.h"

#include <cassert>

namespace prosody::anim {

glm::mat4 toMatrix(const Transform& t) {
  glm::mat4 m = glm::mat4_cast(t.rotation);
  m[0] *= t.scale.x;
  m[1] *= t.scale.y;
  m[2] *= t.scale.z;
  m[3] = glm::vec4(t.translation, 1.0f);
  return m;
}

int32_t Skeleton::find(std::string_view name) const {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int32_t>(i);
  }
  return -1;
}

glm::quat rotationOf(const glm::mat4& model) {
  glm::mat3 r(model);
  for (int c = 0; c < 3; ++c) {
    const float len = glm::length(r[c]);
    if (len > 0.0f) r[c] /= len;
  }
  return glm::normalize(glm::quat_cast(r));
}

void localToModel(const Skeleton& skeleton, std::span<const Transform> local, std::span<glm::mat4> model) {
  assert(local.size() == skeleton.size() && model.size() == skeleton.size());
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const int32_t parent = skeleton.parents[i];
    assert(parent < static_cast<int32_t>(i));
    const glm::mat4 m = toMatrix(local[i]);
    model[i] = parent == kNoParent ? m : model[static_cast<size_t>(parent)] * m;
  }
}

void skinPalette(const SkinBinding& skin, std::span<const glm::mat4> model, std::span<glm::mat4> palette) {
  assert(palette.size() == skin.joints.size());
  for (size_t i = 0; i < skin.joints.size(); ++i) {
    palette[i] = model[static_cast<size_t>(skin.joints[i])] * skin.inverseBind[i];
  }
}

}  // namespace prosody::anim
