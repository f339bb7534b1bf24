// prosody: parses arguments and dispatches to the subcommand (each file of jobs/cli/ adds its own);
// every failure becomes one line and a sysexits code.
#include <CLI/CLI.hpp>

#include <signal.h>
#include <cstdio>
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
}

// A command that ran to its end though a stop was asked for (it had no frame or packet left to
// stop at) still says so: the scheduler asked for it to end, and a rerun gives the same outputs.
int interruptedOr(int code) {
  if (!stopRequested() || code != 0) return code;
  std::fprintf(stderr, "prosody: interrupted (SIGINT or SIGTERM)\n");
  return static_cast<int>(Exit::TempFail);
}

int main(int argc, char** argv) {
  av_log_set_level(AV_LOG_ERROR);  // libav chatter would bury our one-line messages
  CLI::App app{"Prosody: turns dialogue audio into video of a character performing it.\n"
               "Exit codes: 0 ok, 64 usage, 65 bad data, 66 missing input, 69 missing tool, 70 internal, 74 I/O, 75 retry."};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", "prosody 0.1.0");
  ProgressStyle style;
  app.add_flag("-q,--quiet", style.quiet, "no progress output");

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
