// Hostile and unlucky input through the real binary: JSON nested past the limit in glTF files and
// job files, node chains as long as the file likes, FIFOs and devices where a file is expected, a
// folder as the job, a manifest that is not one. Each must end at once with one line and its code,
// never a crash or a hang. The files are generated here, at the limit and past it.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/base/inputs.h"
#include "jobs/characters/mannequin.h"
#include "tests/support.h"

extern char** environ;

using namespace prosody;
using nlohmann::json;

namespace {

std::string nested(size_t levels) { return std::string(levels, '[') + std::string(levels, ']'); }

void writeText(const std::filesystem::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

void writeBytes(const std::filesystem::path& p, const std::vector<uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

// A GLB from JSON text and a binary chunk, both padded as the container requires.
std::vector<uint8_t> glb(std::string jsonText, std::vector<uint8_t> bin) {
  while (jsonText.size() % 4) jsonText += ' ';
  while (bin.size() % 4) bin.push_back(0);
  std::vector<uint8_t> out;
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(uint8_t(v >> (8 * i)));
  };
  const uint32_t total = uint32_t(12 + 8 + jsonText.size() + (bin.empty() ? 0 : 8 + bin.size()));
  u32(0x46546C67), u32(2), u32(total);
  u32(uint32_t(jsonText.size())), u32(0x4E4F534A);
  out.insert(out.end(), jsonText.begin(), jsonText.end());
  if (!bin.empty()) {
    u32(uint32_t(bin.size())), u32(0x004E4942);
    out.insert(out.end(), bin.begin(), bin.end());
  }
  return out;
}

// One triangle under a chain of `chain` nodes (the mesh on the last), with `extras` as raw JSON text.
std::vector<uint8_t> triangleGlb(size_t chain, const std::string& extras) {
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::vector<uint8_t> bin(sizeof positions);
  std::memcpy(bin.data(), positions, sizeof positions);
  json doc = {{"asset", {{"version", "2.0"}}},
              {"buffers", {{{"byteLength", bin.size()}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteLength", bin.size()}}}},
              {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
                              {"min", {0, 0, 0}}, {"max", {1, 1, 0}}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}}}}}}},
              {"scenes", {{{"nodes", {0}}}}},
              {"scene", 0}};
  for (size_t i = 0; i + 1 < chain; ++i) doc["nodes"].push_back({{"children", {i + 1}}});
  doc["nodes"].push_back({{"mesh", 0}});
  std::string text = doc.dump();
  if (!extras.empty()) text.insert(text.size() - 1, ",\"extras\":" + extras);
  return glb(text, bin);
}

json tinyJob(const std::string& audio) {
  return {{"version", 1},
          {"outDir", "out"},
          {"defaults", {{"width", 64}, {"height", 36}, {"fps", 12}, {"outputs", {"mp4"}}}},
          {"lines", {{{"id", "a"}, {"audio", audio}}}}};
}

}  // namespace

TEST(Inputs, JsonNestingIsCountedOutsideStrings) {
  EXPECT_EQ(jobs::jsonNestingBeyond(nested(128), 128), std::string_view::npos);
  EXPECT_EQ(jobs::jsonNestingBeyond(nested(129), 128), 128u);
  EXPECT_EQ(jobs::jsonNestingBeyond(R"({"a": "[[[[\"[[[[", "b": [{}]})", 3), std::string_view::npos);
  EXPECT_EQ(jobs::jsonNestingBeyond(R"({"a": [{}]})", 2), 7u);
  // Depth is current, not cumulative: a thousand siblings at one level are fine.
  std::string wide = "[";
  for (int i = 0; i < 1000; ++i) wide += "[[]],";
  EXPECT_EQ(jobs::jsonNestingBeyond(wide + "[]]", 3), std::string_view::npos);
}

TEST(Inputs, TextInputsAreBoundedAndRegular) {
  const auto dir = test::scratchDir("inputs_text");
  writeText(dir / "t.txt", std::string(1000, 'a'));
  EXPECT_EQ(jobs::readInputFile(dir / "t.txt", "transcript file", 1000).size(), 1000u);
  try {
    jobs::readInputFile(dir / "t.txt", "transcript file", 999);
    ADD_FAILURE() << "a file over the limit was read";
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
    EXPECT_NE(std::string(e.what()).find("more than 999 bytes"), std::string::npos) << e.what();
  }
  for (const char* device : {"/dev/zero", "/dev/null"}) {
    try {
      jobs::readInputFile(device, "transcript file");
      ADD_FAILURE() << device << " was read";
    } catch (const jobs::Error& e) {
      EXPECT_EQ(e.code(), jobs::Exit::NoInput);
      EXPECT_EQ(std::string(e.what()), std::string(device) + ": is a character device; the transcript file must be a regular file");
    }
  }
}

// 20,000 levels crashed tinygltf (10,000 under AddressSanitizer). 127 levels of extras under the
// root object are the limit's 128 and import; one more is refused with the byte where it starts.
TEST(Inputs, GltfJsonPastTheDepthLimitIsRefused) {
  const auto dir = test::scratchDir("inputs_deep_gltf");
  writeBytes(dir / "limit.glb", triangleGlb(1, nested(127)));
  const auto ok = test::runProsody({"inspect", (dir / "limit.glb").string()}, 60);
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  for (size_t levels : {128, 20000, 100000}) {
    writeBytes(dir / "deep.glb", triangleGlb(1, nested(levels)));
    for (const char* command : {"inspect", "render"}) {
      std::vector<std::string> args = {command, (dir / "deep.glb").string()};
      if (std::string(command) == "render")
        args = {"render", "--character", (dir / "deep.glb").string(), "--audio", test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav").string(),
                "--out", (dir / "deep.mp4").string()};
      const auto r = test::runProsody(args, 60);
      EXPECT_EQ(r.exitCode, 65) << command << " " << levels << ": " << r.err;
      EXPECT_NE(r.err.find("deep.glb: byte "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("JSON nested deeper than 128 levels"), std::string::npos) << r.err;
    }
  }
  writeText(dir / "deep.gltf", R"({"asset": {"version": "2.0"}, "extras": )" + nested(50000) + "}");
  const auto r = test::runProsody({"inspect", (dir / "deep.gltf").string()}, 60);
  EXPECT_EQ(r.exitCode, 65) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "deep.mp4"));
}

// A field of a job nested 100,000 levels crashed plan and bake in a recursive JSON copy.
TEST(Inputs, JobFieldsPastTheDepthLimitAreRefused) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("inputs_deep_job");
  for (const char* field : {"params", "basePose", "visemeMap"}) {
    for (size_t levels : {200, 100000}) {
      std::string text = tinyJob(audio.string()).dump();
      const std::string anchor = "\"id\":\"a\"";
      text.insert(text.find(anchor) + anchor.size(), ",\"" + std::string(field) + "\":" + nested(levels));
      writeText(dir / "job.json", text);
      for (const char* command : {"plan", "bake", "status"}) {
        const auto r = test::runProsody({command, (dir / "job.json").string()}, 60);
        EXPECT_EQ(r.exitCode, 65) << command << " " << field << " " << levels << ": " << r.err;
        EXPECT_NE(r.err.find("job.json: byte "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("nested deeper than 128 levels"), std::string::npos) << r.err;
      }
    }
  }
  // At the limit the file is read, and the field is judged for what it is (not an object).
  std::string text = tinyJob(audio.string()).dump();
  text.insert(text.find("\"id\":\"a\"") + 8, ",\"params\":" + nested(125));  // inside {"lines": [{: 128 in all
  ASSERT_EQ(jobs::jsonNestingBeyond(text, 128), std::string_view::npos);
  ASSERT_NE(jobs::jsonNestingBeyond(text, 127), std::string_view::npos);
  writeText(dir / "job.json", text);
  const auto r = test::runProsody({"plan", (dir / "job.json").string()}, 60);
  EXPECT_EQ(r.exitCode, 65) << r.err;
  EXPECT_EQ(r.err.find("nested deeper"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out/a.mp4"));
}

// A chain of 100,000 nodes crashed inspect's tree printer (30,000 under AddressSanitizer): the tree
// walks iterate, and the printed indent stops growing.
TEST(Inputs, LongNodeChainsInspectAndRender) {
  const auto dir = test::scratchDir("inputs_chain");
  writeBytes(dir / "chain.glb", triangleGlb(100000, ""));
  const auto r = test::runProsody({"inspect", (dir / "chain.glb").string()}, 120);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("(level 99999) node99999"), std::string::npos);
  EXPECT_LT(r.out.size(), size_t(20) << 20);  // the indent is bounded: not 10 GB of spaces
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto render = test::runProsody({"render", "--character", (dir / "chain.glb").string(), "--audio", audio.string(),
                                        "--width", "32", "--height", "32", "--fps", "6", "--out", (dir / "chain.mp4").string(), "-q"}, 300);
  EXPECT_EQ(render.exitCode, 0) << render.err;
}

// A FIFO with no writer as --audio hung forever, ignoring SIGTERM; /dev/zero as a transcript read
// until memory ran out; /dev/zero as a character was "no such character file"; a folder as the job gave 70.
TEST(Inputs, FifosDevicesAndFoldersAreRefusedAtOnce) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("inputs_fifo");
  const std::string fifo = (dir / "line.wav").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0) << std::strerror(errno);
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string message;
  };
  const std::string out = (dir / "x.mp4").string();
  const std::vector<Case> cases = {
      {{"render", "--audio", fifo, "--out", out}, 66, fifo + ": is a FIFO; the audio file must be a regular file"},
      {{"analyze", "--audio", fifo, "--out", (dir / "x.json").string()}, 66, fifo + ": is a FIFO; the audio file must be a regular file"},
      {{"lipsync", "--audio", fifo, "--out", (dir / "x.json").string()}, 66, fifo + ": is a FIFO; the audio file must be a regular file"},
      {{"render", "--audio", audio.string(), "--transcript-file", "/dev/zero", "--out", out}, 66,
       "/dev/zero: is a character device; the transcript file must be a regular file"},
      {{"render", "--audio", audio.string(), "--character", "/dev/zero", "--out", out}, 66,
       "/dev/zero: is a character device; the character file must be a regular file"},
      {{"inspect", fifo}, 66, fifo + ": is a FIFO; the character file must be a regular file"},
      {{"bake", dir.string()}, 66, dir.string() + ": is a folder; the job file must be a regular file"},
      {{"plan", fifo}, 66, fifo + ": is a FIFO; the job file must be a regular file"},
  };
  for (const Case& c : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = test::runProsody(c.args, 30);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.exitCode, c.code) << c.args[0] << " " << c.args[1] << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_LT(seconds, 10.0) << c.args[0];
  }
  EXPECT_FALSE(std::filesystem::exists(out));

  // In a bake the FIFO's line fails with its line; the other line completes.
  json job = tinyJob(fifo);
  job["lines"].push_back({{"id", "b"}, {"audio", audio.string()}});
  std::ofstream(dir / "job.json") << job.dump();
  const auto r = test::runProsody({"bake", (dir / "job.json").string(), "-q"}, 120);
  EXPECT_EQ(r.exitCode, 66) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out/b.mp4"));
  EXPECT_NE(test::readFile(dir / "out/a.error.json").find("is a FIFO"), std::string::npos);
}

// A manifest holding [] made status exit 70 and the line fail with 70 on every rerun until --force:
// now it is stale, with a warning, and the line renders again.
TEST(Inputs, AManifestThatIsNotOneIsStale) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("inputs_manifest");
  std::ofstream(dir / "job.json") << tinyJob(audio.string()).dump();
  ASSERT_EQ(test::runProsody({"bake", (dir / "job.json").string(), "-q"}, 120).exitCode, 0);
  for (const std::string& bad : std::vector<std::string>{"[]", "{", nested(1000), "\"text\""}) {
    writeText(dir / "out/a.manifest.json", bad);
    const auto status = test::runProsody({"status", (dir / "job.json").string()}, 60);
    EXPECT_EQ(status.exitCode, 75) << status.err;
    EXPECT_NE(status.out.find("stale"), std::string::npos) << status.out;
    const auto r = test::runProsody({"bake", (dir / "job.json").string()}, 120);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.err.find("a.manifest.json: not a manifest Prosody wrote; line a renders again"), std::string::npos) << r.err;
    EXPECT_EQ(test::runProsody({"status", (dir / "job.json").string()}, 60).exitCode, 0);
  }
}

namespace {

// Starts prosody, waits until it has installed its SIGTERM handler (SigCgt in /proc, so the test
// does not race the dynamic loader), sends SIGTERM and returns the exit code and stderr.
test::RunResult terminated(const std::vector<std::string>& args, const std::filesystem::path& dir) {
  std::vector<std::string> full = {PROSODY_BINARY};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string errPath = (dir / "stderr.txt").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  test::RunResult r;
  if (posix_spawn(&pid, PROSODY_BINARY, &actions, nullptr, argv.data(), environ) != 0) return r;
  posix_spawn_file_actions_destroy(&actions);
  const std::string status = "/proc/" + std::to_string(pid) + "/status";
  for (int i = 0; i < 20000; ++i) {  // up to 20 s
    std::ifstream in(status);
    std::string line;
    bool caught = false;
    while (std::getline(in, line))
      if (line.rfind("SigCgt:", 0) == 0) caught = (std::stoull(line.substr(7), nullptr, 16) >> (SIGTERM - 1)) & 1;
    if (caught) break;
    ::usleep(1000);
  }
  ::kill(pid, SIGTERM);
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  r.exitCode = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  r.signal = WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0;
  r.err = test::readFile(errPath);
  return r;
}

bool partialsIn(const std::filesystem::path& dir) {
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".partial-") != std::string::npos) return true;
  return false;
}

}  // namespace

// track, lipsync and analyze ignored SIGTERM and SIGINT and exited 0. Every command that reads
// audio or video, renders or bakes stops with 75, its outputs absent and no temporaries left.
TEST(Signals, EveryLongCommandStopsWith75AndWritesNothing) {
  const auto address = test::sharedData("audio/gb0_bush_radio_address_2008_male_en_full.wav");
  const auto jfk = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  const auto video = test::sharedData("video/grid/grid_bbaf2n.mpg");
  PROSODY_REQUIRE_DATA(address);
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("signals");
  json job = tinyJob(jfk.string());
  std::ofstream(dir / "job.json") << job.dump();
  const std::string s = dir.string() + "/";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"render", "--audio", jfk.string(), "--width", "64", "--height", "36", "--out", s + "r.mp4"}, s + "r.mp4"},
      {{"analyze", "--audio", address.string(), "--out", s + "a.json", "--plot", s + "a.png"}, s + "a.json"},
      {{"lipsync", "--audio", address.string(), "--out", s + "l.json"}, s + "l.json"},
      {{"track", "--reference", video.string(), "--out", s + "t.json"}, s + "t.json"},
      {{"bake", s + "job.json"}, s + "out/a.mp4"},
  };
  for (const auto& [args, output] : cases) {
    const auto r = terminated(args, dir);
    EXPECT_EQ(r.exitCode, 75) << args[0] << " (signal " << r.signal << "): " << r.err;
    EXPECT_NE(r.err.find("interrupted"), std::string::npos) << args[0] << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(output)) << output;
    EXPECT_FALSE(partialsIn(dir)) << args[0];
  }
}
