// Replays fuzz inputs without libFuzzer, in every build (gcc, the sanitizer build): each target's
// committed regressions and seeds run as ctest tests. `fuzz_replay TARGET FILE|DIR...`: every file
// (directories recursively, in name order) is one input; exit 0 when all pass, otherwise the input
// that broke it is the last one printed.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define PROSODY_FUZZ_TARGET(name) extern "C" int name(const uint8_t*, size_t);
#include "tests/fuzz/targets.inc"
#undef PROSODY_FUZZ_TARGET

namespace {

struct Target {
  const char* name;
  int (*run)(const uint8_t*, size_t);
};

const Target kTargets[] = {
#define PROSODY_FUZZ_TARGET(name) {#name, name},
#include "tests/fuzz/targets.inc"
#undef PROSODY_FUZZ_TARGET
};

}  // namespace

int main(int argc, char** argv) {
  const Target* target = nullptr;
  for (const Target& t : kTargets)
    if (argc > 1 && std::strcmp(argv[1], t.name) == 0) target = &t;
  if (!target) {
    std::fprintf(stderr, "usage: fuzz_replay TARGET FILE|DIR...; targets:");
    for (const Target& t : kTargets) std::fprintf(stderr, " %s", t.name);
    std::fprintf(stderr, "\n");
    return 64;
  }
  std::vector<std::filesystem::path> inputs;
  for (int i = 2; i < argc; ++i) {
    const std::filesystem::path p = argv[i];
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::recursive_directory_iterator(p))
        if (e.is_regular_file()) inputs.push_back(e.path());
    } else if (std::filesystem::is_regular_file(p)) {
      inputs.push_back(p);
    } else {
      std::fprintf(stderr, "fuzz_replay: %s: no such file or folder\n", p.c_str());
      return 66;
    }
  }
  std::sort(inputs.begin(), inputs.end());
  if (inputs.empty()) {
    std::fprintf(stderr, "fuzz_replay: %s: no inputs\n", target->name);
    return 66;
  }
  for (const std::filesystem::path& p : inputs) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::printf("%s %s (%zu bytes)\n", target->name, p.c_str(), bytes.size());
    std::fflush(stdout);
    target->run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%s: %zu inputs, all clean\n", target->name, inputs.size());
  return 0;
}
