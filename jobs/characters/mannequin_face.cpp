// Mannequin face: chin, lips, mouth interior, teeth, eyelids and brows, all generated from one
// FaceShape so that each morph target is simply buildFace(shape) - buildFace(neutral) with the same
// topology. Eyes are separate rigid meshes on the eye joints, so gaze can turn them.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "jobs/characters/mannequin_rig.h"

namespace prosody::jobs::mannequin {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr glm::vec3 kMouth{0.0f, 1.592f, 0.087f};  // centre of the mouth line at rest
constexpr float kHalfWidth = 0.025f;                // half the mouth width (m)
constexpr float kCurve = 2.6f;                      // the face curves back towards the corners: z -= k x^2
constexpr float kEyeRadius = 0.0135f;

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

// Lower face follows the jaw, upper face the head; a smooth split at the mouth corners.
WeightFn jawBlend() {
  const uint16_t head = jointIndex("head"), jaw = jointIndex("jaw");
  return [=](const glm::vec3& p) {
    const float w = smoothstep(kMouth.y + 0.002f, kMouth.y - 0.006f, p.y);
    return Influence{glm::u16vec4(jaw, head, 0, 0), glm::vec4(w, 1.0f - w, 0, 0)};
  };
}

// The mouth opening's inner edge at angle theta (0 = left corner, pi/2 = top, pi = right, 3pi/2 = bottom).
glm::vec3 lipContour(const FaceShape& s, float theta) {
  const float half = kHalfWidth * s.width * (1.0f - 0.38f * s.round);
  const float c = std::cos(theta), sn = std::sin(theta);
  const bool upper = sn >= 0.0f;
  // Rounding pulls the corners in and makes the opening an ellipse rather than a slit.
  const float opening = upper ? s.upper : s.lower + s.press * -0.0008f;
  const float shape = std::pow(std::abs(sn), 1.0f - 0.5f * s.round);
  float y = (upper ? 1.0f : -1.0f) * opening * shape;
  float z = 0.0f;
  if (!upper) {
    y += s.tuck * 0.0055f * shape;
    z -= s.tuck * 0.005f * shape;
  }
  const float x = half * c;
  z += s.protrude * (1.0f - 0.6f * c * c) - kCurve * x * x;
  return kMouth + glm::vec3(x, y, z);
}

void buildLips(MeshBuilder& lips, const FaceShape& s) {
  constexpr int kAround = 48, kTube = 12;
  lips.surface(kAround, kTube, true, [&](float u, float v) {
    const float theta = u * 2.0f * kPi;
    const glm::vec3 inner = lipContour(s, theta);
    const float sn = std::sin(theta), c = std::cos(theta);
    // Thicker at the middle of each lip, thin at the corners; pressing thickens them.
    const float thickness = (0.0030f + 0.0017f * std::abs(sn)) * (1.0f + 0.35f * s.press) * (1.0f + 0.25f * s.round);
    const glm::vec3 outward = glm::normalize(glm::vec3(c / (kHalfWidth * s.width), sn / 0.012f, 0.0f));
    const glm::vec3 centre = inner + outward * thickness * 0.9f;
    const float phi = v * 2.0f * kPi;
    return centre + (outward * std::cos(phi) * -1.0f + glm::vec3(0, 0, 1) * std::sin(phi)) * thickness * glm::vec3(1.0f, 1.0f, 0.8f);
  }, jawBlend());
}

void buildInterior(MeshBuilder& mouth, const FaceShape& s) {
  // A bowl behind the opening: its rim is the lips' inner edge, its centre recessed and dark.
  mouth.surface(8, 48, true, [&](float r, float u) {
    const glm::vec3 rim = lipContour(s, u * 2.0f * kPi) - glm::vec3(0, 0, 0.0015f);
    const glm::vec3 back = kMouth + glm::vec3(0.0f, 0.5f * (s.upper - s.lower), -0.014f);
    const float k = std::sin(r * kPi / 2);
    return glm::mix(rim, back, glm::vec3(k * 0.85f, k, k));
  }, jawBlend());
}

void buildTeeth(MeshBuilder& teeth, const FaceShape& s, bool upper) {
  const float y = upper ? kMouth.y + 0.0035f : kMouth.y - 0.0035f - std::max(0.0f, s.lower - 0.0012f) * 0.85f;
  const uint16_t joint = upper ? jointIndex("head") : jointIndex("jaw");
  teeth.surface(16, 10, true, [&](float u, float v) {
    const float x = (u - 0.5f) * 2.0f * 0.018f;
    const float phi = v * 2.0f * kPi;
    const float z = kMouth.z - 0.0045f - kCurve * x * x * 1.2f;
    return glm::vec3(x, y + 0.0028f * std::cos(phi), z + 0.0022f * std::sin(phi));
  }, rigid(joint));
}

void buildChin(MeshBuilder& skin, const FaceShape& s) {
  const float drop = std::max(0.0f, s.lower - 0.0012f) * 0.9f;
  skin.surface(18, 30, true, [&](float t, float sv) {
    const float theta = t * kPi, phi = sv * 2.0f * kPi;
    const glm::vec3 unit(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
    glm::vec3 p = glm::vec3(0.0f, 1.574f, 0.030f) + unit * glm::vec3(0.056f, 0.036f, 0.052f);
    const float moves = smoothstep(kMouth.y + 0.004f, kMouth.y - 0.012f, p.y) * smoothstep(-0.02f, 0.05f, p.z);
    p.y -= drop * moves;
    p.z -= drop * 0.25f * moves;
    return p;
  }, jawBlend());
}

void buildLid(MeshBuilder& skin, glm::vec3 eye, float closure, bool upperLid) {
  const uint16_t head = jointIndex("head");
  const float open = 0.36f * kPi, closed = 0.64f * kPi;
  const float start = upperLid ? 0.05f * kPi : 0.66f * kPi;
  const float end = upperLid ? open + (closed - open) * closure : 0.97f * kPi;
  skin.surface(8, 16, false, [&](float t, float u) {
    const float theta = start + (end - start) * t;
    const float phi = (u - 0.5f) * 1.15f * kPi;
    const glm::vec3 unit(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
    return eye + unit * (kEyeRadius * 1.12f);
  }, rigid(head));
}

void buildBrow(MeshBuilder& brows, float side, float up) {
  const glm::vec3 lift(0.0f, 0.006f * up, 0.0f);
  const glm::vec3 inner(side * 0.015f, 1.672f, 0.0985f), outer(side * 0.052f, 1.668f, 0.089f);
  brows.capsule(inner + lift, outer + lift * 0.5f, 0.0042f, 0.0030f, rigid(jointIndex("head")), 10, 4, glm::vec2(1.0f, 0.45f));
}

}  // namespace

std::vector<Part> buildFace(const FaceShape& s) {
  Part skin{"skin", {}}, lips{"lips", {}}, mouth{"mouth", {}}, teeth{"teeth", {}}, brows{"brows", {}};
  buildChin(skin.mesh, s);
  for (float side : {1.0f, -1.0f}) {
    const glm::vec3 eye = joints()[jointIndex(side > 0 ? "eye.L" : "eye.R")].position;
    buildLid(skin.mesh, eye, side > 0 ? s.blinkLeft : s.blinkRight, true);
    buildLid(skin.mesh, eye, 0.0f, false);
    buildBrow(brows.mesh, side, s.browUp);
  }
  buildLips(lips.mesh, s);
  buildInterior(mouth.mesh, s);
  buildTeeth(teeth.mesh, s, true);
  buildTeeth(teeth.mesh, s, false);
  return {std::move(skin), std::move(lips), std::move(mouth), std::move(teeth), std::move(brows)};
}

std::vector<Part> buildEyes() {
  Part white{"eyeWhite", {}}, iris{"iris", {}};
  for (const char* name : {"eye.L", "eye.R"}) {
    const uint16_t joint = jointIndex(name);
    const glm::vec3 c = joints()[joint].position;
    white.mesh.ellipsoid(c, glm::vec3(kEyeRadius), rigid(joint), 24, 16);
    iris.mesh.ellipsoid(c + glm::vec3(0, 0, kEyeRadius * 0.93f), {0.0058f, 0.0058f, 0.0016f}, rigid(joint), 16, 8);
  }
  return {std::move(white), std::move(iris)};
}

}  // namespace prosody::jobs::mannequin
