// A joint's local transform as glTF stores it: translation, rotation, scale (TRS).
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace prosody::anim {

// Local transform relative to the parent joint. Units: metres; rotation a unit quaternion.
// Note on layout: glm::quat is constructed as quat(w, x, y, z) but glTF stores x, y, z, w;
// convert with quatFromGltf(), never by brace-initialising from the array.
struct Transform {
  glm::vec3 translation{0.0f};
  glm::quat rotation = glm::identity<glm::quat>();
  glm::vec3 scale{1.0f};
};

// Matrix T * R * S, as glTF composes a node's local matrix.
glm::mat4 toMatrix(const Transform& t);

// glTF quaternion array [x, y, z, w] to glm.
inline glm::quat quatFromGltf(double x, double y, double z, double w) {
  return glm::quat(static_cast<float>(w), static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
}

}  // namespace prosody::anim
