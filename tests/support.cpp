#include "tests/support.h"

#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <numbers>

#include "jobs/characters/mannequin.h"

extern char** environ;

namespace prosody::test {

namespace {
// The suite's imports, in process and in the programs it runs, keep their character cache
// (jobs/characters/character_cache.h) in the build's test output, not in the user's home.
const bool kCacheInTestOutput = [] {
  ::setenv("PROSODY_CACHE_DIR", PROSODY_TEST_OUTPUT "/character-cache", 0);
  return true;
}();
}  // namespace

std::filesystem::path sharedData(const std::string& relative) { return std::filesystem::path(PROSODY_SHARED_DATA) / relative; }

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::filesystem::path scratchDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string commandOutput(const std::string& command) {
  std::string out;
  if (FILE* p = popen(command.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof(buf), p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string privateMountNamespace() {
  static const std::string command = [] {
    const std::string unshare = ::getuid() == 0 ? "unshare -m" : "unshare -rm";
    return std::system((unshare + " true 2> /dev/null").c_str()) == 0 ? unshare : std::string();
  }();
  return command;
}

std::vector<std::vector<std::string>> markdownRows(const std::string& text, const std::string& header) {
  std::vector<std::vector<std::string>> rows;
  const size_t at = text.find(header);
  if (at == std::string::npos) return rows;
  std::istringstream in(text.substr(at));
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line) && line.rfind("|", 0) == 0) {
    if (line.rfind("|---", 0) == 0) continue;
    std::vector<std::string> cells;
    std::istringstream row(line.substr(1));
    for (std::string cell; std::getline(row, cell, '|');) cells.push_back(cell);
    rows.push_back(std::move(cells));
  }
  return rows;
}

RunResult runProsody(const std::vector<std::string>& args, int timeoutSeconds, const std::filesystem::path& cwd) {
  const std::filesystem::path dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "runs";
  std::filesystem::create_directories(dir);
  static std::atomic<int> counter{0};  // runs may start from several threads
  const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const std::string outPath = (dir / (tag + ".out")).string(), errPath = (dir / (tag + ".err")).string();

  std::vector<std::string> argv{"timeout", std::to_string(timeoutSeconds), PROSODY_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargs;
  for (std::string& a : argv) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  pid_t pid;
  RunResult r;
  if (posix_spawnp(&pid, "timeout", &actions, nullptr, cargs.data(), environ) != 0) return r;
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status)) r.exitCode = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.out = readFile(outPath);
  r.err = readFile(errPath);
  return r;
}

namespace {

bool writePng(const std::filesystem::path& path, const uint8_t* rgba, uint32_t w, uint32_t h) {
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) return false;
  OIIO::ImageSpec spec(int(w), int(h), 4, OIIO::TypeDesc::UINT8);
  return out->open(path.string(), spec) && out->write_image(OIIO::TypeDesc::UINT8, rgba) && out->close();
}

}  // namespace

::testing::AssertionResult matchesGolden(const std::string& name, std::span<const std::byte> rgba, uint32_t width,
                                         uint32_t height, int maxChannelDiff, double maxBadFraction) {
  const auto* actual = reinterpret_cast<const uint8_t*>(rgba.data());
  const std::filesystem::path golden = std::filesystem::path(PROSODY_GOLDEN_DIR) / (name + ".png");
  const char* update = std::getenv("PROSODY_UPDATE_GOLDENS");
  if (update && std::string(update) == "1") {
    std::filesystem::create_directories(golden.parent_path());
    if (!writePng(golden, actual, width, height)) return ::testing::AssertionFailure() << "cannot write " << golden;
    return ::testing::AssertionSuccess() << "updated " << golden;
  }
  auto in = OIIO::ImageInput::open(golden.string());
  if (!in)
    return ::testing::AssertionFailure() << "no golden image " << golden << "; render it with PROSODY_UPDATE_GOLDENS=1";
  const OIIO::ImageSpec& spec = in->spec();
  if (uint32_t(spec.width) != width || uint32_t(spec.height) != height)
    return ::testing::AssertionFailure() << golden << " is " << spec.width << "x" << spec.height << ", expected " << width << "x"
                                         << height;
  std::vector<uint8_t> expected(size_t(width) * height * 4);
  in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, expected.data());
  in->close();

  size_t bad = 0;
  int worst = 0;
  std::vector<uint8_t> diff(expected.size());
  for (size_t p = 0; p < size_t(width) * height; ++p) {
    int m = 0;
    for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(int(actual[p * 4 + size_t(c)]) - int(expected[p * 4 + size_t(c)])));
    worst = std::max(worst, m);
    if (m > maxChannelDiff) ++bad;
    const uint8_t v = static_cast<uint8_t>(std::min(255, m * 8));
    diff[p * 4 + 0] = v;
    diff[p * 4 + 1] = m > maxChannelDiff ? 0 : v;
    diff[p * 4 + 2] = m > maxChannelDiff ? 0 : v;
    diff[p * 4 + 3] = 255;
  }
  const double fraction = double(bad) / double(size_t(width) * height);
  if (fraction <= maxBadFraction) return ::testing::AssertionSuccess();
  const std::filesystem::path dir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "golden";
  std::filesystem::create_directories(dir);
  writePng(dir / (name + ".actual.png"), actual, width, height);
  writePng(dir / (name + ".diff.png"), diff.data(), width, height);
  return ::testing::AssertionFailure() << name << ": " << bad << " pixels (" << 100.0 * fraction << "%) differ by more than "
                                       << maxChannelDiff << " (worst " << worst << "); allowed " << 100.0 * maxBadFraction
                                       << "%. Wrote " << (dir / (name + ".actual.png")) << " and the diff beside it.";
}

std::vector<uint8_t> editGlbJson(const std::vector<uint8_t>& glb, const std::function<void(nlohmann::json&)>& edit) {
  const auto u32 = [&](size_t at) { return uint32_t(glb[at]) | uint32_t(glb[at + 1]) << 8 | uint32_t(glb[at + 2]) << 16 | uint32_t(glb[at + 3]) << 24; };
  const uint32_t jsonLength = u32(12);
  nlohmann::json doc = nlohmann::json::parse(glb.begin() + 20, glb.begin() + 20 + jsonLength);
  edit(doc);
  std::string json = doc.dump();
  while (json.size() % 4) json += ' ';
  std::vector<uint8_t> out(glb.begin(), glb.begin() + 12);
  const auto put = [&](uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(uint8_t(v >> (8 * k)));
  };
  put(uint32_t(json.size()));
  put(0x4E4F534Au);  // "JSON"
  out.insert(out.end(), json.begin(), json.end());
  out.insert(out.end(), glb.begin() + 20 + jsonLength, glb.end());
  const uint32_t total = uint32_t(out.size());
  for (int k = 0; k < 4; ++k) out[8 + size_t(k)] = uint8_t(total >> (8 * k));
  return out;
}

std::vector<uint8_t> transformedMannequin(float scale, float yawDegrees) {
  return editGlbJson(jobs::mannequinGlb(), [&](nlohmann::json& doc) {
    auto& scene = doc["scenes"][doc.value("scene", 0)];
    const double half = yawDegrees * std::numbers::pi / 360.0;
    nlohmann::json root = {{"name", "transform"}, {"children", scene["nodes"]}, {"scale", {scale, scale, scale}},
                           {"rotation", {0.0, std::sin(half), 0.0, std::cos(half)}}};
    doc["nodes"].push_back(root);
    scene["nodes"] = {doc["nodes"].size() - 1};
  });
}

}  // namespace prosody::test

namespace prosody::test {

std::filesystem::path gltfValidatorModules() {
  const auto nodeDir = std::filesystem::path(PROSODY_TEST_OUTPUT) / "node";
  if (std::system("command -v node > /dev/null && command -v npm > /dev/null") != 0) {
    ADD_FAILURE() << "node and npm are needed for the glTF validator (./setup.sh installs them)";
    return {};
  }
  std::filesystem::create_directories(nodeDir);
  const std::string install = "flock '" + (nodeDir / "lock").string() + "' sh -c '[ -d \"" + (nodeDir / "node_modules/gltf-validator").string() +
                              "\" ] || npm install --silent --no-audit --no-fund --prefix \"" + nodeDir.string() + "\" gltf-validator' > '" +
                              (nodeDir / "install.log").string() + "' 2>&1";
  if (std::system(install.c_str()) != 0) {
    ADD_FAILURE() << "npm could not install gltf-validator: " << readFile(nodeDir / "install.log");
    return {};
  }
  return nodeDir / "node_modules";
}

nlohmann::json validateGltf(const std::filesystem::path& file) {
  const std::filesystem::path modules = gltfValidatorModules();
  if (modules.empty()) return nlohmann::json{{"errors", -1}, {"warnings", -1}};
  static std::atomic<int> counter{0};  // runs may start from several threads
  const auto report = std::filesystem::path(PROSODY_TEST_OUTPUT) / "node" / ("report-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".json");
  const std::string cmd = "NODE_PATH='" + modules.string() + "' node '" PROSODY_SOURCE_DIR "/tests/validate_gltf.js' '" + file.string() + "' > '" +
                          report.string() + "'";
  const int status = std::system(cmd.c_str());
  if (!WIFEXITED(status) || WEXITSTATUS(status) > 1) {
    ADD_FAILURE() << "the validator did not run on " << file;
    return nlohmann::json{{"errors", -1}, {"warnings", -1}};
  }
  return nlohmann::json::parse(readFile(report));
}

}  // namespace prosody::test
