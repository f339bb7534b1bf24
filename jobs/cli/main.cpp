// prosody: parses arguments and dispatches to the subcommand (each file of jobs/cli/ adds its own);
// every failure becomes one line and a sysexits code.
#include <CLI/CLI.hpp>

#include <signal.h>

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

extern "C" {
#include <libavutil/log.h>
}

#include "jobs/base/error.h"
#include "jobs/base/stop.h"
#include "jobs/cli/subcommands.h"
#include "jobs/runner/render_line.h"
#include "renderer/renderer.h"

using namespace prosody::jobs;

extern "C" void onSignal(int) { prosody::jobs::requestStop(); }

// Ctrl-C or a scheduler's SIGTERM stops every command at its next frame, packet or output, with 75
// (retry), temporaries removed and each output path left as it was. The handlers go in before main
// and before this binary's other static initialisers, so a signal in the first milliseconds (a
// scheduler's quick cancel) is a stop too, not a kill (143).
__attribute__((constructor(101))) static void installStopHandlers() {
  struct sigaction action{};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // The launcher (launcher.cpp) held them while this binary loaded: a signal that came meanwhile
  // is delivered now, to the handler. Children (espeak-ng, ffmpeg) start with them unheld.
  if (const char* held = std::getenv("PROSODY_SIGNALS_HELD"); held && held[0] == '1') {
    unsetenv("PROSODY_SIGNALS_HELD");
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigprocmask(SIG_UNBLOCK, &set, nullptr);
  }
}

// A command that ran to its end though a stop was asked for (it had no frame or packet left to
// stop at) still says so: the scheduler asked for it to end, and a rerun gives the same outputs.
int interruptedOr(int code) {
  if (!stopRequested() || code != 0) return code;
  std::fprintf(stderr, "prosody: interrupted (SIGINT or SIGTERM)\n");
  return static_cast<int>(Exit::TempFail);
}

// libav's own lines ("[mp4 @ 0x55d0...] ...") would bury Prosody's one-line messages, which already
// say what failed: they are dropped unless -v asks for them, then printed as "prosody: libav: ...".
// A line at a time, whole, from any thread.
std::atomic<int> gLibavLevel{AV_LOG_QUIET};
extern "C" void libavLog(void* avcl, int level, const char* format, va_list args) {
  if (level > gLibavLevel.load()) return;
  char line[1024];
  int prefix = 1;
  if (av_log_format_line2(avcl, level, format, args, line, sizeof line, &prefix) < 0) return;
  std::string text(line);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (!text.empty()) std::fprintf(stderr, "prosody: libav: %s\n", text.c_str());
}

int main(int argc, char** argv) {
  av_log_set_callback(libavLog);
  CLI::App app{"Prosody: turns dialogue audio into video of a character performing it.\n"
               "Exit codes: 0 ok, 64 usage, 65 bad data, 66 missing input, 69 missing tool, 70 internal, 74 I/O, 75 retry."};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", "prosody 0.1.0");
  ProgressStyle style;
  app.add_flag("-q,--quiet", style.quiet, "no progress output");
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "also print libav's own warnings and errors (prefixed \"prosody: libav:\")")
      ->each([](const std::string&) { gLibavLevel.store(AV_LOG_WARNING); });

  // In the order --help lists them.
  const std::vector<Subcommand> subcommands = {
      addRenderCommand(app, style),  addCharacterCommand(app),     addInspectCommand(app),       addDevicesCommand(app),
      addDemoCommand(app, style),    addAnalyzeCommand(app),       addMotionReportCommand(app),  addLipSyncCommand(app),
      addLipSyncReportCommand(app),  addTrackCommand(app, style),  addBakeCommand(app, style),   addPlanCommand(app),
      addStatusCommand(app),         addReportCommand(app),        addBenchCommand(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "prosody: %s (see --help)\n", e.what());
    return static_cast<int>(Exit::Usage);
  }

  try {
    for (const auto& [cmd, run] : subcommands)
      if (*cmd) return interruptedOr(run());
  } catch (const Error& e) {
    std::fprintf(stderr, "prosody: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const prosody::render::RenderError& e) {
    std::fprintf(stderr, "prosody: renderer: %s\n", e.what());
    return static_cast<int>(e.deviceLost() ? Exit::TempFail : Exit::Unavailable);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "prosody: internal error: %s\n", e.what());
    return static_cast<int>(Exit::Software);
  }
  return static_cast<int>(Exit::Usage);
}
