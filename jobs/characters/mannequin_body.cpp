// Mannequin skeleton and body. Proportions follow a 1.75 m adult standing with arms relaxed at the
// sides, facing +Z, feet on Y = 0 (glTF's conventions). The look is a segmented artist's mannequin
// dressed in shirt, trousers and shoes, so it reads as a person at any framing.
#include <algorithm>
#include <stdexcept>


#include "jobs/characters/mannequin_rig.h"

namespace prosody::jobs::mannequin {
namespace {

struct JointSpec {
  const char* name;
  const char* parent;
  glm::vec3 position;
};

// Left side only; the right side is mirrored in X (the character's left is +X when facing +Z).
const JointSpec kCentre[] = {
    {"hips", "", {0.0f, 0.98f, 0.0f}},
    {"spine", "hips", {0.0f, 1.08f, 0.0f}},
    {"chest", "spine", {0.0f, 1.24f, 0.0f}},
    {"neck", "chest", {0.0f, 1.455f, -0.01f}},
    {"head", "neck", {0.0f, 1.56f, 0.0f}},
    {"jaw", "head", {0.0f, 1.60f, 0.01f}},
};
const JointSpec kSide[] = {
    {"eye", "head", {0.033f, 1.645f, 0.088f}},
    {"shoulder", "chest", {0.03f, 1.42f, 0.0f}},
    {"upperArm", "shoulder", {0.18f, 1.41f, 0.0f}},
    {"lowerArm", "upperArm", {0.215f, 1.13f, -0.01f}},
    {"hand", "lowerArm", {0.235f, 0.885f, 0.005f}},
    {"thumb1", "hand", {0.235f, 0.865f, 0.035f}},
    {"thumb2", "thumb1", {0.232f, 0.83f, 0.05f}},
    {"index1", "hand", {0.24f, 0.79f, 0.028f}},
    {"index2", "index1", {0.24f, 0.75f, 0.03f}},
    {"middle1", "hand", {0.243f, 0.785f, 0.008f}},
    {"middle2", "middle1", {0.243f, 0.74f, 0.008f}},
    {"ring1", "hand", {0.241f, 0.79f, -0.012f}},
    {"ring2", "ring1", {0.241f, 0.748f, -0.013f}},
    {"pinky1", "hand", {0.236f, 0.80f, -0.03f}},
    {"pinky2", "pinky1", {0.236f, 0.768f, -0.031f}},
    {"upperLeg", "hips", {0.09f, 0.93f, 0.0f}},
    {"lowerLeg", "upperLeg", {0.095f, 0.51f, 0.005f}},
    {"foot", "lowerLeg", {0.10f, 0.085f, -0.01f}},
    {"toes", "foot", {0.10f, 0.02f, 0.12f}},
};

std::vector<Joint> makeJoints() {
  std::vector<Joint> out;
  auto index = [&](const std::string& name) {
    for (size_t i = 0; i < out.size(); ++i)
      if (out[i].name == name) return static_cast<int>(i);
    return -1;
  };
  for (const JointSpec& j : kCentre) out.push_back({j.name, index(j.parent), j.position});
  for (const char* side : {".L", ".R"}) {
    const float mirror = std::string(side) == ".L" ? 1.0f : -1.0f;
    for (const JointSpec& j : kSide) {
      const std::string parent = std::string(j.parent);
      const bool centreParent = parent == "head" || parent == "chest" || parent == "hips";
      out.push_back({std::string(j.name) + side, index(centreParent ? parent : parent + side),
                     j.position * glm::vec3(mirror, 1.0f, 1.0f)});
    }
  }
  return out;
}

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

// Weight along a bone segment from `from` to `to`: the owner, blended with its parent near the
// start and with its child near the end, so joints bend smoothly instead of breaking.
WeightFn segment(const std::string& owner, const std::string& parent, const std::string& child, glm::vec3 from, glm::vec3 to) {
  const uint16_t self = jointIndex(owner);
  const uint16_t up = parent.empty() ? self : jointIndex(parent);
  const uint16_t down = child.empty() ? self : jointIndex(child);
  return [=](const glm::vec3& p) {
    const glm::vec3 axis = to - from;
    const float t = glm::dot(p - from, axis) / glm::dot(axis, axis);
    const float wUp = parent.empty() ? 0.0f : 0.5f * (1.0f - smoothstep(-0.05f, 0.22f, t));
    const float wDown = child.empty() ? 0.0f : 0.5f * smoothstep(0.78f, 1.05f, t);
    Influence inf;
    inf.joints = glm::u16vec4(self, up, down, 0);
    inf.weights = glm::vec4(1.0f - wUp - wDown, wUp, wDown, 0.0f);
    return inf;
  };
}

glm::vec3 at(const std::string& joint) { return joints()[jointIndex(joint)].position; }

}  // namespace

const std::vector<Joint>& joints() {
  static const std::vector<Joint> kJoints = makeJoints();
  return kJoints;
}

uint16_t jointIndex(const std::string& name) {
  const auto& js = joints();
  for (size_t i = 0; i < js.size(); ++i)
    if (js[i].name == name) return static_cast<uint16_t>(i);
  throw std::logic_error("mannequin has no joint " + name);
}

std::vector<Part> buildBody() {
  Part shirt{"shirt", {}}, trousers{"trousers", {}}, skin{"skin", {}}, shoes{"shoes", {}};
  // Torso: chest, abdomen and pelvis; the chest carries the breathing scale.
  // crossScale (depth, width): the torso is wider than it is deep.
  shirt.mesh.capsule({0.0f, 1.24f, -0.005f}, {0.0f, 1.37f, -0.01f}, 0.16f, 0.15f,
                     segment("chest", "spine", "neck", at("chest"), at("neck")), 32, 10, glm::vec2(0.66f, 1.0f));
  shirt.mesh.capsule({0.0f, 1.02f, 0.0f}, {0.0f, 1.22f, -0.003f}, 0.142f, 0.152f,
                     segment("spine", "hips", "chest", at("spine"), at("chest")), 32, 10, glm::vec2(0.68f, 1.0f));
  trousers.mesh.ellipsoid({0.0f, 0.975f, 0.0f}, {0.158f, 0.11f, 0.108f}, segment("hips", "", "spine", at("hips"), at("spine")));
  skin.mesh.capsule({0.0f, 1.41f, -0.008f}, {0.0f, 1.585f, 0.0f}, 0.047f, 0.045f,
                    segment("neck", "chest", "head", at("neck"), at("head")));
  skin.mesh.ellipsoid({0.0f, 1.655f, 0.0f}, {0.086f, 0.108f, 0.097f}, rigid(jointIndex("head")), 36, 24);
  // Nose, tipped down a little, and ears.
  const glm::mat3 tip = glm::mat3(glm::vec3(1, 0, 0), glm::vec3(0, 0.96f, 0.28f), glm::vec3(0, -0.28f, 0.96f));
  skin.mesh.ellipsoid({0.0f, 1.628f, 0.094f}, {0.0125f, 0.024f, 0.018f}, rigid(jointIndex("head")), 16, 10, tip);

  for (const std::string side : {".L", ".R"}) {
    const float m = side == ".L" ? 1.0f : -1.0f;
    skin.mesh.ellipsoid({m * 0.086f, 1.64f, -0.005f}, {0.012f, 0.03f, 0.02f}, rigid(jointIndex("head")), 12, 8);
    // Shoulders and sleeves.
    shirt.mesh.capsule({m * 0.06f, 1.405f, -0.005f}, at("upperArm" + side), 0.06f, 0.056f,
                       segment("shoulder" + side, "chest", "upperArm" + side, at("shoulder" + side), at("upperArm" + side)));
    shirt.mesh.capsule(at("upperArm" + side), at("lowerArm" + side), 0.052f, 0.043f,
                       segment("upperArm" + side, "shoulder" + side, "lowerArm" + side, at("upperArm" + side), at("lowerArm" + side)));
    shirt.mesh.capsule(at("lowerArm" + side), at("hand" + side) + glm::vec3(0, 0.02f, 0), 0.042f, 0.034f,
                       segment("lowerArm" + side, "upperArm" + side, "", at("lowerArm" + side), at("hand" + side)));
    // Hand: a flattened palm and two-segment fingers.
    const glm::vec3 wrist = at("hand" + side);
    skin.mesh.capsule(wrist + glm::vec3(0, 0.015f, 0), wrist - glm::vec3(0, 0.01f, 0), 0.026f, 0.026f,
                      segment("hand" + side, "lowerArm" + side, "", wrist + glm::vec3(0, 0.02f, 0), wrist - glm::vec3(0, 0.08f, 0)),
                      16, 6, glm::vec2(1.0f, 0.55f));
    skin.mesh.ellipsoid(wrist + glm::vec3(m * 0.004f, -0.05f, 0.0f), {0.017f, 0.05f, 0.043f}, rigid(jointIndex("hand" + side)), 20, 12);
    for (const std::string finger : {"thumb", "index", "middle", "ring", "pinky"}) {
      const glm::vec3 a = at(finger + "1" + side), b = at(finger + "2" + side);
      const glm::vec3 tipPos = b + (b - a) * (finger == "thumb" ? 0.8f : 0.75f);
      const float r = finger == "thumb" ? 0.0105f : (finger == "pinky" ? 0.0075f : 0.0088f);
      skin.mesh.capsule(a, b, r, r * 0.95f, segment(finger + "1" + side, "hand" + side, finger + "2" + side, a, b), 10, 4);
      skin.mesh.capsule(b, tipPos, r * 0.95f, r * 0.85f, segment(finger + "2" + side, finger + "1" + side, "", b, tipPos), 10, 4);
    }
    // Legs and shoes.
    trousers.mesh.capsule(at("upperLeg" + side), at("lowerLeg" + side), 0.078f, 0.056f,
                          segment("upperLeg" + side, "hips", "lowerLeg" + side, at("upperLeg" + side), at("lowerLeg" + side)));
    trousers.mesh.capsule(at("lowerLeg" + side), at("foot" + side) + glm::vec3(0, 0.03f, 0), 0.054f, 0.042f,
                          segment("lowerLeg" + side, "upperLeg" + side, "foot" + side, at("lowerLeg" + side), at("foot" + side)));
    shoes.mesh.ellipsoid(at("foot" + side) + glm::vec3(0, -0.035f, 0.05f), {0.048f, 0.05f, 0.125f},
                         segment("foot" + side, "lowerLeg" + side, "toes" + side, at("foot" + side), at("toes" + side)), 24, 14);
  }
  return {std::move(shirt), std::move(trousers), std::move(skin), std::move(shoes)};
}

}  // namespace prosody::jobs::mannequin
