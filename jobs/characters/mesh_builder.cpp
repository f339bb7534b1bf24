#include "jobs/characters/mesh_builder.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace prosody::jobs {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

void perpendiculars(glm::vec3 d, glm::vec3& u, glm::vec3& v) {
  const glm::vec3 helper = std::abs(d.z) < 0.9f ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0);
  u = glm::normalize(glm::cross(helper, d));
  v = glm::cross(d, u);
}

}  // namespace

void MeshBuilder::surface(int rows, int cols, bool wrapCols, const std::function<glm::vec3(float, float)>& point,
                          const WeightFn& weight) {
  const auto first = static_cast<uint32_t>(positions.size());
  const int colVerts = wrapCols ? cols : cols + 1;
  for (int r = 0; r <= rows; ++r) {
    for (int c = 0; c < colVerts; ++c) {
      const glm::vec3 p = point(float(r) / float(rows), float(c) / float(cols));
      positions.push_back(p);
      const Influence inf = weight(p);
      joints.push_back(inf.joints);
      weights.push_back(inf.weights);
    }
  }
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const uint32_t c1 = static_cast<uint32_t>(wrapCols ? (c + 1) % cols : c + 1);
      const uint32_t a = first + static_cast<uint32_t>(r * colVerts + c), b = first + static_cast<uint32_t>(r * colVerts) + c1;
      const uint32_t d = a + static_cast<uint32_t>(colVerts), e = b + static_cast<uint32_t>(colVerts);
      indices.insert(indices.end(), {a, d, b, b, d, e});
    }
  }
  recomputeNormals(first);
}

void MeshBuilder::recomputeNormals(size_t firstVertex) {
  normals.resize(positions.size(), glm::vec3(0.0f));
  for (size_t i = firstVertex; i < positions.size(); ++i) normals[i] = glm::vec3(0.0f);
  // Position-welded accumulation so seams (poles, wrapped columns) shade smoothly.
  for (size_t i = 0; i + 2 < indices.size(); i += 3) {
    if (indices[i] < firstVertex) continue;
    const glm::vec3 a = positions[indices[i]], b = positions[indices[i + 1]], c = positions[indices[i + 2]];
    const glm::vec3 n = glm::cross(b - a, c - a);
    for (int k = 0; k < 3; ++k) normals[indices[i + size_t(k)]] += n;
  }
  for (size_t i = firstVertex; i < positions.size(); ++i) {
    const float len = glm::length(normals[i]);
    normals[i] = len > 1e-12f ? normals[i] / len : glm::vec3(0, 1, 0);
  }
}

void MeshBuilder::capsule(glm::vec3 a, glm::vec3 b, float ra, float rb, const WeightFn& weight, int segments, int rings,
                          glm::vec2 crossScale) {
  const glm::vec3 axis = b - a;
  const float length = glm::length(axis);
  const glm::vec3 d = axis / length;
  glm::vec3 u, v;
  perpendiculars(d, u, v);
  // u runs 0..1 over: start cap (rings), body (rings), end cap (rings).
  const int total = rings * 3;
  surface(total, segments, true, [&](float t, float s) {
    const float phi = s * 2.0f * kPi;
    // v first: rows advance along d, so (d, u) at phi = 0 winds counter-clockwise seen from outside.
    const glm::vec3 radial = crossScale.x * std::cos(phi) * v + crossScale.y * std::sin(phi) * u;
    const float k = t * 3.0f;
    if (k <= 1.0f) {  // start cap: from the pole to the equator
      const float alpha = -kPi / 2 + k * kPi / 2;
      return a + d * (ra * std::sin(alpha)) + radial * (ra * std::cos(alpha));
    }
    if (k <= 2.0f) {
      const float f = k - 1.0f;
      return a + axis * f + radial * (ra + (rb - ra) * f);
    }
    const float alpha = (k - 2.0f) * kPi / 2;
    return b + d * (rb * std::sin(alpha)) + radial * (rb * std::cos(alpha));
  }, weight);
}

void MeshBuilder::ellipsoid(glm::vec3 center, glm::vec3 radii, const WeightFn& weight, int segments, int rings,
                            const glm::mat3& rotation) {
  surface(rings, segments, true, [&](float t, float s) {
    const float theta = t * kPi;  // from +Y down to -Y
    const float phi = s * 2.0f * kPi;
    const glm::vec3 unit(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
    return center + rotation * (unit * radii);
  }, weight);
}

void MeshBuilder::append(const MeshBuilder& o) {
  const auto base = static_cast<uint32_t>(positions.size());
  positions.insert(positions.end(), o.positions.begin(), o.positions.end());
  normals.insert(normals.end(), o.normals.begin(), o.normals.end());
  joints.insert(joints.end(), o.joints.begin(), o.joints.end());
  weights.insert(weights.end(), o.weights.begin(), o.weights.end());
  for (uint32_t i : o.indices) indices.push_back(base + i);
}

}  // namespace prosody::jobs
