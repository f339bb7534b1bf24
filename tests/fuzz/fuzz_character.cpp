// libFuzzer target for the character importer: any bytes, as GLB or as glTF JSON, must give a
// character or a jobs::Error, never a crash, a hang or a sanitizer report.
//   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DPROSODY_FUZZ=ON && cmake --build build-fuzz --target fuzz_character
//   build-fuzz/tests/fuzz_character -max_total_time=120 CORPUS_DIR ../shared/data/characters/edge_cases/*/
#include <cstddef>
#include <cstdint>
#include <span>

#include "jobs/character.h"
#include "jobs/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  for (bool binary : {true, false}) {
    try {
      prosody::jobs::importCharacterFromMemory(bytes, "fuzz", binary);
    } catch (const prosody::jobs::Error&) {
    }
  }
  return 0;
}
