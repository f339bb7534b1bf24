// libFuzzer target for the reference-video reader (our libav and swscale wrapper): any bytes as a
// file must open and give frames of exactly the asked size at the times asked, or be refused naming
// the file. The first input bytes past a small header choose the output size (including odd, tiny
// and equal-to-the-source sizes, the last round's heap corruption); the rest is the file.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "jobs/media/video_decode.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace prosody;
  if (size < 4) return 0;
  const uint8_t mode = data[0], w = data[1], h = data[2], step = data[3];
  const auto file = fuzz::inputFile(data + 4, size - 4, "reference");
  fuzz::refusalsOnly([&] {
    jobs::VideoReader reader(file);
    if (reader.width() == 0 || reader.height() == 0) std::abort();
    // Sizes: the source's own (mode bit 0), else 1..256 from the header bytes.
    const uint32_t width = (mode & 1) ? reader.width() : uint32_t(w) + 1;
    const uint32_t height = (mode & 1) ? reader.height() : uint32_t(h) + 1;
    if (size_t(width) * height > 4096u * 4096u) return;
    const double dt = (double(step) + 1.0) / 120.0;
    double t = 0.0;
    for (int i = 0; i < 6 && !reader.ended(); ++i, t += dt) {
      const auto& frame = reader.frameAt(t, width, height);
      if (frame.size() != size_t(width) * height * 4) std::abort();
    }
  });
  return 0;
}
