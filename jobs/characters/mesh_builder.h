// Procedural geometry for the built-in mannequin: tapered capsules and ellipsoids with per-vertex
// skin weights from a callback. Plain arrays, ready to become glTF accessors.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <glm/glm.hpp>

namespace prosody::jobs {

struct Influence {
  glm::u16vec4 joints{0};
  glm::vec4 weights{1, 0, 0, 0};
};

using WeightFn = std::function<Influence(const glm::vec3& position)>;

struct MeshBuilder {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
  std::vector<glm::u16vec4> joints;
  std::vector<glm::vec4> weights;
  std::vector<uint32_t> indices;

  // Capsule from a to b, radius ra at a and rb at b, hemispherical ends. crossScale squashes the
  // cross-section (x: first perpendicular, y: second) for flat shapes such as fingers.
  void capsule(glm::vec3 a, glm::vec3 b, float ra, float rb, const WeightFn& weight, int segments = 16, int rings = 8,
               glm::vec2 crossScale = glm::vec2(1.0f));
  // Ellipsoid with the given radii, rotated by `rotation`.
  void ellipsoid(glm::vec3 center, glm::vec3 radii, const WeightFn& weight, int segments = 24, int rings = 14,
                 const glm::mat3& rotation = glm::mat3(1.0f));
  // A grid of (rows+1) x (cols+1) points from a parametric surface, with normals from the mesh.
  void surface(int rows, int cols, bool wrapCols, const std::function<glm::vec3(float u, float v)>& point, const WeightFn& weight);

  void append(const MeshBuilder& other);
  void recomputeNormals(size_t firstVertex);
};

// Rigid influence on one joint.
inline WeightFn rigid(uint16_t joint) {
  return [joint](const glm::vec3&) { return Influence{glm::u16vec4(joint, 0, 0, 0), glm::vec4(1, 0, 0, 0)}; };
}

}  // namespace prosody::jobs
