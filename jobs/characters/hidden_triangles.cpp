#include "jobs/characters/hidden_triangles.h"

#include <algorithm>
#include <cstring>
#include <array>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>

namespace prosody::jobs {
namespace {

uint32_t findRoot(std::vector<uint32_t>& parent, uint32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// Per vertex, the lowest-numbered vertex within `distance` of it, through chains: a capsule's pole
// is one point drawn as many vertices a float's rounding apart, a UV seam two at one place.
std::vector<uint32_t> weld(const std::vector<glm::vec3>& positions, float distance) {
  std::vector<uint32_t> parent(positions.size()), byX(positions.size());
  std::iota(parent.begin(), parent.end(), 0u);
  std::iota(byX.begin(), byX.end(), 0u);
  std::sort(byX.begin(), byX.end(), [&](uint32_t a, uint32_t b) { return positions[a].x < positions[b].x; });
  for (size_t i = 0; i < byX.size(); ++i)
    for (size_t j = i + 1; j < byX.size() && positions[byX[j]].x - positions[byX[i]].x <= distance; ++j)
      if (glm::distance(positions[byX[i]], positions[byX[j]]) <= distance) {
        const uint32_t a = findRoot(parent, byX[i]), b = findRoot(parent, byX[j]);
        parent[std::max(a, b)] = std::min(a, b);
      }
  for (uint32_t i = 0; i < positions.size(); ++i) parent[i] = findRoot(parent, i);
  return parent;
}

// Four floats at a time (GCC and Clang vector extensions: SSE on x86-64).
using Lanes = float __attribute__((vector_size(16)));
using Mask = int __attribute__((vector_size(16)));

// An affine matrix applied to a point.
glm::vec3 transformPoint(const glm::mat4& m, glm::vec3 p) {
  return glm::vec3(m[0]) * p.x + glm::vec3(m[1]) * p.y + glm::vec3(m[2]) * p.z + glm::vec3(m[3]);
}

// Six times the volume a closed triangle mesh encloses: positive when its faces wind outward.
float signedVolume6(glm::vec3 a, glm::vec3 b, glm::vec3 c) { return glm::dot(a, glm::cross(b, c)); }

}  // namespace

HiddenTriangles::HiddenTriangles(const Character& character, float margin)
    : character_(&character), margin_(margin > 0.0f ? margin : (character.boundsMax.y - character.boundsMin.y) / 1800.0f) {
  const auto& prims = character.primitives;
  // Welding: a millionth of the height (1.8 um on the mannequin), a thousand times a float's
  // rounding at a metre and a thousand times finer than any modelled detail.
  const float weldDistance = std::max(character.boundsMax.y - character.boundsMin.y, 1e-3f) * 1e-6f;
  positions_.resize(prims.size());
  stamps_.resize(prims.size());
  for (uint32_t p = 0; p < prims.size(); ++p) {
    const Primitive& prim = prims[p];
    const size_t v = prim.positions.size();
    positions_[p].resize(v);
    stamps_[p].assign(v, 0);
    const std::vector<uint32_t> welded = weld(prim.positions, weldDistance);
    std::vector<uint32_t> parent(v);
    std::iota(parent.begin(), parent.end(), 0u);
    const uint32_t triangles = uint32_t(prim.indices.size() / 3);
    for (uint32_t t = 0; t < triangles; ++t)
      for (int k = 1; k < 3; ++k) {
        const uint32_t a = findRoot(parent, welded[prim.indices[3 * t]]), b = findRoot(parent, welded[prim.indices[3 * t + k]]);
        parent[std::max(a, b)] = std::min(a, b);
      }
    std::vector<bool> moves(v, false);  // some morph target displaces it
    const size_t rows = prim.morphVertices.size();
    for (uint32_t m = 0; m < prim.morphCount; ++m)
      for (size_t r = 0; r < rows; ++r) moves[prim.morphVertices[r]] = moves[prim.morphVertices[r]] || prim.morphPositions[m * rows + r] != glm::vec3(0.0f);

    std::unordered_map<uint32_t, uint32_t> partOfRoot;
    for (uint32_t t = 0; t < triangles; ++t) {
      const uint32_t root = findRoot(parent, welded[prim.indices[3 * t]]);
      const auto [it, added] = partOfRoot.emplace(root, uint32_t(parts_.size()));
      if (added) parts_.push_back(Part{p, {}, {}, false, true});
      parts_[it->second].triangles.push_back(t);
    }
    for (const auto& [root, index] : partOfRoot) {
      Part& part = parts_[index];
      // Closed: every edge between distinct welded positions is walked once each way.
      std::vector<uint64_t> edges;
      float volume = 0.0f;
      for (uint32_t t : part.triangles) {
        const uint32_t* tri = &prim.indices[3 * t];
        for (int k = 0; k < 3; ++k) part.candidate = part.candidate && !moves[tri[k]];
        const uint32_t w[3] = {welded[tri[0]], welded[tri[1]], welded[tri[2]]};
        if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;  // no area: no edge, no solid angle
        part.faces.push_back(t);
        for (int k = 0; k < 3; ++k) edges.push_back((uint64_t(w[k]) << 32) | w[(k + 1) % 3]);
        volume += signedVolume6(prim.positions[tri[0]], prim.positions[tri[1]], prim.positions[tri[2]]);
      }
      std::vector<uint64_t> reversed(edges.size());
      for (size_t i = 0; i < edges.size(); ++i) reversed[i] = (edges[i] << 32) | (edges[i] >> 32);
      std::sort(edges.begin(), edges.end());
      std::sort(reversed.begin(), reversed.end());
      const bool closed = !edges.empty() && std::adjacent_find(edges.begin(), edges.end()) == edges.end() && edges == reversed;
      part.host = closed && part.candidate && volume > 0.0f && prim.alphaMode == render::AlphaMode::Opaque;
    }
  }
  for (uint32_t q = 0; q < parts_.size(); ++q)
    if (parts_[q].host) addHost(q);
  model_.resize(character.skeleton.size());
  palettes_.resize(character.skins.size());
  for (size_t s = 0; s < character.skins.size(); ++s) palettes_[s].resize(character.skins[s].joints.size());
}

void HiddenTriangles::addHost(uint32_t part) {
  const Part& p = parts_[part];
  const Primitive& prim = character_->primitives[p.primitive];
  Host h;
  h.part = part;
  // Its frame follows the joint that carries most of its weight: the capsules' middles are bound
  // to it alone, and do not move in that frame at all.
  std::map<int64_t, float> carried;
  for (uint32_t t : p.faces)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = prim.indices[3 * t + uint32_t(k)];
      if (prim.skin < 0 || prim.joints.empty()) carried[anchorOf(p.primitive, v)] += 1.0f;
      else
        for (int j = 0; j < 4; ++j) carried[(int64_t(prim.skin) << 16) | prim.joints[v][j]] += prim.weights[v][j];
    }
  h.anchor = std::max_element(carried.begin(), carried.end(), [](const auto& a, const auto& b) { return a.second < b.second; })->first;
  h.fixed.assign(prim.positions.size(), false);
  std::map<uint32_t, uint32_t> movingIndex;
  h.clusterMoving.resize((p.faces.size() + kClusterFaces - 1) / kClusterFaces);
  for (size_t f = 0; f < p.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = prim.indices[3 * p.faces[f] + uint32_t(k)];
      h.fixed[v] = anchorOf(p.primitive, v) == h.anchor;
      if (h.fixed[v]) continue;
      const auto [it, added] = movingIndex.emplace(v, uint32_t(h.moving.size()));
      if (added) h.moving.push_back(v);
      std::vector<uint32_t>& cluster = h.clusterMoving[f / kClusterFaces];
      if (std::find(cluster.begin(), cluster.end(), it->second) == cluster.end()) cluster.push_back(it->second);
    }
  for (uint32_t c = 0; c < h.clusterMoving.size(); ++c)
    if (!h.clusterMoving[c].empty()) h.movingClusters.push_back(c);
  h.snapshot.resize(h.moving.size());
  hosts_.push_back(std::move(h));
}

glm::vec3 HiddenTriangles::skinned(uint32_t primitive, uint32_t vertex) {
  if (stamps_[primitive][vertex] == frame_) return positions_[primitive][vertex];
  const Primitive& prim = character_->primitives[primitive];
  const glm::vec3 p = prim.positions[vertex];
  glm::vec3 out(0.0f);
  if (prim.skin >= 0 && !prim.joints.empty()) {
    // The vertex shader's linear blend, each matrix applied in turn (the same sum to a float's
    // rounding, far inside the margin).
    const std::vector<glm::mat4>& palette = palettes_[size_t(prim.skin)];
    for (int k = 0; k < 4; ++k)
      if (prim.weights[vertex][k] > 0.0f) out += prim.weights[vertex][k] * transformPoint(palette[prim.joints[vertex][k]], p);
  } else {
    out = transformPoint(prim.skin >= 0 ? palettes_[size_t(prim.skin)][0] : model_[size_t(prim.node)], p);
  }
  stamps_[primitive][vertex] = frame_;
  return positions_[primitive][vertex] = out;
}

int64_t HiddenTriangles::anchorOf(uint32_t primitive, uint32_t vertex) const {
  const Primitive& prim = character_->primitives[primitive];
  if (prim.skin < 0) return -1 - int64_t(prim.node);
  if (prim.joints.empty()) return int64_t(prim.skin) << 16;
  int64_t anchor = kNoAnchor;
  float weight = 0.0f;
  for (int k = 0; k < 4; ++k) {
    if (!(prim.weights[vertex][k] > 0.0f)) continue;
    const int64_t a = (int64_t(prim.skin) << 16) | prim.joints[vertex][k];
    if (anchor != kNoAnchor && anchor != a) return kNoAnchor;
    anchor = a;
    weight += prim.weights[vertex][k];
  }
  // Weights that do not sum to 1 (quantised ones, off by 1/255) scale the vertex: not still.
  return weight == 1.0f ? anchor : kNoAnchor;
}

// Where a vertex is in the host's frame this frame: on the host's anchor, its bind position (what
// the anchor's matrix and its inverse give, without their rounding).
glm::vec3 HiddenTriangles::inHostFrame(const Host& host, uint32_t primitive, uint32_t vertex) {
  if (primitive == parts_[host.part].primitive && host.fixed[vertex]) return character_->primitives[primitive].positions[vertex];
  if (primitive != parts_[host.part].primitive && anchorOf(primitive, vertex) == host.anchor) return character_->primitives[primitive].positions[vertex];
  return transformPoint(host.toHost, skinned(primitive, vertex));
}

HiddenTriangles::Host& HiddenTriangles::hostThisFrame(uint32_t index) {
  Host& h = hosts_[index];
  if (h.frame == frame_) return h;
  h.frame = frame_;
  const Primitive& prim = character_->primitives[parts_[h.part].primitive];
  const glm::mat4 anchor = prim.skin >= 0 ? palettes_[size_t(prim.skin)][size_t(h.anchor & 0xffff)] : model_[size_t(prim.node)];
  h.toHost = glm::inverse(anchor);
  // A distance d in the host's frame is at least d / |toHost| in the world (Frobenius norm: at
  // least the largest stretch), so the world margin asks this much there.
  const glm::mat3 m(h.toHost);
  h.margin = margin_ * std::sqrt(glm::dot(m[0], m[0]) + glm::dot(m[1], m[1]) + glm::dot(m[2], m[2]));
  std::vector<float> moved(h.moving.size());
  for (size_t i = 0; i < h.moving.size(); ++i) moved[i] = glm::distance(inHostFrame(h, parts_[h.part].primitive, h.moving[i]), h.snapshot[i]);
  h.drift.assign(h.movingClusters.size(), 0.0f);
  for (size_t c = 0; c < h.movingClusters.size(); ++c)
    for (uint32_t i : h.clusterMoving[h.movingClusters[c]]) h.drift[c] = std::max(h.drift[c], moved[i]);
  h.maxDrift = h.drift.empty() ? 0.0f : *std::max_element(h.drift.begin(), h.drift.end());
  return h;
}

void HiddenTriangles::planesThisFrame(Host& h) {
  if (h.planesFrame == frame_) return;
  h.planesFrame = frame_;
  const Part& part = parts_[h.part];
  const Primitive& prim = character_->primitives[part.primitive];
  // Padded to whole blocks with planes every point is behind (normal 0, offset the largest float);
  // a face too small for a direction gets normal and offset 0, which no point is behind.
  const size_t n = (part.faces.size() + kPlaneBlock - 1) / kPlaneBlock * kPlaneBlock;
  h.soa.assign(4 * n, 0.0f);
  float *nx = h.soa.data(), *ny = nx + n, *nz = ny + n, *d = nz + n;
  std::fill(d, d + n, std::numeric_limits<float>::max());
  float volume = 0.0f;
  for (size_t f = 0; f < part.faces.size(); ++f) {
    const uint32_t* tri = &prim.indices[3 * part.faces[f]];
    const glm::vec3 a = inHostFrame(h, part.primitive, tri[0]), b = inHostFrame(h, part.primitive, tri[1]), c = inHostFrame(h, part.primitive, tri[2]);
    volume += signedVolume6(a, b, c);
    const glm::vec3 normal = glm::cross(b - a, c - a);
    const float len = glm::length(normal);
    const glm::vec3 unit = len > 0.0f ? normal / len : glm::vec3(0.0f);
    nx[f] = unit.x;
    ny[f] = unit.y;
    nz[f] = unit.z;
    d[f] = glm::dot(unit, a);
  }
  // Turned inside out this frame (its faces wind inward): it encloses nothing.
  if (!(volume > 0.0f)) std::fill(h.soa.begin(), h.soa.end(), 0.0f);
}

namespace {

// Four of a host's planes from `first` on: normals' x, y, z and the offsets.
struct PlaneLanes {
  Lanes nx, ny, nz, d;
  PlaneLanes(const std::vector<float>& soa, size_t first) {
    const size_t n = soa.size() / 4;
    std::memcpy(&nx, soa.data() + first, sizeof nx);
    std::memcpy(&ny, soa.data() + n + first, sizeof ny);
    std::memcpy(&nz, soa.data() + 2 * n + first, sizeof nz);
    std::memcpy(&d, soa.data() + 3 * n + first, sizeof d);
  }
  Lanes behind(glm::vec3 x) const { return d - (nx * x.x + ny * x.y + nz * x.z); }
};

}  // namespace

// The least distance a point lies behind each cluster's face planes (a cluster is one block of
// planes), into `slack`; false when it is not at least the margin behind every plane.
bool HiddenTriangles::slackOfPoint(Host& h, glm::vec3 x, std::span<float> slack) {
  planesThisFrame(h);
  const Lanes margin = Lanes{} + h.margin;
  for (size_t block = 0; block * kPlaneBlock < h.soa.size() / 4; ++block) {
    Lanes least = Lanes{} + std::numeric_limits<float>::max();
    Mask behindAll = Mask{} - 1;
    for (size_t i = block * kPlaneBlock; i < (block + 1) * kPlaneBlock; i += 4) {
      const Lanes behind = PlaneLanes(h.soa, i).behind(x);
      least = behind < least ? behind : least;
      behindAll &= behind > margin;  // false for NaN, which `least` would pass over
    }
    for (int k = 0; k < 4; ++k)
      if (!behindAll[k]) return false;
    slack[block] = std::min(std::min(least[0], least[1]), std::min(least[2], least[3]));
  }
  return true;
}

float HiddenTriangles::moved(Host& h, uint32_t point) {
  Tracked& p = h.points[point];
  if (p.frame != frame_) {
    p.frame = frame_;
    p.moved = p.fixed ? 0.0f : glm::distance(transformPoint(h.toHost, skinned(p.primitive, p.vertex)), p.first);
  }
  return p.moved;
}

// Whether the three corners lie at least the margin behind every face plane, four planes at a
// time (the planes are padded to whole blocks with planes every point is behind).
bool HiddenTriangles::allBehind(Host& h, const std::array<glm::vec3, 3>& corners) {
  planesThisFrame(h);
  const Lanes margin = Lanes{} + h.margin;
  for (size_t start = 0; start < h.soa.size() / 4; start += kPlaneBlock) {
    Mask behind = Mask{} - 1;
    for (size_t i = start; i < start + kPlaneBlock; i += 4) {
      const PlaneLanes planes(h.soa, i);
      for (const glm::vec3& x : corners) behind &= planes.behind(x) > margin;
    }
    for (int k = 0; k < 4; ++k)
      if (!behind[k]) return false;
  }
  return true;
}

bool HiddenTriangles::stillInside(Candidate& t, Enclosure& e) {
  Host& h = hostThisFrame(e.host);
  const float corners = std::max(moved(h, e.points[0]), std::max(moved(h, e.points[1]), moved(h, e.points[2])));
  // Since the first frame the corners moved at most `corners`, each cluster's faces at most its
  // drift (host frame): if neither closed the gap, no face crossed the triangle on the way, so it
  // is still inside (the winding number cannot change without a crossing), by the rest of the gap.
  bool clear = e.stillSlack - corners > h.margin;
  if (clear && e.movingSlack - corners - h.maxDrift > h.margin) return true;  // every moving cluster at once
  for (size_t c = 0; c < e.slack.size() && clear; ++c) clear = e.slack[c] - corners - h.drift[c] > h.margin;
  if (clear) return true;
  const uint32_t* tri = &character_->primitives[t.primitive].indices[3 * t.triangle];
  std::array<glm::vec3, 3> now;
  for (int k = 0; k < 3; ++k) now[size_t(k)] = inHostFrame(h, t.primitive, tri[k]);
  return allBehind(h, now);
}

uint32_t HiddenTriangles::track(Host& h, uint32_t primitive, uint32_t vertex, glm::vec3 first) {
  const auto [it, added] = h.pointIndex.emplace((uint64_t(primitive) << 32) | vertex, uint32_t(h.points.size()));
  if (added) {
    const bool fixed = primitive == parts_[h.part].primitive ? bool(h.fixed[vertex]) : anchorOf(primitive, vertex) == h.anchor;
    h.points.push_back(Tracked{primitive, vertex, first, fixed, 0, 0.0f});
  }
  return it->second;
}

void HiddenTriangles::observe(std::span<const anim::Transform> local) {
  const Character& c = *character_;
  ++frame_;
  anim::localToModel(c.skeleton, local, model_);
  for (size_t s = 0; s < c.skins.size(); ++s) anim::skinPalette(c.skins[s], model_, palettes_[s]);
  if (frame_ > 1) {
    std::erase_if(candidates_, [&](Candidate& t) {
      for (size_t i = 0; i < t.in.size(); ++i) {
        if (!stillInside(t, t.in[i])) continue;
        std::rotate(t.in.begin(), t.in.begin() + std::ptrdiff_t(i), t.in.begin() + std::ptrdiff_t(i) + 1);
        return false;
      }
      return true;
    });
    return;
  }
  findCandidates();
}

// Each part's box in the first frame, as skinned.
std::vector<std::pair<glm::vec3, glm::vec3>> HiddenTriangles::partBoxes() {
  const Character& c = *character_;
  std::vector<std::pair<glm::vec3, glm::vec3>> boxes(parts_.size());
  for (size_t q = 0; q < parts_.size(); ++q) {
    const Part& part = parts_[q];
    const Primitive& prim = c.primitives[part.primitive];
    glm::vec3 lo(std::numeric_limits<float>::max()), hi = -lo;
    for (uint32_t t : part.triangles)
      for (int k = 0; k < 3; ++k) {
        const glm::vec3 x = skinned(part.primitive, prim.indices[3 * t + uint32_t(k)]);
        lo = glm::min(lo, x);
        hi = glm::max(hi, x);
      }
    boxes[q] = {lo, hi};
  }
  return boxes;
}

// The first frame: every part against every host whose box meets its own.
void HiddenTriangles::findCandidates() {
  const Character& c = *character_;
  const std::vector<std::pair<glm::vec3, glm::vec3>> boxes = partBoxes();
  for (uint32_t hi = 0; hi < hosts_.size(); ++hi) {
    Host& now = hostThisFrame(hi);
    for (size_t i = 0; i < now.moving.size(); ++i) now.snapshot[i] = inHostFrame(now, parts_[now.part].primitive, now.moving[i]);
    std::fill(now.drift.begin(), now.drift.end(), 0.0f);
    now.maxDrift = 0.0f;
    now.points.clear();
    now.pointIndex.clear();
  }
  // Per vertex of the part against one host: the least slack behind each cluster's planes, or
  // nothing when the vertex is outside (a triangle is inside when its three corners are).
  std::vector<uint32_t> stamp, slot;
  std::vector<float> slacks;
  uint32_t pair = 0;
  for (uint32_t q = 0; q < parts_.size(); ++q) {
    const Part& part = parts_[q];
    if (!part.candidate) continue;
    const Primitive& prim = c.primitives[part.primitive];
    stamp.assign(prim.positions.size(), 0);
    slot.resize(prim.positions.size());
    std::vector<Candidate> found(part.triangles.size());
    for (uint32_t hi = 0; hi < hosts_.size(); ++hi) {
      Host& h = hostThisFrame(hi);
      const auto& hb = boxes[h.part];
      if (h.part == q || glm::any(glm::lessThan(boxes[q].second, hb.first)) || glm::any(glm::greaterThan(boxes[q].first, hb.second))) continue;
      ++pair;
      const size_t clusters = h.clusterMoving.size();
      slacks.clear();
      auto slotOf = [&](uint32_t v) {  // into `slacks`, or kOutside
        if (stamp[v] != pair) {
          stamp[v] = pair;
          slot[v] = kOutside;
          const glm::vec3 w = skinned(part.primitive, v);
          if (glm::all(glm::greaterThan(w, hb.first)) && glm::all(glm::lessThan(w, hb.second))) {
            slacks.resize(slacks.size() + clusters);
            if (slackOfPoint(h, inHostFrame(h, part.primitive, v), std::span<float>(slacks).last(clusters)))
              slot[v] = uint32_t(slacks.size() - clusters);
            else
              slacks.resize(slacks.size() - clusters);
          }
        }
        return slot[v];
      };
      for (size_t i = 0; i < found.size(); ++i) {
        const uint32_t* tri = &prim.indices[3 * part.triangles[i]];
        std::array<uint32_t, 3> slots{};
        bool inside = true;
        for (int k = 0; k < 3 && inside; ++k) inside = (slots[size_t(k)] = slotOf(tri[k])) != kOutside;
        if (!inside) continue;
        // Pointers only now: slotOf grows `slacks`.
        const float *s0 = slacks.data() + slots[0], *s1 = slacks.data() + slots[1], *s2 = slacks.data() + slots[2];
        Enclosure e{hi, {}, std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), {}};
        for (int k = 0; k < 3; ++k) e.points[size_t(k)] = track(h, part.primitive, tri[k], inHostFrame(h, part.primitive, tri[k]));
        size_t next = 0;  // movingClusters ascend
        for (uint32_t cl = 0; cl < clusters; ++cl) {
          const float least = std::min(s0[cl], std::min(s1[cl], s2[cl]));
          if (next < h.movingClusters.size() && h.movingClusters[next] == cl) {
            e.slack.push_back(least);
            ++next;
          } else {
            e.stillSlack = std::min(e.stillSlack, least);
          }
        }
        e.movingSlack = e.slack.empty() ? std::numeric_limits<float>::max() : *std::min_element(e.slack.begin(), e.slack.end());
        found[i].in.push_back(std::move(e));
      }
    }
    for (size_t i = 0; i < found.size(); ++i) {
      if (found[i].in.empty()) continue;
      found[i].primitive = part.primitive;
      found[i].triangle = part.triangles[i];
      candidates_.push_back(std::move(found[i]));
    }
  }
}

size_t HiddenTriangles::hiddenCount() const { return candidates_.size(); }

std::vector<uint32_t> HiddenTriangles::visibleIndices(size_t primitive) const {
  const std::vector<uint32_t>& all = character_->primitives[primitive].indices;
  std::vector<bool> hidden(all.size() / 3, false);
  for (const Candidate& t : candidates_)
    if (t.primitive == primitive) hidden[t.triangle] = true;
  std::vector<uint32_t> out;
  out.reserve(all.size());
  for (size_t t = 0; t < hidden.size(); ++t)
    if (!hidden[t]) out.insert(out.end(), all.begin() + std::ptrdiff_t(3 * t), all.begin() + std::ptrdiff_t(3 * t + 3));
  return out;
}

std::vector<std::vector<uint32_t>> shownTriangles(const Character& character, const anim::Performance& performance, uint32_t frames,
                                                  const std::atomic<bool>* stop) {
  HiddenTriangles occluded(character);
  if (occluded.hostCount() == 0 || frames == 0) return {};
  std::vector<anim::Transform> local(character.skeleton.size());
  std::vector<float> weights(character.morphChannels.size());
  anim::Performance::Scratch scratch;
  for (uint32_t f = 0; f < frames && (f == 0 || occluded.hiddenCount() > 0); ++f) {
    if (stop && stop->load()) return {};
    performance.evaluate(f, local, weights, scratch);
    occluded.observe(local);
  }
  if (occluded.hiddenCount() == 0) return {};
  std::vector<std::vector<uint32_t>> out(character.primitives.size());
  for (size_t p = 0; p < out.size(); ++p) out[p] = occluded.visibleIndices(p);
  return out;
}

}  // namespace prosody::jobs
