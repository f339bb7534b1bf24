#include "jobs/runner/bake_job.h"
#include "jobs/runner/bake.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <span>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/base/fnv.h"
#include "jobs/base/inputs.h"
#include "jobs/characters/mannequin.h"
#include "jobs/media/audio_decode.h"
#include "jobs/media/output.h"
#include "jobs/runner/edit_list.h"
#include "jobs/runner/job_file.h"
#include "jobs/runner/report_page.h"

namespace prosody::jobs {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
constexpr const char* kVersion = "0.1.0";

// FNV-1a, 64 bit: change detection for manifests, not security.

std::string fileHash(const std::filesystem::path& p) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) return "missing";  // a FIFO would block: the render names it
  std::ifstream in(p, std::ios::binary);
  if (!in) return "missing";
  Fnv f;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    f.add(buf.data(), size_t(in.gcount()));
  }
  return f.hex();
}

// The manifest's key: the audio and character bytes, the line's effective settings and the version.
json inputsOf(const JobLine& line) {
  static const std::string builtin = [] {
    const std::vector<uint8_t> glb = mannequinGlb();
    Fnv f;
    f.add(glb.data(), glb.size());
    return f.hex();
  }();
  Fnv settings;
  settings.add(line.effective.dump());
  json inputs = {{"audio", fileHash(line.request.audio.empty() ? line.request.reference : line.request.audio)},
                 {"character", line.characterFile.empty() ? "builtin:" + builtin : fileHash(line.characterFile)},
                 {"settings", settings.hex()},
                 {"version", kVersion}};
  if (!line.request.reference.empty()) inputs["reference"] = fileHash(line.request.reference);
  return inputs;
}

std::vector<std::filesystem::path> outputsOf(const Job& job, const JobLine& line) {
  std::vector<std::filesystem::path> out;
  for (LineOutput k : line.outputs) {
    const std::filesystem::path p = outputPath(job, line, k);
    out.push_back(k == LineOutput::Exr || k == LineOutput::Png ? p.parent_path() : p);
  }
  return out;
}

// A manifest or failure record: a JSON object, or nothing. A torn, foreign, non-object or
// over-deep file counts as absent, so its line renders again (a stale manifest, not an error).
std::optional<json> readJson(const std::filesystem::path& p) {
  std::error_code ec;
  if (!std::filesystem::exists(p, ec)) return std::nullopt;
  try {
    const std::string text = readInputFile(p, "manifest");
    if (jsonNestingBeyond(text) != std::string_view::npos) return std::nullopt;
    json doc = json::parse(text);
    if (doc.is_object()) return doc;
  } catch (const Error&) {
  } catch (const json::exception&) {
  }
  return std::nullopt;
}

// Whether the line's manifest (as readJson gave it) matches `inputs` and its outputs all exist.
bool isDone(const Job& job, const JobLine& line, const json& inputs, const std::optional<json>& manifest) {
  if (!manifest || manifest->value("inputs", json()) != inputs) return false;
  for (const auto& p : outputsOf(job, line))
    if (!std::filesystem::exists(p)) return false;
  return true;
}

// Held while a process bakes the line: ".<id>.lock" beside its outputs.
std::filesystem::path lockPath(const Job& job, const JobLine& line) { return job.outDir / ("." + line.id + ".lock"); }

// Whether `name` is a temporary of line `id`'s files: ".<stem>.partial-<pid>-<n><ext>" (temporaryBeside)
// where <stem> is exactly the stem of one of them (<id>.mp4, <id>.review.png, <id>_exr/, <id>.events.json,
// ...). Exact, not a prefix: line "a" must not take line "a.b"'s or "a_2"'s temporaries.
bool temporaryOfLine(const std::string& name, const std::string& id) {
  const size_t at = name.find(".partial-");
  if (name.empty() || name[0] != '.' || at == std::string::npos) return false;
  const std::string stem = name.substr(1, at - 1);
  for (const char* suffix : {"", ".review", "_exr", "_png", ".events", ".manifest", ".error", ".thumb"})
    if (stem == id + suffix) return true;
  return false;
}

// Temporaries a killed run left for this line in the output folder. The caller holds the line's
// lock, so no live process is writing them.
void removeStale(const Job& job, const JobLine& line) {
  std::error_code ec;
  if (!std::filesystem::is_directory(job.outDir, ec)) return;
  for (const auto& e : std::filesystem::directory_iterator(job.outDir, ec))
    if (temporaryOfLine(e.path().filename().string(), line.id)) std::filesystem::remove_all(e.path(), ec);
}

struct LineResult {
  std::string id, status = "pending";  // done, skipped, failed
  int code = 0;
  std::string error;
  double seconds = 0.0, audioSeconds = 0.0;
  double overheadSeconds = 0.0;  // seconds but for its frames' (RenderResult::framesSeconds)
  uint32_t frames = 0;
  std::vector<std::string> outputs;
  json review;  // the review metrics, for a line with a reference
  std::string device;
  std::vector<std::string> warnings;
  json checks;  // the method's targets (PerformanceChecks)
};

json checksJson(const PerformanceChecks& c) {
  return {{"counts", c.counts}, {"maxGesturesIn10s", c.maxGesturesIn10s}, {"pauses", c.pauses}, {"pausesNeutral", c.pausesNeutral},
          {"worstPauseDegrees", round3(c.worstPauseDegrees)}};
}

// The bake's page from what is on disk (so that it covers every line of the job, whichever process
// or array task baked it) and the states this process knows (rendering, queued, skipped).
json pageReport(const Job& job, const std::map<std::string, std::string>& live, const std::string& state, double wallSeconds) {
  json lines = json::array();
  for (const JobLine& line : job.lines) {
    json l = {{"id", line.id}};
    const auto it = live.find(line.id);
    std::string known = it == live.end() ? "" : it->second;
    if (state != "running" && (known == "queued" || known == "rendering")) known = "pending";  // never finished
    auto manifest = readJson(manifestPath(job, line));
    auto failure = readJson(job.outDir / (line.id + ".error.json"));
    if (manifest && !manifest->is_object()) manifest.reset();  // foreign files count as absent
    if (failure && !failure->is_object()) failure.reset();
    const bool inFlight = known == "rendering" || known == "queued";  // what is on disk is from an earlier run
    if (manifest && !inFlight) {
      for (const char* key : {"frames", "audioSeconds", "seconds", "device", "warnings", "checks", "review"})
        if (manifest->contains(key)) l[key] = (*manifest)[key];
      l["status"] = known == "skipped" ? "skipped" : "done";
    } else if (failure && !inFlight) {
      l["status"] = "failed";
      const json& code = (*failure)["code"];
      const json& error = (*failure)["error"];
      l["code"] = code.is_number_integer() ? code.get<int>() : int(Exit::Software);
      l["error"] = error.is_string() ? error.get<std::string>() : std::string();
    } else {
      l["status"] = known.empty() ? "pending" : known;
    }
    json outputs = json::array();
    for (const auto& p : outputsOf(job, line)) outputs.push_back(p.filename().string());
    l["outputs"] = outputs;
    lines.push_back(std::move(l));
  }
  char host[256] = "";
  ::gethostname(host, sizeof(host) - 1);
  return {{"job", job.file.string()}, {"state", state}, {"version", kVersion}, {"wallSeconds", round3(wallSeconds)},
          {"machine", {{"host", host}, {"cores", std::thread::hardware_concurrency()}}}, {"lines", lines}};
}

class Progress {
 public:
  Progress(size_t lines, bool machine, bool quiet) : lines_(lines), machine_(machine), quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0) {}

  void frame(const std::string& id, uint32_t done, uint32_t total) {
    std::lock_guard lock(mutex_);
    active_[id] = double(done) / total;
    report(id, done, total);
  }
  void finished(const std::string& id, const std::string& status) {
    std::lock_guard lock(mutex_);
    active_.erase(id);
    ++finished_;
    if (machine_) std::printf("openjd_status: %s %s (%zu/%zu lines)\n", id.c_str(), status.c_str(), finished_, lines_);
    report(id, 0, 0);
    if (machine_) std::fflush(stdout);
  }

 private:
  void report(const std::string& id, uint32_t done, uint32_t total) {
    double sum = double(finished_);
    for (const auto& [k, v] : active_) sum += v;
    const int percent = static_cast<int>(100.0 * sum / double(std::max<size_t>(lines_, 1)));
    if (machine_ && percent != lastPercent_) {
      std::printf("openjd_progress: %d\n", percent);
      std::fflush(stdout);
    }
    if (!quiet_ && total > 0) {
      if (tty_) {
        std::string active;
        for (const auto& [k, v] : active_) active += " " + k + " " + std::to_string(int(100 * v)) + "%";
        std::fprintf(stderr, "\r[%zu/%zu lines, %d%%]%s   ", finished_, lines_, percent, active.c_str());
      } else if ((done * 10 / total) != ((done - 1) * 10 / total) || done == total) {
        std::fprintf(stderr, "progress: %s %u/%u frames; job %d%% (%zu/%zu lines done)\n", id.c_str(), done, total, percent, finished_, lines_);
      }
    }
    lastPercent_ = percent;
  }

  std::mutex mutex_;
  size_t lines_, finished_ = 0;
  bool machine_, quiet_, tty_;
  int lastPercent_ = -1;
  std::map<std::string, double> active_;
};

int exitCodeFor(const std::vector<LineResult>& results) {
  bool retry = false, bad = false, missing = false, internal = false;
  for (const LineResult& r : results) {
    if (r.status != "failed") continue;
    retry = retry || r.code == int(Exit::TempFail) || r.code == int(Exit::IoErr);
    bad = bad || r.code == int(Exit::DataErr) || r.code == int(Exit::Usage);
    missing = missing || r.code == int(Exit::NoInput);
    internal = internal || r.code == int(Exit::Software) || r.code == int(Exit::Unavailable);
  }
  for (const LineResult& r : results) retry = retry || r.status == "pending";
  if (retry) return int(Exit::TempFail);
  if (bad) return int(Exit::DataErr);
  if (missing) return int(Exit::NoInput);
  if (internal) return int(Exit::Software);
  return 0;
}

std::optional<size_t> taskIndexFromEnvironment() {
  for (const char* name : {"SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"}) {
    const char* v = std::getenv(name);
    if (v && *v) {
      char* end = nullptr;
      const unsigned long long n = std::strtoull(v, &end, 10);
      if (v[0] >= '0' && v[0] <= '9' && end && *end == '\0' && n <= SIZE_MAX / 2) return size_t(n);  // strtoull takes "-3"
      throw Error(Exit::Usage, std::string(name) + "=" + v + ": expected a task index");
    }
  }
  return std::nullopt;
}

}  // namespace

int runPlan(const std::string& jobFile) {
  const Job job = loadJob(jobFile);
  if (job.scene) {
    printScenePlan(*job.scene);
    return 0;
  }
  // One row per array task: its index, then the ids of its lines, space-separated.
  for (size_t task = 0; task < job.taskCount(); ++task) {
    std::printf("%zu\t", task);
    const char* gap = "";
    for (const JobLine& line : job.taskLines(task)) std::printf("%s%s", std::exchange(gap, " "), line.id.c_str());
    std::printf("\n");
  }
  return 0;
}

int runStatus(const std::string& jobFile, const std::string& outDir) {
  const Job job = loadJob(jobFile, outDir);
  if (job.scene) return sceneStatus(job);
  std::map<std::string, int> counts;
  for (const JobLine& line : job.lines) {
    std::string state = "missing";
    if (isDone(job, line, inputsOf(line), readJson(manifestPath(job, line)))) state = "done";
    else if (const auto err = readJson(job.outDir / (line.id + ".error.json"))) state = "failed: " + err->value("error", std::string());
    else if (std::filesystem::exists(manifestPath(job, line))) state = "stale (inputs changed)";
    std::printf("%-24s %s\n", line.id.c_str(), state.c_str());
    ++counts[state.substr(0, state.find(':'))];
  }
  std::printf("%zu lines: %d done, %d missing, %d failed, %d stale\n", job.lines.size(), counts["done"], counts["missing"], counts["failed"],
              counts["stale (inputs changed)"]);
  return counts["done"] == int(job.lines.size()) ? 0 : int(Exit::TempFail);
}

// The bake's edit lists, <job>.otio and <job>.edl beside the videos: every line with a finished
// video (the MOV, editorial's master, where a line has both), in the job's order, back to back
// from 01:00:00:00. Nothing is written while no line has a video.
void writeEditLists(const Job& job) {
  std::vector<EditClip> clips;
  for (const JobLine& line : job.lines) {
    const auto manifest = readJson(manifestPath(job, line));
    if (!manifest || !manifest->is_object() || !(*manifest)["frames"].is_number_integer()) continue;
    const auto has = [&](LineOutput k) { return std::find(line.outputs.begin(), line.outputs.end(), k) != line.outputs.end(); };
    const std::filesystem::path video = has(LineOutput::Mov) ? outputPath(job, line, LineOutput::Mov)
                                        : has(LineOutput::Mp4) ? outputPath(job, line, LineOutput::Mp4) : std::filesystem::path();
    std::error_code ec;
    if (video.empty() || !std::filesystem::is_regular_file(video, ec)) continue;
    const FrameRate rate = frameRateOf(line.request.fps);
    const std::string& tc = line.request.startTimecode;
    int channels = 2;
    try {
      channels = audioChannelsOf(video);  // what the file carries: one channel reads as one audio track
    } catch (const Error&) {  // a video that cannot be probed keeps the usual stereo field; its line's own check reports it
    }
    clips.push_back({line.id, video.filename().string(), (*manifest)["frames"].get<int64_t>(), tc.empty() ? midnight(rate) : parseTimecode(tc, rate),
                     channels});
  }
  if (clips.empty()) return;
  const FrameRate rate = clips.front().start.rate;
  const Timecode record = parseTimecode(clips.front().start.dropFrame ? "01:00:00;00" : "01:00:00:00", rate);  // the first clip's convention
  const std::string name = job.file.stem().string();
  const std::string otio = otioTimeline(name, clips, record), edl = cmx3600Edl(name, clips, record);
  writeFileAtomically(job.outDir / (name + ".otio"), otio.data(), otio.size());
  writeFileAtomically(job.outDir / (name + ".edl"), edl.data(), edl.size());
}

namespace {

// A number of the review as the table shows it, or a dash where the line has none.
std::string reviewFigure(const json& v, const char* format) {
  if (!v.is_number()) return "-";
  char text[32];
  std::snprintf(text, sizeof(text), format, v.get<double>());
  return text;
}

// The review of every line with an actor reference, one row each: the face measures against the
// actor (`prosody track`'s tracker on the footage, the render's own poses), as the README's table.
void printReviewTable(const Job& job, const json& report) {
  std::printf("| line | actor | lip-sync offset vs actor (ms) | its r | mouth r, lag 0 | nods per 10 s, render / actor | "
              "head power above 3 Hz, render / actor | brow raises per 10 s, render / actor |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  size_t rows = 0, inSync = 0;
  for (const JobLine& line : job.lines) {
    if (line.request.reference.empty()) continue;
    const auto it = std::find_if(report["lines"].begin(), report["lines"].end(), [&](const json& l) { return l.value("id", "") == line.id; });
    const std::string actor = line.request.reference.filename().string();
    ++rows;
    if (it == report["lines"].end() || !it->contains("review")) {
      std::printf("| %s | %s | %s |  |  |  |  |  |\n", line.id.c_str(), actor.c_str(), it == report["lines"].end() ? "not baked" : it->value("status", "").c_str());
      continue;
    }
    const json& face = (*it)["review"].value("face", json::object());
    if (!face.contains("lipSync")) {
      std::printf("| %s | %s | not tracked: %s |  |  |  |  |  |\n", line.id.c_str(), actor.c_str(), face.value("note", "").c_str());
      continue;
    }
    const json& lip = face["lipSync"];
    const json brows = face.value("brows", json::object()).value("raisesPer10s", json::object());
    const json power = face.value("powerAbove3Hz", json::object()), nods = face.value("nodsPer10s", json::object());
    const double offset = lip.value("offsetMs", 1e9), mouth = face.value("mouthCorrelation", 0.0);
    inSync += std::abs(offset) <= 60.0 && mouth >= 0.5;
    std::printf("| %s | %s | %s | %s | %s | %s / %s | %s%% / %s%% | %s / %s |\n", line.id.c_str(), actor.c_str(), reviewFigure(lip["offsetMs"], "%+.0f").c_str(),
                reviewFigure(lip["correlation"], "%.2f").c_str(), reviewFigure(face["mouthCorrelation"], "%.2f").c_str(),
                reviewFigure(nods.value("render", json()), "%.1f").c_str(), reviewFigure(nods.value("actor", json()), "%.1f").c_str(),
                reviewFigure(power.contains("render") ? json(100.0 * power["render"].get<double>()) : json(), "%.0f").c_str(),
                reviewFigure(power.contains("actor") ? json(100.0 * power["actor"].get<double>()) : json(), "%.0f").c_str(),
                reviewFigure(brows.value("render", json()), "%.1f").c_str(), reviewFigure(brows.value("actor", json()), "%.1f").c_str());
  }
  std::printf("\n%zu of %zu lines in sync with the actor (mouth within 60 ms, mouth r at least 0.5).\n", inSync, rows);
}

}  // namespace

int runReport(const std::string& jobFile, const std::string& outDir, bool markdown) {
  const Job job = loadJob(jobFile, outDir);
  if (job.scene) throw Error(Exit::Usage, jobFile + ": a scene's review page is not built yet; its cameras are " + job.scene->id + "_*.mp4");
  if (!std::filesystem::is_directory(job.outDir)) throw Error(Exit::NoInput, job.outDir.string() + ": no output folder (bake the job first)");
  const json report = pageReport(job, {}, "finished", NAN);
  writeReportPage(job.outDir, report);
  writeEditLists(job);
  int done = 0, failed = 0;
  for (const json& l : report["lines"]) {
    done += l["status"] == "done";
    failed += l["status"] == "failed";
  }
  std::fprintf(markdown ? stderr : stdout, "%s: %zu lines, %d done, %d failed, %zu not baked\n", (job.outDir / "report.html").string().c_str(),
               job.lines.size(), done, failed, job.lines.size() - size_t(done + failed));
  if (markdown) printReviewTable(job, report);
  return 0;
}

namespace {

// The lines this run bakes: one array task's, those --only names, or all, in job order.
std::vector<const JobLine*> linesToBake(const Job& job, const BakeOptions& o, const std::string& jobFile) {
  std::vector<const JobLine*> todo;
  if (o.taskIndex) {
    if (*o.taskIndex >= job.taskCount())
      throw Error(Exit::Usage, "task index " + std::to_string(*o.taskIndex) + ": the job has " + std::to_string(job.taskCount()) +
                                   (job.chunk > 1 ? " tasks of " + std::to_string(job.chunk) + " lines" : " lines") + " (0.." +
                                   std::to_string(job.taskCount() - 1) + ")");
    for (const JobLine& line : job.taskLines(*o.taskIndex)) todo.push_back(&line);
    return todo;
  }
  for (const std::string& id : o.only)
    if (std::none_of(job.lines.begin(), job.lines.end(), [&](const JobLine& l) { return l.id == id; }))
      throw Error(Exit::Usage, "--only " + id + ": no line with this id in " + jobFile);
  for (const JobLine& line : job.lines)
    if (o.only.empty() || std::find(o.only.begin(), o.only.end(), line.id) != o.only.end()) todo.push_back(&line);
  return todo;
}

// The output folder, made if need be, without a killed run's half-written report.
void prepareOutDir(const Job& job) {
  std::error_code ec;
  std::filesystem::create_directories(job.outDir, ec);
  if (!std::filesystem::is_directory(job.outDir)) throw Error(Exit::IoErr, job.outDir.string() + ": cannot create the output folder");
  for (const auto& e : std::filesystem::directory_iterator(job.outDir, ec))
    if (e.path().filename().string().rfind(".report.partial-", 0) == 0) std::filesystem::remove(e.path(), ec);
}

// The page (report.html) is rewritten as lines finish, so a long bake can be watched, and says
// whether it is still running, was interrupted or finished. Thread-safe.
class LivePage {
 public:
  LivePage(const Job& job, std::span<const JobLine* const> todo, bool quiet) : job_(job), quiet_(quiet), start_(Clock::now()) {
    for (const JobLine* line : todo) live_[line->id] = "queued";
  }
  void update(const std::string& id, const std::string& status, const std::string& state) {
    std::lock_guard lock(mutex_);
    if (!id.empty()) live_[id] = status;
    try {
      writeReportPage(job_.outDir, pageReport(job_, live_, state, std::chrono::duration<double>(Clock::now() - start_).count()));
    } catch (const std::exception& e) {  // an I/O error, or a torn manifest of another process's
      if (!quiet_) std::fprintf(stderr, "prosody: report.html: %s (the bake goes on)\n", e.what());
    }
  }

 private:
  const Job& job_;
  bool quiet_;
  Clock::time_point start_;
  std::mutex mutex_;
  std::map<std::string, std::string> live_;
};

// What every worker of a bake shares.
struct Bake {
  const Job& job;
  const BakeOptions& options;
  Progress& progress;
  LivePage& page;
  uint32_t renderers = 0;  // RenderRequest::renderers of every line
};

// Renders one line that is not up to date and writes its manifest; the result says what happened.
void renderAndRecord(const Bake& bake, const JobLine& line, const json& inputs, RenderContext& context, LineResult& r,
                     Clock::time_point t0) {
  const Job& job = bake.job;
  std::error_code ec;
  bake.page.update(line.id, "rendering", "running");
  std::filesystem::remove(manifestPath(job, line), ec);  // the old manifest no longer describes what is there
  RenderRequest request = line.request;
  request.label = line.id;
  request.context = &context;
  request.renderers = bake.renderers;
  if (std::any_of(line.outputs.begin(), line.outputs.end(), [](LineOutput k) { return k == LineOutput::Mp4 || k == LineOutput::Mov; }))
    request.thumbnail = job.outDir / (line.id + ".thumb.png");  // for the page
  request.progress = [&progress = bake.progress, id = line.id](uint32_t done, uint32_t total) { progress.frame(id, done, total); };
  const RenderResult done = renderLine(request);
  r.frames = done.frames;
  r.audioSeconds = done.audioSeconds;
  if (done.review) r.review = reviewJson(*done.review);
  r.device = done.device;
  r.warnings = done.warnings;
  r.checks = checksJson(done.checks);
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.overheadSeconds = std::max(0.0, r.seconds - done.framesSeconds);
  json manifest = {{"id", line.id},         {"inputs", inputs},   {"outputs", r.outputs}, {"frames", r.frames},
                   {"audioSeconds", r.audioSeconds}, {"seconds", round3(r.seconds)}, {"overheadSeconds", round3(r.overheadSeconds)}, {"device", r.device},
                   {"warnings", r.warnings}, {"checks", r.checks}};
  if (!r.review.is_null()) manifest["review"] = r.review;
  writeJsonAtomically(manifestPath(job, line), manifest);
  std::filesystem::remove(job.outDir / (line.id + ".error.json"), ec);
  r.status = "done";
}

// One line, never throwing: skipped when up to date, else rendered; a failure is written beside
// its outputs (<id>.error.json) and the other lines go on.
void bakeLine(const Bake& bake, const JobLine& line, RenderContext& context, LineResult& r) {
  const Job& job = bake.job;
  r.id = line.id;
  if (stopRequested()) {  // SIGINT/SIGTERM: lines not started stay pending for the rerun
    r.status = "pending";
    r.code = int(Exit::TempFail);
    return;
  }
  const Clock::time_point t0 = Clock::now();
  std::optional<FileLock> lock;
  try {
    // One process a line: a second bake into this folder (or an array task given the same line)
    // waits here, then finds the line done. Only the holder touches the line's temporaries.
    lock.emplace(lockPath(job, line), [&](const std::string& holder) {
      if (!bake.options.quiet)
        std::fprintf(stderr, "prosody: line %s is being baked by %s (%s); waiting\n", line.id.c_str(), holder.c_str(),
                     lockPath(job, line).c_str());
    });
    removeStale(job, line);
    const json inputs = inputsOf(line);
    for (const auto& p : outputsOf(job, line)) r.outputs.push_back(p.string());
    const std::optional<json> manifest = bake.options.force ? std::nullopt : readJson(manifestPath(job, line));
    std::error_code ec;
    if (!bake.options.force && !bake.options.quiet && !manifest && std::filesystem::exists(manifestPath(job, line), ec))
      std::fprintf(stderr, "prosody: warning: %s: not a manifest Prosody wrote; line %s renders again\n",
                   manifestPath(job, line).c_str(), line.id.c_str());
    if (!bake.options.force && isDone(job, line, inputs, manifest)) {
      r.status = "skipped";
      bake.progress.finished(line.id, "skipped (up to date)");
      bake.page.update(line.id, "skipped", "running");
      return;
    }
    renderAndRecord(bake, line, inputs, context, r, t0);
  } catch (const Error& e) {
    r.status = "failed";
    r.code = int(e.code());
    r.error = e.what();
  } catch (const std::exception& e) {
    r.status = "failed";
    r.code = int(Exit::Software);
    r.error = std::string("internal error: ") + e.what();
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const bool interrupted = r.status == "failed" && stopRequested();
  if (interrupted) r.status = "pending";  // not a failure of the line: the rerun renders it
  if (r.status == "failed") {
    try {
      writeJsonAtomically(job.outDir / (line.id + ".error.json"), {{"id", line.id}, {"code", r.code}, {"error", r.error}});
    } catch (const Error&) {
    }
    if (!bake.options.quiet)
      std::fprintf(stderr, "%sprosody: line %s failed: %s\n", ::isatty(STDERR_FILENO) ? "\n" : "", line.id.c_str(), r.error.c_str());
  }
  bake.progress.finished(line.id, r.status);
  bake.page.update(line.id, r.status, "running");
}

// After the last line: the final page, the edit lists, report.json and the table on stderr.
int finishBake(const Bake& bake, const std::vector<LineResult>& results, size_t workers, uint32_t renderersCreated) {
  const Job& job = bake.job;
  json lines = json::array();
  double audio = 0.0;
  int done = 0, skipped = 0, failed = 0, pending = 0;
  std::vector<double> overheads;  // of the lines rendered
  for (const LineResult& r : results) {
    lines.push_back({{"id", r.id}, {"status", r.status}, {"code", r.code}, {"error", r.error}, {"frames", r.frames},
                     {"audioSeconds", r.audioSeconds}, {"seconds", r.seconds}, {"outputs", r.outputs}});
    if (r.status == "done") {
      lines.back()["overheadSeconds"] = round3(r.overheadSeconds);
      overheads.push_back(r.overheadSeconds);
    }
    if (!r.review.is_null()) lines.back()["review"] = r.review;
    if (!r.checks.is_null()) lines.back()["checks"] = r.checks;
    if (!r.device.empty()) lines.back()["device"] = r.device;
    if (!r.warnings.empty()) lines.back()["warnings"] = r.warnings;
    audio += r.audioSeconds;
    done += r.status == "done";
    skipped += r.status == "skipped";
    failed += r.status == "failed";
    pending += r.status == "pending";
  }
  const int code = exitCodeFor(results);
  bake.page.update("", "", pending > 0 ? "interrupted" : "finished");
  writeEditLists(job);
  // A line's overhead: its time but for its frames (audio, character, plan, renderer, outputs'
  // finish); the character and the renderer are loaded once a worker, not once a line.
  std::sort(overheads.begin(), overheads.end());
  json overhead = json::object();
  if (!overheads.empty())
    overhead = {{"median", round3(overheads[overheads.size() / 2])}, {"max", round3(overheads.back())}, {"lines", overheads.size()}};
  writeJsonAtomically(job.outDir / "report.json", {{"job", job.file.string()}, {"exitCode", code}, {"workers", workers},
                                                   {"done", done}, {"skipped", skipped}, {"failed", failed}, {"pending", pending},
                                                   {"renderersCreated", renderersCreated}, {"overheadSeconds", overhead}, {"lines", lines}});
  if (!bake.options.quiet) {
    if (::isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "%-24s %-8s %7s %8s %9s  %s\n", "line", "status", "frames", "seconds", "overhead", "outputs / error");
    for (const LineResult& r : results) {
      char overheadCell[32] = "";
      if (r.status == "done") std::snprintf(overheadCell, sizeof(overheadCell), "%.2f", r.overheadSeconds);
      std::fprintf(stderr, "%-24s %-8s %7u %8.1f %9s  %s\n", r.id.c_str(), r.status.c_str(), r.frames, r.seconds, overheadCell,
                   r.status == "failed" ? r.error.c_str() : (r.outputs.empty() ? "" : r.outputs.front().c_str()));
    }
    if (!overheads.empty())
      std::fprintf(stderr, "per-line overhead (time but for the frames): median %.2f s, at most %.2f s\n", overheads[overheads.size() / 2],
                   overheads.back());
    std::fprintf(stderr, "%d done, %d skipped (up to date), %d failed, %d not finished (interrupted); %.1f s of dialogue; report: %s, %s\n",
                 done, skipped, failed, pending, audio, (job.outDir / "report.json").string().c_str(),
                 (job.outDir / "report.html").string().c_str());
  }
  if (bake.options.machineReadable && code != 0) std::printf("openjd_fail: %d line(s) failed\n", failed);
  return code;
}

}  // namespace

int runBake(const std::string& jobFile, BakeOptions o) {
  const Job job = loadJob(jobFile, o.outDir);
  if (!o.taskIndex) o.taskIndex = taskIndexFromEnvironment();
  if (job.scene) {
    if (!o.only.empty()) throw Error(Exit::Usage, "--only names lines; a scene's tasks are its cameras (--task-index, prosody plan)");
    return bakeScene(job, o.taskIndex, o.quiet);
  }
  const std::vector<const JobLine*> todo = linesToBake(job, o, jobFile);
  prepareOutDir(job);
  // Each worker owns a renderer (Vulkan queues are not shared across threads); lavapipe spreads
  // each over every core anyway, so two workers on a small machine mostly overlap decode and encode.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const size_t workers = std::clamp<size_t>(o.workers > 0 ? size_t(o.workers) : std::max(1u, cores / 2), 1, std::max<size_t>(todo.size(), 1));
  Progress progress(todo.size(), o.machineReadable, o.quiet);
  LivePage page(job, todo, o.quiet);
  // A worker's second renderer fills the cores one device leaves idle; where the workers already
  // have fewer than two cores each, they fill them (bench20 on 2 cores: 1 worker with two renderers
  // 48.2 s, 2 workers with one each 48.4 s, with two each 49.7 s).
  const Bake bake{job, o, progress, page, workers * 2 <= cores ? 0u : 1u};
  page.update("", "", "running");

  std::vector<LineResult> results(todo.size());
  std::atomic<size_t> next{0};
  std::atomic<uint32_t> renderersCreated{0};
  const auto characters = RenderContext::makeSharedCharacters();
  auto work = [&]() {
    RenderContext context(characters);  // this worker's renderers, reused from line to line
    for (size_t i; (i = next++) < todo.size();) bakeLine(bake, *todo[i], context, results[i]);
    renderersCreated += context.renderersCreated();
  };
  std::vector<std::thread> pool;
  for (size_t w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  return finishBake(bake, results, workers, renderersCreated.load());
}

}  // namespace prosody::jobs
