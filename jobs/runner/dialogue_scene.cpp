#include "jobs/runner/dialogue_scene.h"

#include <algorithm>
#include <cmath>
#include <regex>
#include <set>

#include "jobs/base/error.h"
#include "jobs/base/timecode.h"
#include "jobs/media/output.h"
#include "jobs/runner/params_json.h"

namespace prosody::jobs {
namespace {

using nlohmann::json;

// Errors name the job file and the field: "job.json: scene.cast[1] (id "ben"): mark: expected ...".
struct SceneReader {
  std::string file;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const { badData(file, where + ": " + what); }
  void only(const json& o, const std::string& where, const std::set<std::string>& fields) const {
    if (!o.is_object()) fail(where, "expected an object");
    for (const auto& [key, value] : o.items())
      if (!fields.count(key)) fail(where + "." + key, "unknown field (see jobs/job.schema.json, \"scene\")");
  }
  std::string text(const json& o, const std::string& where, const char* field) const {
    const json& v = o.at(field);
    if (!v.is_string() || v.get<std::string>().empty()) fail(where + "." + field, "expected a non-empty string, got " + v.dump());
    return v.get<std::string>();
  }
  double number(const json& o, const std::string& where, const char* field, double lo, double hi) const {
    const json& v = o.at(field);
    if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi))
      fail(where + "." + field, "expected a number from " + json(lo).dump() + " to " + json(hi).dump() + ", got " + v.dump());
    return v.get<double>();
  }
  int64_t integer(const json& o, const std::string& where, const char* field, int64_t lo, int64_t hi) const {
    const json& v = o.at(field);
    if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi)
      fail(where + "." + field, "expected an integer " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + v.dump());
    return v.get<int64_t>();
  }
};

// An id that names files: letters, digits, '_', '-', '.', at most 64, checked for length first
// (a hostile megabyte-long id never reaches the regex's backtracking).
bool isId(const std::string& id) {
  static const std::regex pattern("^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$");
  return !id.empty() && id.size() <= 64 && std::regex_match(id, pattern);
}

std::filesystem::path resolved(const std::filesystem::path& base, const std::string& p) {
  const std::filesystem::path path(p);
  return path.is_absolute() ? path : (base / path).lexically_normal();
}

std::vector<CastMember> readCast(const SceneReader& r, const json& scene, const std::filesystem::path& base) {
  if (!scene.contains("cast") || !scene["cast"].is_array() || scene["cast"].size() < 2 || scene["cast"].size() > 4)
    r.fail("scene.cast", "expected an array of two to four people");
  std::vector<CastMember> cast;
  std::set<std::string> ids;
  for (size_t i = 0; i < scene["cast"].size(); ++i) {
    const json& m = scene["cast"][i];
    std::string where = "scene.cast[" + std::to_string(i) + "]";
    r.only(m, where, {"id", "character", "assetRoot", "mark", "facing"});
    if (!m.contains("id")) r.fail(where + ".id", "required");
    CastMember c;
    c.id = r.text(m, where, "id");
    if (!isId(c.id)) r.fail(where + ".id", "expected 1 to 64 letters, digits, '_', '-', '.' (it names the cameras)");
    if (!ids.insert(c.id).second) r.fail(where + ".id", "\"" + c.id + "\" is in the cast twice");
    where += " (id \"" + c.id + "\")";
    if (m.contains("character")) c.character = resolved(base, r.text(m, where, "character"));
    if (m.contains("assetRoot")) c.assetRoot = resolved(base, r.text(m, where, "assetRoot"));
    if (m.contains("mark")) {
      const json& at = m["mark"];
      if (!at.is_array() || at.size() != 2 || !at[0].is_number() || !at[1].is_number() || std::abs(at[0].get<double>()) > 100.0 ||
          std::abs(at[1].get<double>()) > 100.0)
        r.fail(where + ".mark", "expected [x, z] in metres within 100 m of the origin, got " + at.dump());
      if (!m.contains("facing")) r.fail(where + ".facing", "required with a mark: degrees about the vertical from +z (90: towards +x)");
      c.mark = Mark{glm::vec2(at[0].get<float>(), at[1].get<float>()), float(r.number(m, where, "facing", -360.0, 360.0))};
    } else if (m.contains("facing")) {
      r.fail(where + ".facing", "given without a mark");
    }
    cast.push_back(std::move(c));
  }
  const size_t marked = size_t(std::count_if(cast.begin(), cast.end(), [](const CastMember& c) { return c.mark.has_value(); }));
  if (marked != 0 && marked != cast.size()) r.fail("scene.cast", "give every person a mark, or none (the default marks place them all)");
  return cast;
}

std::vector<SceneLine> readLines(const SceneReader& r, const json& scene, const std::vector<CastMember>& cast, const std::filesystem::path& base) {
  if (!scene.contains("lines") || !scene["lines"].is_array() || scene["lines"].empty()) r.fail("scene.lines", "expected a non-empty array of lines");
  std::vector<SceneLine> lines;
  std::set<std::string> ids;
  for (size_t i = 0; i < scene["lines"].size(); ++i) {
    const json& l = scene["lines"][i];
    std::string where = "scene.lines[" + std::to_string(i) + "]";
    r.only(l, where, {"id", "speaker", "audio", "start", "gap"});
    for (const char* field : {"id", "speaker", "audio"})
      if (!l.contains(field)) r.fail(where + "." + field, "required");
    SceneLine line;
    line.id = r.text(l, where, "id");
    if (!isId(line.id)) r.fail(where + ".id", "expected 1 to 64 letters, digits, '_', '-', '.'");
    if (!ids.insert(line.id).second) r.fail(where + ".id", "\"" + line.id + "\" is used by an earlier line");
    where += " (id \"" + line.id + "\")";
    const std::string speaker = r.text(l, where, "speaker");
    const auto who = std::find_if(cast.begin(), cast.end(), [&](const CastMember& c) { return c.id == speaker; });
    if (who == cast.end()) r.fail(where + ".speaker", "\"" + speaker + "\" is not in the cast");
    line.speaker = size_t(who - cast.begin());
    line.audio = resolved(base, r.text(l, where, "audio"));
    if (l.contains("start") && l.contains("gap")) r.fail(where, "give a start or a gap, not both");
    if (l.contains("start")) line.start = r.number(l, where, "start", 0.0, 3600.0);
    if (l.contains("gap")) line.gap = r.number(l, where, "gap", -60.0, 600.0);
    lines.push_back(std::move(line));
  }
  return lines;
}

// splitmix64: the scene's own stream for its natural gaps, so a gap is a function of the seed and
// the line's index.
double unitDraw(uint64_t seed, uint64_t index) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return double(z >> 11) / double(1ull << 53);
}

// scene.cut: the first cut's timing, in seconds.
CutOptions readCut(const SceneReader& r, const json& j) {
  CutOptions o;
  if (!j.contains("cut")) return o;
  const json& c = j["cut"];
  if (!c.is_object()) r.fail("scene.cut", "expected an object");
  r.only(c, "scene.cut", {"lead", "jl", "minShot", "establish", "reactionAfter", "reaction"});
  if (c.contains("lead")) o.lead = r.number(c, "scene.cut", "lead", -2.0, 2.0);
  if (c.contains("jl")) o.jl = r.number(c, "scene.cut", "jl", 0.0, 2.0);
  if (c.contains("minShot")) o.minShot = r.number(c, "scene.cut", "minShot", 0.5, 10.0);
  if (c.contains("establish")) o.establish = r.number(c, "scene.cut", "establish", 0.5, 30.0);
  if (c.contains("reactionAfter")) o.reactionAfter = r.number(c, "scene.cut", "reactionAfter", 1.0, 600.0);
  if (c.contains("reaction")) o.reaction = r.number(c, "scene.cut", "reaction", 0.5, 10.0);
  return o;
}

}  // namespace

DialogueScene parseScene(const json& j, const std::filesystem::path& base, const std::string& file) {
  const SceneReader r{file};
  r.only(j, "scene", {"id", "cast", "lines", "width", "height", "fps", "samples", "seed", "style", "params", "cut"});
  DialogueScene s;
  if (!j.contains("id")) r.fail("scene.id", "required (it names the cameras' files)");
  s.id = r.text(j, "scene", "id");
  if (!isId(s.id)) r.fail("scene.id", "expected 1 to 64 letters, digits, '_', '-', '.'");
  s.cast = readCast(r, j, base);
  s.lines = readLines(r, j, s.cast, base);
  if (j.contains("width")) s.width = uint32_t(r.integer(j, "scene", "width", 16, 8192));
  if (j.contains("height")) s.height = uint32_t(r.integer(j, "scene", "height", 16, 8192));
  if (s.width % 2 || s.height % 2)
    r.fail("scene.width", "the cameras write H.264 (yuv420p), which needs an even width and height, got " + std::to_string(s.width) + "x" +
                              std::to_string(s.height));
  if (j.contains("fps")) {
    const json& f = j["fps"];
    try {
      s.fps = parseFrameRate(f.is_string() ? f.get<std::string>() : f.dump(), "fps").value();
    } catch (const Error& e) {
      r.fail("scene.fps", std::string(e.what()).substr(std::string("fps: ").size()));
    }
  }
  if (j.contains("samples")) {
    const int64_t n = r.integer(j, "scene", "samples", 1, 4);
    if (n != 1 && n != 4) r.fail("scene.samples", "expected 1 or 4");
    s.samples = uint32_t(n);
  }
  if (j.contains("seed")) s.seed = uint64_t(r.integer(j, "scene", "seed", 0, INT64_MAX));
  if (j.contains("style")) s.style = r.text(j, "scene", "style");
  try {
    s.params = anim::styleParams(s.style);
  } catch (const std::invalid_argument&) {
    r.fail("scene.style", "expected calm, default or animated, got \"" + s.style + "\"");
  }
  if (j.contains("params")) applyParams(s.params, j["params"], file + ": scene.params");
  std::vector<std::string> ids;
  for (const CastMember& c : s.cast) ids.push_back(c.id);
  s.shots = coverageShots(ids);
  s.cut = readCut(r, j);
  return s;
}

std::vector<PlacedLine> placeLines(const DialogueScene& scene, std::span<const double> durations) {
  std::vector<PlacedLine> placed;
  double previousEnd = 0.0;
  for (size_t i = 0; i < scene.lines.size(); ++i) {
    const SceneLine& l = scene.lines[i];
    double start;
    if (l.start) start = *l.start;
    else if (i == 0) start = l.gap.value_or(0.0);
    else start = previousEnd + l.gap.value_or(0.3 + 0.3 * unitDraw(scene.seed, i));
    start = std::max(start, 0.0);
    placed.push_back(PlacedLine{start, start + durations[i]});
    previousEnd = placed.back().end;
  }
  return placed;
}

std::filesystem::path shotPath(const std::filesystem::path& outDir, const DialogueScene& scene, const Shot& shot) {
  return outDir / (scene.id + "_" + shot.id + ".mp4");
}

std::filesystem::path cutPath(const std::filesystem::path& outDir, const DialogueScene& scene) { return outDir / (scene.id + "_cut.mp4"); }

}  // namespace prosody::jobs
