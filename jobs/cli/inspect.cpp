// `prosody inspect CHARACTER [--sheet sheet.png]`: what Prosody found in a character and what each
// layer will do with it, as text, and a contact sheet rendered through the real renderer (front and
// three-quarter views in the rest pose and the base pose, the mouth at aa, O and PP, a blink) so a
// person sees it in one glance.
#include <algorithm>
#include <cstdio>
#include <map>

#include "animation/face_map.h"
#include "jobs/base/error.h"
#include "jobs/characters/scene.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/output.h"
#include "jobs/review/canvas.h"
#include "jobs/runner/params_json.h"

namespace prosody::jobs {
namespace {

using anim::Bone;
using anim::Viseme;

// What each humanoid role drives, for the "missing" line.
const char* roleUse(Bone b) {
  switch (b) {
    case Bone::Hips: return "sway";
    case Bone::Spine: return "sway balance, lean";
    case Bone::Chest: return "breathing, shrug";
    case Bone::Neck: return "nothing yet";
    case Bone::Head: return "nods, tilts, gaze";
    case Bone::Jaw: return "lip sync on a face without mouth morphs";
    case Bone::LeftEye:
    case Bone::RightEye: return "eye gaze and saccades";
    default: return "gestures";
  }
}

std::string join(const std::vector<std::string>& items, const char* sep = ", ") {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}

std::string bindText(const Character& c, const std::vector<anim::MorphBind>& binds) {
  std::vector<std::string> parts;
  for (const anim::MorphBind& b : binds) {
    std::string part = c.morphChannels[size_t(b.channel)];
    if (b.weight != 1.0f) {
      char w[16];
      std::snprintf(w, sizeof(w), " %.2g", double(b.weight));
      part += w;
    }
    parts.push_back(part);
  }
  return parts.empty() ? "-" : join(parts);
}

void printTree(const Character& c, const anim::HumanoidRig& rig) {
  std::vector<std::vector<size_t>> children(c.skeleton.size());
  std::vector<size_t> roots;
  for (size_t j = 0; j < c.skeleton.size(); ++j)
    (c.skeleton.parents[j] == anim::kNoParent ? roots : children[size_t(c.skeleton.parents[j])]).push_back(j);
  std::map<int32_t, std::string> roles;
  for (size_t b = 0; b < anim::kBoneCount; ++b)
    if (rig.joints[b] >= 0) roles[rig.joints[b]] += (roles[rig.joints[b]].empty() ? "" : ",") + std::string(anim::boneName(Bone(b)));
  // Depth first with an explicit stack: the file decides the depth (a chain of 100,000 nodes), so no
  // recursion, and the indent stops growing at kIndentLevels, the level printed beside the name.
  constexpr int kIndentLevels = 32;
  std::vector<std::pair<size_t, int>> stack;
  for (auto r = roots.rbegin(); r != roots.rend(); ++r) stack.emplace_back(*r, 0);
  while (!stack.empty()) {
    const auto [j, depth] = stack.back();
    stack.pop_back();
    const bool skin = j < c.isSkinJoint.size() && c.isSkinJoint[j];
    const auto role = roles.find(int32_t(j));
    const std::string level = depth > kIndentLevels ? "(level " + std::to_string(depth) + ") " : "";
    std::printf("    %*s%s%s%s%s\n", 2 * std::min(depth, kIndentLevels), "", level.c_str(), c.skeleton.names[j].c_str(),
                skin ? " *" : "", role != roles.end() ? (" [" + role->second + "]").c_str() : "");
    for (auto k = children[j].rbegin(); k != children[j].rend(); ++k) stack.emplace_back(*k, depth + 1);
  }
}

// The contact sheet: 4 x 2 tiles of kTile pixels under a header.
constexpr int kTile = 320, kHeader = 56, kColumns = 4, kRows = 2;

struct Tile {
  std::string title, caption;
  CameraPreset camera;
  float azimuth = 0.0f;
  std::vector<float> weights;
  std::vector<anim::Transform> local;
};

void writeSheet(const std::string& path, const std::string& source, const Character& c, const anim::HumanoidRig& rig,
                const anim::FaceMap& face, const anim::BasePose& base) {
  const std::vector<float> rest(c.morphChannels.size(), 0.0f);
  const std::string baseCaption = "base pose, what every layer plays from";
  std::vector<Tile> tiles = {{"front", "rest pose (" + std::string(anim::restPoseClassName(base.restClass)) + ")", CameraPreset::Full, 0.0f, rest, c.skeleton.rest},
                             {"front", baseCaption, CameraPreset::Full, 0.0f, rest, base.local},
                             {"three-quarter", "rest pose", CameraPreset::Full, 35.0f, rest, c.skeleton.rest},
                             {"three-quarter", baseCaption, CameraPreset::Full, 35.0f, rest, base.local}};
  // The jaw scheme turns the jaw joint about the character's left axis, as the performance does.
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, c.skeleton.rest, model);
  const glm::quat facing = characterFacing(c);
  auto mouth = [&](Viseme v) {
    Tile t{std::string(anim::visemeName(v)), "", CameraPreset::Closeup, 0.0f, rest, c.skeleton.rest};
    anim::VisemeWeights w{};
    w[size_t(v)] = 1.0f;
    anim::applyVisemes(face, w, t.weights);
    t.caption = face.jaw ? "jaw joint" : bindText(c, face.visemes[size_t(v)]);
    if (face.jaw && rig.has(Bone::Jaw)) {
      const int32_t j = rig[Bone::Jaw];
      const glm::quat parent = c.skeleton.parents[size_t(j)] == anim::kNoParent ? glm::identity<glm::quat>()
                                                                                 : anim::rotationOf(model[size_t(c.skeleton.parents[size_t(j)])]);
      const glm::quat turn = facing * glm::angleAxis(glm::radians(14.0f * anim::visemeAperture(v)), glm::vec3(1, 0, 0)) * glm::inverse(facing);
      t.local[size_t(j)].rotation = glm::normalize(glm::inverse(parent) * turn * parent * t.local[size_t(j)].rotation);
    }
    if (!face.hasMouth()) t.caption = "no mouth shapes: at rest";
    if (v == Viseme::PP && face.scheme == "vrm") t.caption = "VRM: lips close by releasing the vowels";
    return t;
  };
  tiles.push_back(mouth(Viseme::aa));
  tiles.push_back(mouth(Viseme::O));
  tiles.push_back(mouth(Viseme::PP));
  // A blink with the brows at a full raise: the two eye-region layers in one tile.
  Tile blink{"blink, brows up", "", CameraPreset::Closeup, 0.0f, rest, c.skeleton.rest};
  for (const auto* binds : {&face.blinkLeft, &face.blinkRight, &face.browRaise})
    for (const anim::MorphBind& b : *binds) blink.weights[size_t(b.channel)] = b.weight;
  blink.caption = face.blinkLeft.empty() && face.blinkRight.empty() ? "no blink shapes"
                                                                    : bindText(c, face.blinkLeft) + (face.blinkRight.empty() ? "" : " + " + bindText(c, face.blinkRight));
  blink.caption += face.browRaise.empty() ? "; no brow shapes" : "; " + bindText(c, face.browRaise);
  tiles.push_back(blink);

  render::RendererOptions options;
  options.width = options.height = kTile;
  render::Renderer renderer(options);
  CharacterInstance instance(c, renderer);
  Canvas sheet(kTile * kColumns, kHeader + kTile * kRows, {0.925f, 0.925f, 0.93f});
  std::vector<std::byte> pixels(renderer.frameBytes());
  for (size_t i = 0; i < tiles.size(); ++i) {
    const Tile& t = tiles[i];
    renderer.render(frameCamera(c, t.camera, 1.0f, t.azimuth), stageFor(c), instance.pose(t.local, t.weights), pixels);
    sheet.paste(int(i % kColumns) * kTile, kHeader + int(i / kColumns) * kTile, reinterpret_cast<const uint8_t*>(pixels.data()), kTile, kTile);
  }
  size_t roles = 0;
  for (int32_t j : rig.joints) roles += j >= 0;
  char summary[256];
  std::snprintf(summary, sizeof(summary), "%zu joints, %zu morph targets, %zu of %zu humanoid roles, face: %s, %.2f m tall", c.skeleton.size(),
                c.morphChannels.size(), roles, anim::kBoneCount, face.scheme.c_str(), double(c.boundsMax.y - c.boundsMin.y));
  sheet.text(10, 24, source, 18, {0.1f, 0.1f, 0.1f});
  sheet.text(10, 46, summary, 14, {0.25f, 0.25f, 0.25f});
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int x0 = int(i % kColumns) * kTile, y0 = kHeader + int(i / kColumns) * kTile;
    sheet.text(x0 + 8, y0 + 20, tiles[i].title, 16, {0.05f, 0.05f, 0.05f});
    std::string caption = tiles[i].caption;
    if (caption.size() > 44) caption = caption.substr(0, 41) + "...";
    sheet.text(x0 + 8, y0 + kTile - 10, caption, 12, {0.15f, 0.15f, 0.15f});
  }
  sheet.writePng(path);
}

}  // namespace

int runInspect(const std::string& path, const std::string& sheet, const anim::BasePoseSpec& basePose, const std::string& assetRoot) {
  const Character c = importCharacter(path, assetRoot);
  size_t vertices = 0, triangles = 0;
  for (const Primitive& p : c.primitives) {
    vertices += p.positions.size();
    triangles += p.indices.size() / 3;
  }
  const anim::HumanoidRig rig = humanoidRig(c);
  anim::FaceMap face;
  try {
    face = anim::resolveFaceMap(c.morphChannels, c.expressions, {}, rig.has(Bone::Jaw), c.skeleton.names);
  } catch (const std::invalid_argument& e) {
    throw Error(Exit::DataErr, path + ": " + e.what());
  }

  std::printf("%s\n  %zu joints, %zu skins, %zu primitives, %zu vertices, %zu triangles, %zu textures, %zu morph targets\n", path.c_str(),
              c.skeleton.size(), c.skins.size(), c.primitives.size(), vertices, triangles, c.textures.size(), c.morphChannels.size());
  if (c.primitives.empty()) {  // valid, perhaps, but no character: said as render says it, and nothing more to measure
    std::printf("  %s; prosody render refuses it\n", kNothingToDraw);
    for (const std::string& w : c.warnings) std::printf("  note: %s\n", w.c_str());
    if (!sheet.empty()) throw Error(Exit::DataErr, path + ": " + kNothingToDraw + "; no contact sheet");
    return 0;
  }
  const glm::vec3 forward = characterFacing(c) * glm::vec3(0, 0, 1);
  std::printf("  %.3f m tall, facing (%.2f, %.2f, %.2f); bounds (%.3f, %.3f, %.3f) .. (%.3f, %.3f, %.3f) m\n",
              double(c.boundsMax.y - c.boundsMin.y), double(forward.x), double(forward.y), double(forward.z), c.boundsMin.x, c.boundsMin.y,
              c.boundsMin.z, c.boundsMax.x, c.boundsMax.y, c.boundsMax.z);
  std::printf("  extensions used: %s; required: %s\n", c.extensionsUsed.empty() ? "none" : join(c.extensionsUsed).c_str(),
              c.extensionsRequired.empty() ? "none" : join(c.extensionsRequired).c_str());
  std::printf("  materials (%zu):", c.materials.size());
  for (const MaterialInfo& m : c.materials) {
    std::vector<std::string> traits = {m.alphaMode};
    if (m.doubleSided) traits.push_back("double-sided");
    if (m.textured) traits.push_back("textured");
    traits.insert(traits.end(), m.extensions.begin(), m.extensions.end());
    std::printf(" %s [%s]", m.name.c_str(), join(traits).c_str());
  }
  std::printf("\n");

  size_t found = 0;
  std::vector<std::string> missing;
  for (size_t b = 0; b < anim::kBoneCount; ++b) {
    if (rig.joints[b] >= 0) ++found;
    else missing.push_back(std::string(anim::boneName(Bone(b))) + " (" + roleUse(Bone(b)) + ")");
  }
  std::printf("  humanoid (%zu of %zu roles):", found, anim::kBoneCount);
  for (size_t b = 0; b < anim::kBoneCount; ++b)
    if (rig.joints[b] >= 0) std::printf(" %s=%s", std::string(anim::boneName(Bone(b))).c_str(), c.skeleton.names[size_t(rig.joints[b])].c_str());
  std::printf("\n");
  if (found == 0) std::printf("    none: not a humanoid (only its morph targets can animate)\n");
  else if (!missing.empty()) std::printf("    missing: %s\n", join(missing).c_str());

  std::printf("  face: %s%s\n", face.scheme.c_str(),
              face.scheme == "none" ? " (no mouth morphs and no jaw joint: lip sync is skipped)" : face.jaw ? " (the jaw joint turns with the aperture)" : "");
  if (!face.jaw)
    for (size_t v = 1; v < anim::kVisemeCount && face.hasMouth(); ++v)
      std::printf("    %-3s %s\n", std::string(anim::visemeName(Viseme(v))).c_str(), bindText(c, face.visemes[v]).c_str());
  std::printf("    blink %s | %s\n", bindText(c, face.blinkLeft).c_str(), bindText(c, face.blinkRight).c_str());
  if (!face.browRaise.empty()) {
    std::printf("    brows (%s) %s\n", face.browScheme.c_str(), bindText(c, face.browRaise).c_str());
  } else if (!face.browJoints.empty()) {
    std::vector<std::string> names;
    for (int32_t j : face.browJoints) names.push_back(c.skeleton.names[size_t(j)]);
    std::printf("    brows (joints) %s rise up to 4 mm\n", join(names).c_str());
  } else {
    std::printf("    brows: nothing can raise them (no brow morph target, expression or joint); the brow layer is skipped\n");
  }
  if (!c.expressions.empty()) {
    std::vector<std::string> names;
    for (const anim::Expression& e : c.expressions) names.push_back(e.name + "(" + std::to_string(e.binds.size()) + ")");
    std::printf("  VRM expressions: %s\n", join(names).c_str());
  }
  std::printf("  morph targets:");
  for (const std::string& m : c.morphChannels) std::printf(" %s", m.c_str());
  std::printf("\n  skeleton (* deforms a skin, [role]):\n");
  printTree(c, rig);
  const glm::quat facing = characterFacing(c, rig);
  const std::vector<glm::vec3> centroids = jointCentroids(c);
  const anim::BasePose base = anim::computeBasePose(c.skeleton, rig, facing, centroids, basePose);
  const char* kind = basePose.kind == anim::BasePoseSpec::Kind::Natural ? "natural" : basePose.kind == anim::BasePoseSpec::Kind::Rest ? "rest" : "from the file";
  std::printf("  rest pose: %s; base pose: %s\n", std::string(anim::restPoseClassName(base.restClass)).c_str(), kind);
  for (const std::string& n : base.notes) std::printf("    %s\n", n.c_str());
  const anim::PoseMeasure measured = anim::measurePose(c.skeleton, rig, facing, base.local, centroids);
  for (size_t a = 0; a < 2; ++a)
    if (measured.arms[a].valid)
      std::printf("    %s arm: %.0f deg from the spine, elbow %.0f deg, hand %.2f of the shoulder height below it\n", a == 0 ? "left" : "right",
                  double(measured.arms[a].upperArmToSpineDegrees), double(measured.arms[a].elbowBendDegrees), double(measured.arms[a].handDrop));
  for (const std::string& w : c.warnings) std::printf("  note: %s\n", w.c_str());
  if (!sheet.empty()) {
    writeSheet(sheet, std::filesystem::path(path).filename().string(), c, rig, face, base);
    std::printf("  contact sheet: %s\n", sheet.c_str());
  }
  return 0;
}

Subcommand addInspectCommand(CLI::App& app) {
  struct State {
    std::string inspectPath, inspectSheet, inspectBasePose = "natural", inspectAssetRoot;
  };
  auto s = std::make_shared<State>();
  CLI::App* inspectCmd = app.add_subcommand("inspect", "print a character's skeleton, humanoid and face maps, materials; render a contact sheet");
  inspectCmd->add_option("character", s->inspectPath, "glTF/GLB/VRM file")->required();
  inspectCmd->add_option("--sheet", s->inspectSheet, "sheet.png: front and three-quarter views (rest and base pose), the mouth at aa, O, PP, a blink with the brows raised");
  inspectCmd->add_option("--asset-root", s->inspectAssetRoot, "folder its external buffers and textures may come from (default: its own)");
  inspectCmd->add_option("--base-pose", s->inspectBasePose, "natural, rest or a JSON file of role -> [x, y, z] degrees")->capture_default_str();
  return {inspectCmd, [s] { return runInspect(s->inspectPath, s->inspectSheet, parseBasePose(s->inspectBasePose), s->inspectAssetRoot); }};
}

}  // namespace prosody::jobs
