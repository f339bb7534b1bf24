// libFuzzer target for the review composition: the actor's footage beside (or above) the render at
// any render size, frame rate, frame count and line id, through the burn-ins, the strip and the
// sheet. The input's header picks the geometry; the references are the shared GRID clips (MPEG-1,
// 360x288) and whatever files PROSODY_FUZZ_REFERENCES lists (colon-separated: odd sizes, rotations,
// non-square pixels; tests/fuzz/run_fuzzers.sh makes some with ffmpeg). Each reference's actor track
// is made once, at its own rate, and handed to every review of it (resampled there): tracking the
// 3 s GRID clip again for every input took 4-19 s under the sanitizers, so the target hung.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "jobs/review/actor_track.h"
#include "jobs/review/review.h"
#include "jobs/runner/render_line.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace prosody;

struct Fixture {
  jobs::Character character;
  jobs::DecodedAudio audio;
  std::vector<std::filesystem::path> references;
  std::map<int, jobs::LinePlan> plans;  // by frame rate: planning is the same for every geometry
  std::map<size_t, std::shared_ptr<const jobs::ActorTrack>> tracks;  // by reference
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture x;
    x.character = jobs::loadCharacter(std::nullopt);
    x.audio = jobs::decodeAudio(fuzz::sharedData() / "audio/cmu_arctic_aew_a0002_male_en.wav", 48000, 1.0);
    x.references.push_back(fuzz::sharedData() / "video/grid/grid_id2_vcd_swwp2s.mpg");
    if (const char* list = std::getenv("PROSODY_FUZZ_REFERENCES")) {
      std::stringstream s(list);
      for (std::string item; std::getline(s, item, ':');)
        if (!item.empty()) x.references.emplace_back(item);
    }
    return x;
  }();
  return f;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 8) return 0;
  Fixture& fx = fixture();
  const uint32_t width = 1 + uint32_t(data[0] | (data[1] & 3) << 8);  // 1..1024
  const uint32_t height = 1 + uint32_t(data[2] | (data[3] & 3) << 8);
  const bool stacked = data[1] & 4, sheet = data[1] & 8;
  const int fps = 1 + data[4] % 120;
  const uint32_t frames = 1 + data[5] % 16;
  const size_t which = data[6] % fx.references.size();
  const std::filesystem::path& reference = fx.references[which];
  const uint8_t skip = data[7];
  const std::string lineId(reinterpret_cast<const char*>(data + 8), size - 8);

  fuzz::refusalsOnly([&] {
    auto planned = fx.plans.find(fps);
    if (planned == fx.plans.end()) {
      jobs::PlanOptions options;
      options.fps = fps;
      planned = fx.plans.emplace(fps, jobs::planLine(fx.character, fx.audio, options)).first;
    }
    const jobs::LinePlan& plan = planned->second;
    auto& track = fx.tracks[which];
    if (!track) {
      try {
        track = std::make_shared<const jobs::ActorTrack>(jobs::trackActor(reference));
      } catch (const jobs::Error&) {
        track = std::make_shared<const jobs::ActorTrack>();  // no face to compare: the review says so
      }
    }
    jobs::ReviewRequest request{reference, stacked, sheet ? fuzz::scratch() / "sheet.png" : std::filesystem::path(), lineId};
    request.track = track;
    jobs::Review review(request, width, height, fps);
    if (review.width() < width || review.height() < height) std::abort();
    review.begin(*plan.performance, plan.features, fx.character, frames, fx.audio.seconds());
    std::vector<anim::Transform> local(fx.character.skeleton.size());
    std::vector<float> weights(fx.character.morphChannels.size());
    for (uint32_t f = 0; f < frames; ++f) {  // the poses a render loop hands over, every frame in order
      plan.performance->evaluate(f, local, weights);
      review.posed(f, local);
    }
    std::vector<std::byte> render(size_t(width) * height * 4, std::byte{0x80});
    for (uint32_t f = 0; f < frames; f += 1 + (skip >> 5)) {
      const std::span<const std::byte> composed = review.compose(f, render);
      if (composed.size() != size_t(review.width()) * review.height() * 4) std::abort();
    }
    (void)review.finish();
  });
  return 0;
}
