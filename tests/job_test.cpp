// The job runner through the real binary: bad job files, mixed good and bad lines, resume after
// kill -9, skip when done and re-render when changed, determinism, plan, status and task indices.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include "jobs/runner/job_file.h"
#include "jobs/runner/report_page.h"
#include "tests/support.h"

extern char** environ;

using namespace prosody;
using nlohmann::json;

namespace {

void writeJob(const std::filesystem::path& p, const json& doc) { std::ofstream(p) << doc.dump(1); }

json smallJob(const std::vector<std::pair<std::string, std::string>>& lines) {
  json doc = {{"version", 1}, {"outDir", "out"},
              {"defaults", {{"width", 64}, {"height", 36}, {"fps", 12}, {"camera", "closeup"}, {"outputs", {"mp4", "events"}}}}};
  for (const auto& [id, audio] : lines) doc["lines"].push_back({{"id", id}, {"audio", audio}});
  return doc;
}

std::string audioFile(const std::string& name) { return test::sharedData("audio/" + name).string(); }

std::set<std::string> strays(const std::filesystem::path& dir) {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".partial-") != std::string::npos) out.insert(e.path().string());
  return out;
}

}  // namespace

TEST(Job, SchemaAndLoaderAgreeOnTheFields) {
  const json schema = json::parse(test::readFile(std::filesystem::path(PROSODY_SOURCE_DIR) / "jobs/job.schema.json"));
  std::set<std::string> inSchema;
  for (const auto& [key, value] : schema["$defs"]["settings"]["properties"].items()) inSchema.insert(key);
  const std::set<std::string> inLoader(jobs::jobSettingNames().begin(), jobs::jobSettingNames().end());
  EXPECT_EQ(inSchema, inLoader);
}

TEST(Job, BadJobFilesNameTheLineAndTheField) {
  const auto dir = test::scratchDir("job_bad");
  struct Case {
    std::string name, text, expect;
    int code;
  };
  const std::vector<Case> cases = {
      {"syntax.json", R"({"lines": [ {"id": "a", "audio": "x.wav"} )", "invalid JSON", 65},
      {"unknown.json", R"({"lines": [{"id": "a", "audio": "x.wav", "colour": "red"}]})", "lines[0]: colour: unknown field", 65},
      {"noaudio.json", R"({"lines": [{"id": "a"}]})", "lines[0] (id \"a\"): audio: required", 65},
      {"type.json", R"({"lines": [{"id": "a", "audio": "x.wav", "width": "wide"}]})", "(id \"a\"): width: expected an integer", 65},
      {"fps.json", R"({"lines": [{"id": "a", "audio": "x.wav", "fps": -5}]})", "(id \"a\"): fps: expected frames per second 1..240", 65},
      {"fps_text.json", R"({"lines": [{"id": "a", "audio": "x.wav", "fps": "24000/0"}]})", "(id \"a\"): fps: expected frames per second", 65},
      {"timecode.json", R"({"lines": [{"id": "a", "audio": "x.wav", "fps": 25, "startTimecode": "01:00:00;00"}]})",
       "(id \"a\"): startTimecode: a drop-frame timecode (';') exists only at 29.97 and 59.94 fps", 65},
      {"background.json", R"({"lines": [{"id": "a", "audio": "x.wav", "background": "green"}]})", "(id \"a\"): background: expected stage or none", 65},
      {"turn.json", R"({"lines": [{"id": "a", "audio": "x.wav", "cameraTurn": 270}]})", "(id \"a\"): cameraTurn: expected degrees from -180 to 180, got 270", 65},
      {"alpha_mp4.json", R"({"defaults": {"background": "none"}, "lines": [{"id": "a", "audio": "x.wav"}]})",
       "(id \"a\"): background: none cannot go to mp4 (H.264 carries no alpha)", 65},
      {"odd_mp4.json", R"({"lines": [{"id": "a", "audio": "x.wav", "width": 34, "height": 17}]})",
       "(id \"a\"): width: mp4: H.264 yuv420p needs an even width and height, got 34x17", 65},
      {"odd_mov.json", R"({"lines": [{"id": "a", "audio": "x.wav", "width": 33, "height": 18, "outputs": ["mov"]}]})",
       "(id \"a\"): width: mov: ProRes 422 yuv422p10le needs an even width, got 33x18", 65},
      {"colorspace.json", R"({"lines": [{"id": "a", "audio": "x.wav", "colorspace": "p3"}]})", "(id \"a\"): colorspace: expected acescg", 65},
      {"dup.json", R"({"lines": [{"id": "a", "audio": "x.wav"}, {"id": "a", "audio": "y.wav"}]})", "lines[1]: id: \"a\" is used", 65},
      {"params.json", R"({"lines": [{"id": "a", "audio": "x.wav", "params": {"nodDepth": 3}}]})", "params: nodDepth: unknown parameter", 65},
      {"output.json", R"({"lines": [{"id": "a", "audio": "x.wav", "outputs": ["avi"]}]})", "outputs: unknown output avi", 65},
      {"empty.json", R"({"lines": []})", "lines: expected a non-empty array", 65},
      {"viseme.json", R"({"lines": [{"id": "a", "audio": "x.wav", "visemeMap": {"ah": "MouthA"}}]})", "visemeMap: ah: unknown viseme", 65},
      {"visemew.json", R"({"lines": [{"id": "a", "audio": "x.wav", "visemeMap": {"aa": {"MouthA": 2}}}]})", "aa: MouthA: expected a weight 0..1", 65},
      {"transcript.json", R"({"lines": [{"id": "a", "audio": "x.wav", "transcript": 7}]})", "transcript: expected a string", 65},
  };
  for (const Case& c : cases) {
    std::ofstream(dir / c.name) << c.text;
    const auto r = test::runProsody({"bake", (dir / c.name).string()});
    EXPECT_EQ(r.exitCode, c.code) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.name), std::string::npos) << c.name << ": " << r.err;
  }
  EXPECT_EQ(test::runProsody({"bake", (dir / "none.json").string()}).exitCode, 66);
}

TEST(Job, MixedJobCompletesTheGoodLinesAndReportsTheBad) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_mixed");
  std::ofstream(dir / "broken.wav") << "not audio";
  json doc = smallJob({{"good1", audioFile("cmu_arctic_aew_a0002_male_en.wav")}, {"missing", "nope.wav"}, {"broken", "broken.wav"},
                       {"good2", audioFile("aishell1_BAC009S0724W0121_zh.wav")}});
  doc["lines"].push_back({{"id", "badchar"}, {"audio", audioFile("cmu_arctic_aew_a0002_male_en.wav")},
                          {"character", test::sharedData("characters/edge_cases/glb/invalid_magic.glb").string()}});
  writeJob(dir / "job.json", doc);
  const auto r = test::runProsody({"bake", (dir / "job.json").string(), "--workers", "2"});
  EXPECT_EQ(r.exitCode, 65) << r.err;  // bad input in some lines
  const json report = json::parse(test::readFile(dir / "out/report.json"));
  std::map<std::string, json> byId;
  for (const auto& l : report["lines"]) byId[l["id"]] = l;
  EXPECT_EQ(byId["good1"]["status"], "done");
  EXPECT_EQ(byId["good2"]["status"], "done");
  // Each rendered line's overhead (its time but for its frames), and the bake's median and worst.
  for (const char* id : {"good1", "good2"}) {
    EXPECT_GE(byId[id]["overheadSeconds"].get<double>(), 0.0) << id;
    EXPECT_LT(byId[id]["overheadSeconds"].get<double>(), byId[id]["seconds"].get<double>()) << id;
  }
  EXPECT_FALSE(byId["broken"].contains("overheadSeconds"));
  EXPECT_EQ(report["overheadSeconds"]["lines"], 2);
  EXPECT_LE(report["overheadSeconds"]["median"].get<double>(), report["overheadSeconds"]["max"].get<double>());
  EXPECT_EQ(byId["missing"]["code"], 66);
  EXPECT_EQ(byId["broken"]["code"], 65);
  EXPECT_EQ(byId["badchar"]["code"], 65);
  EXPECT_NE(byId["badchar"]["error"].get<std::string>().find("invalid_magic.glb"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir / "out/good1.mp4"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out/good2.events.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/missing.mp4"));
  EXPECT_TRUE(strays(dir).empty());
  const auto status = test::runProsody({"status", (dir / "job.json").string()});
  EXPECT_NE(status.out.find("2 done, 0 missing, 3 failed"), std::string::npos) << status.out;
}

TEST(Job, SkipsWhatIsDoneAndRerendersWhatChanged) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_resume");
  std::filesystem::copy_file(audioFile("cmu_arctic_aew_a0002_male_en.wav"), dir / "a.wav");
  json doc = smallJob({{"a", "a.wav"}, {"b", audioFile("aishell1_BAC009S0724W0121_zh.wav")}});
  writeJob(dir / "job.json", doc);
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "--workers", "1", "-q"}).exitCode, 0);
  const std::string firstA = test::readFile(dir / "out/a.mp4");
  // One worker, two lines with the same settings: one Vulkan device, reused.
  EXPECT_EQ(json::parse(test::readFile(dir / "out/report.json"))["renderersCreated"], 1);
  auto statusOf = [&](const std::string& id) {
    const json report = json::parse(test::readFile(dir / "out/report.json"));  // keep it alive while iterating
    for (const auto& l : report["lines"])
      if (l["id"] == id) return l["status"].get<std::string>();
    return std::string();
  };
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "-q"}).exitCode, 0);
  EXPECT_EQ(statusOf("a"), "skipped");
  EXPECT_EQ(statusOf("b"), "skipped");
  doc["lines"][1]["seed"] = 5;  // b's settings change
  writeJob(dir / "job.json", doc);
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "-q"}).exitCode, 0);
  EXPECT_EQ(statusOf("a"), "skipped");
  EXPECT_EQ(statusOf("b"), "done");
  std::filesystem::copy_file(audioFile("librispeech_1995-1837-0001_female_en.wav"), dir / "a.wav",
                             std::filesystem::copy_options::overwrite_existing);  // a's audio changes
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "-q"}).exitCode, 0);
  EXPECT_EQ(statusOf("a"), "done");
  EXPECT_NE(test::readFile(dir / "out/a.mp4"), firstA);
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "--force", "--only", "b", "-q"}).exitCode, 0);
  EXPECT_EQ(statusOf("b"), "done");
}

namespace {
// Where two renders of a line first part, from the frame hashes each wrote (PROSODY_FRAME_HASHES):
// a line per frame, "frame pixels pose".
std::string firstDifference(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::istringstream x(test::readFile(a)), y(test::readFile(b));
  std::string fa, pa, qa, fb, pb, qb;
  while (x >> fa >> pa >> qa) {
    if (!(y >> fb >> pb >> qb)) return "the second render has fewer frames than " + fa;
    if (qa != qb) return "the poses first differ at frame " + fa + " (the animation differed)";
    if (pa != pb) return "the rendered frames first differ at frame " + fa + " with identical poses (the renderer differed)";
  }
  if (test::readFile(a).empty()) return "no frame hashes were written";
  return "the rendered frames are identical, so the encoder differed";
}
}  // namespace

TEST(Job, ResumesAfterKillMinus9WithTheSameOutputs) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_kill");
  const json doc = smallJob({{"long", audioFile("derived/gb0_excerpt_0-28.7s_16k_mono.wav")},
                             {"short", audioFile("cmu_arctic_aew_a0002_male_en.wav")},
                             {"zh", audioFile("aishell1_BAC009S0724W0121_zh.wav")}});
  std::filesystem::create_directories(dir / "killed");
  std::filesystem::create_directories(dir / "clean");
  writeJob(dir / "killed/job.json", doc);
  writeJob(dir / "clean/job.json", doc);
  // Each bake records its frames' hashes, so a differing video says which stage differed.
  std::filesystem::create_directories(dir / "hashes/clean");
  std::filesystem::create_directories(dir / "hashes/killed");
  ::setenv("PROSODY_FRAME_HASHES", (dir / "hashes/clean").c_str(), 1);
  ASSERT_EQ(test::runProsody({"bake", (dir / "clean/job.json").string(), "-q"}).exitCode, 0);
  ::setenv("PROSODY_FRAME_HASHES", (dir / "hashes/killed").c_str(), 1);

  // Start a bake, let it get into its first lines, then SIGKILL it: no handler runs.
  std::string job = (dir / "killed/job.json").string();
  std::vector<char*> argv = {const_cast<char*>(PROSODY_BINARY), const_cast<char*>("bake"), job.data(), const_cast<char*>("-q"), nullptr};
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, PROSODY_BINARY, nullptr, nullptr, argv.data(), environ), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the bake finished before it could be killed";

  const auto r = test::runProsody({"bake", job, "-q"});
  ::unsetenv("PROSODY_FRAME_HASHES");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(strays(dir / "killed").empty());
  for (const std::string id : {"long", "short", "zh"}) {
    // The same job gives the same bytes, whether or not a bake of it was killed on the way.
    EXPECT_EQ(test::readFile(dir / "killed/out" / (id + ".events.json")), test::readFile(dir / "clean/out" / (id + ".events.json"))) << id;
    const std::string killed = test::readFile(dir / "killed/out" / (id + ".mp4")), clean = test::readFile(dir / "clean/out" / (id + ".mp4"));
    EXPECT_FALSE(clean.empty()) << id;
    EXPECT_TRUE(killed == clean) << id << ".mp4 differs from the clean bake's: "
                                 << firstDifference(dir / "hashes/clean" / (id + ".framehashes"), dir / "hashes/killed" / (id + ".framehashes"));
  }
}

TEST(Job, SigtermStopsCleanlyAndTheRerunFinishes) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_sigterm");
  writeJob(dir / "job.json", smallJob({{"long", audioFile("derived/gb0_excerpt_0-28.7s_16k_mono.wav")},
                                       {"short", audioFile("cmu_arctic_aew_a0002_male_en.wav")}}));
  // SIGTERM once the first line is rendering (its temporary exists), not after a fixed delay that a
  // slow start (a sanitizer build: 1.8 s before main) could outlast.
  const std::string out = (dir / "out").string();
  const std::string cmd = "'" PROSODY_BINARY "' bake '" + (dir / "job.json").string() + "' --workers 1 -q & pid=$!; n=0; while ! ls -a '" + out +
                          "' 2> /dev/null | grep -q partial && [ $n -lt 600 ]; do sleep 0.05; n=$((n+1)); done; t0=$(date +%s%N); kill -TERM $pid; wait $pid; rc=$?; "
                          "echo $(( ($(date +%s%N) - t0) / 1000000 )) > '" + (dir / "stop_ms.txt").string() + "'; exit $rc";
  const int status = std::system(cmd.c_str());
  EXPECT_LT(std::stol(test::readFile(dir / "stop_ms.txt")), 6000) << "stops within a few seconds of the signal";
  EXPECT_EQ(WEXITSTATUS(status), 75);
  EXPECT_TRUE(strays(dir).empty());
  EXPECT_FALSE(std::filesystem::exists(dir / "out/long.mp4"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/long.error.json"));  // interrupted, not failed
  // The review page says so, and lists both lines as not finished.
  std::string page = test::readFile(dir / "out/report.html");
  EXPECT_NE(page.find("Interrupted: 0 of 2 lines finished"), std::string::npos);
  EXPECT_NE(page.find("<tbody data-status=\"pending\" id=\"line-long\">"), std::string::npos);
  EXPECT_NE(page.find("<tbody data-status=\"pending\" id=\"line-short\">"), std::string::npos);
  EXPECT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "-q"}).exitCode, 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "out/long.mp4"));
  page = test::readFile(dir / "out/report.html");
  EXPECT_NE(page.find("Finished: 2 of 2 lines."), std::string::npos);
}

TEST(Job, PlanAndTaskIndexRunExactlyOneLine) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_index");
  writeJob(dir / "job.json", smallJob({{"first", audioFile("cmu_arctic_aew_a0002_male_en.wav")},
                                       {"second", audioFile("aishell1_BAC009S0724W0121_zh.wav")}}));
  const auto plan = test::runProsody({"plan", (dir / "job.json").string()});
  EXPECT_EQ(plan.out, "0\tfirst\n1\tsecond\n");
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "--task-index", "1", "-q"}).exitCode, 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "out/first.mp4"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out/second.mp4"));
  EXPECT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "--task-index", "2"}).exitCode, 64);
  EXPECT_EQ(test::runProsody({"status", (dir / "job.json").string()}).exitCode, 75);  // first is missing
  const auto machine = test::runProsody({"bake", (dir / "job.json").string(), "--machine-readable", "-q"});
  EXPECT_NE(machine.out.find("openjd_progress: 100"), std::string::npos) << machine.out;
  EXPECT_NE(machine.out.find("openjd_status: first done"), std::string::npos) << machine.out;
  EXPECT_EQ(test::runProsody({"status", (dir / "job.json").string()}).exitCode, 0);
}

// "chunk": N gives each array task N lines, baked by one process (start-up once); plan lists the
// tasks and their lines, and a task index past the last chunk is a usage error.
TEST(Job, ChunksGiveEachTaskSeveralLines) {
  PROSODY_REQUIRE_DATA(test::sharedData("audio"));
  const auto dir = test::scratchDir("job_chunks");
  json doc = smallJob({{"a", audioFile("cmu_arctic_aew_a0002_male_en.wav")},
                       {"b", audioFile("aishell1_BAC009S0724W0121_zh.wav")},
                       {"c", audioFile("cmu_arctic_aew_a0002_male_en.wav")}});
  doc["chunk"] = 2;
  writeJob(dir / "job.json", doc);
  const auto plan = test::runProsody({"plan", (dir / "job.json").string()});
  EXPECT_EQ(plan.out, "0\ta b\n1\tc\n");
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "--task-index", "0", "-q"}).exitCode, 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "out/a.mp4"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out/b.mp4"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/c.mp4"));
  const auto late = test::runProsody({"bake", (dir / "job.json").string(), "--task-index", "2"});
  EXPECT_EQ(late.exitCode, 64);
  EXPECT_NE(late.err.find("2 tasks of 2 lines"), std::string::npos) << late.err;
  doc["chunk"] = 0;
  writeJob(dir / "job.json", doc);
  const auto bad = test::runProsody({"plan", (dir / "job.json").string()});
  EXPECT_EQ(bad.exitCode, 65);
  EXPECT_NE(bad.err.find("chunk"), std::string::npos) << bad.err;
}

TEST(Job, LinesReviewAgainstTheirReferenceAndABadOneFailsAlone) {
  const auto video = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("job_review");
  std::ofstream(dir / "broken.mp4") << "not a video";
  json doc = {{"version", 1},
              {"outDir", "out"},
              {"defaults", {{"width", 96}, {"height", 72}, {"camera", "closeup"}, {"outputs", {"mp4", "sheet", "events"}}}},
              {"lines",
               {{{"id", "grid"}, {"reference", video.string()}, {"transcript", "set white with p two soon"}},
                {{"id", "broken"}, {"reference", "broken.mp4"}, {"audio", audioFile("cmu_arctic_aew_a0002_male_en.wav")}}}}};
  writeJob(dir / "job.json", doc);
  const auto r = test::runProsody({"bake", (dir / "job.json").string(), "-q"});
  EXPECT_EQ(r.exitCode, 65) << r.err;
  const auto out = dir / "out";
  EXPECT_TRUE(std::filesystem::exists(out / "grid.mp4"));
  EXPECT_TRUE(std::filesystem::exists(out / "grid.review.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "grid.manifest.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "broken.error.json"));
  EXPECT_FALSE(std::filesystem::exists(out / "broken.mp4"));
  const json report = json::parse(test::readFile(out / "report.json"));
  ASSERT_EQ(report["lines"].size(), 2u);
  EXPECT_EQ(report["lines"][0]["status"], "done");
  EXPECT_TRUE(report["lines"][0]["review"].contains("motionCorrelation"));
  EXPECT_EQ(report["lines"][1]["status"], "failed");
  EXPECT_NE(report["lines"][1]["error"].get<std::string>().find("broken.mp4"), std::string::npos);
  // A sheet without a reference is a job error naming the line.
  doc["lines"] = {{{"id", "nosheet"}, {"audio", audioFile("cmu_arctic_aew_a0002_male_en.wav")}}};
  writeJob(dir / "bad.json", doc);
  const auto bad = test::runProsody({"bake", (dir / "bad.json").string(), "-q"});
  EXPECT_EQ(bad.exitCode, 65);
  EXPECT_NE(bad.err.find("sheet needs a reference"), std::string::npos) << bad.err;
}

namespace {

// "codec,frames" of a video's first video stream, as ffprobe (not our code) decodes it.
std::string ffprobeVideo(const std::filesystem::path& file) {
  return test::commandOutput("ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=codec_name,nb_read_frames -of csv=p=0 '" +
                             file.string() + "'");
}

}  // namespace

// Every output kind for every shared character, from one job reviewed against a GRID clip (its own
// audio): MP4 and MOV decode with ffprobe to every frame, the EXR and PNG sequences read back with
// OpenImageIO at their sizes (EXR the render alone, PNG the composed review), the GLB passes the
// Khronos validator, the event log and the review sheet are there, and each line has its manifest.
TEST(Job, EverySharedCharacterWritesEveryOutputKind) {
  const auto grid = test::sharedData("video/grid/grid_id2_vcd_swwp2s.mpg");  // 360x288, 3 s
  PROSODY_REQUIRE_DATA(grid);
  const auto dir = test::scratchDir("job_every_output");
  const std::vector<std::pair<std::string, std::string>> characters = {{"mannequin", ""},
                                                                       {"valid", "characters/VALID_Black_M_1_Default.glb"},
                                                                       {"cesium", "characters/CesiumMan.glb"},
                                                                       {"rigged", "characters/RiggedFigure.glb"},
                                                                       {"robot", "characters/RobotExpressive.glb"},
                                                                       {"vrm", "characters/vrm/cryptovoxels_vrm0x.vrm"}};
  json doc = {{"version", 1},
              {"outDir", "out"},
              {"defaults",
               {{"width", 64}, {"height", 48}, {"fps", 10}, {"reference", grid.string()}, {"outputs", {"mp4", "mov", "exr", "png", "glb", "events", "sheet"}}}}};
  for (const auto& [id, file] : characters) {
    json line = {{"id", id}};
    if (!file.empty()) line["character"] = test::sharedData(file).string();
    doc["lines"].push_back(line);
  }
  writeJob(dir / "job.json", doc);
  const auto r = test::runProsody({"bake", (dir / "job.json").string(), "-q"}, 600);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto out = dir / "out";
  const uint32_t frames = 30, reviewW = 64 + 60, reviewH = 48 + 28;  // the actor at 60x48 beside; the strip 28 high
  for (const auto& [id, file] : characters) {
    EXPECT_EQ(ffprobeVideo(out / (id + ".mp4")), "h264," + std::to_string(frames)) << id;
    EXPECT_EQ(ffprobeVideo(out / (id + ".mov")), "prores," + std::to_string(frames)) << id;
    for (const auto& [folder, size] : {std::pair{id + "_exr", std::pair{64u, 48u}}, std::pair{id + "_png", std::pair{reviewW, reviewH}}}) {
      size_t count = 0;
      const std::string ext = "." + folder.substr(folder.size() - 3);
      for (const auto& e : std::filesystem::directory_iterator(out / folder)) count += e.is_regular_file() && e.path().extension() == ext;
      EXPECT_EQ(count, frames) << folder;
      EXPECT_TRUE(std::filesystem::is_regular_file(out / folder / (id + ".wav"))) << folder << ": the sequence's sound";
      for (uint32_t f : {0u, frames - 1}) {
        char name[64];
        std::snprintf(name, sizeof(name), "%s.%05u%s", id.c_str(), f, ext.c_str());
        auto in = OIIO::ImageInput::open((out / folder / name).string());
        ASSERT_TRUE(in) << folder << "/" << name;
        EXPECT_EQ(uint32_t(in->spec().width), size.first) << folder;
        EXPECT_EQ(uint32_t(in->spec().height), size.second) << folder;
      }
    }
    const json report = test::validateGltf(out / (id + ".glb"));
    const json source = file.empty() ? json{{"errors", 0}} : test::validateGltf(test::sharedData(file));
    EXPECT_LE(report["errors"].get<int>(), source["errors"].get<int>()) << id << ": " << report.dump();
    EXPECT_FALSE(json::parse(test::readFile(out / (id + ".events.json")))["events"].empty()) << id;
    auto sheet = OIIO::ImageInput::open((out / (id + ".review.png")).string());
    EXPECT_TRUE(sheet) << id;
    EXPECT_TRUE(std::filesystem::exists(out / (id + ".manifest.json"))) << id;
  }
  EXPECT_TRUE(strays(dir).empty());
}

namespace prosody {

// The review page shows strings from jobs, transcripts and errors as text, links only files inside
// the output folder, and says whether the bake is running, was interrupted or finished.
TEST(Job, TheReviewPageEscapesTextAndSaysItsState) {
  const auto dir = test::scratchDir("job_page");
  { std::ofstream(dir / "a.mp4") << "x"; }
  nlohmann::json report = {{"job", "jobs/<b>job.json"}, {"version", "0.1.0"}, {"state", "running"},
                           {"lines", {{{"id", "a"}, {"status", "failed"}, {"code", 65}, {"error", "<script>alert(\"x\")</script> & 'q'"},
                                       {"outputs", {"a.mp4", "../../etc/passwd", "/etc/hosts"}}},
                                      {{"id", "b"}, {"status", "done"}, {"audioSeconds", 2.5},
                                       {"checks", {{"counts", {{"gesture", 7}}}, {"maxGesturesIn10s", 7}, {"pauses", 2}, {"pausesNeutral", 1},
                                                   {"worstPauseDegrees", 1.6}}},
                                       {"warnings", {"a \"quoted\" <warning>"}}, {"outputs", nlohmann::json::array()},
                                       {"review", {{"face", {{"lipSync", {{"offsetMs", 166.667}, {"correlation", 0.25}}}, {"mouthCorrelation", 0.41}}}}}},
                                      {{"id", "c"}, {"status", "queued"}}}}};
  std::string page = jobs::reportPageHtml(report, dir);
  EXPECT_EQ(page.find("<script>alert"), std::string::npos);
  EXPECT_NE(page.find("&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#39;q&#39;"), std::string::npos);
  EXPECT_NE(page.find("a &quot;quoted&quot; &lt;warning&gt;"), std::string::npos);
  EXPECT_NE(page.find("&lt;b&gt;job.json"), std::string::npos);
  EXPECT_NE(page.find("href=\"a.mp4\""), std::string::npos);
  EXPECT_EQ(page.find("passwd"), std::string::npos);  // outside the folder, and absent: never linked
  EXPECT_EQ(page.find("/etc/hosts"), std::string::npos);
  EXPECT_NE(page.find("Still running: 2 of 3 lines finished"), std::string::npos);
  // The flagged line and the failure both need a look; the failure is listed first.
  EXPECT_NE(page.find("7 gestures in 10 s (at most 5)"), std::string::npos);
  EXPECT_NE(page.find("1 of 2 pauses not neutral within 1 s (worst 1.6 deg)"), std::string::npos);
  EXPECT_NE(page.find("mouth 167 ms behind the actor&#39;s (at most 60)"), std::string::npos);
  EXPECT_NE(page.find("mouth r 0.41 against the actor&#39;s (at least 0.5)"), std::string::npos);
  EXPECT_LT(page.find("id=\"line-a\""), page.find("id=\"line-b\""));
  EXPECT_LT(page.find("id=\"line-b\""), page.find("id=\"line-c\""));
  report["state"] = "interrupted";
  page = jobs::reportPageHtml(report, dir);
  EXPECT_NE(page.find("Interrupted: 2 of 3 lines finished"), std::string::npos);
  report["state"] = "finished";
  EXPECT_NE(jobs::reportPageHtml(report, dir).find("Finished: 2 of 3 lines."), std::string::npos);
}

}  // namespace prosody

namespace prosody {

// `prosody report` rebuilds the page from the files on disk without rendering, and a foreign or torn
// error file or manifest counts as absent rather than stopping it.
TEST(Job, ReportRebuildsThePageFromWhatIsOnDisk) {
  const auto dir = test::scratchDir("job_report");
  writeJob(dir / "job.json", smallJob({{"a", (dir / "a.wav").string()}, {"b", (dir / "b.wav").string()}, {"c", (dir / "c.wav").string()}}));
  EXPECT_EQ(test::runProsody({"report", (dir / "job.json").string()}).exitCode, 66);  // nothing baked: no output folder
  std::filesystem::create_directories(dir / "out");
  std::ofstream(dir / "out/a.error.json") << "[1, 2]";
  std::ofstream(dir / "out/b.error.json") << R"({"id": "b", "code": "sixty-five", "error": ["x"]})";
  std::ofstream(dir / "out/c.manifest.json") << R"({"id": "c", "frames": "many", "checks": [1]})";
  const auto r = test::runProsody({"report", (dir / "job.json").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string page = test::readFile(dir / "out/report.html");
  EXPECT_NE(page.find("<tbody data-status=\"pending\" id=\"line-a\">"), std::string::npos);
  EXPECT_NE(page.find("<tbody data-status=\"failed\" id=\"line-b\">"), std::string::npos);
  EXPECT_NE(page.find("exit 70: </pre>"), std::string::npos);
  EXPECT_NE(page.find("<tbody data-status=\"done\" id=\"line-c\">"), std::string::npos);
  EXPECT_NE(r.out.find("3 lines, 1 done, 1 failed, 1 not baked"), std::string::npos) << r.out;
}

}  // namespace prosody
