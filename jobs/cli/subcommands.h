// Each subcommand's file adds its options to the app and returns what runs it once they are
// parsed (main.cpp only dispatches). The run checks what CLI11 cannot (a frame rate, a list) and
// throws Error(Usage) for a bad value; main turns every Error into one line and its exit code.
#pragma once

#include <functional>
#include <string>
#include <utility>

#include <CLI/CLI.hpp>

#include "jobs/cli/commands.h"

namespace prosody::jobs {

using Subcommand = std::pair<CLI::App*, std::function<int()>>;

// A subcommand's options and its --fps as typed, parsed when it runs (29.97 means 30000/1001).
template <class Options>
struct WithFps {
  Options options;
  std::string fps;
};

// `style` is the global -q, read when the subcommand runs.
Subcommand addRenderCommand(CLI::App& app, const ProgressStyle& style);
Subcommand addCharacterCommand(CLI::App& app);
Subcommand addInspectCommand(CLI::App& app);
Subcommand addDevicesCommand(CLI::App& app);
Subcommand addDemoCommand(CLI::App& app, const ProgressStyle& style);
Subcommand addAnalyzeCommand(CLI::App& app);
Subcommand addMotionReportCommand(CLI::App& app);
Subcommand addLipSyncCommand(CLI::App& app);
Subcommand addLipSyncReportCommand(CLI::App& app);
Subcommand addTrackCommand(CLI::App& app, const ProgressStyle& style);
Subcommand addBakeCommand(CLI::App& app, const ProgressStyle& style);
Subcommand addPlanCommand(CLI::App& app);
Subcommand addStatusCommand(CLI::App& app);
Subcommand addReportCommand(CLI::App& app);
Subcommand addBenchCommand(CLI::App& app);

}  // namespace prosody::jobs
