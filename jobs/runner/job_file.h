// Job files: a `defaults` block and a list of dialogue `lines`, each a full render request once the
// defaults are applied. The format is documented in jobs/runner/README.md and described by jobs/job.schema.json;
// this loader enforces the same rules and names the line and field of anything wrong.
#pragma once

#include <algorithm>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jobs/runner/dialogue_scene.h"
#include "jobs/runner/render_line.h"

namespace prosody::jobs {

enum class LineOutput { Mp4, Mov, Exr, Png, Glb, Events, Sheet };

struct JobLine {
  std::string id;
  RenderRequest request;                 // audio, character, size, fps, camera, style, params, seed...
  std::vector<LineOutput> outputs;
  std::filesystem::path characterFile;   // empty: the built-in mannequin
  nlohmann::json effective;              // the line's settings after defaults, for the manifest hash
};

struct Job {
  std::filesystem::path file;
  std::filesystem::path outDir;
  std::vector<JobLine> lines;
  // Lines per array task: task i bakes lines i*chunk .. i*chunk+chunk-1 in one process, so a farm of
  // short lines pays start-up (device, shaders, character) once per chunk, not once per line.
  size_t chunk = 1;
  // A dialogue scene instead of lines: one task per camera of its coverage, then the first cut.
  std::optional<DialogueScene> scene;

  size_t taskCount() const { return scene ? sceneTaskCount(*scene) : (lines.size() + chunk - 1) / chunk; }
  // The lines array task `task` bakes (task < taskCount()).
  std::span<const JobLine> taskLines(size_t task) const {
    if (scene) return {};  // a scene's tasks are cameras
    const size_t first = task * chunk;
    return std::span<const JobLine>(lines).subspan(first, std::min(chunk, lines.size() - first));
  }
};

// Throws Error(NoInput) when the file is missing, Error(DataErr) for syntax errors, unknown fields,
// wrong types and bad values ("<file>: lines[2] (id "a"): fps: expected 1..240, got -5").
Job loadJob(const std::filesystem::path& file, const std::filesystem::path& outDirOverride = {});

// The fields a line (or `defaults`) may have; jobs/job.schema.json lists the same.
const std::vector<std::string>& jobSettingNames();

// Where a line's outputs go: <outDir>/<id>.mp4, <id>.mov, <id>_exr/<id>.%05d.exr, <id>_png/<id>.%05d.png
// (each with the sequence's sound, <id>.wav),
// <id>.glb, <id>.events.json, <id>.review.png; the manifest <id>.manifest.json is written last.
std::filesystem::path outputPath(const Job& job, const JobLine& line, LineOutput kind);
std::filesystem::path manifestPath(const Job& job, const JobLine& line);

}  // namespace prosody::jobs
