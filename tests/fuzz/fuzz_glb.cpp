// libFuzzer target for the GLB container check alone (glTF 2.0 section 4.4): header, chunk lengths,
// padding and order. What it accepts must lie inside the input.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "jobs/characters/glb_container.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  (void)prosody::jobs::looksLikeGlb(bytes);
  prosody::fuzz::refusalsOnly([&] {
    const prosody::jobs::GlbChunks chunks = prosody::jobs::checkGlb(bytes, "fuzz.glb");
    for (std::span<const uint8_t> chunk : {chunks.json, chunks.bin})
      if (!chunk.empty() && (chunk.data() < data || chunk.data() + chunk.size() > data + size)) std::abort();
    if (chunks.json.empty()) std::abort();  // a GLB without JSON is refused, never accepted empty
  });
  return 0;
}
