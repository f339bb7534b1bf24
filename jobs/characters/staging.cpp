#include "jobs/characters/staging.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "animation/rig.h"
#include "jobs/characters/scene.h"

namespace prosody::jobs {
namespace {

constexpr float kConversationMetres = 1.2f;
constexpr float kFovY = 0.48869219f;  // 28 degrees, as frameCamera

glm::vec3 onFloor(glm::vec2 p) { return glm::vec3(p.x, 0.0f, p.y); }
glm::vec2 flat(const glm::vec3& p) { return glm::vec2(p.x, p.z); }

// A camera at `eye` looking at `target`, its near and far planes from the distance.
render::Camera lookFrom(const glm::vec3& eye, const glm::vec3& target, float aspect) {
  render::Camera cam;
  cam.view = glm::lookAt(eye, target, glm::vec3(0, 1, 0));
  const float distance = std::max(glm::length(target - eye), 1e-3f);
  cam.projection = glm::perspective(kFovY, aspect, std::max(distance * 0.02f, 1e-4f), distance * 20.0f + 10.0f);
  return cam;
}

// The side of the line between the first two people the cameras stand on: perpendicular to it,
// away from a third person where there is one (the master then sees all three).
glm::vec2 cameraSide(const std::vector<Staged>& cast) {
  const glm::vec2 a = flat(cast[0].feet), b = flat(cast[1].feet);
  const glm::vec2 d = b - a;
  const glm::vec2 u = glm::length(d) > 1e-6f ? glm::normalize(d) : glm::vec2(1.0f, 0.0f);
  glm::vec2 n(-u.y, u.x);
  if (cast.size() > 2) {
    glm::vec2 rest(0.0f);
    for (size_t i = 2; i < cast.size(); ++i) rest += flat(cast[i].feet);
    rest /= float(cast.size() - 2);
    if (glm::dot(rest - (a + b) * 0.5f, n) > 0.0f) n = -n;
  }
  return n;
}

// Where a person's eyes are, about a third of the way from the head's base to the crown.
glm::vec3 eyes(const Staged& s) { return s.headBase + (s.crown - s.headBase) * 0.35f; }

render::Camera masterCamera(const std::vector<Staged>& cast, float aspect) {
  const glm::vec2 n = cameraSide(cast);
  const glm::vec2 along(n.y, -n.x);
  // From the crowns down to the waists: the people's extent across the camera and in height.
  float lo = 1e30f, hi = -1e30f, top = -1e30f, waist = 1e30f, nearest = -1e30f;
  glm::vec2 centre(0.0f);
  for (const Staged& s : cast) {
    const float x = glm::dot(flat(s.feet), along);
    lo = std::min(lo, x - s.radius);
    hi = std::max(hi, x + s.radius);
    top = std::max(top, s.crown.y);
    waist = std::min(waist, s.feet.y + 0.5f * s.height);
    nearest = std::max(nearest, glm::dot(flat(s.feet), n) + s.radius);
    centre += flat(s.feet);
  }
  centre /= float(cast.size());
  const float halfTan = std::tan(kFovY / 2);
  const float spanY = (top - waist) * 1.15f, spanX = (hi - lo) * 1.15f;
  const float distance = std::max(spanY / 2 / halfTan, spanX / 2 / (halfTan * aspect));
  const float midX = (lo + hi) / 2;
  const glm::vec2 aim = centre + along * (midX - glm::dot(centre, along));
  const glm::vec3 target(aim.x, waist + spanY / 2, aim.y);
  // From the nearest person's front, not the group's centre: nobody stands inside the lens. Those
  // nearer the camera look larger, so it steps back until every crown, waist and side is inside
  // 95% of the frame.
  float back = std::max(distance, nearest - glm::dot(aim, n) + 0.5f);
  render::Camera cam;
  for (int step = 0; step < 60; ++step, back *= 1.04f) {
    const glm::vec3 eye = target + onFloor(n * back) + glm::vec3(0.0f, 0.04f * spanY, 0.0f);
    cam = lookFrom(eye, target, aspect);
    bool inside = true;
    for (const Staged& s : cast)
      for (const glm::vec3& p : {s.crown, glm::vec3(s.feet.x, waist, s.feet.z), s.feet + glm::vec3(along.x, 0.0f, along.y) * s.radius + glm::vec3(0.0f, s.height * 0.6f, 0.0f),
                                 s.feet - glm::vec3(along.x, 0.0f, along.y) * s.radius + glm::vec3(0.0f, s.height * 0.6f, 0.0f)}) {
        const ScreenPoint sp = project(cam, p);
        inside = inside && sp.inFront && std::abs(sp.ndc.x) <= 0.95f && std::abs(sp.ndc.y) <= 0.95f;
      }
    if (inside) break;
  }
  return cam;
}

// A medium close-up of `s` from the cameras' side, 35 degrees off the line towards the person it
// faces (its partner, or the group's centre), about chest up.
render::Camera singleCamera(const std::vector<Staged>& cast, size_t subject, float aspect) {
  const Staged& s = cast[subject];
  const glm::vec2 n = cameraSide(cast);
  glm::vec2 towards(0.0f);
  for (size_t i = 0; i < cast.size(); ++i)
    if (i != subject) towards += flat(cast[i].feet);
  towards = towards / float(cast.size() - 1) - flat(s.feet);
  const glm::vec2 u = glm::length(towards) > 1e-6f ? glm::normalize(towards) : glm::vec2(0.0f, 1.0f);
  const float angle = glm::radians(35.0f);
  const glm::vec2 dir = glm::normalize(u * std::cos(angle) + n * std::sin(angle));
  const float span = 0.38f * s.height;
  const float distance = (span / 2) / std::tan(kFovY / 2);
  const glm::vec3 target = eyes(s) - glm::vec3(0.0f, 0.2f * span, 0.0f);
  const glm::vec3 eye(target.x + dir.x * distance, eyes(s).y, target.z + dir.y * distance);
  return lookFrom(eye, target, aspect);
}

// `s` over the shoulder of `o`: from behind o, a little to the cameras' side, at o's head height.
render::Camera overCamera(const std::vector<Staged>& cast, size_t subject, size_t over, float aspect) {
  const Staged &s = cast[subject], &o = cast[over];
  const glm::vec2 n = cameraSide(cast);
  const glm::vec2 d = flat(s.feet) - flat(o.feet);
  const glm::vec2 u = glm::length(d) > 1e-6f ? glm::normalize(d) : glm::vec2(0.0f, 1.0f);
  const glm::vec2 at = flat(o.feet) - u * (o.radius + 0.35f) + n * (o.radius + 0.1f);
  const glm::vec3 eye(at.x, o.headBase.y, at.y);
  return lookFrom(eye, eyes(s) - glm::vec3(0.0f, 0.05f * s.height, 0.0f), aspect);
}

}  // namespace

std::vector<Mark> defaultMarks(size_t people) {
  if (people == 0) throw std::invalid_argument("defaultMarks: nobody to place");
  if (people == 1) return {Mark{{0.0f, 0.0f}, 0.0f}};
  if (people == 2) return {Mark{{-kConversationMetres / 2, 0.0f}, 90.0f}, Mark{{kConversationMetres / 2, 0.0f}, -90.0f}};
  // On a circle whose chord between neighbours is the conversational distance, facing the centre:
  // the first two in front (positive z, the first on the left as the cameras see it, as with two),
  // the rest behind them.
  const double step = 2.0 * std::numbers::pi / double(people);
  const double radius = kConversationMetres / (2.0 * std::sin(step / 2.0));
  std::vector<Mark> marks;
  for (size_t i = 0; i < people; ++i) {
    const double a = 1.5 * std::numbers::pi - step / 2.0 + step * double(i);
    const glm::vec2 at(float(radius * std::cos(a)), float(-radius * std::sin(a)));
    marks.push_back(Mark{at, float(glm::degrees(std::atan2(-at.x, -at.y)))});
  }
  return marks;
}

namespace {

// The box of the character as it stands to perform: in its base pose (arms hanging), not the rest
// pose a T-posed rig is authored in, whose arms would push its partner a metre away.
PosedBounds standingBounds(const Character& c) {
  const anim::HumanoidRig rig = humanoidRig(c);
  const PosedBounds b = posedBounds(c, basePoseFor(c, rig, anim::BasePoseSpec{}).local);
  if (b.max.y > b.min.y) return b;
  return PosedBounds{c.boundsMin, c.boundsMax};  // nothing skinned: the rest bounds
}

glm::mat4 placementFrom(const Character& c, const PosedBounds& b, const Mark& mark) {
  const glm::vec3 front = characterFacing(c) * glm::vec3(0, 0, 1);
  const float frontYaw = std::atan2(front.x, front.z);
  const float turn = glm::radians(mark.facingDegrees) - frontYaw;
  const glm::vec3 footprint((b.min.x + b.max.x) / 2, b.min.y, (b.min.z + b.max.z) / 2);
  return glm::translate(glm::mat4(1.0f), onFloor(mark.at)) * glm::rotate(glm::mat4(1.0f), turn, glm::vec3(0, 1, 0)) *
         glm::translate(glm::mat4(1.0f), -footprint);
}

}  // namespace

glm::mat4 placementOn(const Character& c, const Mark& mark) { return placementFrom(c, standingBounds(c), mark); }

Staged stage(const Character& c, const Mark& mark) {
  const PosedBounds b = standingBounds(c);
  Staged s;
  s.placement = placementFrom(c, b, mark);
  const glm::vec3 centre = (b.min + b.max) * 0.5f;
  s.height = std::max(b.max.y - b.min.y, 1e-3f);
  s.radius = 0.5f * std::max(b.max.x - b.min.x, b.max.z - b.min.z);
  float headBase = b.max.y - 0.13f * s.height;
  const anim::HumanoidRig rig = humanoidRig(c);
  if (rig.has(anim::Bone::Head)) {
    std::vector<glm::mat4> model(c.skeleton.size());
    anim::localToModel(c.skeleton, c.skeleton.rest, model);
    const float y = model[size_t(rig[anim::Bone::Head])][3].y;
    if (y > b.min.y + 0.5f * s.height && y < b.max.y) headBase = y;
  }
  s.crown = glm::vec3(s.placement * glm::vec4(centre.x, b.max.y, centre.z, 1.0f));
  s.headBase = glm::vec3(s.placement * glm::vec4(centre.x, headBase, centre.z, 1.0f));
  s.feet = glm::vec3(s.placement * glm::vec4(centre.x, b.min.y, centre.z, 1.0f));
  return s;
}

std::vector<Shot> coverageShots(const std::vector<std::string>& castIds) {
  std::vector<Shot> shots{Shot{Shot::Kind::Master, "master", 0, 0}};
  if (castIds.size() < 2) return shots;
  for (size_t i = 0; i < castIds.size(); ++i) shots.push_back(Shot{Shot::Kind::Single, "single_" + castIds[i], i, i});
  if (castIds.size() == 2)
    for (size_t i = 0; i < 2; ++i) shots.push_back(Shot{Shot::Kind::Over, "over_" + castIds[1 - i] + "_" + castIds[i], i, 1 - i});
  return shots;
}

render::Camera shotCamera(const Shot& shot, const std::vector<Staged>& cast, float aspect) {
  if (cast.size() < 2) throw std::invalid_argument("shotCamera: coverage needs two people or more");
  switch (shot.kind) {
    case Shot::Kind::Single:
      return singleCamera(cast, shot.subject, aspect);
    case Shot::Kind::Over:
      return overCamera(cast, shot.subject, shot.over, aspect);
    case Shot::Kind::Master:
    default:
      return masterCamera(cast, aspect);
  }
}

ScreenPoint project(const render::Camera& camera, const glm::vec3& world) {
  const glm::vec4 clip = camera.projection * camera.view * glm::vec4(world, 1.0f);
  ScreenPoint p;
  p.inFront = clip.w > 1e-6f;
  if (p.inFront) p.ndc = glm::vec2(clip) / clip.w;
  return p;
}

}  // namespace prosody::jobs
