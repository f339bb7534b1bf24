// Procedural geometry for the built-in mannequin: tapered capsules and ellipsoids with per-vertex
// skin weights from a callback. Plain arrays, ready to become glTF accessors.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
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

  // The convex solids capsule() and ellipsoid() made, and the triangles of each.
  struct Solid {
    glm::vec3 a{0.0f}, b{0.0f};  // a capsule's axis ends; an ellipsoid's centre (a)
    float ra = 0.0f, rb = 0.0f;  // a capsule's radii at a and b
    glm::mat3 frame{1.0f};       // to the solid's frame: a capsule's (v, u, axis), an ellipsoid's rotation
    glm::vec3 scale{1.0f};       // a capsule's cross-section (x: v, y: u, z: 1), an ellipsoid's radii
    bool isEllipsoid = false;
    WeightFn weight;  // its skinning: what a point inside it would move with
    size_t firstIndex = 0, endIndex = 0;
    // How far p is inside (m), never more than it is; negative outside.
    float depth(const glm::vec3& p) const;
  };
  std::vector<Solid> solids;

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

// The extreme poses of joint a against joint b, as where they take a point of a's seen from b: none
// (just the identity) for one rigid joint, a handful for joints that turn a little against each
// other (the torso's), nullopt where the two move freely (an arm against the chest).
using RelativeMotion = std::function<std::optional<std::vector<glm::mat4>>(uint16_t a, uint16_t b)>;

// Drops the triangles whose corners all lie deeper than `margin` inside another of the meshes' solids
// in every extreme pose `motion` gives (a capsule's cap inside the next torso segment, the hips' top
// inside the abdomen): the solids are convex (a tapered capsule to within a fraction of a millimetre
// where its cap meets its body, well inside the margin), so such a triangle is wholly inside, and,
// the depth being concave and the poses small turns, so it is between the extremes: never seen.
// The vertices only they used go with them.
void dropEnclosedTriangles(const std::vector<MeshBuilder*>& meshes, float margin, const RelativeMotion& motion);

// Rigid influence on one joint.
inline WeightFn rigid(uint16_t joint) {
  return [joint](const glm::vec3&) { return Influence{glm::u16vec4(joint, 0, 0, 0), glm::vec4(1, 0, 0, 0)}; };
}

}  // namespace prosody::jobs
