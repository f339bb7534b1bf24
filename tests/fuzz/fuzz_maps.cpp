// libFuzzer target for the files that fit a character to the performance: bone maps (`--bone-map`),
// viseme maps (`--viseme-map`) and base poses (`--base-pose FILE`). The same bytes go through each
// loader; whatever one accepts is planned on the built-in mannequin and on RobotExpressive (a rig
// with expressions and no fingers) with a half second of real speech, as a render would plan it.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "jobs/runner/params_json.h"
#include "jobs/runner/render_line.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace prosody;

struct Fixture {
  std::vector<jobs::Character> characters;
  jobs::DecodedAudio audio;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.characters.push_back(jobs::loadCharacter(std::nullopt));
    x.characters.push_back(jobs::loadCharacter(fuzz::sharedData() / "characters/RobotExpressive.glb"));
    x.audio = jobs::decodeAudio(fuzz::sharedData() / "audio/cmu_arctic_aew_a0002_male_en.wav", 48000, 0.5);
    return x;
  }();
  return f;
}

void plan(const jobs::PlanOptions& options) {
  for (const jobs::Character& c : fixture().characters) (void)jobs::planLine(c, fixture().audio, options);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string file = fuzz::inputFile(data, size, "map.json").string();
  fuzz::refusalsOnly([&] {
    jobs::PlanOptions o;
    o.boneMap = jobs::loadBoneMap(file);
    plan(o);
  });
  fuzz::refusalsOnly([&] {
    jobs::PlanOptions o;
    o.visemeMap = jobs::loadVisemeMap(file);
    plan(o);
  });
  fuzz::refusalsOnly([&] {
    jobs::PlanOptions o;
    o.basePose = jobs::parseBasePose(file);
    plan(o);
  });
  return 0;
}
