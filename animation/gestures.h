// The gesture pool: five authored poses as delta rotations on humanoid bones, in character space
// (x to the character's left, y up, z forward), applied additively at full weight at the apex.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "animation/rig.h"

namespace prosody::anim {

struct GestureKey {
  Bone bone;
  glm::vec3 degrees;  // rotation about character-space x (pitch forward), y (turn left), z (roll to the left)
};

struct Gesture {
  std::string_view name;
  std::vector<GestureKey> keys;
};

// palmRaise, forwardLean, point, spread, shrug, in the order of PerformanceParams::gestureWeights.
const std::vector<Gesture>& gesturePool();

}  // namespace prosody::anim
