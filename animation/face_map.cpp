#include "animation/face_map.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>
#include <string_view>

namespace prosody::anim {
namespace {

using V = Viseme;

struct Named {
  std::string_view name;
  float weight;
};
struct Row {
  Viseme viseme;
  std::initializer_list<Named> binds;
};

// Rocketbox / VALID: one shape per phoneme class; the teeth mesh has a "t_" twin of each.
const std::initializer_list<Row> kRocketbox = {
    {V::PP, {{"MPB_Up_h", 1.0f}, {"MPB_Down_h", 1.0f}}}, {V::FF, {{"FV_h", 1.0f}}},
    {V::TH, {{"TD_I_h", 0.7f}}},                        {V::DD, {{"TD_I_h", 1.0f}}},
    {V::kk, {{"KG_h", 1.0f}}},                          {V::CH, {{"SH_CH_h", 1.0f}}},
    {V::SS, {{"S_h", 1.0f}}},                           {V::nn, {{"TD_I_h", 0.8f}}},
    {V::RR, {{"UH_OO_h", 0.7f}}},                       {V::aa, {{"AE_AA_h", 1.0f}}},
    {V::E, {{"Ax_E_h", 1.0f}}},                         {V::I, {{"TD_I_h", 0.5f}, {"H_EST_h", 0.5f}}},
    {V::O, {{"AO_a_h", 1.0f}}},                         {V::U, {{"UW_U_h", 0.8f}, {"UH_OO_h", 0.2f}}}};

// ARKit: the research's table (section 3.1); mouthClose only means something with jawOpen.
const std::initializer_list<Row> kArkit = {
    {V::PP, {{"mouthClose", 0.8f}, {"mouthPressLeft", 0.4f}, {"mouthPressRight", 0.4f}, {"jawOpen", 0.1f}}},
    {V::FF, {{"mouthRollLower", 0.6f}, {"mouthUpperUpLeft", 0.2f}, {"mouthUpperUpRight", 0.2f}, {"jawOpen", 0.1f}}},
    {V::TH, {{"jawOpen", 0.15f}, {"tongueOut", 0.4f}}},
    {V::DD, {{"jawOpen", 0.2f}}},
    {V::kk, {{"jawOpen", 0.25f}}},
    {V::CH, {{"mouthFunnel", 0.55f}, {"mouthPucker", 0.2f}, {"jawOpen", 0.15f}}},
    {V::SS, {{"jawOpen", 0.1f}, {"mouthStretchLeft", 0.3f}, {"mouthStretchRight", 0.3f}}},
    {V::nn, {{"jawOpen", 0.15f}}},
    {V::RR, {{"mouthFunnel", 0.3f}, {"mouthPucker", 0.3f}, {"jawOpen", 0.15f}}},
    {V::aa, {{"jawOpen", 0.65f}}},
    {V::E, {{"jawOpen", 0.35f}, {"mouthStretchLeft", 0.3f}, {"mouthStretchRight", 0.3f}}},
    {V::I, {{"jawOpen", 0.25f}, {"mouthSmileLeft", 0.25f}, {"mouthSmileRight", 0.25f}}},
    {V::O, {{"jawOpen", 0.4f}, {"mouthFunnel", 0.6f}}},
    {V::U, {{"jawOpen", 0.15f}, {"mouthPucker", 0.8f}, {"mouthFunnel", 0.3f}}}};

// VRM has five vowel presets and no closed-lips one: consonants borrow vowels; PP closes by letting go.
// Each entry names the 1.0 preset; the 0.x name is its first letter's vowel (aa->a, ih->i, ...).
const std::initializer_list<Row> kVrm = {
    {V::FF, {{"ih", 0.2f}}},  {V::TH, {{"ih", 0.35f}}}, {V::DD, {{"ih", 0.35f}}},
    {V::kk, {{"ih", 0.35f}}}, {V::CH, {{"ou", 0.4f}, {"ih", 0.2f}}},
    {V::SS, {{"ih", 0.5f}}},  {V::nn, {{"ih", 0.35f}}}, {V::RR, {{"ou", 0.5f}}},
    {V::aa, {{"aa", 1.0f}}},  {V::E, {{"ee", 1.0f}}},   {V::I, {{"ih", 1.0f}}},
    {V::O, {{"oh", 1.0f}}},   {V::U, {{"ou", 1.0f}}}};
std::string_view vrm0Name(std::string_view preset) {
  if (preset == "aa") return "a";
  if (preset == "ih") return "i";
  if (preset == "ou") return "u";
  if (preset == "ee") return "e";
  if (preset == "oh") return "o";
  return preset;
}

constexpr std::array<std::string_view, kVisemeCount> kVrchat = {"sil", "pp", "ff", "th", "dd", "kk", "ch", "ss",
                                                                "nn",  "rr", "aa", "e",  "ih", "oh", "ou"};

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The part after the last '.': VALID's channels are "h_expressions.AE_AA_h".
std::string_view tail(std::string_view n) {
  const size_t dot = n.find_last_of('.');
  return dot == std::string_view::npos ? n : n.substr(dot + 1);
}

class Names {
 public:
  explicit Names(std::span<const std::string> channels) : channels_(channels) {}
  // All channels whose full name or tail equals `name` (case-insensitively): VALID's head and its
  // eyelashes both carry "LeyeClose_h".
  std::vector<int32_t> find(std::string_view name) const {
    std::vector<int32_t> out;
    const std::string want = lower(name);
    for (size_t i = 0; i < channels_.size(); ++i)
      if (lower(channels_[i]) == want || lower(tail(channels_[i])) == want) out.push_back(int32_t(i));
    return out;
  }
  bool has(std::string_view name) const { return !find(name).empty(); }

 private:
  std::span<const std::string> channels_;
};

void bindAll(std::vector<MorphBind>& out, const std::vector<int32_t>& channels, float weight) {
  for (int32_t c : channels) out.push_back({c, weight});
}

bool fromTable(FaceMap& m, const Names& names, std::initializer_list<Row> table, bool teethTwins) {
  bool any = false;
  for (const Row& row : table)
    for (const Named& b : row.binds) {
      std::vector<int32_t> found = names.find(b.name);
      any = any || !found.empty();
      bindAll(m.visemes[size_t(row.viseme)], found, b.weight);
      if (teethTwins) {
        std::string twin = "t_" + std::string(b.name);
        if (b.name.starts_with("MPB_")) twin = "t_MPB_h";
        if (!(b.name == "MPB_Down_h")) bindAll(m.visemes[size_t(row.viseme)], names.find(twin), b.weight);
      }
    }
  return any;
}

const Expression* findExpression(std::span<const Expression> expressions, std::string_view name) {
  for (const Expression& e : expressions)
    if (lower(e.name) == lower(name) && !e.binds.empty()) return &e;
  return nullptr;
}

bool fromVrm(FaceMap& m, std::span<const Expression> expressions) {
  bool any = false;
  for (const Row& row : kVrm)
    for (const Named& b : row.binds) {
      const Expression* e = findExpression(expressions, b.name);
      if (!e) e = findExpression(expressions, vrm0Name(b.name));
      if (!e) continue;
      any = true;
      for (const MorphBind& mb : e->binds) m.visemes[size_t(row.viseme)].push_back({mb.channel, mb.weight * b.weight});
    }
  return any;
}

void resolveBlinks(FaceMap& m, const Names& names, std::span<const Expression> expressions) {
  auto fromExpression = [&](std::vector<MorphBind>& out, std::initializer_list<std::string_view> presets) {
    for (std::string_view p : presets)
      if (const Expression* e = findExpression(expressions, p)) {
        out = e->binds;
        return true;
      }
    return false;
  };
  auto fromNames = [&](std::vector<MorphBind>& out, std::initializer_list<std::string_view> aliases) {
    for (std::string_view a : aliases)
      if (std::vector<int32_t> found = names.find(a); !found.empty()) {
        bindAll(out, found, 1.0f);
        return;
      }
  };
  if (m.blinkLeft.empty() && !fromExpression(m.blinkLeft, {"blinkLeft", "blink_l", "blink"}))
    fromNames(m.blinkLeft, {"eyeBlinkLeft", "eyeBlink_L", "LeyeClose_h", "blinkLeft", "Blink_L", "eyesClosed", "blink"});
  if (m.blinkRight.empty() && !fromExpression(m.blinkRight, {"blinkRight", "blink_r", "blink"}))
    fromNames(m.blinkRight, {"eyeBlinkRight", "eyeBlink_R", "ReyeClose_h", "blinkRight", "Blink_R", "eyesClosed", "blink"});
  // One "blink" for both eyes must not be applied twice.
  if (m.blinkLeft.size() == m.blinkRight.size() &&
      std::equal(m.blinkLeft.begin(), m.blinkLeft.end(), m.blinkRight.begin(), [](const MorphBind& a, const MorphBind& b) { return a.channel == b.channel; }))
    m.blinkRight.clear();
}

bool contains(std::string_view haystack, std::string_view needle) { return haystack.find(needle) != std::string_view::npos; }

// A name that says brow and up: "browInnerUp", "Brow_Up_L", "brows_raise", not "browDown" or "BrowAngry".
bool raisesBrow(std::string_view name) {
  const std::string n = lower(tail(name));
  return contains(n, "brow") && (contains(n, "up") || contains(n, "raise")) && !contains(n, "down") && !contains(n, "lower");
}

void resolveBrows(FaceMap& m, const Names& names, std::span<const std::string> channels, std::span<const Expression> expressions,
                  std::span<const std::string> joints) {
  if (!m.browRaise.empty()) {
    m.browScheme = "map";
    return;
  }
  // Inner brows fully, outer ones less: a raise lifts the inner brow most (AU1 with some AU2).
  const auto table = [&](std::initializer_list<Named> binds) {
    for (const Named& b : binds) bindAll(m.browRaise, names.find(b.name), b.weight);
    return !m.browRaise.empty();
  };
  if (table({{"browInnerUp", 1.0f}, {"browOuterUpLeft", 0.6f}, {"browOuterUpRight", 0.6f}})) {
    m.browScheme = "arkit";
    return;
  }
  if (table({{"LbrowUp_h", 1.0f}, {"RbrowUp_h", 1.0f}, {"LLbrowUp_h", 0.6f}, {"RRbrowUp_h", 0.6f}})) {
    m.browScheme = "rocketbox";
    return;
  }
  for (const Expression& e : expressions)
    if (raisesBrow(e.name)) m.browRaise.insert(m.browRaise.end(), e.binds.begin(), e.binds.end());
  if (!m.browRaise.empty()) {
    m.browScheme = "expression";
    return;
  }
  for (size_t i = 0; i < channels.size(); ++i)
    if (raisesBrow(channels[i])) m.browRaise.push_back({int32_t(i), 1.0f});
  if (!m.browRaise.empty()) {
    m.browScheme = "names";
    return;
  }
  for (size_t j = 0; j < joints.size(); ++j) {
    const std::string n = lower(joints[j]);
    if (contains(n, "brow") && !contains(n, "end")) m.browJoints.push_back(int32_t(j));
  }
  if (!m.browJoints.empty()) m.browScheme = "bones";
}

}  // namespace

bool FaceMap::hasMouthMorphs() const {
  return std::any_of(visemes.begin(), visemes.end(), [](const std::vector<MorphBind>& b) { return !b.empty(); });
}

bool FaceMap::hasMouth() const { return jaw || hasMouthMorphs(); }

bool FaceMap::hasLook() const {
  return std::any_of(look.begin(), look.end(), [](const std::vector<MorphBind>& b) { return !b.empty(); });
}

FaceMap resolveFaceMap(std::span<const std::string> channels, std::span<const Expression> expressions, const VisemeMapSpec& spec,
                       bool hasJawBone, std::span<const std::string> joints) {
  FaceMap m;
  const Names names(channels);

  if (fromVrm(m, expressions)) {
    m.scheme = "vrm";
  } else if (names.has("viseme_aa") || names.has("vrc.v_aa")) {
    for (size_t v = 1; v < kVisemeCount; ++v) {
      bindAll(m.visemes[v], names.find("viseme_" + std::string(visemeName(Viseme(v)))), 1.0f);
      bindAll(m.visemes[v], names.find("vrc.v_" + std::string(kVrchat[v])), 1.0f);
    }
    m.scheme = "oculus";
  } else if (names.has("AE_AA_h")) {
    fromTable(m, names, kRocketbox, true);
    m.scheme = "rocketbox";
  } else if (names.has("jawOpen")) {
    fromTable(m, names, kArkit, false);
    m.scheme = "arkit";
  } else {
    for (std::string_view open : {"mouthOpen", "MouthOpen_h", "Mouth_Open", "MTH_A", "A"}) {
      const std::vector<int32_t> found = names.find(open);
      if (found.empty()) continue;
      for (size_t v = 1; v < kVisemeCount; ++v) bindAll(m.visemes[v], found, visemeAperture(Viseme(v)));
      m.scheme = "open";
      break;
    }
    if (m.scheme == "none" && hasJawBone) {
      m.jaw = true;
      m.scheme = "jaw";
    }
  }
  if (!spec.empty()) {
    std::array<bool, kVisemeCount> replaced{};
    bool blinkLeftReplaced = false, blinkRightReplaced = false, browReplaced = false;
    for (const auto& [key, binds] : spec) {
      Viseme v;
      std::vector<MorphBind>* slot = nullptr;
      bool* fresh = nullptr;
      if (key == "blinkLeft") slot = &m.blinkLeft, fresh = &blinkLeftReplaced;
      else if (key == "blinkRight") slot = &m.blinkRight, fresh = &blinkRightReplaced;
      else if (key == "browRaise") slot = &m.browRaise, fresh = &browReplaced;
      else if (visemeFromName(key, v)) slot = &m.visemes[size_t(v)], fresh = &replaced[size_t(v)];
      else throw std::invalid_argument("viseme map: unknown viseme \"" + key + "\" (expected sil PP FF TH DD kk CH SS nn RR aa E I O U, blinkLeft, blinkRight, browRaise)");
      if (!*fresh) slot->clear();  // the map's entry replaces what detection found
      *fresh = true;
      for (const auto& [morph, weight] : binds) {
        const std::vector<int32_t> found = names.find(morph);
        if (found.empty()) throw std::invalid_argument("viseme map: " + key + ": the character has no morph target \"" + morph + "\"");
        bindAll(*slot, found, weight);
      }
    }
    m.scheme = "map";
    m.jaw = m.jaw && !m.hasMouthMorphs();
  }
  resolveBlinks(m, names, expressions);
  resolveBrows(m, names, channels, expressions, joints);
  const std::array<std::string_view, 4> looks = {"lookUp", "lookDown", "lookLeft", "lookRight"};
  for (size_t k = 0; k < looks.size(); ++k)
    if (const Expression* e = findExpression(expressions, looks[k])) m.look[k] = e->binds;
  return m;
}

void applyVisemes(const FaceMap& map, const VisemeWeights& visemes, std::span<float> weights) {
  for (size_t v = 1; v < kVisemeCount; ++v)
    for (const MorphBind& b : map.visemes[v])
      if (b.channel >= 0 && size_t(b.channel) < weights.size()) weights[size_t(b.channel)] = 0.0f;
  for (size_t v = 1; v < kVisemeCount; ++v)
    for (const MorphBind& b : map.visemes[v])
      if (b.channel >= 0 && size_t(b.channel) < weights.size()) weights[size_t(b.channel)] += visemes[v] * b.weight;
  for (size_t v = 1; v < kVisemeCount; ++v)
    for (const MorphBind& b : map.visemes[v])
      if (b.channel >= 0 && size_t(b.channel) < weights.size()) weights[size_t(b.channel)] = std::clamp(weights[size_t(b.channel)], 0.0f, 1.0f);
}

}  // namespace prosody::anim
