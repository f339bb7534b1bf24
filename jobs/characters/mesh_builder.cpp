#include "jobs/characters/mesh_builder.h"

#include <algorithm>
#include <cmath>
#include <map>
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
  Solid solid;
  solid.a = a;
  solid.b = b;
  solid.ra = ra;
  solid.rb = rb;
  solid.frame = glm::transpose(glm::mat3(v, u, d));
  solid.scale = glm::vec3(crossScale, 1.0f);
  solid.weight = weight;
  solid.firstIndex = indices.size();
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
  solid.endIndex = indices.size();
  solids.push_back(solid);
}

void MeshBuilder::ellipsoid(glm::vec3 center, glm::vec3 radii, const WeightFn& weight, int segments, int rings,
                            const glm::mat3& rotation) {
  Solid solid;
  solid.a = center;
  solid.frame = glm::transpose(rotation);
  solid.scale = radii;
  solid.isEllipsoid = true;
  solid.weight = weight;
  solid.firstIndex = indices.size();
  surface(rings, segments, true, [&](float t, float s) {
    const float theta = t * kPi;  // from +Y down to -Y
    const float phi = s * 2.0f * kPi;
    const glm::vec3 unit(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
    return center + rotation * (unit * radii);
  }, weight);
  solid.endIndex = indices.size();
  solids.push_back(solid);
}

float MeshBuilder::Solid::depth(const glm::vec3& p) const {
  const glm::vec3 q = frame * (p - a);  // rotations: lengths kept
  const float shrink = std::min(scale.x, std::min(scale.y, scale.z));
  if (isEllipsoid) {
    // Inside the unit ball by 1 - |s|, so by at least that much times the smallest radius.
    return (1.0f - glm::length(q / scale)) * shrink;
  }
  // In the frame where the cross-section is round: a tapered cylinder with round ends of ra at a and
  // rb at b (the shape capsule() draws); distances there shrink by at most the smallest scale.
  const float length = glm::length(b - a);
  const float rho = glm::length(glm::vec2(q.x / scale.x, q.y / scale.y));
  float inside;
  if (q.z < 0.0f) inside = ra - glm::length(glm::vec2(rho, q.z));
  else if (q.z > length) inside = rb - glm::length(glm::vec2(rho, q.z - length));
  else inside = (ra + (rb - ra) * q.z / length - rho) * length / std::hypot(length, rb - ra);
  return inside * shrink;  // scale.z is 1, so shrink <= 1
}

void dropEnclosedTriangles(const std::vector<MeshBuilder*>& meshes, float margin, const RelativeMotion& motion) {
  std::vector<const MeshBuilder::Solid*> all;
  for (const MeshBuilder* m : meshes)
    for (const MeshBuilder::Solid& s : m->solids) all.push_back(&s);
  // The poses of each pair of joints, asked once: most vertices share a handful of pairs.
  std::map<std::pair<uint16_t, uint16_t>, std::optional<std::vector<glm::mat4>>> posesOf;
  auto poses = [&](uint16_t a, uint16_t b) -> const std::optional<std::vector<glm::mat4>>& {
    auto it = posesOf.find({a, b});
    if (it == posesOf.end()) it = posesOf.emplace(std::pair{a, b}, motion(a, b)).first;
    return it->second;
  };
  // Deeper than the margin in every extreme pose of every joint moving the vertex against every
  // joint moving s's inside there.
  auto deepEnough = [&](const MeshBuilder::Solid& s, const MeshBuilder& m, uint32_t v) {
    const glm::vec3 p = m.positions[v];
    if (s.depth(p) < margin) return false;
    const Influence host = s.weight(p);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) {
        if (m.weights[v][i] <= 0.0f || host.weights[k] <= 0.0f) continue;
        const std::optional<std::vector<glm::mat4>>& turns = poses(m.joints[v][i], host.joints[k]);
        if (!turns) return false;
        for (const glm::mat4& pose : *turns)
          if (s.depth(glm::vec3(pose * glm::vec4(p, 1.0f))) < margin) return false;
      }
    return true;
  };
  for (MeshBuilder* m : meshes) {
    std::vector<uint32_t> kept;
    kept.reserve(m->indices.size());
    for (size_t i = 0; i + 2 < m->indices.size(); i += 3) {
      const MeshBuilder::Solid* own = nullptr;
      for (const MeshBuilder::Solid& s : m->solids)
        if (i >= s.firstIndex && i < s.endIndex) own = &s;
      bool enclosed = false;
      for (const MeshBuilder::Solid* s : all) {
        if (s == own) continue;
        enclosed = true;
        for (int k = 0; k < 3 && enclosed; ++k) enclosed = deepEnough(*s, *m, m->indices[i + size_t(k)]);
        if (enclosed) break;
      }
      if (!enclosed) kept.insert(kept.end(), m->indices.begin() + std::ptrdiff_t(i), m->indices.begin() + std::ptrdiff_t(i) + 3);
    }
    // The vertices only the dropped triangles used go too (the vertex shader runs on every one).
    std::vector<uint32_t> remap(m->positions.size(), UINT32_MAX);
    for (uint32_t index : kept) remap[index] = 0;
    MeshBuilder used;
    for (size_t v = 0; v < remap.size(); ++v) {
      if (remap[v] == UINT32_MAX) continue;
      remap[v] = static_cast<uint32_t>(used.positions.size());
      used.positions.push_back(m->positions[v]);
      used.normals.push_back(m->normals[v]);
      used.joints.push_back(m->joints[v]);
      used.weights.push_back(m->weights[v]);
    }
    for (uint32_t& index : kept) index = remap[index];
    m->positions = std::move(used.positions);
    m->normals = std::move(used.normals);
    m->joints = std::move(used.joints);
    m->weights = std::move(used.weights);
    m->indices = std::move(kept);
  }
  for (MeshBuilder* m : meshes) m->solids.clear();  // their index ranges no longer hold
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
