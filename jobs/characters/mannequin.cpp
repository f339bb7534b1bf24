#include "jobs/characters/mannequin.h"

#include <cstring>
#include <map>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <tiny_gltf.h>

#include "jobs/base/error.h"
#include "jobs/characters/mannequin_rig.h"

namespace prosody::jobs {
namespace {

using mannequin::FaceShape;
using mannequin::Part;

struct MaterialSpec {
  const char* name;
  glm::vec3 color;  // linear
  float roughness;
  bool doubleSided = false;  // an open surface seen from either side: the mouth's bowl, from inside
};
constexpr MaterialSpec kMaterials[] = {
    {"skin", {0.56f, 0.40f, 0.31f}, 0.62f},    {"shirt", {0.12f, 0.19f, 0.31f}, 0.85f},
    {"trousers", {0.085f, 0.085f, 0.10f}, 0.85f}, {"shoes", {0.035f, 0.03f, 0.028f}, 0.45f},
    {"lips", {0.40f, 0.16f, 0.14f}, 0.5f},     {"mouth", {0.05f, 0.012f, 0.012f}, 0.95f, true},
    {"teeth", {0.78f, 0.76f, 0.70f}, 0.35f},    {"brows", {0.045f, 0.032f, 0.024f}, 0.9f},
    {"eyeWhite", {0.80f, 0.80f, 0.77f}, 0.2f}, {"iris", {0.045f, 0.027f, 0.016f}, 0.15f},
};

// Oculus viseme shapes as mouth parameters (Oculus viseme reference images; a wide open "aa",
// rounded "O"/"U", lips pressed for "PP", lower lip tucked for "FF").
std::vector<std::pair<std::string, FaceShape>> targetShapes() {
  auto shape = [](float width, float upper, float lower, float protrude, float round) {
    FaceShape s;
    s.width = width;
    s.upper = upper;
    s.lower = lower;
    s.protrude = protrude;
    s.round = round;
    return s;
  };
  FaceShape pp = shape(0.96f, 0.0f, 0.0f, 0.0015f, 0.0f);
  pp.press = 1.0f;
  FaceShape ff = shape(1.0f, 0.0025f, 0.001f, 0.0f, 0.0f);
  ff.tuck = 1.0f;
  FaceShape blinkL, blinkR, brow;
  blinkL.blinkLeft = 1.0f;
  blinkR.blinkRight = 1.0f;
  brow.browUp = 1.0f;
  return {
      {"viseme_sil", FaceShape{}},
      {"viseme_PP", pp},
      {"viseme_FF", ff},
      {"viseme_TH", shape(1.0f, 0.003f, 0.006f, 0.0f, 0.0f)},
      {"viseme_DD", shape(1.0f, 0.0035f, 0.009f, 0.0f, 0.0f)},
      {"viseme_kk", shape(1.0f, 0.004f, 0.012f, 0.0f, 0.0f)},
      {"viseme_CH", shape(0.84f, 0.0045f, 0.008f, 0.006f, 0.45f)},
      {"viseme_SS", shape(1.06f, 0.0028f, 0.0035f, 0.0f, 0.0f)},
      {"viseme_nn", shape(1.0f, 0.003f, 0.0075f, 0.0f, 0.0f)},
      {"viseme_RR", shape(0.80f, 0.004f, 0.008f, 0.005f, 0.55f)},
      {"viseme_aa", shape(1.04f, 0.006f, 0.022f, 0.0f, 0.0f)},
      {"viseme_E", shape(1.14f, 0.0045f, 0.012f, 0.0f, 0.0f)},
      {"viseme_I", shape(1.16f, 0.0032f, 0.0075f, 0.0f, 0.0f)},
      {"viseme_O", shape(0.74f, 0.007f, 0.016f, 0.006f, 0.85f)},
      {"viseme_U", shape(0.60f, 0.004f, 0.0075f, 0.010f, 1.0f)},
      {"jawOpen", shape(1.0f, 0.0015f, 0.024f, 0.0f, 0.0f)},
      {"eyeBlinkLeft", blinkL},
      {"eyeBlinkRight", blinkR},
      {"browInnerUp", brow},
  };
}

class GltfWriter {
 public:
  tinygltf::Model model;

  GltfWriter() {
    model.asset.version = "2.0";
    model.asset.generator = "Prosody mannequin";
    model.buffers.emplace_back();
  }

  int view(const void* data, size_t bytes, int target) {
    std::vector<unsigned char>& buf = model.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = bytes;
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model.bufferViews.push_back(v);
    return static_cast<int>(model.bufferViews.size() - 1);
  }

  int accessor(const void* data, size_t count, int type, int componentType, int target, bool minMax = false) {
    const size_t comps = size_t(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(type)));
    const size_t size = size_t(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(componentType)));
    tinygltf::Accessor a;
    a.bufferView = view(data, count * comps * size, target);
    a.count = count;
    a.type = type;
    a.componentType = componentType;
    if (minMax) {  // float VEC3 only (POSITION requires bounds)
      const auto* f = static_cast<const float*>(data);
      a.minValues.assign(comps, 1e30);
      a.maxValues.assign(comps, -1e30);
      for (size_t i = 0; i < count; ++i)
        for (size_t c = 0; c < comps; ++c) {
          a.minValues[c] = std::min<double>(a.minValues[c], f[i * comps + c]);
          a.maxValues[c] = std::max<double>(a.maxValues[c], f[i * comps + c]);
        }
    }
    model.accessors.push_back(a);
    return static_cast<int>(model.accessors.size() - 1);
  }

  int material(const std::string& name) {
    for (size_t i = 0; i < model.materials.size(); ++i)
      if (model.materials[i].name == name) return static_cast<int>(i);
    for (const MaterialSpec& m : kMaterials) {
      if (name != m.name) continue;
      tinygltf::Material mat;
      mat.name = m.name;
      mat.pbrMetallicRoughness.baseColorFactor = {m.color.r, m.color.g, m.color.b, 1.0};
      mat.pbrMetallicRoughness.metallicFactor = 0.0;
      mat.pbrMetallicRoughness.roughnessFactor = m.roughness;
      mat.doubleSided = m.doubleSided;
      model.materials.push_back(mat);
      return static_cast<int>(model.materials.size() - 1);
    }
    throw Error(Exit::Software, "mannequin: unknown material " + name);
  }

  tinygltf::Primitive primitive(const Part& part) {
    const MeshBuilder& m = part.mesh;
    tinygltf::Primitive p;
    p.mode = TINYGLTF_MODE_TRIANGLES;
    p.attributes["POSITION"] = accessor(m.positions.data(), m.positions.size(), TINYGLTF_TYPE_VEC3,
                                        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    p.attributes["NORMAL"] = accessor(m.normals.data(), m.normals.size(), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                      TINYGLTF_TARGET_ARRAY_BUFFER);
    // Unused influence slots point at joint 0, as the glTF validator asks (ACCESSOR_JOINTS_USED_ZERO_WEIGHT).
    std::vector<glm::u16vec4> joints = m.joints;
    for (size_t i = 0; i < joints.size(); ++i)
      for (int k = 0; k < 4; ++k)
        if (m.weights[i][k] == 0.0f) joints[i][k] = 0;
    p.attributes["JOINTS_0"] = accessor(joints.data(), joints.size(), TINYGLTF_TYPE_VEC4,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TARGET_ARRAY_BUFFER);
    p.attributes["WEIGHTS_0"] = accessor(m.weights.data(), m.weights.size(), TINYGLTF_TYPE_VEC4,
                                         TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER);
    p.indices = accessor(m.indices.data(), m.indices.size(), TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                         TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    p.material = material(part.material);
    return p;
  }
};

}  // namespace

const std::vector<std::string>& mannequinMorphNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const auto& [name, shape] : targetShapes()) names.push_back(name);
    return names;
  }();
  return kNames;
}

std::vector<uint8_t> mannequinGlb() {
  GltfWriter w;
  tinygltf::Model& model = w.model;
  const auto& joints = mannequin::joints();

  // Joint nodes: identity rest rotations, translations relative to the parent.
  std::vector<glm::mat4> inverseBind;
  for (size_t i = 0; i < joints.size(); ++i) {
    tinygltf::Node n;
    n.name = joints[i].name;
    const glm::vec3 local = joints[i].parent < 0 ? joints[i].position : joints[i].position - joints[size_t(joints[i].parent)].position;
    n.translation = {local.x, local.y, local.z};
    model.nodes.push_back(n);
    inverseBind.push_back(glm::translate(glm::mat4(1.0f), -joints[i].position));
  }
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].parent >= 0) model.nodes[size_t(joints[i].parent)].children.push_back(static_cast<int>(i));

  tinygltf::Skin skin;
  skin.name = "mannequin";
  for (size_t i = 0; i < joints.size(); ++i) skin.joints.push_back(static_cast<int>(i));
  skin.skeleton = 0;
  skin.inverseBindMatrices = w.accessor(inverseBind.data(), inverseBind.size(), TINYGLTF_TYPE_MAT4, TINYGLTF_COMPONENT_TYPE_FLOAT, 0);
  model.skins.push_back(skin);

  auto addMeshNode = [&](const std::string& name, tinygltf::Mesh mesh) {
    mesh.name = name;
    model.meshes.push_back(std::move(mesh));
    tinygltf::Node n;
    n.name = name;
    n.mesh = static_cast<int>(model.meshes.size() - 1);
    n.skin = 0;
    model.nodes.push_back(n);
    return static_cast<int>(model.nodes.size() - 1);
  };

  tinygltf::Mesh body;
  for (const Part& part : mannequin::buildBody()) body.primitives.push_back(w.primitive(part));
  const int bodyNode = addMeshNode("body", body);

  tinygltf::Mesh eyes;
  for (const Part& part : mannequin::buildEyes()) eyes.primitives.push_back(w.primitive(part));
  const int eyesNode = addMeshNode("eyes", eyes);

  // Face with morph targets: each target is the face built with that shape minus the neutral face.
  const std::vector<Part> neutral = mannequin::buildFace(FaceShape{});
  tinygltf::Mesh face;
  for (const Part& part : neutral) face.primitives.push_back(w.primitive(part));
  tinygltf::Value::Array names;
  for (const auto& [name, shape] : targetShapes()) {
    const std::vector<Part> posed = mannequin::buildFace(shape);
    for (size_t p = 0; p < neutral.size(); ++p) {
      const MeshBuilder &a = neutral[p].mesh, &b = posed[p].mesh;
      std::vector<glm::vec3> dp(a.positions.size()), dn(a.normals.size());
      for (size_t i = 0; i < dp.size(); ++i) {
        dp[i] = b.positions[i] - a.positions[i];
        dn[i] = b.normals[i] - a.normals[i];
      }
      std::map<std::string, int> target;
      target["POSITION"] = w.accessor(dp.data(), dp.size(), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                      TINYGLTF_TARGET_ARRAY_BUFFER, true);
      target["NORMAL"] = w.accessor(dn.data(), dn.size(), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER);
      face.primitives[p].targets.push_back(target);
    }
    names.emplace_back(name);
    face.weights.push_back(0.0);
  }
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(names);
  face.extras = tinygltf::Value(extras);
  const int faceNode = addMeshNode("face", face);

  tinygltf::Scene scene;
  scene.name = "mannequin";
  scene.nodes = {0, bodyNode, eyesNode, faceNode};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  model.buffers[0].name = "mannequin";

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true)) throw Error(Exit::Software, "mannequin: tinygltf could not write the GLB");
  const std::string bytes = out.str();
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

}  // namespace prosody::jobs
