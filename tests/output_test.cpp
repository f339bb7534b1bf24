#include <gtest/gtest.h>

#include "jobs/base/error.h"
#include "jobs/media/output.h"

using namespace prosody::jobs;

TEST(OutputPath, KindFollowsThePath) {
  EXPECT_EQ(parseOutput("line.mp4").kind, OutputKind::Mp4);
  EXPECT_EQ(parseOutput("frames/%05d.exr").kind, OutputKind::Exr);
  EXPECT_EQ(parseOutput("frames/f_%d.png").kind, OutputKind::Png);
  const OutputTarget folder = parseOutput("frames/");
  EXPECT_EQ(folder.kind, OutputKind::Exr);
  EXPECT_EQ(folder.path.filename(), "%05d.exr");
}

TEST(OutputPath, RejectsAmbiguousOrUnknownPaths) {
  for (const char* bad : {"", "frames/x.exr", "frames/%05d_%05d.png", "%d/x.mp4", "out.avi", "f/%s.png"}) {
    try {
      parseOutput(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), Exit::Usage) << bad;
    }
  }
}
