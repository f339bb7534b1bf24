#include "jobs/runner/job_file.h"

#include <fstream>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/timecode.h"
#include "jobs/media/output.h"
#include "jobs/runner/params_json.h"

namespace prosody::jobs {
namespace {

using nlohmann::json;

const std::set<std::string> kSettings = {"id", "audio", "transcript", "character", "camera", "width", "height", "fps", "outputs",
                                         "style", "params", "boneMap", "basePose", "visemeMap", "assetRoot", "analysis", "seed", "samples",
                                         "reference", "layout", "startTimecode", "background", "colorspace", "cameraTurn"};

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void fail(const std::string& where, const std::string& field, const std::string& what) const {
    badData(file_, where + (field.empty() ? "" : ": " + field) + ": " + what);
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

void checkSettingsObject(const Reader& r, const json& o, const std::string& where) {
  if (!o.is_object()) r.fail(where, "", "expected an object");
  for (const auto& [key, value] : o.items())
    if (!kSettings.count(key)) r.fail(where, key, "unknown field (see jobs/job.schema.json)");
}

int64_t integer(const Reader& r, const json& v, const std::string& where, const char* field, int64_t lo, int64_t hi) {
  if (!v.is_number_integer()) r.fail(where, field, "expected an integer, got " + v.dump());
  const auto x = v.get<int64_t>();
  if (x < lo || x > hi) r.fail(where, field, "expected " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + v.dump());
  return x;
}

std::string text(const Reader& r, const json& v, const std::string& where, const char* field) {
  if (!v.is_string()) r.fail(where, field, "expected a string, got " + v.dump());
  return v.get<std::string>();
}

std::filesystem::path resolve(const std::filesystem::path& base, const std::string& p) {
  const std::filesystem::path path(p);
  return path.is_absolute() ? path : (base / path).lexically_normal();
}

// Where a line's files are: its audio, reference (and how the review lays them out), character,
// asset root, and what it says.
void readSources(const Reader& r, const json& s, const std::string& where, const std::filesystem::path& base, JobLine& line) {
  RenderRequest& q = line.request;
  if (s.contains("audio")) q.audio = resolve(base, text(r, s["audio"], where, "audio"));
  if (s.contains("reference")) q.reference = resolve(base, text(r, s["reference"], where, "reference"));
  if (s.contains("layout")) {
    const std::string l = text(r, s["layout"], where, "layout");
    if (l != "side" && l != "stacked") r.fail(where, "layout", "expected side or stacked, got \"" + l + "\"");
    q.stacked = l == "stacked";
  }
  if (s.contains("character")) {
    line.characterFile = resolve(base, text(r, s["character"], where, "character"));
    q.character = line.characterFile;
  }
  if (s.contains("assetRoot")) q.assetRoot = resolve(base, text(r, s["assetRoot"], where, "assetRoot"));
  if (s.contains("transcript")) q.transcript = text(r, s["transcript"], where, "transcript");
}

// The picture: camera, size, rate, timecode, background, colour space, seed and samples.
void readPicture(const Reader& r, const json& s, const std::string& where, RenderRequest& q) {
  if (s.contains("camera")) {
    const std::string c = text(r, s["camera"], where, "camera");
    if (c != "closeup" && c != "medium" && c != "full") r.fail(where, "camera", "expected closeup, medium or full, got \"" + c + "\"");
    q.camera = parseCamera(c);
  }
  if (s.contains("cameraTurn")) {
    const json& t = s["cameraTurn"];
    if (!t.is_number() || t.get<double>() < -180.0 || t.get<double>() > 180.0)
      r.fail(where, "cameraTurn", "expected degrees from -180 to 180, got " + t.dump());
    q.cameraTurn = t.get<float>();
  }
  if (s.contains("width")) q.width = static_cast<uint32_t>(integer(r, s["width"], where, "width", 16, 8192));
  if (s.contains("height")) q.height = static_cast<uint32_t>(integer(r, s["height"], where, "height", 16, 8192));
  if (s.contains("fps")) {  // 25, 29.97 (30000/1001) or "24000/1001"
    const json& f = s["fps"];
    if (!f.is_number() && !f.is_string()) r.fail(where, "fps", "expected a number 1..240 or a fraction such as \"24000/1001\", got " + f.dump());
    try {
      q.fps = parseFrameRate(f.is_string() ? f.get<std::string>() : f.dump(), "fps").value();
    } catch (const Error& e) {
      r.fail(where, "", e.what());
    }
  }
  if (s.contains("startTimecode")) {
    q.startTimecode = text(r, s["startTimecode"], where, "startTimecode");
    try {
      parseTimecode(q.startTimecode, frameRateOf(q.fps), "startTimecode");
    } catch (const Error& e) {
      r.fail(where, "", e.what());
    }
  }
  if (s.contains("background")) {
    const std::string b = text(r, s["background"], where, "background");
    if (b != "stage" && b != "none") r.fail(where, "background", "expected stage or none, got \"" + b + "\"");
    q.transparent = b == "none";
  }
  if (s.contains("colorspace")) {
    try {
      q.colorSpace = parseColorSpace(text(r, s["colorspace"], where, "colorspace"));
    } catch (const Error& e) {
      r.fail(where, "", std::string(e.what()).substr(2));  // "colorspace: expected ..."
    }
  }
  if (s.contains("seed")) q.seed = static_cast<uint64_t>(integer(r, s["seed"], where, "seed", 0, INT64_MAX));
  if (s.contains("samples")) {
    const int64_t n = integer(r, s["samples"], where, "samples", 1, 4);
    if (n != 1 && n != 4) r.fail(where, "samples", "expected 1 or 4");
    q.samples = static_cast<uint32_t>(n);
  }
}

// The performance: the analysis, the style and its parameters, the maps and the base pose.
void readPerformance(const Reader& r, const json& s, const std::string& where, const std::filesystem::path& file, RenderRequest& q) {
  if (s.contains("analysis")) {
    const std::string a = text(r, s["analysis"], where, "analysis");
    if (a != "robust" && a != "faithful") r.fail(where, "analysis", "expected robust or faithful, got \"" + a + "\"");
    q.analysis = a == "robust" ? audio::AnalysisMode::Robust : audio::AnalysisMode::Faithful;
  }
  q.style = s.contains("style") ? text(r, s["style"], where, "style") : "default";
  try {
    q.params = anim::styleParams(q.style);
  } catch (const std::invalid_argument&) {
    r.fail(where, "style", "expected calm, default or animated, got \"" + q.style + "\"");
  }
  if (s.contains("params")) applyParams(q.params, s["params"], file.string() + ": " + where + ": params");
  if (s.contains("boneMap")) {
    if (!s["boneMap"].is_object()) r.fail(where, "boneMap", "expected an object of role -> joint name");
    for (const auto& [role, joint] : s["boneMap"].items()) q.boneMap.emplace_back(role, text(r, joint, where, "boneMap"));
  }
  if (s.contains("basePose")) {
    // Inline, so the manifest's settings hash covers every degree of it.
    const json& b = s["basePose"];
    if (b.is_string() && (b == "natural" || b == "rest")) q.basePose = parseBasePose(b.get<std::string>());
    else if (b.is_object()) q.basePose = parseBasePose(b, file.string() + ": " + where + ": basePose");
    else r.fail(where, "basePose", "expected \"natural\", \"rest\" or an object of role -> [x, y, z] degrees, got " + b.dump());
  }
  if (s.contains("visemeMap")) q.visemeMap = parseVisemeMap(s["visemeMap"], file.string() + ": " + where + ": visemeMap");
}

// The outputs, each once, and what each allows of the picture (sizes, alpha, a review).
void readOutputs(const Reader& r, const json& s, const std::string& where, JobLine& line) {
  const RenderRequest& q = line.request;
  const json outs = s.value("outputs", json::array({"mp4"}));
  if (!outs.is_array() || outs.empty()) r.fail(where, "outputs", "expected a non-empty array of mp4, exr, png, glb, events");
  for (const json& o : outs) {
    const std::string kind = o.is_string() ? o.get<std::string>() : o.dump();
    const LineOutput k = kind == "mp4" ? LineOutput::Mp4 : kind == "mov" ? LineOutput::Mov : kind == "exr" ? LineOutput::Exr
                       : kind == "png" ? LineOutput::Png : kind == "glb" ? LineOutput::Glb : kind == "events" ? LineOutput::Events
                       : kind == "sheet" ? LineOutput::Sheet
                                         : (r.fail(where, "outputs", "unknown output " + kind + "; expected mp4, mov, exr, png, glb, events, sheet"), LineOutput::Mp4);
    if (k == LineOutput::Sheet && !s.contains("reference")) r.fail(where, "outputs", "sheet needs a reference video to review against");
    if (std::find(line.outputs.begin(), line.outputs.end(), k) != line.outputs.end()) r.fail(where, "outputs", kind + " listed twice");
    line.outputs.push_back(k);
  }
  for (const LineOutput video : {LineOutput::Mp4, LineOutput::Mov}) {
    if (std::find(line.outputs.begin(), line.outputs.end(), video) == line.outputs.end()) continue;
    VideoSettings settings;
    settings.width = q.width;
    settings.height = q.height;
    settings.prores = video == LineOutput::Mov;
    settings.alpha = settings.prores && q.transparent;
    if (const std::string problem = frameSizeProblem(settings); !problem.empty())
      r.fail(where, "width", std::string(video == LineOutput::Mp4 ? "mp4" : "mov") + ": " + problem);
  }
  if (q.transparent && std::find(line.outputs.begin(), line.outputs.end(), LineOutput::Mp4) != line.outputs.end())
    r.fail(where, "background", "none cannot go to mp4 (H.264 carries no alpha); use mov (ProRes 4444), exr or png");
  if (q.transparent && s.contains("reference")) r.fail(where, "background", "none cannot be reviewed against a reference (the review needs the stage)");
}

// Line i of the job: its id, checked unique, and its settings, the defaults under its own fields.
JobLine readLine(const Reader& r, const json& raw, const json& defaults, size_t i, const std::filesystem::path& file,
                 const std::filesystem::path& base, std::set<std::string>& ids) {
  static const std::regex idPattern("^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$");
  std::string where = "lines[" + std::to_string(i) + "]";
  checkSettingsObject(r, raw, where);
  if (!raw.contains("id")) r.fail(where, "id", "required");
  JobLine line;
  line.id = text(r, raw["id"], where, "id");
  if (!std::regex_match(line.id, idPattern)) r.fail(where, "id", "expected letters, digits, '_', '-', '.' (it names output files)");
  if (!ids.insert(line.id).second) r.fail(where, "id", "\"" + line.id + "\" is used by an earlier line");
  where += " (id \"" + line.id + "\")";
  json s = defaults;
  for (const auto& [key, value] : raw.items()) s[key] = value;
  if (!s.contains("audio") && !s.contains("reference")) r.fail(where, "audio", "required (or a reference video with its own audio)");
  readSources(r, s, where, base, line);
  readPicture(r, s, where, line.request);
  readPerformance(r, s, where, file, line.request);
  readOutputs(r, s, where, line);
  line.effective = s;
  line.effective.erase("id");
  return line;
}

}  // namespace

Job loadJob(const std::filesystem::path& file, const std::filesystem::path& outDirOverride) {
  const Reader r(file.string());
  const json doc = readJsonFile(file.string(), "job file");
  if (!doc.is_object()) r.fail("/", "", "expected an object with \"lines\"");
  for (const auto& [key, value] : doc.items())
    if (key != "version" && key != "outDir" && key != "chunk" && key != "defaults" && key != "lines" && key != "scene") r.fail("/", key, "unknown field");
  if (doc.contains("version") && doc["version"] != 1) r.fail("/", "version", "expected 1");
  const std::filesystem::path base = file.parent_path().empty() ? std::filesystem::path(".") : file.parent_path();

  Job job;
  job.file = file;
  job.outDir = !outDirOverride.empty() ? outDirOverride
               : doc.contains("outDir")  ? resolve(base, text(r, doc["outDir"], "/", "outDir"))
                                         : base;
  if (doc.contains("scene")) {
    if (doc.contains("lines") || doc.contains("defaults") || doc.contains("chunk"))
      r.fail("/", "scene", "a job is either a scene or lines (with their defaults and chunk), not both");
    job.scene = parseScene(doc["scene"], base, file.string());
    return job;
  }
  if (doc.contains("chunk")) job.chunk = size_t(integer(r, doc["chunk"], "/", "chunk", 1, 100000));
  const json defaults = doc.value("defaults", json::object());
  checkSettingsObject(r, defaults, "defaults");
  if (defaults.contains("id") || defaults.contains("audio")) r.fail("defaults", defaults.contains("id") ? "id" : "audio", "belongs on each line");
  if (!doc.contains("lines") || !doc["lines"].is_array() || doc["lines"].empty()) r.fail("/", "lines", "expected a non-empty array of lines");
  std::set<std::string> ids;
  for (size_t i = 0; i < doc["lines"].size(); ++i) job.lines.push_back(readLine(r, doc["lines"][i], defaults, i, file, base, ids));
  for (JobLine& line : job.lines) {
    for (LineOutput k : line.outputs) {
      if (k == LineOutput::Events) line.request.events = outputPath(job, line, k).string();
      else if (k == LineOutput::Sheet) line.request.reviewSheet = outputPath(job, line, k).string();
      else line.request.outputs.push_back(outputPath(job, line, k).string());
    }
  }
  return job;
}

const std::vector<std::string>& jobSettingNames() {
  static const std::vector<std::string> kNames(kSettings.begin(), kSettings.end());
  return kNames;
}

std::filesystem::path outputPath(const Job& job, const JobLine& line, LineOutput kind) {
  switch (kind) {
    case LineOutput::Mp4: return job.outDir / (line.id + ".mp4");
    case LineOutput::Mov: return job.outDir / (line.id + ".mov");
    case LineOutput::Sheet: return job.outDir / (line.id + ".review.png");
    case LineOutput::Exr: return job.outDir / (line.id + "_exr") / (line.id + ".%05d.exr");  // and its sound, <id>.wav
    case LineOutput::Png: return job.outDir / (line.id + "_png") / (line.id + ".%05d.png");
    case LineOutput::Glb: return job.outDir / (line.id + ".glb");
    case LineOutput::Events: return job.outDir / (line.id + ".events.json");
  }
  return {};
}

std::filesystem::path manifestPath(const Job& job, const JobLine& line) { return job.outDir / (line.id + ".manifest.json"); }

}  // namespace prosody::jobs
