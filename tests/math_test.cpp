#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "animation/skeleton.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "tests/support.h"

using namespace prosody;

namespace {

float maxAbsDiff(const glm::mat4& a, const glm::mat4& b) {
  float m = 0.0f;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m = std::max(m, std::abs(a[c][r] - b[c][r]));
  return m;
}

[[maybe_unused]] void expectBindPaletteIsIdentity(const jobs::Character& c, float tolerance) {
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, c.skeleton.rest, model);
  for (const anim::SkinBinding& skin : c.skins) {
    std::vector<glm::mat4> palette(skin.joints.size());
    anim::skinPalette(skin, model, palette);
    for (size_t j = 0; j < palette.size(); ++j)
      EXPECT_LT(maxAbsDiff(palette[j], glm::mat4(1.0f)), tolerance) << c.source << " joint " << c.skeleton.names[size_t(skin.joints[j])];
  }
}

}  // namespace

TEST(Quaternion, GltfLayoutIsXyzw) {
  // glTF [x, y, z, w] for 90 degrees about +Z: (0, 0, sin 45, cos 45). It must turn +X into +Y.
  const float s = std::sqrt(0.5f);
  const glm::quat q = anim::quatFromGltf(0.0, 0.0, s, s);
  const glm::vec3 v = q * glm::vec3(1, 0, 0);
  EXPECT_NEAR(v.x, 0.0f, 1e-6f);
  EXPECT_NEAR(v.y, 1.0f, 1e-6f);
  EXPECT_NEAR(v.z, 0.0f, 1e-6f);
  EXPECT_FLOAT_EQ(q.w, s);
  EXPECT_FLOAT_EQ(q.z, s);
}

TEST(Transform, ComposesTranslationRotationScale) {
  anim::Transform t;
  t.translation = {1, 2, 3};
  t.rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  t.scale = {2, 2, 2};
  // (1,0,0) scaled to (2,0,0), rotated about +Y by 90 degrees to (0,0,-2), then moved by (1,2,3).
  const glm::vec4 p = anim::toMatrix(t) * glm::vec4(1, 0, 0, 1);
  EXPECT_NEAR(p.x, 1.0f, 1e-5f);
  EXPECT_NEAR(p.y, 2.0f, 1e-5f);
  EXPECT_NEAR(p.z, 1.0f, 1e-5f);
}

TEST(Skeleton, LocalToModelChainsParentsFirst) {
  anim::Skeleton s;
  s.names = {"root", "child", "grandchild"};
  s.parents = {anim::kNoParent, 0, 1};
  s.rest.resize(3);
  s.rest[0].translation = {0, 1, 0};
  s.rest[1].translation = {0, 1, 0};
  s.rest[1].rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 0, 1));
  s.rest[2].translation = {1, 0, 0};  // along the child's rotated X, i.e. world +Y
  std::vector<glm::mat4> model(3);
  anim::localToModel(s, s.rest, model);
  EXPECT_NEAR(model[2][3].x, 0.0f, 1e-5f);
  EXPECT_NEAR(model[2][3].y, 3.0f, 1e-5f);
  EXPECT_EQ(s.find("child"), 1);
  EXPECT_EQ(s.find("missing"), -1);
}

TEST(Skinning, BindPosePaletteIsIdentityForTheMannequin) {
  expectBindPaletteIsIdentity(jobs::importCharacterFromMemory(jobs::mannequinGlb(), "mannequin"), 1e-5f);
}

TEST(Skinning, BindPosePaletteIsOneRigidTransformForRiggedFigure) {
  // COLLADA2GLTF files keep the Z-up to Y-up turn on an ancestor of the joints, so at the bind pose
  // every palette matrix is that one transform rather than the identity.
  const auto path = test::sharedData("characters/RiggedFigure.glb");
  PROSODY_REQUIRE_DATA(path);
  const jobs::Character c = jobs::importCharacter(path);
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, c.skeleton.rest, model);
  std::vector<glm::mat4> palette(c.skins.at(0).joints.size());
  anim::skinPalette(c.skins[0], model, palette);
  for (size_t j = 1; j < palette.size(); ++j) EXPECT_LT(maxAbsDiff(palette[j], palette[0]), 2e-3f) << j;
  EXPECT_NEAR(glm::determinant(glm::mat3(palette[0])), 1.0f, 1e-3f);
}

TEST(Skinning, PaletteMovesAVertexWithItsJoint) {
  anim::SkinBinding skin;
  skin.joints = {0};
  skin.inverseBind = {glm::translate(glm::mat4(1.0f), glm::vec3(0, -1, 0))};  // joint at y = 1
  const std::vector<glm::mat4> model = {glm::translate(glm::mat4(1.0f), glm::vec3(0, 1, 0)) *
                                        glm::mat4_cast(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 0, 1)))};
  std::vector<glm::mat4> palette(1);
  anim::skinPalette(skin, model, palette);
  // A vertex one metre above the joint swings to one metre to its -X side.
  const glm::vec4 p = palette[0] * glm::vec4(0, 2, 0, 1);
  EXPECT_NEAR(p.x, -1.0f, 1e-5f);
  EXPECT_NEAR(p.y, 1.0f, 1e-5f);
}
