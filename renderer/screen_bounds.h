// Where on screen a skinned, morphing mesh can be this frame, found on the CPU without skinning it,
// so a frame shades only that rectangle and takes the rest from the still stage.
//
// Why it is conservative. A vertex v is morphed, then linear-blend skinned: p = sum_j w_j M_j v with
// w_j >= 0. Its projection is that of the normalised blend sum_j u_j M_j v (u_j = w_j / sum w: the
// homogeneous w carries the sum and the divide cancels it). Written around one joint d of the
// vertex's influences, p = M_d v + sum_{j != d} u_j (M_j - M_d) v. The vertices are grouped by their
// set of influences; each group has a bind-space box B (grown by the morph deltas' reach: a vertex
// moves at most sum_t |w_t| * target t's longest delta), a reference joint d and, per other joint,
// the largest u_j in the group. So p lies in M_d(B), grown by sum_j u_j max_B |(M_j - M_d) v|, and
// a box's image is spanned by its 8 corners. The rectangle around every group's projected corners
// holds every pixel the mesh can touch. Grouping by influences keeps the bound tight: a vertex with
// a trace of the spine's weight on an outstretched hand moves the bound by that trace, not by the
// spine's idea of where the hand is.
//
// A mesh with a negative or non-finite weight, a palette matrix that is not affine, or a corner at
// or behind the eye has no bound: the whole frame is drawn.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace prosody::render {

// Pixels [x0, x1) x [y0, y1), rows counted from the top of the image.
struct PixelRect {
  uint32_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  uint64_t area() const { return empty() ? 0 : uint64_t(x1 - x0) * (y1 - y0); }
  friend bool operator==(const PixelRect&, const PixelRect&) = default;
};

// The smallest rectangle holding both (an empty one holds nothing).
PixelRect unite(const PixelRect& a, const PixelRect& b);

class SkinBounds {
 public:
  SkinBounds() = default;
  // joints/weights: V entries or empty (then every vertex follows joint 0). morphPositions:
  // morphTargetCount rows of deltas, target-major (of every vertex, or of those the targets move).
  SkinBounds(std::span<const glm::vec3> positions, std::span<const glm::u16vec4> joints, std::span<const glm::vec4> weights,
             uint32_t morphTargetCount, std::span<const glm::vec3> morphPositions);

  // Grows rect (normalised device x, y in [-1, 1] terms: lo, hi) by where the mesh can be with this
  // palette and these morph weights under viewProj. False when it cannot be bounded.
  bool extend(const glm::mat4& viewProj, std::span<const glm::mat4> palette, std::span<const float> morphWeights, glm::vec2& lo,
              glm::vec2& hi) const;

 private:
  struct Influence {
    uint32_t joint = 0;
    float maxShare = 0.0f;  // the largest normalised weight any vertex of the group gives it
  };
  struct Group {
    uint32_t joint = 0;               // d: the influence with the largest total weight
    std::vector<Influence> others;    // the rest of the group's influences
    glm::vec3 lo{0.0f}, hi{0.0f};     // bind-space box of the group's vertices
  };
  std::vector<Group> groups_;
  std::vector<float> morphReach_;  // per target: its longest position delta
  bool bounded_ = false;
};

// The pixel rectangle of an NDC box on a width x height image (Y up in NDC, rows from the top), grown
// by margin pixels and clipped to the image.
PixelRect pixelRect(glm::vec2 lo, glm::vec2 hi, uint32_t width, uint32_t height, uint32_t margin);

}  // namespace prosody::render
