#include "jobs/runner/params_json.h"

#include <cmath>

#include <fstream>
#include <functional>
#include <map>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/inputs.h"

namespace prosody::jobs {
namespace {

using anim::PerformanceParams;

struct Field {
  std::function<void(PerformanceParams&, const nlohmann::json&, const std::string&)> set;
  std::function<nlohmann::json(const PerformanceParams&)> get;
};

Field number(double PerformanceParams::*member, double lo, double hi) {
  return {[=](PerformanceParams& p, const nlohmann::json& v, const std::string& where) {
            if (!v.is_number()) badData(where, "expected a number");
            const double x = v.get<double>();
            if (x < lo || x > hi) badData(where, "expected " + std::to_string(lo) + " .. " + std::to_string(hi) + ", got " + v.dump());
            p.*member = x;
          },
          [=](const PerformanceParams& p) { return nlohmann::json(p.*member); }};
}

Field range(double (PerformanceParams::*member)[2], double lo, double hi) {
  return {[=](PerformanceParams& p, const nlohmann::json& v, const std::string& where) {
            if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
              badData(where, "expected [min, max] seconds");
            const double a = v[0].get<double>(), b = v[1].get<double>();
            if (a < lo || b > hi || a > b) badData(where, "expected " + std::to_string(lo) + " <= min <= max <= " + std::to_string(hi));
            (p.*member)[0] = a;
            (p.*member)[1] = b;
          },
          [=](const PerformanceParams& p) { return nlohmann::json::array({(p.*member)[0], (p.*member)[1]}); }};
}

const std::map<std::string, Field>& fields() {
  static const std::map<std::string, Field> kFields = {
      {"breathCycleSeconds", number(&PerformanceParams::breathCycleSeconds, 1.0, 20.0)},
      {"inhaleSeconds", number(&PerformanceParams::inhaleSeconds, 0.2, 10.0)},
      {"breathScale", number(&PerformanceParams::breathScale, 0.0, 0.1)},
      {"speechBreathFactor", number(&PerformanceParams::speechBreathFactor, 0.0, 1.0)},
      {"swayPeriodSeconds", number(&PerformanceParams::swayPeriodSeconds, 1.0, 60.0)},
      {"swayDegrees", number(&PerformanceParams::swayDegrees, 0.0, 10.0)},
      {"nodMinDegrees", number(&PerformanceParams::nodMinDegrees, 0.0, 20.0)},
      {"nodMaxDegrees", number(&PerformanceParams::nodMaxDegrees, 0.0, 20.0)},
      {"nodAttackSeconds", number(&PerformanceParams::nodAttackSeconds, 0.01, 2.0)},
      {"nodReleaseSeconds", number(&PerformanceParams::nodReleaseSeconds, 0.01, 2.0)},
      {"nodBlend", number(&PerformanceParams::nodBlend, 0.01, 1.0)},
      {"nodCooldownSeconds", number(&PerformanceParams::nodCooldownSeconds, 0.0, 10.0)},
      {"nodMinStrength", number(&PerformanceParams::nodMinStrength, 1.0, 10.0)},
      {"nodFullStrength", number(&PerformanceParams::nodFullStrength, 1.0, 10.0)},
      {"nodStressLoudness", number(&PerformanceParams::nodStressLoudness, 0.0, 1.0)},
      {"tiltMinDegrees", number(&PerformanceParams::tiltMinDegrees, 0.0, 20.0)},
      {"tiltMaxDegrees", number(&PerformanceParams::tiltMaxDegrees, 0.0, 20.0)},
      {"tiltSemitones", number(&PerformanceParams::tiltSemitones, 0.1, 24.0)},
      {"tiltBlend", number(&PerformanceParams::tiltBlend, 0.001, 1.0)},
      {"pauseBlend", number(&PerformanceParams::pauseBlend, 0.001, 1.0)},
      {"gestureEaseInSeconds", range(&PerformanceParams::gestureEaseInSeconds, 0.01, 5.0)},
      {"gestureHoldSeconds", range(&PerformanceParams::gestureHoldSeconds, 0.0, 10.0)},
      {"gestureEaseOutSeconds", range(&PerformanceParams::gestureEaseOutSeconds, 0.01, 5.0)},
      {"gestureCooldownSeconds", range(&PerformanceParams::gestureCooldownSeconds, 0.0, 60.0)},
      {"gestureScale", number(&PerformanceParams::gestureScale, 0.0, 3.0)},
      {"gestureWeights",
       {[](PerformanceParams& p, const nlohmann::json& v, const std::string& where) {
          if (!v.is_array() || v.size() != 5) badData(where, "expected 5 weights: palmRaise, forwardLean, point, spread, shrug");
          std::vector<double> w;
          for (const auto& x : v) {
            if (!x.is_number() || x.get<double>() < 0.0) badData(where, "expected non-negative numbers");
            w.push_back(x.get<double>());
          }
          p.gestureWeights = w;
        },
        [](const PerformanceParams& p) { return nlohmann::json(p.gestureWeights); }}},
      {"browAccentSemitones", number(&PerformanceParams::browAccentSemitones, 0.1, 24.0)},
      {"browAccentWindowSeconds", number(&PerformanceParams::browAccentWindowSeconds, 0.05, 5.0)},
      {"browMinWeight", number(&PerformanceParams::browMinWeight, 0.0, 1.0)},
      {"browMaxWeight", number(&PerformanceParams::browMaxWeight, 0.0, 1.0)},
      {"browEmphasisBoost", number(&PerformanceParams::browEmphasisBoost, 1.0, 4.0)},
      {"browLeadSeconds", number(&PerformanceParams::browLeadSeconds, 0.0, 1.0)},
      {"browRiseSeconds", range(&PerformanceParams::browRiseSeconds, 0.01, 2.0)},
      {"browHoldSeconds", range(&PerformanceParams::browHoldSeconds, 0.0, 5.0)},
      {"browReleaseSeconds", range(&PerformanceParams::browReleaseSeconds, 0.01, 5.0)},
      {"browCooldownSeconds", number(&PerformanceParams::browCooldownSeconds, 0.0, 60.0)},
      {"browMaxPer10Seconds", number(&PerformanceParams::browMaxPer10Seconds, 0.0, 100.0)},
      {"browGain", number(&PerformanceParams::browGain, 0.0, 2.0)},
      {"weightShiftMinPauseSeconds", number(&PerformanceParams::weightShiftMinPauseSeconds, 0.0, 60.0)},
      {"weightShiftSeconds", number(&PerformanceParams::weightShiftSeconds, 0.05, 10.0)},
      {"weightShiftMetres", number(&PerformanceParams::weightShiftMetres, 0.0, 0.2)},
      {"weightShiftDegrees", number(&PerformanceParams::weightShiftDegrees, 0.0, 10.0)},
      {"headPitchSdDegrees", number(&PerformanceParams::headPitchSdDegrees, 0.0, 20.0)},
      {"headRollSdDegrees", number(&PerformanceParams::headRollSdDegrees, 0.0, 20.0)},
      {"carriageHoldSeconds", number(&PerformanceParams::carriageHoldSeconds, 0.1, 60.0)},
      {"carriageMaxDegrees", number(&PerformanceParams::carriageMaxDegrees, 0.0, 30.0)},
      {"carriageYawShare", number(&PerformanceParams::carriageYawShare, 0.0, 2.0)},
      {"saccadeDegrees", number(&PerformanceParams::saccadeDegrees, 0.0, 10.0)},
      {"saccadeIntervalSeconds", range(&PerformanceParams::saccadeIntervalSeconds, 0.05, 30.0)},
      {"headFollowsGaze", number(&PerformanceParams::headFollowsGaze, 0.0, 1.0)},
      {"headSteadyBlend", number(&PerformanceParams::headSteadyBlend, 0.01, 1.0)},
  };
  return kFields;
}

}  // namespace

nlohmann::json readJsonFile(const std::string& file, const std::string& what) {
  const std::string text = readInputFile(file, what);
  checkJsonDepth(text, file);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    badData(file, "byte " + std::to_string(e.byte) + ": invalid JSON");
  } catch (const nlohmann::json::exception& e) {  // out_of_range for numbers such as 1e999
    badData(file, std::string("invalid JSON: ") + e.what());
  }
}

void applyParams(anim::PerformanceParams& params, const nlohmann::json& overrides, const std::string& where) {
  if (!overrides.is_object()) badData(where, "expected an object of parameter overrides");
  for (const auto& [key, value] : overrides.items()) {
    auto it = fields().find(key);
    if (it == fields().end()) badData(where, key + ": unknown parameter (see animation/README.md, \"Performance parameters\")");
    it->second.set(params, value, where + ": " + key);
  }
  if (params.nodMinDegrees > params.nodMaxDegrees) badData(where, "nodMinDegrees: expected <= nodMaxDegrees");
  if (params.tiltMinDegrees > params.tiltMaxDegrees) badData(where, "tiltMinDegrees: expected <= tiltMaxDegrees");
  if (params.inhaleSeconds >= params.breathCycleSeconds) badData(where, "inhaleSeconds: expected < breathCycleSeconds");
  if (params.nodMinStrength >= params.nodFullStrength) badData(where, "nodMinStrength: expected < nodFullStrength");
  if (params.browMinWeight > params.browMaxWeight) badData(where, "browMinWeight: expected <= browMaxWeight");
}

anim::PerformanceParams loadParams(const std::string& style, const std::string& overridesFile) {
  anim::PerformanceParams params;
  try {
    params = anim::styleParams(style);
  } catch (const std::invalid_argument& e) {
    throw Error(Exit::Usage, std::string("--style: ") + e.what());
  }
  if (overridesFile.empty()) return params;
  applyParams(params, readJsonFile(overridesFile, "parameter file"), overridesFile);
  return params;
}

std::vector<std::pair<std::string, std::string>> loadBoneMap(const std::string& file) {
  const nlohmann::json doc = readJsonFile(file, "bone map");
  if (!doc.is_object()) badData(file, "expected an object of humanoid role -> joint name");
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [role, joint] : doc.items()) {
    if (!joint.is_string()) badData(file, role + ": expected a joint name (string)");
    out.emplace_back(role, joint.get<std::string>());
  }
  return out;
}

anim::VisemeMapSpec parseVisemeMap(const nlohmann::json& map, const std::string& where) {
  if (!map.is_object()) badData(where, "expected an object of viseme -> morph target name(s)");
  anim::VisemeMapSpec out;
  for (const auto& [key, value] : map.items()) {
    anim::Viseme v;
    if (!anim::visemeFromName(key, v) && key != "blinkLeft" && key != "blinkRight" && key != "browRaise")
      badData(where, key + ": unknown viseme; expected sil PP FF TH DD kk CH SS nn RR aa E I O U, blinkLeft, blinkRight or browRaise");
    std::vector<std::pair<std::string, float>> binds;
    if (value.is_string()) {
      binds.emplace_back(value.get<std::string>(), 1.0f);
    } else if (value.is_array()) {
      for (const auto& name : value) {
        if (!name.is_string()) badData(where, key + ": expected morph target names (strings), got " + name.dump());
        binds.emplace_back(name.get<std::string>(), 1.0f);
      }
    } else if (value.is_object()) {
      for (const auto& [name, weight] : value.items()) {
        if (!weight.is_number() || weight.get<double>() < 0.0 || weight.get<double>() > 1.0)
          badData(where, key + ": " + name + ": expected a weight 0..1, got " + weight.dump());
        binds.emplace_back(name, weight.get<float>());
      }
    } else {
      badData(where, key + ": expected a morph target name, a list of names or an object of name -> weight");
    }
    out.emplace_back(key, std::move(binds));
  }
  return out;
}

anim::VisemeMapSpec loadVisemeMap(const std::string& file) { return parseVisemeMap(readJsonFile(file, "viseme map"), file); }

anim::BasePoseSpec parseBasePose(const nlohmann::json& roles, const std::string& where) {
  if (!roles.is_object()) badData(where, "expected an object of humanoid role -> [x, y, z] degrees");
  anim::BasePoseSpec spec;
  spec.kind = anim::BasePoseSpec::Kind::Custom;
  for (const auto& [role, value] : roles.items()) {
    anim::Bone bone;
    if (!anim::boneFromName(role, bone)) badData(where, role + ": not a humanoid role (hips, spine, chest, neck, head, leftShoulder, leftUpperArm, ...)");
    if (!value.is_array() || value.size() != 3) badData(where, role + ": expected [x, y, z] in degrees, got " + value.dump());
    glm::vec3 degrees;
    for (int k = 0; k < 3; ++k) {
      if (!value[size_t(k)].is_number() || !(std::abs(value[size_t(k)].get<double>()) <= 180.0))
        badData(where, role + ": expected degrees in -180..180, got " + value[size_t(k)].dump());
      degrees[k] = value[size_t(k)].get<float>();
    }
    spec.degrees.emplace_back(bone, degrees);
  }
  return spec;
}

anim::BasePoseSpec parseBasePose(const std::string& value) {
  anim::BasePoseSpec spec;
  if (value == "natural" || value.empty()) return spec;
  if (value == "rest") {
    spec.kind = anim::BasePoseSpec::Kind::Rest;
    return spec;
  }
  return parseBasePose(readJsonFile(value, "base pose"), value);
}

nlohmann::json paramsToJson(const anim::PerformanceParams& params) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, field] : fields()) out[key] = field.get(params);
  return out;
}

}  // namespace prosody::jobs
