// libFuzzer target for `--params` files: overrides of a style's performance parameters, each field
// checked. Whatever loads must give finite parameters that the JSON round trip keeps.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "jobs/runner/params_json.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = prosody::fuzz::inputFile(data, size, "params.json");
  for (const char* style : {"default", "calm", "animated"})
    prosody::fuzz::refusalsOnly([&] {
      const prosody::anim::PerformanceParams params = prosody::jobs::loadParams(style, file.string());
      const nlohmann::json json = prosody::jobs::paramsToJson(params);
      for (const auto& [name, value] : json.items())
        if (value.is_number() && !std::isfinite(value.get<double>())) std::abort();
      prosody::anim::PerformanceParams again = prosody::jobs::loadParams(style, "");
      prosody::jobs::applyParams(again, json, "round trip");
      if (prosody::jobs::paramsToJson(again) != json) std::abort();
    });
  return 0;
}
