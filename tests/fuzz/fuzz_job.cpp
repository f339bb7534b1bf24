// libFuzzer target for job files: any bytes as a job file must load (every line a full request) or
// be refused naming the file, never crash. Seeds: jobs/examples.
#include <cstddef>
#include <cstdint>

#include "jobs/runner/job_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = prosody::fuzz::inputFile(data, size, "job.json");
  prosody::fuzz::refusalsOnly([&] {
    const prosody::jobs::Job job = prosody::jobs::loadJob(file, prosody::fuzz::scratch() / "out");
    for (const prosody::jobs::JobLine& line : job.lines) {
      for (prosody::jobs::LineOutput kind : line.outputs) (void)prosody::jobs::outputPath(job, line, kind);
      (void)prosody::jobs::manifestPath(job, line);
      (void)line.effective.dump();
    }
    if (job.scene)
      for (const prosody::jobs::Shot& shot : job.scene->shots) (void)prosody::jobs::shotPath(job.outDir, *job.scene, shot);
  });
  return 0;
}
