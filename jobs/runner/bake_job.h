// `prosody bake`, `plan` and `status`: every line of a job rendered exactly once, in parallel,
// resumable (a manifest per finished line), isolated (a bad line fails alone), with a report.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace prosody::jobs {

struct BakeOptions {
  int workers = 0;                     // 0: from the core count
  std::vector<std::string> only;       // line ids; empty: all
  bool force = false;                  // re-render lines whose manifest matches
  std::string outDir;                  // overrides the job's outDir
  bool machineReadable = false;        // Open Job Description progress lines on stdout
  bool quiet = false;
  std::optional<size_t> taskIndex;     // run exactly this line (plan order); also from SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX
};

int runBake(const std::string& jobFile, BakeOptions options);
int runPlan(const std::string& jobFile);
int runStatus(const std::string& jobFile, const std::string& outDir);
// Rebuilds OUT/report.html from the job's manifests and error files, without rendering; markdown:
// also prints the review of every line with an actor reference as a Markdown table (stdout).
int runReport(const std::string& jobFile, const std::string& outDir, bool markdown = false);

}  // namespace prosody::jobs
