// What every fuzz target shares: the input handed over the way a user hands it (as a file), and
// the rule that an input may be refused but never break us. An Error with a user-facing code (bad
// data, missing input, usage) is a refusal; Error(Software) is a bug the input found, and so is any
// other exception: both abort, which libFuzzer reports as a crash with the input saved.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "jobs/base/error.h"

namespace prosody::fuzz {

// A per-process scratch folder (the fuzzer's workers each have their own).
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d = std::filesystem::temp_directory_path() / ("prosody-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes the input to <scratch>/<name> and returns that path.
inline std::filesystem::path inputFile(const uint8_t* data, size_t size, const std::string& name) {
  const std::filesystem::path path = scratch() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

// Runs `body`; a refusal is fine, anything else aborts.
template <typename Body>
void refusalsOnly(Body&& body) {
  try {
    body();
  } catch (const jobs::Error& e) {
    if (e.code() == jobs::Exit::Software) {
      std::fprintf(stderr, "fuzz: internal error (70) from an input: %s\n", e.what());
      std::abort();
    }
  }
}

// Test material beside the repository (PROSODY_SHARED_DATA overrides it).
inline std::filesystem::path sharedData() {
  if (const char* env = std::getenv("PROSODY_SHARED_DATA")) return env;
  return PROSODY_FUZZ_SHARED_DATA;
}

}  // namespace prosody::fuzz
