// Loads libprosody_imaging.so (jobs/imaging.h) on first use. It is found like a linked library:
// through the binary's RUNPATH (CMake writes the module's build folder there), then the loader's
// usual paths; PROSODY_IMAGING_MODULE names a file instead.
#include "jobs/imaging.h"

#include <dlfcn.h>

#include <cstdlib>
#include <mutex>

#include "jobs/error.h"

namespace prosody::jobs::imaging {

const Api& api() {
  static std::once_flag once;
  static const Api* loaded = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    const char* named = std::getenv("PROSODY_IMAGING_MODULE");
    const std::string file = named && *named ? named : "libprosody_imaging.so";
    void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      failure = file + ": cannot load Prosody's image module (" + (why ? why : "unknown reason") +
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
