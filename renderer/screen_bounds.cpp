#include "renderer/screen_bounds.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

namespace prosody::render {

PixelRect unite(const PixelRect& a, const PixelRect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

SkinBounds::SkinBounds(std::span<const glm::vec3> positions, std::span<const glm::u16vec4> joints, std::span<const glm::vec4> weights,
                       uint32_t morphTargetCount, std::span<const glm::vec3> morphPositions) {
  // Per set of influences (joint indices, ascending, zero-padded): the box, each joint's total weight
  // and largest share.
  struct Acc {
    glm::vec3 lo{std::numeric_limits<float>::max()}, hi{std::numeric_limits<float>::lowest()};
    std::array<double, 4> total{};
    std::array<float, 4> maxShare{};
    uint32_t count = 0;
  };
  std::map<std::array<uint32_t, 5>, Acc> sets;  // [count, joints...]
  bounded_ = true;
  for (size_t i = 0; i < positions.size(); ++i) {
    const glm::vec3& p = positions[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) bounded_ = false;
    // (joint, weight) pairs with positive weight, duplicates merged, by joint.
    std::array<std::pair<uint32_t, float>, 4> inf{};
    uint32_t n = 0;
    float sum = 0.0f;
    for (int k = 0; k < 4; ++k) {
      const float w = joints.empty() ? (k == 0 ? 1.0f : 0.0f) : weights[i][k];
      if (!(w >= 0.0f) || !std::isfinite(w)) bounded_ = false;  // NaN fails w >= 0
      if (!(w > 0.0f)) continue;
      const uint32_t j = joints.empty() ? 0 : joints[i][k];
      sum += w;
      uint32_t m = 0;
      while (m < n && inf[m].first != j) ++m;
      if (m == n) inf[n++] = {j, w};
      else inf[m].second += w;
    }
    if (!(sum > 0.0f)) {  // an unweighted vertex lands at the homogeneous origin
      bounded_ = false;
      continue;
    }
    for (uint32_t m = 1; m < n; ++m)  // by joint: at most four, so an insertion sort
      for (uint32_t k = m; k > 0 && inf[k - 1].first > inf[k].first; --k) std::swap(inf[k - 1], inf[k]);
    std::array<uint32_t, 5> key{n, 0, 0, 0, 0};
    for (uint32_t m = 0; m < n; ++m) key[m + 1] = inf[m].first;
    Acc& acc = sets[key];
    acc.lo = glm::min(acc.lo, p);
    acc.hi = glm::max(acc.hi, p);
    for (uint32_t m = 0; m < n; ++m) {
      acc.total[m] += inf[m].second;
      acc.maxShare[m] = std::max(acc.maxShare[m], inf[m].second / sum);
    }
    ++acc.count;
  }
  for (const auto& [key, acc] : sets) {
    const uint32_t n = key[0];
    const uint32_t d = uint32_t(std::max_element(acc.total.begin(), acc.total.begin() + n) - acc.total.begin());
    Group g;
    g.joint = key[d + 1];
    g.lo = acc.lo;
    g.hi = acc.hi;
    for (uint32_t m = 0; m < n; ++m)
      if (m != d) g.others.push_back({key[m + 1], acc.maxShare[m]});
    groups_.push_back(std::move(g));
  }
  morphReach_.assign(morphTargetCount, 0.0f);
  const size_t v = morphTargetCount ? morphPositions.size() / morphTargetCount : 0;
  for (uint32_t t = 0; t < morphTargetCount && v > 0; ++t) {
    float reach = 0.0f;
    for (size_t i = 0; i < v; ++i) reach = std::max(reach, glm::length(morphPositions[t * v + i]));
    if (!std::isfinite(reach)) bounded_ = false;
    morphReach_[t] = reach;
  }
}

namespace {

bool affine(const glm::mat4& m) {
  return std::abs(m[0][3]) < 1e-6f && std::abs(m[1][3]) < 1e-6f && std::abs(m[2][3]) < 1e-6f && std::abs(m[3][3] - 1.0f) < 1e-6f;
}

// The longest |A v| for v in the box [lo, hi], A affine: |A c| + |abs(linear A) * half extent|.
float longestImage(const glm::mat4& a, const glm::vec3& lo, const glm::vec3& hi) {
  const glm::vec3 c = (lo + hi) * 0.5f, e = (hi - lo) * 0.5f;
  const glm::vec3 centre = glm::vec3(a * glm::vec4(c, 1.0f));
  const glm::mat3 linear(a);
  glm::vec3 spread(0.0f);
  for (int col = 0; col < 3; ++col) spread += glm::abs(linear[col]) * e[col];
  return glm::length(centre) + glm::length(spread);
}

}  // namespace

bool SkinBounds::extend(const glm::mat4& viewProj, std::span<const glm::mat4> palette, std::span<const float> morphWeights,
                        glm::vec2& lo, glm::vec2& hi) const {
  if (!bounded_) return false;
  float reach = 0.0f;
  for (size_t t = 0; t < morphReach_.size() && t < morphWeights.size(); ++t) reach += std::abs(morphWeights[t]) * morphReach_[t];
  if (!std::isfinite(reach)) return false;
  // A w this small is at the eye: its projection has no useful bound.
  constexpr float kMinW = 1e-4f;
  auto project = [&](const glm::vec3& p, glm::vec2& plo, glm::vec2& phi) {
    const glm::vec4 clip = viewProj * glm::vec4(p, 1.0f);
    if (!(clip.w > kMinW) || !std::isfinite(clip.x) || !std::isfinite(clip.y)) return false;
    const glm::vec2 ndc = glm::vec2(clip) / clip.w;
    plo = glm::min(plo, ndc);
    phi = glm::max(phi, ndc);
    return true;
  };
  auto corner = [](const glm::vec3& a, const glm::vec3& b, int c) {
    return glm::vec3((c & 1) ? b.x : a.x, (c & 2) ? b.y : a.y, (c & 4) ? b.z : a.z);
  };
  for (const Group& g : groups_) {
    if (g.joint >= palette.size() || !affine(palette[g.joint])) return false;
    const glm::mat4& md = palette[g.joint];
    const glm::vec3 a = g.lo - glm::vec3(reach), b = g.hi + glm::vec3(reach);
    // Two bounds, both holding the group; the frame takes their overlap.
    // (1) The hull: every M_j v of the group's joints lies in M_j(B).
    glm::vec2 hullLo(std::numeric_limits<float>::max()), hullHi(std::numeric_limits<float>::lowest());
    // (2) Around the reference joint: M_d(B) grown by the other joints' shares of their pull.
    glm::vec2 growLo = hullLo, growHi = hullHi;
    // M_d(B)'s corners serve both: projected into the hull, and boxed in world space for (2).
    glm::vec3 wlo(std::numeric_limits<float>::max()), whi(std::numeric_limits<float>::lowest());
    for (int c = 0; c < 8; ++c) {
      const glm::vec3 w = glm::vec3(md * glm::vec4(corner(a, b, c), 1.0f));
      if (!project(w, hullLo, hullHi)) return false;
      wlo = glm::min(wlo, w);
      whi = glm::max(whi, w);
    }
    float grow = 0.0f;
    for (const Influence& other : g.others) {
      if (other.joint >= palette.size() || !affine(palette[other.joint])) return false;
      const glm::mat4& mj = palette[other.joint];
      grow += other.maxShare * longestImage(mj - md, a, b);
      for (int c = 0; c < 8; ++c)
        if (!project(glm::vec3(mj * glm::vec4(corner(a, b, c), 1.0f)), hullLo, hullHi)) return false;
    }
    const glm::vec3 glo = wlo - glm::vec3(grow), ghi = whi + glm::vec3(grow);
    bool grown = true;
    for (int c = 0; c < 8 && grown; ++c) grown = project(corner(glo, ghi, c), growLo, growHi);
    if (grown) {  // a grown box reaching behind the eye leaves the hull alone
      hullLo = glm::max(hullLo, growLo);
      hullHi = glm::min(hullHi, growHi);
    }
    lo = glm::min(lo, hullLo);
    hi = glm::max(hi, hullHi);
  }
  return true;
}

PixelRect pixelRect(glm::vec2 lo, glm::vec2 hi, uint32_t width, uint32_t height, uint32_t margin) {
  if (!(lo.x <= hi.x) || !(lo.y <= hi.y)) return {};
  // NDC x -1 is the left edge; NDC y +1 is the top row (the viewport's negative height flips Y).
  const double w = width, h = height;
  const double left = (double(lo.x) * 0.5 + 0.5) * w, right = (double(hi.x) * 0.5 + 0.5) * w;
  const double top = (0.5 - double(hi.y) * 0.5) * h, bottom = (0.5 - double(lo.y) * 0.5) * h;
  auto clampTo = [](double v, double limit) { return uint32_t(std::clamp(v, 0.0, limit)); };
  PixelRect r{clampTo(std::floor(left) - margin, w), clampTo(std::floor(top) - margin, h), clampTo(std::ceil(right) + margin, w),
              clampTo(std::ceil(bottom) + margin, h)};
  return r.empty() ? PixelRect{} : r;
}

}  // namespace prosody::render
