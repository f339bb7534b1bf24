// Performance parameters from JSON: a style's defaults with any field overridden, every field
// checked. The same object appears per job and per line in job files.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

#include "animation/base_pose.h"
#include "animation/face_map.h"
#include "animation/params.h"

namespace prosody::jobs {

// Applies the fields of `overrides` (an object) to `params`. Unknown fields, wrong types and values
// outside a field's range throw Error(DataErr) "<where>: <field>: expected ...".
void applyParams(anim::PerformanceParams& params, const nlohmann::json& overrides, const std::string& where);

// A style ("calm", "default", "animated") plus an optional JSON file of overrides.
anim::PerformanceParams loadParams(const std::string& style, const std::string& overridesFile);

// A bone map file: a JSON object of humanoid role ("head", "leftUpperArm", ...) -> joint name.
std::vector<std::pair<std::string, std::string>> loadBoneMap(const std::string& file);

// A viseme map: an object of viseme ("aa", "PP", ..., "blinkLeft") -> a morph name, a list of names,
// or an object of name -> weight (0..1). Throws Error(DataErr) "<where>: <viseme>: expected ...".
anim::VisemeMapSpec parseVisemeMap(const nlohmann::json& map, const std::string& where);
anim::VisemeMapSpec loadVisemeMap(const std::string& file);

// A base pose: "natural", "rest", or a JSON file of humanoid role -> [x, y, z] degrees in character
// space ({"leftUpperArm": [0, 0, -75]}) applied to the rest pose. Throws Error(DataErr) naming the
// role and what was expected, Error(NoInput) for a file that cannot be read.
anim::BasePoseSpec parseBasePose(const std::string& value);
anim::BasePoseSpec parseBasePose(const nlohmann::json& roles, const std::string& where);

// A JSON file: Error(NoInput) when it cannot be opened, Error(DataErr) with the byte offset when invalid.
nlohmann::json readJsonFile(const std::string& file, const std::string& what);

// The parameter set as JSON (every field), for the event log and `--help-params`.
nlohmann::json paramsToJson(const anim::PerformanceParams& params);

}  // namespace prosody::jobs
