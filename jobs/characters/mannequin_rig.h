// Internal to the mannequin: its joints and geometry builders.
#pragma once

#include <string>
#include <vector>

#include "jobs/characters/mesh_builder.h"

namespace prosody::jobs::mannequin {

struct Joint {
  std::string name;
  int parent;          // index, -1 for the root
  glm::vec3 position;  // world position at rest (m); every rest rotation is identity
};

const std::vector<Joint>& joints();
uint16_t jointIndex(const std::string& name);

// Body parts by material.
struct Part {
  std::string material;
  MeshBuilder mesh;
};
std::vector<Part> buildBody();

// Face parameters: one topology, deformed by these, gives every morph target as a difference.
struct FaceShape {
  float width = 1.0f;      // mouth width scale
  float upper = 0.0012f;   // upper lip lift from the mouth line (m)
  float lower = 0.0012f;   // lower lip drop (m)
  float protrude = 0.0f;   // lips forward (m)
  float round = 0.0f;      // 0 flat .. 1 rounded, narrower mouth
  float tuck = 0.0f;       // lower lip up and in under the upper teeth (FF)
  float press = 0.0f;      // lips pressed together, thicker (PP)
  float blinkLeft = 0.0f;  // 0 open .. 1 closed
  float blinkRight = 0.0f;
  float browUp = 0.0f;     // 0 .. 1
};
// Face parts by material; vertex order is fixed for any FaceShape.
std::vector<Part> buildFace(const FaceShape& shape);
std::vector<Part> buildEyes();

}  // namespace prosody::jobs::mannequin
