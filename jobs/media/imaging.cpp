// Loads libprosody_imaging.so (jobs/media/imaging.h) on first use, from beside the running binary, the
// folder above it (test and fuzz binaries live in build/tests) or ../lib (an installed bin/), then
// wherever the loader looks; PROSODY_IMAGING_MODULE names a file instead. Not through RUNPATH:
// under AddressSanitizer dlopen() is intercepted, and the caller whose RUNPATH counts becomes the
// sanitizer's runtime, which has none.
#include "jobs/media/imaging.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <vector>

#include "jobs/base/error.h"

namespace prosody::jobs::imaging {

const Api& api() {
  static std::once_flag once;
  static const Api* loaded = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    constexpr const char* kName = "libprosody_imaging.so";
    std::vector<std::string> candidates;
    const char* named = std::getenv("PROSODY_IMAGING_MODULE");
    if (named && *named) {
      candidates.push_back(named);
    } else {
      std::error_code ec;
      const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
      if (!ec)
        for (const std::filesystem::path& dir : {exe.parent_path(), exe.parent_path().parent_path(), exe.parent_path().parent_path() / "lib"})
          if (std::filesystem::exists(dir / kName, ec)) candidates.push_back((dir / kName).string());
      candidates.push_back(kName);  // the loader's own search
    }
    void* handle = nullptr;
    std::string why;
    for (const std::string& file : candidates) {
      handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (handle) break;
      const char* reason = dlerror();
      if (why.empty()) why = reason ? reason : "unknown reason";
    }
    const std::string file = candidates.front();
    if (!handle) {
      failure = file + ": cannot load Prosody's image module (" + why +
                "); EXR, PNG, burn-ins and review pictures need it beside the prosody binary";
      return;
    }
    using Entry = const Api* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, "prosody_imaging_api"));
    const Api* a = entry ? entry() : nullptr;
    if (!a || a->version != kApiVersion) {
      failure = file + ": not this version of Prosody's image module (rebuild it with the binary)";
      return;
    }
    loaded = a;  // the module stays loaded for the life of the process
  });
  if (!loaded) throw Error(Exit::Software, failure);
  return *loaded;
}

}  // namespace prosody::jobs::imaging
