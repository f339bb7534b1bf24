// Shared helpers for the tests: the shared data folder, image comparison, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace prosody::test {

// ../shared/data/<relative>; GTEST_SKIP()s the calling test when the folder is missing.
std::filesystem::path sharedData(const std::string& relative);
#define PROSODY_REQUIRE_DATA(path)                                                                \
  do {                                                                                            \
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared test data not found: " << (path); \
  } while (false)

// The whole file as bytes in a string ("" if it cannot be read).
std::string readFile(const std::filesystem::path& path);

// A fresh, empty folder under the build tree for this test.
std::filesystem::path scratchDir(const std::string& name);

struct RunResult {
  int exitCode = -1;  // -1 when killed by a signal
  int signal = 0;
  std::string out, err;
};
// Runs the prosody binary with arguments; never through a shell.
// The body rows of the Markdown table in `text` whose header row starts with `header` ("| clip |"),
// each as the cells between its pipes (untrimmed), up to the table's last row; empty without one.
std::vector<std::vector<std::string>> markdownRows(const std::string& text, const std::string& header);

// `cwd`: where it runs (empty: the test's own working directory), for arguments that are relative paths.
RunResult runProsody(const std::vector<std::string>& args, int timeoutSeconds = 300, const std::filesystem::path& cwd = {});

// The unshare command that gives a child a private mount namespace ("unshare -m" as root,
// "unshare -rm" otherwise), or "" where none can be made: inside a chroot, whose "/" is not a mount
// point, unshare cannot make the mounts private ("cannot change root filesystem propagation").
std::string privateMountNamespace();

// What a shell command (a tool such as ffprobe) prints on stdout, trailing newlines dropped.
std::string commandOutput(const std::string& command);

// Golden comparison of RGBA8 pixels against tests/golden/<name>.png. A pixel is bad when any
// channel differs by more than maxChannelDiff; the test fails when more than maxBadFraction of
// pixels are bad. On failure writes <name>.actual.png and <name>.diff.png under the test output.
// PROSODY_UPDATE_GOLDENS=1 rewrites the golden instead.
::testing::AssertionResult matchesGolden(const std::string& name, std::span<const std::byte> rgba, uint32_t width,
                                         uint32_t height, int maxChannelDiff = 16, double maxBadFraction = 0.005);

// A GLB with its JSON chunk rewritten by `edit` (the binary chunk kept), for variants of real files.
std::vector<uint8_t> editGlbJson(const std::vector<uint8_t>& glb, const std::function<void(nlohmann::json&)>& edit);

// The Khronos glTF validator (npm's gltf-validator), installed under the build tree on first use
// (one npm install for the whole suite, under a lock). Returns the node_modules folder for NODE_PATH;
// an empty path, with the test failed, when node or npm is missing or the install fails: setup.sh
// installs both, so a missing tool is an error, never a skip.
std::filesystem::path gltfValidatorModules();

// The validator's counts for a file ({"errors", "warnings", "messages"}), via tests/validate_gltf.js.
nlohmann::json validateGltf(const std::filesystem::path& file);

// The built-in mannequin under a new root node with this scale and turn about Y (degrees).
std::vector<uint8_t> transformedMannequin(float scale, float yawDegrees);

}  // namespace prosody::test
