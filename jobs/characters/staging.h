// Two or three people on a floor, and the coverage that films them: where each stands and faces,
// the transform that puts a character on its mark, and the cameras of a dialogue scene (a master,
// a single of each, over-the-shoulder pairs), all on one side of the line between the first two
// so each person keeps their side of the frame across the cut.
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "jobs/characters/character.h"
#include "renderer/renderer.h"

namespace prosody::jobs {

// A place on the floor (x, z in metres, y up) and the direction a person there faces, in degrees
// about the vertical from +z (90: towards +x).
struct Mark {
  glm::vec2 at{0.0f};
  float facingDegrees = 0.0f;
};

// People talking stand about 1.2 m apart (personal distance, Hall's 0.45-1.2 m): two face each
// other across the origin on the x axis; three stand on a circle through the corners of an
// equilateral triangle with 1.2 m sides, each facing the centre. Other counts: a circle of the same
// spacing. Throws std::invalid_argument for none.
std::vector<Mark> defaultMarks(size_t people);

// The model-to-world transform that stands `character` on `mark`: its front (characterFacing)
// turned to the mark's facing, its footprint as it stands to perform (the natural base pose, arms
// hanging) centred on the mark, its soles on y = 0.
glm::mat4 placementOn(const Character& character, const Mark& mark);

// One person as the cameras see them: their placement and, in world space, the top of the head,
// the head's base (the head joint, else the top eighth), the soles, its height and half its widest
// horizontal extent, standing in its base pose.
struct Staged {
  glm::mat4 placement{1.0f};
  glm::vec3 crown{0.0f};
  glm::vec3 headBase{0.0f};
  glm::vec3 feet{0.0f};
  float height = 0.0f;
  float radius = 0.0f;
};
Staged stage(const Character& character, const Mark& mark);

// A camera of the coverage. master: everyone (two-shot, or wide for three); single: a medium
// close-up of `subject` from the side of the line the master is on; over: `subject` over the
// shoulder of `over`. Ids name the outputs: "master", "single_<subject>", "over_<over>_<subject>".
struct Shot {
  enum class Kind { Master, Single, Over };
  Kind kind = Kind::Master;
  std::string id;
  size_t subject = 0, over = 0;  // indices into the cast
};
// The master, a single of each person, and with two people the two over-the-shoulder shots.
std::vector<Shot> coverageShots(const std::vector<std::string>& castIds);

// The camera of a shot, for an image of the given aspect ratio (width / height).
render::Camera shotCamera(const Shot& shot, const std::vector<Staged>& cast, float aspect);

// Where a world point lands in a camera's image: x and y in -1..1 (y up), and whether it is in
// front of the camera.
struct ScreenPoint {
  glm::vec2 ndc{0.0f};
  bool inFront = false;
};
ScreenPoint project(const render::Camera& camera, const glm::vec3& world);

}  // namespace prosody::jobs
