// `prosody bake`, `plan`, `status` and `report`: the command line of the job runner (jobs/runner/bake_job.h).
#include <memory>
#include <string>

#include "jobs/cli/subcommands.h"
#include "jobs/runner/bake_job.h"

namespace prosody::jobs {

Subcommand addBakeCommand(CLI::App& app, const ProgressStyle& style) {
  struct State {
    std::string jobFile, onlyList;
    BakeOptions bakeOptions;
    long taskIndex = -1;
  };
  auto s = std::make_shared<State>();
  BakeOptions& bakeOptions = s->bakeOptions;
  CLI::App* bakeCmd = app.add_subcommand("bake", "render every line of a job file: parallel, resumable, with a report");
  bakeCmd->add_option("job", s->jobFile, "job file (JSON: jobs/job.schema.json, jobs/runner/README.md)")->required();
  bakeCmd->add_option("--workers", bakeOptions.workers, "lines rendered at once (default: half the cores)");
  bakeCmd->add_option("--only", s->onlyList, "comma-separated line ids");
  bakeCmd->add_flag("--force", bakeOptions.force, "re-render lines that are up to date");
  bakeCmd->add_option("--out-dir", bakeOptions.outDir, "output folder (default: the job's outDir)");
  bakeCmd->add_option("--task-index", s->taskIndex, "run only this task: one line, or the job's chunk of lines (plan order); default from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX")
      ->check(digitsUpTo(uint64_t(INT32_MAX)));
  bakeCmd->add_flag("--machine-readable", bakeOptions.machineReadable, "openjd_progress / openjd_status lines on stdout");
  return {bakeCmd, [s, &style] {
            const std::string& onlyList = s->onlyList;
            for (size_t at = 0; !onlyList.empty() && at != std::string::npos;) {
              const size_t comma = onlyList.find(',', at);
              s->bakeOptions.only.push_back(onlyList.substr(at, comma == std::string::npos ? comma : comma - at));
              at = comma == std::string::npos ? comma : comma + 1;
            }
            if (s->taskIndex >= 0) s->bakeOptions.taskIndex = size_t(s->taskIndex);
            s->bakeOptions.quiet = style.quiet;
            return runBake(s->jobFile, s->bakeOptions);
          }};
}

Subcommand addPlanCommand(CLI::App& app) {
  auto jobFile = std::make_shared<std::string>();
  CLI::App* planCmd = app.add_subcommand("plan", "print a job's task list: index and line id");
  planCmd->add_option("job", *jobFile, "job file")->required();
  return {planCmd, [jobFile] { return runPlan(*jobFile); }};
}

namespace {
// status and report: a job file and the folder its bake wrote.
Subcommand addJobFolderCommand(CLI::App& app, const char* name, const char* description,
                               int (*run)(const std::string& jobFile, const std::string& outDir)) {
  struct State {
    std::string jobFile, outDir;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(name, description);
  cmd->add_option("job", s->jobFile, "job file")->required();
  cmd->add_option("--out-dir", s->outDir, "output folder (default: the job's outDir)");
  return {cmd, [s, run] { return run(s->jobFile, s->outDir); }};
}
}  // namespace

Subcommand addStatusCommand(CLI::App& app) {
  return addJobFolderCommand(app, "status", "summarise a job's done, missing, stale and failed lines from its manifests", runStatus);
}

Subcommand addReportCommand(CLI::App& app) {
  struct State {
    std::string jobFile, outDir;
    bool markdown = false;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand("report", "rebuild a bake's review page (OUT/report.html) from its manifests, without rendering");
  cmd->add_option("job", s->jobFile, "job file")->required();
  cmd->add_option("--out-dir", s->outDir, "output folder (default: the job's outDir)");
  cmd->add_flag("--markdown", s->markdown, "also print the review against each line's actor as a Markdown table (stdout)");
  return {cmd, [s] { return runReport(s->jobFile, s->outDir, s->markdown); }};
}

}  // namespace prosody::jobs
