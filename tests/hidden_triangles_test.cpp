// HiddenTriangles on hand-built geometry: a closed box that follows the root and a small triangle
// that follows a second joint, so each case's answer can be worked out by hand.
#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

#include "jobs/characters/hidden_triangles.h"

namespace prosody {
namespace {

// A 1 m box about the origin (outward winding unless `inward`), one triangle of 10 cm at `at`;
// `openBox` leaves out the box's last face.
jobs::Character boxAndTriangle(glm::vec3 at, bool inward = false, bool openBox = false) {
  jobs::Character c;
  c.skeleton.names = {"root", "arm"};
  c.skeleton.parents = {anim::kNoParent, 0};
  c.skeleton.rest.resize(2);
  c.skins.push_back({{0, 1}, {glm::mat4(1.0f), glm::mat4(1.0f)}});
  c.boundsMin = glm::vec3(-0.5f, 0.0f, -0.5f);
  c.boundsMax = glm::vec3(0.5f, 1.8f, 0.5f);  // 1.8 m tall: a 1 mm margin
  jobs::Primitive box;
  box.skin = 0;
  for (int i = 0; i < 8; ++i) box.positions.push_back(glm::vec3(i & 1 ? 0.5f : -0.5f, i & 2 ? 0.5f : -0.5f, i & 4 ? 0.5f : -0.5f));
  // Two triangles per face, counter-clockwise seen from outside.
  const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (int f = 0; f < (openBox ? 5 : 6); ++f) {
    const uint32_t* q = faces[f];
    if (inward) box.indices.insert(box.indices.end(), {q[0], q[2], q[1], q[0], q[3], q[2]});
    else box.indices.insert(box.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
  }
  box.normals.assign(8, glm::vec3(0, 1, 0));
  box.joints.assign(8, glm::u16vec4(0));
  box.weights.assign(8, glm::vec4(1, 0, 0, 0));
  jobs::Primitive tri;
  tri.skin = 0;
  tri.positions = {at, at + glm::vec3(0.1f, 0, 0), at + glm::vec3(0, 0.1f, 0)};
  tri.normals.assign(3, glm::vec3(0, 0, 1));
  tri.indices = {0, 1, 2};
  tri.joints.assign(3, glm::u16vec4(1, 0, 0, 0));
  tri.weights.assign(3, glm::vec4(1, 0, 0, 0));
  c.primitives = {box, tri};
  return c;
}

std::vector<anim::Transform> armAt(glm::vec3 offset) {
  std::vector<anim::Transform> pose(2);
  pose[1].translation = offset;
  return pose;
}

TEST(HiddenTriangles, ATriangleInsideAClosedPartIsLeftOutUntilAFrameShowsIt) {
  const jobs::Character c = boxAndTriangle(glm::vec3(0.0f));
  jobs::HiddenTriangles o(c);
  EXPECT_EQ(o.hostCount(), 1u) << "the box; a lone triangle encloses nothing";
  EXPECT_EQ(o.hiddenCount(), 0u) << "nothing is hidden before a frame is seen";
  o.observe(armAt(glm::vec3(0.0f)));
  o.observe(armAt(glm::vec3(0.3f, 0.0f, 0.0f)));  // its far corner at 0.4: still 10 cm inside
  EXPECT_EQ(o.hiddenCount(), 1u);
  EXPECT_TRUE(o.visibleIndices(1).empty());
  EXPECT_EQ(o.visibleIndices(0), c.primitives[0].indices);
  o.observe(armAt(glm::vec3(0.45f, 0.0f, 0.0f)));  // its far corner at 0.55: out of the box
  EXPECT_EQ(o.hiddenCount(), 0u);
  EXPECT_EQ(o.visibleIndices(1), c.primitives[1].indices);
  o.observe(armAt(glm::vec3(0.0f)));  // back inside: shown once is shown for the line
  EXPECT_EQ(o.hiddenCount(), 0u);
}

TEST(HiddenTriangles, TheMarginIsKept) {
  // Its far corner 0.5 mm inside the box's +x face (margin: 1 mm on a 1.8 m figure), then 2 mm.
  for (const auto& [inset, hidden] : {std::pair{0.0005f, 0u}, std::pair{0.002f, 1u}}) {
    const jobs::Character c = boxAndTriangle(glm::vec3(0.4f - inset, 0.0f, 0.0f));
    jobs::HiddenTriangles o(c);
    o.observe(armAt(glm::vec3(0.0f)));
    EXPECT_EQ(o.hiddenCount(), hidden) << inset;
  }
}

TEST(HiddenTriangles, OnlyClosedOutwardOpaqueStillPartsHide) {
  const glm::vec3 inside(0.0f);
  auto hidden = [](const jobs::Character& c) {
    jobs::HiddenTriangles o(c);
    o.observe(armAt(glm::vec3(0.0f)));
    return o.hiddenCount();
  };
  EXPECT_EQ(hidden(boxAndTriangle(inside)), 1u);
  EXPECT_EQ(hidden(boxAndTriangle(inside, true)), 0u) << "inside out";
  EXPECT_EQ(hidden(boxAndTriangle(inside, false, true)), 0u) << "a face missing";
  jobs::Character blended = boxAndTriangle(inside);
  blended.primitives[0].alphaMode = render::AlphaMode::Blend;
  EXPECT_EQ(hidden(blended), 0u) << "a blended box hides nothing";
  jobs::Character morphing = boxAndTriangle(inside);
  morphing.primitives[1].morphCount = 1;
  morphing.primitives[1].morphVertices = {2};
  morphing.primitives[1].morphPositions = {glm::vec3(0.0f, 0.0f, 0.01f)};
  EXPECT_EQ(hidden(morphing), 0u) << "a morph target can move the triangle where no pose shows";
}

TEST(HiddenTriangles, ABoxBentBySkinningStillHidesWhatIsInsideIt) {
  // The box's +x corners follow the arm: moved 0.2 m out, the box stretches and the triangle at
  // the origin stays inside; moved 0.45 m in, its +x faces pass through the triangle.
  jobs::Character c = boxAndTriangle(glm::vec3(0.0f));
  for (int i = 1; i < 8; i += 2) c.primitives[0].joints[size_t(i)] = glm::u16vec4(1, 0, 0, 0);
  jobs::HiddenTriangles stretched(c);
  stretched.observe(armAt(glm::vec3(0.0f)));
  stretched.observe(armAt(glm::vec3(0.2f, 0.0f, 0.0f)));  // the triangle moves with the arm too
  EXPECT_EQ(stretched.hiddenCount(), 1u);
  jobs::Character still = c;
  still.primitives[1].joints.assign(3, glm::u16vec4(0));  // the triangle follows the root
  jobs::HiddenTriangles squashed(still);
  squashed.observe(armAt(glm::vec3(0.0f)));
  squashed.observe(armAt(glm::vec3(-0.45f, 0.0f, 0.0f)));  // the +x faces at x = 0.05, the triangle reaches 0.1
  EXPECT_EQ(squashed.hiddenCount(), 0u);
}

TEST(HiddenTriangles, WeightsThatDoNotSumToOneAreTakenAsTheShaderTakesThem) {
  // The triangle follows the box's own joint, but with 0.99 of it (a quantised weight): with the
  // root moved 10 m (and turned 45 degrees, so that the box's bounds are wider than the box), the
  // shader puts it 10 cm short of where the box went, through the -x face.
  jobs::Character c = boxAndTriangle(glm::vec3(-0.45f, 0.0f, 0.0f));
  c.primitives[1].joints.assign(3, glm::u16vec4(0));
  c.primitives[1].weights.assign(3, glm::vec4(0.99f, 0, 0, 0));
  std::vector<anim::Transform> pose(2);
  pose[0].translation = glm::vec3(10.0f, 0.0f, 0.0f);
  pose[0].rotation = glm::angleAxis(glm::radians(45.0f), glm::vec3(0.0f, 1.0f, 0.0f));
  jobs::HiddenTriangles o(c);
  o.observe(pose);
  EXPECT_EQ(o.hiddenCount(), 0u);
  c.primitives[1].weights.assign(3, glm::vec4(1.0f, 0, 0, 0));  // whole: 5 cm inside
  jobs::HiddenTriangles whole(c);
  whole.observe(pose);
  EXPECT_EQ(whole.hiddenCount(), 1u);
}

}  // namespace
}  // namespace prosody
