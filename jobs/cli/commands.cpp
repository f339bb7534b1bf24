#include "jobs/cli/commands.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>

#include "animation/rig.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/characters/mannequin.h"
#include "jobs/media/output.h"

extern char** environ;

namespace prosody::jobs {
namespace {

// A live line on a terminal, plain "progress:" lines every 10% otherwise (logs, CI).
std::function<void(uint32_t, uint32_t)> progressPrinter(const ProgressStyle& style, const std::string& label) {
  if (style.quiet) return {};
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  return [tty, label, start](uint32_t done, uint32_t total) {
    const int percent = static_cast<int>(100.0 * done / total);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = elapsed / done * (total - done);
    if (tty) {
      std::fprintf(stderr, "\r%s: frame %u/%u (%d%%), %.0f s left   ", label.c_str(), done, total, percent, eta);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || (done * 10 / total) != ((done - 1) * 10 / total)) {
      std::fprintf(stderr, "progress: %s %u/%u frames (%d%%), %.0f s left\n", label.c_str(), done, total, percent, eta);
    }
  };
}

}  // namespace

int runRender(RenderRequest request, const ProgressStyle& style) {
  request.progress = progressPrinter(style, request.label.empty() ? request.audio.filename().string() : request.label);
  const RenderResult r = renderLine(request);
  for (const std::string& w : r.warnings) std::fprintf(stderr, "prosody: note: %s\n", w.c_str());
  if (!style.quiet)
    std::fprintf(stderr, "wrote %s: %u frames, %.2f s of audio, in %.2f s (render %.2f s, write %.2f s) on %s\n",
                 r.outputs.front().path.string().c_str(), r.frames, r.audioSeconds, r.wallSeconds, r.renderSeconds, r.writeSeconds,
                 r.device.c_str());
  if (request.validation && r.validationMessages > 0) {
    std::fprintf(stderr, "prosody: %u Vulkan validation messages\n", r.validationMessages);
    return static_cast<int>(Exit::Software);
  }
  return 0;
}

int runCharacter(const std::string& out) {
  const std::vector<uint8_t> glb = mannequinGlb();
  writeFileAtomically(out, glb.data(), glb.size());
  std::fprintf(stderr, "wrote %s (%zu bytes)\n", out.c_str(), glb.size());
  return 0;
}

int runDevices() {
  const std::vector<render::DeviceInfo> devices = render::listDevices();
  if (devices.empty()) {
    std::fprintf(stderr, "prosody: no Vulkan 1.3 device (install mesa-vulkan-drivers for lavapipe)\n");
    return static_cast<int>(Exit::Unavailable);
  }
  for (const render::DeviceInfo& d : devices)
    std::printf("%u: %s (%s; %s; Vulkan %u.%u)\n", d.index, d.name.c_str(), d.type.c_str(), d.driver.c_str(),
                d.apiVersion >> 22, (d.apiVersion >> 12) & 0x3ff);
  return 0;
}

int runDemo(RenderRequest request, const std::string& text, const ProgressStyle& style) {
  const std::filesystem::path wav = temporaryBeside(std::filesystem::temp_directory_path() / "prosody-demo.wav");
  std::string textArg = text;
  const char* args[] = {"espeak-ng", "-v", "en-us", "-s", "150", "-w", wav.c_str(), textArg.c_str(), nullptr};
  pid_t pid;
  if (posix_spawnp(&pid, "espeak-ng", nullptr, nullptr, const_cast<char* const*>(args), environ) != 0)
    throw Error(Exit::Unavailable, "espeak-ng: not found; the demo speaks its line with it (Debian: apt-get install espeak-ng)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw Error(Exit::Unavailable, "espeak-ng failed to synthesise the demo line");
  request.audio = wav;
  request.label = "demo";
  struct Cleanup {
    std::filesystem::path p;
    ~Cleanup() { std::error_code ec; std::filesystem::remove(p, ec); }
  } cleanup{wav};
  return runRender(request, style);
}

}  // namespace prosody::jobs
