// Each subcommand's file adds its options to the app and returns what runs it once they are
// parsed (main.cpp only dispatches). The run checks what CLI11 cannot (a frame rate, a list) and
// throws Error(Usage) for a bad value; main turns every Error into one line and its exit code.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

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

// A whole number written in decimal digits only, at most `max`: CLI11 reads "-1" into an unsigned
// option as 2^64-1, so unsigned options (seeds, indices) take this check, as job files do.
inline CLI::Validator digitsUpTo(uint64_t max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        const bool digits = !text.empty() && text.size() <= 20 && text.find_first_not_of("0123456789") == std::string::npos;
        if (digits && (text.size() < 20 || text <= "18446744073709551615") && std::stoull(text) <= max) return {};
        return "expected a whole number 0.." + std::to_string(max) + ", got " + text;
      },
      "UINT");
}

// The MSAA sample counts the renderer takes.
inline const CLI::Validator kSampleCounts = CLI::IsMember({1u, 4u});
// x264's speed presets, the runner's list (kX264PresetNames).
inline const CLI::Validator kX264Presets = CLI::IsMember(std::vector<std::string>(kX264PresetNames.begin(), kX264PresetNames.end()));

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
