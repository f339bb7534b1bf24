// libFuzzer target for the character importer: any bytes, as GLB or as glTF JSON, must give a
// character or a refusal, never a crash, a hang or a sanitizer report. Seeds: the shared characters'
// edge cases (tests/fuzz/run_fuzzers.sh).
#include <cstddef>
#include <cstdint>
#include <span>

#include "jobs/characters/character.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  for (bool binary : {true, false})
    prosody::fuzz::refusalsOnly([&] { prosody::jobs::importCharacterFromMemory(bytes, "fuzz", binary); });
  return 0;
}
