// `prosody bake`, `plan` and `status` of a job that is a dialogue scene: its tasks are the cameras
// of its coverage, each rendered whole, then the first cut with its OTIO and EDL (dialogue_scene.h);
// the scene's timeline beside them.
#include <cstdio>

#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/base/timecode.h"
#include "jobs/runner/bake.h"
#include "jobs/runner/edit_list.h"
#include "jobs/runner/job_file.h"

namespace prosody::jobs {
namespace {

// <outDir>/<scene>.scene.json: where everyone stood, when each line plays, and every camera's file.
void writeSceneRecord(const Job& job, const DialogueScene& scene, const SceneShotResult& r) {
  nlohmann::ordered_json doc;
  doc["scene"] = scene.id;
  doc["seconds"] = round3(r.seconds);
  doc["fps"] = scene.fps;
  doc["frames"] = r.frames;
  for (size_t i = 0; i < scene.cast.size(); ++i) {
    const Staged& s = r.cast[i];
    doc["cast"].push_back({{"id", scene.cast[i].id},
                           {"character", scene.cast[i].character ? scene.cast[i].character->filename().string() : "built-in mannequin"},
                           {"feet", {round3(s.feet.x), round3(s.feet.y), round3(s.feet.z)}},
                           {"height", round3(s.height)},
                           {"backchannelNods", r.backchannelNods[i]}});
  }
  for (size_t i = 0; i < scene.lines.size(); ++i)
    doc["lines"].push_back({{"id", scene.lines[i].id},
                            {"speaker", scene.cast[scene.lines[i].speaker].id},
                            {"start", round3(r.timeline[i].start)},
                            {"end", round3(r.timeline[i].end)}});
  for (const Shot& shot : scene.shots) doc["cameras"].push_back({{"id", shot.id}, {"file", shotPath({}, scene, shot).string()}});
  doc["cut"] = {{"file", cutPath({}, scene).string()}, {"shots", nlohmann::ordered_json::array()}};
  for (const CutShot& c : r.cut)
    doc["cut"]["shots"].push_back({{"camera", scene.shots[c.shot].id}, {"first", c.first}, {"frames", c.frames}, {"why", c.why}});
  const std::string text = doc.dump(1) + "\n";
  writeFileAtomically(job.outDir / (scene.id + ".scene.json"), text.data(), text.size());
}

// <scene>_cut.otio and <scene>_cut.edl: the first cut as editorial opens it, each shot a clip of
// its camera's file (the frames it uses), from 01:00:00:00, so an editor can re-cut it.
void writeCutEditLists(const Job& job, const DialogueScene& scene, const SceneShotResult& r) {
  const FrameRate rate = frameRateOf(scene.fps);
  std::vector<EditClip> clips;
  for (const CutShot& c : r.cut) {
    EditClip clip{scene.shots[c.shot].id, shotPath({}, scene, scene.shots[c.shot]).string(), c.frames, midnight(rate), 1};
    clip.sourceIn = c.first;
    clip.mediaFrames = r.frames;
    clips.push_back(clip);
  }
  const Timecode record = parseTimecode(rate.dropFrame() ? "01:00:00;00" : "01:00:00:00", rate);
  const std::string name = scene.id + "_cut";
  const std::string otio = otioTimeline(name, clips, record), edl = cmx3600Edl(name, clips, record);
  writeFileAtomically(job.outDir / (name + ".otio"), otio.data(), otio.size());
  writeFileAtomically(job.outDir / (name + ".edl"), edl.data(), edl.size());
}

}  // namespace

int bakeScene(const Job& job, std::optional<size_t> taskIndex, bool quiet) {
  const DialogueScene& scene = *job.scene;
  const size_t tasks = sceneTaskCount(scene);
  if (taskIndex && *taskIndex >= tasks)
    throw Error(Exit::Usage, "task index " + std::to_string(*taskIndex) + ": the scene has " + std::to_string(tasks) + " tasks (0.." +
                                 std::to_string(tasks - 1) + ": its " + std::to_string(scene.shots.size()) + " cameras, then the cut)");
  std::error_code ec;
  std::filesystem::create_directories(job.outDir, ec);
  if (!std::filesystem::is_directory(job.outDir)) throw Error(Exit::IoErr, job.outDir.string() + ": cannot create the output folder");
  for (size_t i = 0; i < tasks; ++i) {
    if (taskIndex && i != *taskIndex) continue;
    const bool cut = i == scene.shots.size();
    const std::string id = cut ? "cut" : scene.shots[i].id;
    SceneShotRequest req;
    req.out = cut ? cutPath(job.outDir, scene) : shotPath(job.outDir, scene, scene.shots[i]);
    uint32_t lastTenth = 0;
    if (!quiet)
      req.progress = [&](uint32_t done, uint32_t total) {
        const uint32_t tenth = done * 10 / std::max<uint32_t>(total, 1);
        if (tenth != lastTenth) std::fprintf(stderr, "progress: %s %u/%u frames\n", id.c_str(), done, total);
        lastTenth = tenth;
      };
    const SceneShotResult r = renderSceneShot(scene, i, req);
    for (const std::string& w : r.warnings)
      if (!quiet) std::fprintf(stderr, "prosody: note: %s\n", w.c_str());
    if (cut) writeCutEditLists(job, scene, r);
    writeSceneRecord(job, scene, r);
    std::printf("%-24s %5u frames  %6.1f s of scene  %6.1f s  %s\n", id.c_str(), r.frames, r.seconds, r.wallSeconds, req.out.string().c_str());
  }
  return 0;
}

void printScenePlan(const DialogueScene& scene) {
  for (size_t i = 0; i < scene.shots.size(); ++i) std::printf("%zu\t%s\n", i, scene.shots[i].id.c_str());
  std::printf("%zu\tcut\n", scene.shots.size());
}

int sceneStatus(const Job& job) {
  const DialogueScene& scene = *job.scene;
  size_t done = 0;
  for (size_t i = 0; i < sceneTaskCount(scene); ++i) {
    const bool cut = i == scene.shots.size();
    const bool there = std::filesystem::is_regular_file(cut ? cutPath(job.outDir, scene) : shotPath(job.outDir, scene, scene.shots[i]));
    done += there;
    std::printf("%-24s %s\n", cut ? "cut" : scene.shots[i].id.c_str(), there ? "done" : "missing");
  }
  const size_t tasks = sceneTaskCount(scene);
  std::printf("%zu cameras and the cut: %zu done, %zu missing\n", scene.shots.size(), done, tasks - done);
  return done == tasks ? 0 : int(Exit::TempFail);
}

}  // namespace prosody::jobs
