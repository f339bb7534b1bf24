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

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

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

// Starts prosody with stdout to /dev/null and stderr to `errPath`; the child's pid, or -1.
pid_t spawnProsody(const std::vector<std::string>& args, const std::string& errPath) {
  std::vector<std::string> full = {PROSODY_BINARY};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, PROSODY_BINARY, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

test::RunResult waitFor(pid_t pid, const std::string& errPath) {
  test::RunResult r;
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  r.exitCode = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  r.signal = WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0;
  r.err = test::readFile(errPath);
  return r;
}

// Whether SIGTERM is in any of the given signal masks of /proc/<pid>/status ("SigCgt:" caught,
// "SigBlk:" blocked).
bool sigtermIn(pid_t pid, const std::vector<std::string>& fields) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  uint64_t mask = 0;
  while (std::getline(in, line))
    for (const std::string& f : fields)
      if (line.rfind(f, 0) == 0) mask |= std::stoull(line.substr(f.size()), nullptr, 16);
  return (mask >> (SIGTERM - 1)) & 1;
}

// Starts prosody, waits until it has installed its SIGTERM handler (SigCgt in /proc, so the test
// does not race the dynamic loader), sends SIGTERM and returns the exit code and stderr.
test::RunResult terminated(const std::vector<std::string>& args, const std::filesystem::path& dir) {
  const std::string errPath = (dir / "stderr.txt").string();
  const pid_t pid = spawnProsody(args, errPath);
  if (pid < 0) return {};
  for (int i = 0; i < 20000 && !sigtermIn(pid, {"SigCgt:"}); ++i) ::usleep(1000);  // up to 20 s
  ::kill(pid, SIGTERM);
  return waitFor(pid, errPath);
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

// Two bakes of one job into one folder had no lock: one deleted the other's live temporaries and
// the other failed lines with 75. Each line is now baked by one process at a time: the second bake
// waits on each line the first holds, names the holder, then finds it done; the bytes are a lone bake's.
TEST(Bake, TwoBakesIntoOneFolderTakeTurnsByLine) {
  const auto jfk = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  const auto lj = test::sharedData("audio/ljspeech_LJ001-0001_female_en.wav");
  PROSODY_REQUIRE_DATA(jfk);
  const auto dir = test::scratchDir("bake_two");
  json job = tinyJob(jfk.string());
  job["defaults"]["outputs"] = {"mp4", "events"};
  // Ids that share a prefix: each line's cleanup must take only its own temporaries.
  job["lines"].push_back({{"id", "a.b"}, {"audio", lj.string()}});
  job["lines"].push_back({{"id", "a_2"}, {"audio", lj.string()}});
  for (const char* folder : {"alone", "two"}) {
    std::filesystem::create_directories(dir / folder);
    std::ofstream(dir / folder / "job.json") << job.dump();
  }
  ASSERT_EQ(test::runProsody({"bake", (dir / "alone/job.json").string(), "-q"}, 300).exitCode, 0);

  const std::string firstErr = (dir / "first.txt").string();
  const pid_t first = spawnProsody({"bake", (dir / "two/job.json").string(), "--workers", "1"}, firstErr);
  ASSERT_GT(first, 0);
  for (int i = 0; i < 20000 && !std::filesystem::exists(dir / "two/out/.a.lock"); ++i) ::usleep(1000);
  const auto second = test::runProsody({"bake", (dir / "two/job.json").string(), "--workers", "1"}, 300);
  const auto firstResult = waitFor(first, firstErr);
  EXPECT_EQ(firstResult.exitCode, 0) << firstResult.err;
  EXPECT_EQ(second.exitCode, 0) << second.err;
  // The second waits on the line the first holds (or, should it take a line between two of the
  // first's, the first waits on it): either way one names the other.
  const bool secondWaited = second.err.find(" is being baked by pid " + std::to_string(first) + " on ") != std::string::npos;
  const bool firstWaited = firstResult.err.find(" is being baked by pid ") != std::string::npos;
  EXPECT_TRUE(secondWaited || firstWaited) << second.err;
  for (const char* file : {"a.mp4", "a.events.json", "a.b.mp4", "a_2.mp4"})
    EXPECT_EQ(test::readFile(dir / "two/out" / file), test::readFile(dir / "alone/out" / file)) << file;
  EXPECT_FALSE(partialsIn(dir / "two/out"));
  for (const auto& e : std::filesystem::directory_iterator(dir / "two/out"))
    EXPECT_NE(e.path().extension(), ".lock") << "left behind: " << e.path();

  // A killed run's temporaries go with their own line only.
  writeText(dir / "two/out/.a.partial-999999-0.mp4", "stale");
  writeText(dir / "two/out/.a.b.partial-999999-0.mp4", "another line's");
  writeText(dir / "two/out/.a_2.events.partial-999999-1.json", "another line's");
  EXPECT_EQ(test::runProsody({"bake", (dir / "two/job.json").string(), "--only", "a", "-q"}, 300).exitCode, 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "two/out/.a.partial-999999-0.mp4"));
  EXPECT_TRUE(std::filesystem::exists(dir / "two/out/.a.b.partial-999999-0.mp4"));
  EXPECT_TRUE(std::filesystem::exists(dir / "two/out/.a_2.events.partial-999999-1.json"));
}

namespace {

// Runs prosody with `args` (OUT in them replaced by the folder) on a tmpfs of 8 MiB with `freeBytes`
// left, in a mount namespace of its own: "rc=<code>", then prosody's stderr, then "--", then every
// file left in the folder (the filler aside). Empty when this machine may not mount (not root).
std::string onAFullDisk(const std::vector<std::string>& args, size_t freeBytes, const std::filesystem::path& dir) {
  const std::string mount = (dir / "disk").string();
  std::filesystem::create_directories(mount);
  std::string command = "'" + std::string(PROSODY_BINARY) + "'";
  for (std::string a : args) {
    if (const size_t at = a.find("OUT"); at != std::string::npos) a.replace(at, 3, mount);
    command += " '" + a + "'";
  }
  const std::string err = (dir / "err.txt").string();
  std::ofstream(dir / "disk.sh") << "mount -t tmpfs -o size=8m tmpfs '" << mount << "' || exit 0\n"
                                 << "head -c " << ((size_t(8) << 20) - freeBytes) << " /dev/zero > '" << mount << "/filler' 2>/dev/null\n"
                                 << command << " -q 2> '" << err << "'\n"
                                 << "echo rc=$?; cat '" << err << "'; echo --\n"
                                 << "cd '" << mount << "' && find . -mindepth 1 ! -name filler | sort\n";
  return test::commandOutput(test::privateMountNamespace() + " sh '" + (dir / "disk.sh").string() + "' 2>&1");
}

}  // namespace

// A render that failed with 74 on a full disk left a 0-byte ".x.partial-PID-0.mp4"; a sequence left
// the folder it made. At the header, in mid-stream and at the trailer (where the MP4's index moves
// to the front), every output kind fails with 74 and leaves the folder as it was, or succeeds whole.
TEST(Output, AFullDiskLeavesNothingBehind) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("full_disk_points");
  if (test::privateMountNamespace().empty() || onAFullDisk({"--version"}, 1 << 20, dir).empty())
    GTEST_SKIP() << "no private mount namespace with a tmpfs here (a chroot, or not root)";
  const std::vector<std::string> render = {"render", "--audio", audio.string(), "--width", "64", "--height", "36"};
  struct Kind {
    std::string out;
    std::vector<std::string> failsAt;  // at no space, half the file's size, and a page short of it
  };
  const std::vector<Kind> kinds = {
      {"x.mp4", {"avformat_write_header", "av_write_trailer", "av_write_trailer"}},
      {"x.mov", {"avformat_write_header", "av_interleaved_write_frame", "av_write_trailer"}},
      {"p/x.%04d.png", {"", "", ""}},
      {"e/x.%04d.exr", {"", "", ""}},
  };
  for (const Kind& k : kinds) {
    std::vector<std::string> args = render;
    args.insert(args.end(), {"--out", "OUT/" + k.out});
    const std::string whole = onAFullDisk(args, size_t(6) << 20, dir);
    ASSERT_NE(whole.find("rc=0\n"), std::string::npos) << whole;
    // The whole output's size, from a render with room to spare (a sequence: its folder's files).
    size_t bytes = 0;
    std::vector<std::string> sized = args;
    sized.back() = (dir / "sized" / k.out).string();
    ASSERT_EQ(test::runProsody(sized).exitCode, 0);
    if (k.out.find('/') == std::string::npos)
      bytes = std::filesystem::file_size(dir / "sized" / k.out);
    else
      for (const auto& e : std::filesystem::directory_iterator((dir / "sized" / k.out).parent_path())) bytes += e.file_size();
    const size_t page = 4096;
    const std::vector<size_t> room = {0, bytes / 2 / page * page, bytes / page * page - page};
    for (size_t i = 0; i < room.size(); ++i) {
      const std::string r = onAFullDisk(args, room[i], dir);
      EXPECT_NE(r.find("rc=74\n"), std::string::npos) << k.out << " with " << room[i] << " bytes free: " << r;
      EXPECT_NE(r.find("No space left on device"), std::string::npos) << r;
      EXPECT_NE(r.find(k.failsAt[i]), std::string::npos) << k.out << " with " << room[i] << " bytes free: " << r;
      EXPECT_TRUE(r.ends_with("\n--")) << k.out << " left behind with " << room[i] << " bytes free: " << r;
    }
  }
  // A bake: its lines fail (75: retry once there is room), and nothing partial stays.
  json job = tinyJob(audio.string());
  job["outDir"] = (dir / "disk/out").string();
  job["lines"].push_back({{"id", "b"}, {"audio", audio.string()}, {"outputs", {"mov", "exr"}}});
  std::ofstream(dir / "job.json") << job.dump();
  for (size_t free : {size_t(0), size_t(16) << 10, size_t(200) << 10}) {
    const std::string r = onAFullDisk({"bake", (dir / "job.json").string()}, free, dir);
    EXPECT_EQ(r.find(".partial-"), std::string::npos) << free << ": " << r;
    EXPECT_EQ(r.find("rc=0\n"), std::string::npos) << r;
  }
}

// Values that reached the renderer (70 "internal error"), wrapped around (a seed of -1 became
// 2^64-1, a task index of -1 baked the whole job) or were taken for a default (track --fps 0):
// each is a usage error naming its option, and a frame rate above 60 no longer trips --poll-rate.
TEST(Codes, BadOptionValuesAreUsageErrorsNamingTheOption) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  const auto video = test::sharedData("video/grid/grid_bbaf2n.mpg");
  PROSODY_REQUIRE_DATA(audio);
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("codes");
  std::ofstream(dir / "job.json") << tinyJob(audio.string()).dump();
  const std::string a = audio.string(), out = (dir / "x.mp4").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"render", "--audio", a, "--samples", "3", "--out", out}, "--samples"},
      {{"bench", "--width", "20000", "--height", "20000"}, "--width"},
      {{"bench", "--samples", "2"}, "--samples"},
      {{"render", "--audio", a, "--seed", "-1", "--out", out}, "--seed"},
      {{"render", "--audio", a, "--seed", "18446744073709551616", "--out", out}, "--seed"},
      {{"render", "--audio", a, "--width", "0", "--out", out}, "--width"},
      {{"bake", (dir / "job.json").string(), "--task-index", "-1"}, "--task-index"},
      {{"track", "--reference", video.string(), "--fps", "0", "--out", (dir / "t.json").string()}, "--fps"},
      {{"render", "--audio", a, "--out", (dir / "f/f%0200d.png").string()}, "%0200d"},
      {{"render", "--audio", a, "--out", out, "--events", out}, "--events"},
      {{"analyze", "--audio", a, "--fps", "120", "--poll-rate", "60", "--out", (dir / "a.json").string()}, "--poll-rate"},
  };
  for (const auto& [args, option] : cases) {
    const auto r = test::runProsody(args, 60);
    EXPECT_EQ(r.exitCode, 64) << args[0] << " " << option << ": " << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(dir / "f"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/a.mp4"));  // --task-index -1 baked nothing
  const auto fast = test::runProsody({"analyze", "--audio", a, "--fps", "120", "--out", (dir / "a.json").string()}, 60);
  EXPECT_EQ(fast.exitCode, 0) << fast.err;

  // The task index from the scheduler's environment, negative: refused, naming the variable.
  const auto env = test::commandOutput("JOB_COMPLETION_INDEX=-3 '" + std::string(PROSODY_BINARY) + "' bake '" + (dir / "job.json").string() +
                                       "' -q 2>&1; echo rc=$?");
  EXPECT_NE(env.find("JOB_COMPLETION_INDEX=-3: expected a task index"), std::string::npos) << env;
  EXPECT_NE(env.find("rc=64"), std::string::npos) << env;
}

// An accessor count of 2^62 or 2^63 wrapped the size check and ended in 70 "cannot create
// std::vector larger than max_size()", naming no file.
TEST(Inputs, HugeAccessorCountsAreNamed) {
  const auto dir = test::scratchDir("inputs_count");
  for (const char* count : {"4611686018427387904", "9223372036854775808", "18446744073709551615"}) {
    std::vector<uint8_t> bytes = triangleGlb(1, "");
    std::string text(bytes.begin() + 20, bytes.begin() + 20 + (bytes[12] | bytes[13] << 8));
    const size_t at = text.find("\"count\":3");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 9, std::string("\"count\":") + count);
    std::vector<uint8_t> bin(bytes.end() - 36, bytes.end());
    writeBytes(dir / "huge.glb", glb(text, bin));
    const auto r = test::runProsody({"inspect", (dir / "huge.glb").string()}, 60);
    EXPECT_EQ(r.exitCode, 65) << count << ": " << r.err;
    EXPECT_NE(r.err.find("huge.glb: "), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  }
}

// A WAV whose header says 4.02 s and holds 3.00 s rendered 3.00 s with no word.
TEST(Inputs, AWavShorterThanItsHeaderSaysSo) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("inputs_short_wav");
  const std::string whole = test::readFile(audio);
  writeText(dir / "cut.wav", whole.substr(0, 44 + 16000 * 2 * 3));  // 16 kHz 16-bit mono: 3 s of 4.02
  const auto r = test::runProsody({"render", "--audio", (dir / "cut.wav").string(), "--width", "32", "--height", "32", "--out",
                                   (dir / "cut.mp4").string()}, 120);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("cut.wav: its header says 4.02 s of audio, the file holds 3.00 s"), std::string::npos) << r.err;
  const auto intact = test::runProsody({"analyze", "--audio", audio.string(), "--out", (dir / "a.json").string()}, 60);
  EXPECT_EQ(intact.err.find("header says"), std::string::npos) << intact.err;
}

// libav's own lines ("[mp3 @ 0x...] Header missing") reached stderr between Prosody's; now only
// with -v, and then marked as libav's.
TEST(Codes, LibavSpeaksOnlyWhenAsked) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(audio);
  const auto dir = test::scratchDir("libav_log");
  const std::string mp3 = (dir / "bad.mp3").string();
  ASSERT_EQ(std::system(("ffmpeg -v error -y -t 0.5 -i '" + audio.string() + "' -c:a libmp3lame '" + mp3 + "'").c_str()), 0);
  std::string bytes = test::readFile(mp3).substr(0, 3000);
  for (int i = 0; i < 2000; ++i) bytes += char((i * 7919) & 0xff);  // garbage after a good start
  writeText(mp3, bytes);
  const auto quiet = test::runProsody({"analyze", "--audio", mp3, "--out", (dir / "a.json").string()}, 60);
  EXPECT_EQ(quiet.err.find(" @ 0x"), std::string::npos) << quiet.err;
  const auto verbose = test::runProsody({"-v", "analyze", "--audio", mp3, "--out", (dir / "a.json").string()}, 60);
  EXPECT_NE(verbose.err.find("prosody: libav: [mp3"), std::string::npos) << verbose.err;
  EXPECT_EQ(quiet.exitCode, verbose.exitCode);
}

namespace {

struct OptionSpec {
  std::string name;  // "--width"
  int values = 1;    // "--gaze FLOAT x 3" takes 3
  bool text = true;  // TEXT, not a number
};

// The options of a subcommand that take values, read from its own --help (CLI11's layout:
// "  --name TYPE..." with TYPE in capitals; flags have none), so a new option is swept unasked.
std::vector<OptionSpec> valueOptions(const std::string& help) {
  std::vector<OptionSpec> out;
  std::istringstream in(help);
  std::string line;
  static const std::regex option(R"(^  (?:-[A-Za-z],)?(--[a-z0-9-]+) ([A-Z]+)[^ ]*(?: x ([0-9]+))?)");
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, option) && m[1] != "--help") out.push_back({m[1], m[3].matched ? std::stoi(m[3]) : 1, m[2] == "TEXT"});
  return out;
}

}  // namespace

// Every option of every subcommand, given values a stranger or a script gets wrong (negative,
// huge, non-numeric, out of a double's range, empty): never 70, a crash or a hang; a failure is one
// "prosody: " line with a sysexits code, and a usage error names the option.
TEST(Codes, EveryOptionOfEverySubcommandSweep) {
  const auto audio = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  const auto video = test::sharedData("video/grid/grid_bbaf2n.mpg");
  PROSODY_REQUIRE_DATA(audio);
  PROSODY_REQUIRE_DATA(video);
  const auto dir = test::scratchDir("sweep");
  const std::string d = dir.string() + "/";
  ASSERT_EQ(std::system(("ffmpeg -v error -y -t 0.5 -i '" + audio.string() + "' '" + d + "short.wav'").c_str()), 0);
  json job = tinyJob(d + "short.wav");
  job["defaults"]["width"] = 16;
  job["defaults"]["height"] = 16;
  std::ofstream(dir / "job.json") << job.dump();
  ASSERT_EQ(test::runProsody({"character", "--out", d + "c.glb"}).exitCode, 0);
  const std::vector<std::string> small = {"--width", "16", "--height", "16", "--fps", "6"};
  auto with = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  // What each subcommand needs to run at all, small and short.
  const std::map<std::string, std::vector<std::string>> base = {
      {"render", with({"--audio", d + "short.wav", "--out", d + "r.mp4"}, small)},
      {"character", {"--out", d + "c2.glb"}},
      {"inspect", {d + "c.glb"}},
      {"devices", {}},
      {"demo", with({"--out", d + "demo.mp4", "--text", "Hi."}, small)},
      {"analyze", {"--audio", d + "short.wav", "--out", d + "a.json"}},
      {"motion-report", {d + "short.wav"}},
      {"lipsync", {"--audio", d + "short.wav", "--out", d + "l.json"}},
      {"lipsync-report", {d + "short.wav"}},
      {"track", {"--reference", video.string(), "--out", d + "t.json"}},
      {"bake", {d + "job.json", "--out-dir", d + "bake"}},
      {"plan", {d + "job.json"}},
      {"status", {d + "job.json"}},
      {"report", {d + "job.json"}},
      {"bench", {"--seconds", "0.5", "--width", "16", "--height", "16", "--fps", "6"}},
  };
  // Numbers get the out-of-range ones too; for a text option they are just more text. Under the
  // sanitizers (a process start there costs several times more) one value of each kind: negative,
  // not a number, out of range, empty; the plain build sweeps them all.
#if defined(__SANITIZE_ADDRESS__)
  const std::vector<std::string> badNumbers = {"-1", "abc", "1e999", ""};
  const std::vector<std::string> badText = {"-1", ""};
#else
  const std::vector<std::string> badNumbers = {"-1", "abc", "1e999", "99999999999999999999", ""};
  const std::vector<std::string> badText = {"-1", "abc", ""};
#endif

  struct Run {
    std::string command, option, value;
    std::vector<std::string> args;
    test::RunResult result;
  };
  std::vector<Run> runs;
  const std::string top = test::runProsody({"--help"}).out;
  const std::string subcommands = top.substr(top.find("Subcommands:"));
  std::istringstream names(subcommands);
  std::string line;
  std::getline(names, line);
  while (std::getline(names, line)) {
    std::istringstream words(line);
    std::string command;
    if (!(words >> command)) continue;
    ASSERT_TRUE(base.count(command)) << "a new subcommand: give it its arguments in this test: " << command;
    const auto options = valueOptions(test::runProsody({command, "--help"}).out);
    EXPECT_TRUE(command == "devices" || command == "plan" || !options.empty()) << command;
    for (const OptionSpec& o : options)
      for (const std::string& value : o.text ? badText : badNumbers) {
        std::vector<std::string> args = {command};
        const std::vector<std::string>& b = base.at(command);
        for (size_t i = 0; i < b.size(); ++i) {
          if (b[i] == o.name) {  // the option under test replaces its base value
            i += size_t(o.values);
            continue;
          }
          args.push_back(b[i]);
        }
        args.push_back(o.name);
        for (int k = 0; k < o.values; ++k) args.push_back(value);
        args.push_back("-q");
        runs.push_back({command, o.name, value, args, {}});
      }
  }
#if defined(__SANITIZE_ADDRESS__)
  ASSERT_GT(runs.size(), 150u);
#else
  ASSERT_GT(runs.size(), 250u);
#endif
  // Two at a time: the machine's two cores, each run a process of its own.
  std::atomic<size_t> next{0};
  auto worker = [&] {
    // In the scratch folder: a path option given "-1" or "abc" writes a file of that name there.
    for (size_t i = next++; i < runs.size(); i = next++) runs[i].result = test::runProsody(runs[i].args, 120, dir);
  };
  std::thread other(worker);
  worker();
  other.join();
  const std::set<int> codes = {0, 64, 65, 66, 69, 74, 75};
  for (const Run& r : runs) {
    const std::string what = r.command + " " + r.option + " \"" + r.value + "\"";
    EXPECT_EQ(r.result.signal, 0) << what << ": killed by signal " << r.result.signal;
    EXPECT_TRUE(codes.count(r.result.exitCode)) << what << ": exit " << r.result.exitCode << ": " << r.result.err;
    if (r.result.exitCode == 0) continue;
    // status answers "not all done" with 75 and its table on stdout, by design.
    if (r.command == "status" && r.result.exitCode == 75 && r.result.out.find(" lines: ") != std::string::npos) continue;
    std::string last = r.result.err.substr(0, r.result.err.find_last_not_of('\n') + 1);
    last = last.substr(last.rfind('\n') == std::string::npos ? 0 : last.rfind('\n') + 1);
    EXPECT_EQ(last.rfind("prosody: ", 0), 0u) << what << ": " << r.result.err;
    if (r.result.exitCode == 64) {
      EXPECT_NE(last.find(r.option.substr(2)), std::string::npos) << what << ": " << last;
    }
  }
}

// A render signalled in its first 50 ms exited 143: the signal came while the dynamic loader was
// still mapping the engine's libraries, before any handler. The launcher holds SIGINT/SIGTERM
// from its first instructions, so the test sends SIGTERM the moment /proc shows it held or caught,
// and requires (1) a stop, never a kill, every time, and (2) that in most runs it was held before
// the engine's handler was in, the window that killed it before: the loader's 40-70 ms, which a
// poll every 0.1 ms does not miss (no deadline, so a loaded machine only makes the window wider).
TEST(Signals, ASignalInTheFirstMillisecondsIsAStopNotAKill) {
  const auto jfk = test::sharedData("audio/jfk_inaugural_1961_male_en.wav");
  PROSODY_REQUIRE_DATA(jfk);
  const auto dir = test::scratchDir("signals_early");
  const std::string errPath = (dir / "stderr.txt").string();
  int heldBeforeHandler = 0;
  const int runs = 5;
  for (int run = 0; run < runs; ++run) {
    const std::string out = (dir / ("r" + std::to_string(run) + ".mp4")).string();
    const pid_t pid = spawnProsody({"render", "--audio", jfk.string(), "--width", "64", "--height", "36", "--out", out}, errPath);
    ASSERT_GT(pid, 0);
    for (int i = 0; i < 200000 && !sigtermIn(pid, {"SigBlk:", "SigCgt:"}); ++i) ::usleep(100);  // up to 20 s
    heldBeforeHandler += !sigtermIn(pid, {"SigCgt:"});
    ::kill(pid, SIGTERM);
    const auto r = waitFor(pid, errPath);
    EXPECT_EQ(r.signal, 0) << "run " << run << ": killed by signal " << r.signal;
    EXPECT_EQ(r.exitCode, 75) << "run " << run << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
    EXPECT_FALSE(partialsIn(dir));
  }
  EXPECT_GE(heldBeforeHandler, 3) << "of " << runs << " runs, the signal was sent before the engine's handler was in";
}
