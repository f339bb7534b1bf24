#include "jobs/runner/bake.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/characters/glb_container.h"
#include "jobs/characters/gltf_meshopt.h"
#include "jobs/characters/mannequin.h"
#include "jobs/characters/texture_image.h"
#include "jobs/media/output.h"
#include "jobs/runner/params_json.h"

namespace prosody::jobs {
namespace {

std::string readWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(Exit::NoInput, path.string() + ": cannot open for reading");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

int appendAccessor(tinygltf::Model& m, const std::vector<float>& data, int type, bool minMax) {
  if (m.buffers.empty()) m.buffers.emplace_back();
  std::vector<unsigned char>& buf = m.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buf.size();
  view.byteLength = data.size() * sizeof(float);
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  buf.insert(buf.end(), bytes, bytes + view.byteLength);
  m.bufferViews.push_back(view);
  tinygltf::Accessor a;
  a.bufferView = static_cast<int>(m.bufferViews.size() - 1);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = type;
  const size_t comps = size_t(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(type)));
  a.count = data.size() / comps;
  if (minMax) {  // glTF requires bounds on animation inputs
    a.minValues = {data.front()};
    a.maxValues = {data.back()};
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

// An image's stored bytes: its bufferView's slice of the (single) buffer, or the file its relative
// URI names beside the source; empty for a data URI or anything unreadable.
std::vector<uint8_t> imageBytes(const tinygltf::Model& m, const tinygltf::Image& image, const std::filesystem::path& dir) {
  if (image.bufferView >= 0 && size_t(image.bufferView) < m.bufferViews.size()) {
    const tinygltf::BufferView& v = m.bufferViews[size_t(image.bufferView)];
    if (v.buffer < 0 || size_t(v.buffer) >= m.buffers.size()) return {};
    const std::vector<unsigned char>& buf = m.buffers[size_t(v.buffer)].data;
    if (v.byteOffset > buf.size() || v.byteLength > buf.size() - v.byteOffset) return {};
    return std::vector<uint8_t>(buf.begin() + std::ptrdiff_t(v.byteOffset), buf.begin() + std::ptrdiff_t(v.byteOffset + v.byteLength));
  }
  if (image.uri.empty() || image.uri.rfind("data:", 0) == 0 || dir.empty()) return {};
  std::ifstream in(dir / image.uri, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// EXT_texture_webp rewritten as core glTF, which allows PNG and JPEG only: each WebP image decoded
// (libwebp) and stored as a PNG in the BIN chunk, under the same index, so every texture samples
// it through its plain `source`, and the extension leaves extensionsUsed and extensionsRequired.
// Blender 3.4's importer refuses a file that requires EXT_texture_webp; a WebP beside a PNG
// fallback would double the textures' bytes for the importers that read either.
void rewriteWebpAsPng(tinygltf::Model& m, const std::filesystem::path& dir, const std::string& file) {
  bool rewrote = false;
  for (size_t i = 0; i < m.images.size(); ++i) {
    tinygltf::Image& image = m.images[i];
    const std::vector<uint8_t> bytes = imageBytes(m, image, dir);
    if (!isWebp(bytes)) continue;
    const std::optional<RgbaImage> pixels = decodeWebp(bytes);
    if (!pixels) throw Error(Exit::DataErr, file + ": /images/" + std::to_string(i) + ": a WebP image libwebp cannot decode");
    const std::vector<uint8_t> png = encodePng(pixels->rgba.data(), pixels->width, pixels->height, file + ": /images/" + std::to_string(i));
    std::vector<unsigned char>& bin = m.buffers[0].data;
    while (bin.size() % 4) bin.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bin.size();
    view.byteLength = png.size();
    bin.insert(bin.end(), png.begin(), png.end());
    // The WebP's own view, pointed at the PNG where no other image shares it (no unused view is
    // left behind); a new view otherwise.
    const bool shared = image.bufferView >= 0 && std::count_if(m.images.begin(), m.images.end(), [&](const tinygltf::Image& o) {
                                                    return o.bufferView == image.bufferView;
                                                  }) > 1;
    if (image.bufferView >= 0 && !shared) {
      m.bufferViews[size_t(image.bufferView)] = view;
    } else {
      m.bufferViews.push_back(view);
      image.bufferView = int(m.bufferViews.size() - 1);
    }
    image.uri.clear();
    image.mimeType = "image/png";
    rewrote = true;
  }
  for (tinygltf::Texture& t : m.textures) {
    const auto ext = t.extensions.find("EXT_texture_webp");
    if (ext == t.extensions.end()) continue;
    const tinygltf::Value& webp = ext->second.Get("source");
    if (t.source < 0 && webp.IsInt() && webp.Get<int>() >= 0 && size_t(webp.Get<int>()) < m.images.size())
      t.source = webp.Get<int>();  // no fallback: the WebP, now a PNG
    t.extensions.erase(ext);
  }
  if (!rewrote && std::find(m.extensionsUsed.begin(), m.extensionsUsed.end(), "EXT_texture_webp") == m.extensionsUsed.end()) return;
  for (auto* list : {&m.extensionsUsed, &m.extensionsRequired}) list->erase(std::remove(list->begin(), list->end(), "EXT_texture_webp"), list->end());
}

}  // namespace

double round3(double x) { return std::round(x * 1000.0) / 1000.0; }

// The review metrics as the event log and the bake report carry them.
nlohmann::ordered_json reviewJson(const ReviewMetrics& r) {
  nlohmann::ordered_json j;
  j["audioSeconds"] = round3(r.audioSeconds);
  j["referenceSeconds"] = round3(r.referenceSeconds);
  j["outputSeconds"] = round3(r.outputSeconds);
  j["gesturesPer10s"] = round3(r.gesturesPer10s);
  j["nodsPer10s"] = round3(r.nodsPer10s);
  j["stillness"] = {{"render", round3(r.renderStillness)}, {"actor", round3(r.actorStillness)}};
  j["motionCorrelation"] = round3(r.motionCorrelation);
  j["bestLag"] = {{"seconds", round3(r.bestLagSeconds)}, {"correlation", round3(r.bestLagCorrelation)}};
  j["beatAlignment"] = {{"render", round3(r.renderBeatAlignment)}, {"actor", round3(r.actorBeatAlignment)}};
  const FaceComparison& f = r.face;
  if (f.tracked) {
    j["face"] = {{"faceShare", round3(f.faceShare)},
                 {"lipSync", {{"offsetMs", round3(f.lipSyncOffsetMs)}, {"correlation", round3(f.lipSyncCorrelation)}}},
                 {"mouthCorrelation", round3(f.mouthCorrelation)},
                 {"nodsPer10s", {{"render", round3(f.renderNodsPer10s)}, {"actor", round3(f.actorNodsPer10s)}}},
                 {"headVelocity",
                  {{"pitch", {{"correlation", round3(f.pitchCorrelation)}, {"bestCorrelation", round3(f.pitchBestCorrelation)}, {"bestLagSeconds", round3(f.pitchBestLagSeconds)}}},
                   {"roll", {{"correlation", round3(f.rollCorrelation)}, {"bestCorrelation", round3(f.rollBestCorrelation)}, {"bestLagSeconds", round3(f.rollBestLagSeconds)}}}}},
                 {"powerAbove3Hz", {{"render", round3(f.renderHighPowerShare)}, {"actor", round3(f.actorHighPowerShare)}}},
                 {"brows",
                  {{"raisesPer10s", {{"render", round3(f.renderBrowRaisesPer10s)}, {"actor", round3(f.actorBrowRaisesPer10s)}}},
                   {"raisesOnPitchAccents", {{"render", round3(f.renderBrowRaisesOnAccents)}, {"actor", round3(f.actorBrowRaisesOnAccents)}}},
                   {"pitchAccents", f.pitchAccents},
                   {"actorHeightSd", round3(f.actorBrowSd)},
                   {"correlation", round3(f.browCorrelation)},
                   {"bestCorrelation", round3(f.browBestCorrelation)},
                   {"bestLagSeconds", round3(f.browBestLagSeconds)}}}};
  } else {
    j["face"] = {{"tracked", false}, {"note", f.note}};
  }
  return j;
}

nlohmann::ordered_json alignmentJson(const AlignmentScore& j, bool used, bool trusted) {
  nlohmann::ordered_json doc;
  doc["score"] = round3(j.score);
  doc["threshold"] = kAlignmentThreshold;
  doc["acousticGap"] = round3(j.acousticGap);
  doc["implausibleWords"] = round3(j.implausibleShare);
  doc["used"] = used;
  if (trusted) doc["trusted"] = true;  // used whatever the score: the audio was spoken from it
  return doc;
}

void writeEvents(const std::filesystem::path& path, const anim::Performance& p, const anim::PerformanceParams& params,
                 const BakeInfo& info, const ReviewMetrics* review) {
  nlohmann::ordered_json doc;
  doc["audio"] = info.audio;
  doc["fps"] = info.fps;
  doc["frames"] = info.frames;
  doc["style"] = info.style;
  std::map<std::string, int> counts;
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const anim::PerformanceEvent& e : p.events()) {
    ++counts[e.kind];
    nlohmann::ordered_json j;
    j["kind"] = e.kind;
    if (!e.name.empty()) j["name"] = e.name;
    j["start"] = e.start;
    j["peak"] = e.peak;
    j["end"] = e.end;
    if (e.kind == "nod" || e.kind == "tilt" || e.kind == "weightShift") j["degrees"] = e.degrees;
    if (e.kind == "brow") j["weight"] = e.weight;
    j["trigger"] = {{"loudness", e.loudness}, {"movingAverage", e.average}, {"broadband", e.broadband}, {"semitones", e.semitones}};
    events.push_back(std::move(j));
  }
  doc["counts"] = counts;
  std::vector<std::string> warnings = p.warnings();
  warnings.insert(warnings.end(), info.notes.begin(), info.notes.end());
  doc["warnings"] = warnings;
  doc["params"] = paramsToJson(params);
  doc["events"] = std::move(events);
  // Voice activity per frame: the probability (two decimals) and the speech segments it decided.
  nlohmann::ordered_json probability = nlohmann::ordered_json::array(), segments = nlohmann::ordered_json::array();
  size_t speechFrames = 0;
  for (size_t i = 0; i < info.speech.size(); ++i) {
    probability.push_back(std::round(double(info.speechProbability[i]) * 100.0) / 100.0);
    speechFrames += info.speech[i];
    if (info.speech[i] && (i == 0 || !info.speech[i - 1])) {
      size_t end = i;
      while (end < info.speech.size() && info.speech[end]) ++end;
      segments.push_back({round3(double(i) / info.fps), round3(double(end) / info.fps)});
    }
  }
  doc["voiceActivity"] = {{"gates", info.speechGates}, {"speechSeconds", round3(double(speechFrames) / info.fps)},
                          {"segments", std::move(segments)}, {"probability", std::move(probability)}};
  // Lip sync: where the shapes came from, which face scheme took them, and the shape sequence.
  nlohmann::ordered_json cues = nlohmann::ordered_json::array();
  for (const anim::VisemeCue& c : p.visemes().cues)
    cues.push_back({{"viseme", anim::visemeName(c.viseme)}, {"start", round3(c.start)}, {"end", round3(c.end)}});
  doc["lipSync"] = {{"source", p.visemes().source}, {"faceScheme", p.face().scheme}, {"cues", std::move(cues)}};
  if (info.alignment) doc["lipSync"]["transcript"] = alignmentJson(*info.alignment, info.transcriptUsed, info.transcriptTrusted);
  if (review) doc["review"] = reviewJson(*review);
  writeJsonAtomically(path, doc);
}

namespace {

// The character's file as tinygltf reads it, images passed through as the file stores them (a
// bufferView or a URI), never decoded: WebP and KTX2 textures need no decoder to be copied. A GLB
// is read as the importer reads it: meshopt-compressed buffer views decoded first (the written file
// carries them plain and drops EXT_meshopt_compression).
tinygltf::Model loadSourceModel(tinygltf::TinyGLTF& loader, const std::optional<std::filesystem::path>& source) {
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) { return true; },
                        nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok;
  if (!source) {
    const std::vector<uint8_t> glb = mannequinGlb();
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), static_cast<unsigned>(glb.size()));
  } else if (source->extension() == ".gltf") {
    ok = loader.LoadASCIIFromFile(&model, &err, &warn, source->string());
  } else {
    const std::string bytes = readWholeFile(*source);
    const std::span<const uint8_t> file(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    const GlbChunks chunks = checkGlb(file, source->string());
    const std::vector<uint8_t> plain = decompressMeshopt(chunks, nlohmann::json::parse(chunks.json.begin(), chunks.json.end()), source->string());
    const std::span<const uint8_t> glb = plain.empty() ? chunks.glb : std::span<const uint8_t>(plain);
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), static_cast<unsigned>(glb.size()), source->parent_path().string());
  }
  if (!ok) throw Error(Exit::DataErr, (source ? source->string() : std::string("mannequin")) + ": " + err);
  return model;
}

// One buffer, so the GLB's BIN chunk holds everything: tinygltf would write any second buffer
// (a decoded meshopt fallback, say) as a base64 data URI, a third larger and flagged by validators.
void mergeBuffers(tinygltf::Model& model) {
  for (size_t b = 1; b < model.buffers.size(); ++b) {
    std::vector<unsigned char>& bin = model.buffers[0].data;
    while (bin.size() % 16) bin.push_back(0);
    const size_t offset = bin.size();
    bin.insert(bin.end(), model.buffers[b].data.begin(), model.buffers[b].data.end());
    for (tinygltf::BufferView& v : model.bufferViews)
      if (v.buffer == int(b)) {
        v.buffer = 0;
        v.byteOffset += offset;
      }
  }
  if (model.buffers.size() > 1) model.buffers.resize(1);
  if (model.buffers.empty()) model.buffers.emplace_back();
  model.buffers[0].uri.clear();
}

// The performance's animation: one key per video frame, LINEAR, for every joint that moves and
// every mesh node whose morph weights do.
tinygltf::Animation bakeAnimation(tinygltf::Model& model, const Character& c, const anim::Performance& p, const BakeInfo& info) {
  const uint32_t frames = info.frames;
  std::vector<anim::Transform> local(c.skeleton.size());
  std::vector<float> weights(c.morphChannels.size());
  std::vector<std::vector<anim::Transform>> poses(frames);
  std::vector<std::vector<float>> channelWeights(frames);
  anim::Performance::Scratch scratch;
  for (uint32_t f = 0; f < frames; ++f) {
    p.evaluate(f, local, weights, scratch);
    poses[f] = local;
    channelWeights[f] = weights;
  }
  std::vector<float> times(frames);
  for (uint32_t f = 0; f < frames; ++f) times[f] = static_cast<float>(double(f) / info.fps);

  tinygltf::Animation anim;
  anim.name = "prosody";
  const int input = appendAccessor(model, times, TINYGLTF_TYPE_SCALAR, true);
  auto addChannel = [&](int node, const char* pathName, const std::vector<float>& values, int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = appendAccessor(model, values, type, false);
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(anim.samplers.size() - 1);
    channel.target_node = node;
    channel.target_path = pathName;
    anim.channels.push_back(channel);
  };
  for (size_t j = 0; j < c.skeleton.size(); ++j) {
    const anim::Transform& rest = c.skeleton.rest[j];
    bool rotates = false, scales = false, translates = false;  // translation: the weight shift's hips, brow joints
    for (const auto& pose : poses) {
      rotates = rotates || pose[j].rotation != rest.rotation;
      scales = scales || pose[j].scale != rest.scale;
      translates = translates || pose[j].translation != rest.translation;
    }
    if (translates) {
      std::vector<float> t;
      for (const auto& pose : poses) t.insert(t.end(), {pose[j].translation.x, pose[j].translation.y, pose[j].translation.z});
      addChannel(c.jointNode[j], "translation", t, TINYGLTF_TYPE_VEC3);
    }
    if (rotates) {
      std::vector<float> q;
      for (const auto& pose : poses) q.insert(q.end(), {pose[j].rotation.x, pose[j].rotation.y, pose[j].rotation.z, pose[j].rotation.w});
      addChannel(c.jointNode[j], "rotation", q, TINYGLTF_TYPE_VEC4);
    }
    if (scales) {
      std::vector<float> s;
      for (const auto& pose : poses) s.insert(s.end(), {pose[j].scale.x, pose[j].scale.y, pose[j].scale.z});
      addChannel(c.jointNode[j], "scale", s, TINYGLTF_TYPE_VEC3);
    }
  }
  // Morph weights: one curve per mesh node, its targets in the mesh's order.
  std::map<int, const Primitive*> meshNodes;
  for (const Primitive& prim : c.primitives)
    if (prim.morphCount > 0 && prim.node >= 0) meshNodes.emplace(c.jointNode[size_t(prim.node)], &prim);
  for (const auto& [node, prim] : meshNodes) {
    std::vector<float> w;
    bool moves = false;
    for (uint32_t f = 0; f < frames; ++f)
      for (uint32_t t = 0; t < prim->morphCount; ++t) {
        const float v = channelWeights[f][size_t(prim->morphChannels[t])];
        moves = moves || v != 0.0f;
        w.push_back(v);
      }
    if (moves) addChannel(node, "weights", w, TINYGLTF_TYPE_SCALAR);
  }
  return anim;
}

}  // namespace

void writeAnimatedGlb(const std::filesystem::path& path, const std::optional<std::filesystem::path>& source,
                      const Character& c, const anim::Performance& p, const BakeInfo& info) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model = loadSourceModel(loader, source);
  mergeBuffers(model);
  rewriteWebpAsPng(model, source ? source->parent_path() : std::filesystem::path(), source ? source->string() : std::string("mannequin"));
  model.animations = {bakeAnimation(model, c, p, info)};
  model.asset.generator = "Prosody (performance baked from " + info.audio + ")";

  std::ostringstream out;
  if (!loader.WriteGltfSceneToStream(&model, out, false, true))
    throw Error(Exit::Software, path.string() + ": tinygltf could not write the GLB");
  const std::string bytes = out.str();
  writeFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace prosody::jobs
