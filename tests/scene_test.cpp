// Dialogue scenes: the cast's marks, the lines on the scene's timeline, the coverage's cameras
// keeping each person on their side of the line, and a two-person scene baked through the real
// binary, every camera with the scene's sound.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include <nlohmann/json.hpp>

#include "jobs/base/error.h"
#include "jobs/characters/staging.h"
#include "jobs/runner/dialogue_scene.h"
#include "jobs/runner/job_file.h"
#include "tests/support.h"

using namespace prosody;
using nlohmann::json;

namespace {

std::string audio(const std::string& name) { return test::sharedData("audio/" + name).string(); }

glm::vec2 facingVector(const jobs::Mark& m) {
  const float a = glm::radians(m.facingDegrees);
  return glm::vec2(std::sin(a), std::cos(a));
}

json twoPeople() {
  return {{"id", "sc"},
          {"cast", {{{"id", "anna"}}, {{"id", "ben"}}}},
          {"lines",
           {{{"id", "l1"}, {"speaker", "anna"}, {"audio", audio("cmu_arctic_aew_a0002_male_en.wav")}},
            {{"id", "l2"}, {"speaker", "ben"}, {"audio", audio("jfk_inaugural_1961_male_en.wav")}},
            {{"id", "l3"}, {"speaker", "anna"}, {"audio", audio("cmu_arctic_aew_a0002_male_en.wav")}}}}};
}

jobs::DialogueScene parsed(const json& scene) { return jobs::parseScene(scene, std::filesystem::current_path(), "job.json"); }

std::string parseError(const json& scene) {
  try {
    parsed(scene);
  } catch (const jobs::Error& e) {
    EXPECT_EQ(e.code(), jobs::Exit::DataErr);
    return e.what();
  }
  return "(accepted)";
}

// Where a person's eyes are, as the cameras aim at them.
glm::vec3 eyes(const jobs::Staged& s) { return s.headBase + (s.crown - s.headBase) * 0.35f; }

}  // namespace

namespace {

using jobs::CastMember;
using jobs::CutOptions;
using jobs::CutShot;
using jobs::DialogueScene;
using jobs::PlacedLine;

// A scene of `people` with lines of the given lengths (seconds) said in turn, placed back to back
// with 0.4 s gaps (or as `starts` says), for the edit alone: no audio is read.
struct CutCase {
  DialogueScene scene;
  std::vector<PlacedLine> timeline;
  uint32_t frames = 0;
};
CutCase cutCase(size_t people, const std::vector<double>& lengths, double gap = 0.4, double first = 0.0) {
  CutCase c;
  std::vector<std::string> ids;
  for (size_t i = 0; i < people; ++i) {
    ids.push_back(std::string(1, char('a' + i)));
    c.scene.cast.push_back({ids.back(), std::nullopt, {}, std::nullopt});
  }
  c.scene.shots = jobs::coverageShots(ids);
  c.scene.fps = 30.0;
  double at = first;
  for (size_t l = 0; l < lengths.size(); ++l) {
    c.scene.lines.push_back({"l" + std::to_string(l + 1), l % people, {}, std::nullopt, std::nullopt});
    c.timeline.push_back({at, at + lengths[l]});
    at += lengths[l] + gap;
  }
  c.frames = uint32_t(std::ceil((c.timeline.back().end + 0.5) * c.scene.fps));
  return c;
}

size_t shotAt(const std::vector<CutShot>& cut, uint32_t frame) {
  for (const CutShot& s : cut)
    if (frame >= s.first && frame < s.first + s.frames) return s.shot;
  return SIZE_MAX;
}

void expectAWholeCut(const CutCase& c, const std::vector<CutShot>& cut, const CutOptions& o, const std::string& what) {
  ASSERT_FALSE(cut.empty()) << what;
  EXPECT_EQ(cut.front().shot, 0u) << what << ": opens on the master";
  EXPECT_GE(cut.front().frames, uint32_t(std::floor(o.establish * c.scene.fps))) << what;
  uint32_t next = 0;
  for (size_t k = 0; k < cut.size(); ++k) {
    EXPECT_EQ(cut[k].first, next) << what << ": shot " << k << " starts where the last ended";
    EXPECT_GE(cut[k].frames, uint32_t(std::floor(o.minShot * c.scene.fps))) << what << ": shot " << k << " (" << cut[k].why << ")";
    if (k > 0) {
      EXPECT_NE(cut[k].shot, cut[k - 1].shot) << what << ": a cut changes the camera";
    }
    next = cut[k].first + cut[k].frames;
  }
  EXPECT_EQ(next, c.frames) << what << ": the cut covers the scene";
}

// A frame of a video as RGB bytes (ffmpeg), for comparing the cut's pictures with its cameras'.
std::string frameOf(const std::filesystem::path& video, uint32_t frame) {
  const auto raw = std::filesystem::path(video).replace_extension("frame.rgb");
  const std::string cmd = "ffmpeg -v error -y -i '" + video.string() + "' -vf 'select=eq(n\\," + std::to_string(frame) +
                          ")' -frames:v 1 -f rawvideo -pix_fmt rgb24 '" + raw.string() + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return test::readFile(raw);
}
double meanDifference(const std::string& a, const std::string& b) {
  if (a.size() != b.size() || a.empty()) return 255.0;
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::abs(int(uint8_t(a[i])) - int(uint8_t(b[i])));
  return sum / double(a.size());
}

// The cut's MP4 shows, in the middle of each of its shots, the picture its camera's file has there
// (two encodes of one picture) and not the master's; its OTIO and EDL name those files and frames.
void expectTheCutIsItsCameras(const std::filesystem::path& out, const json& record) {
  const json& shots = record["cut"]["shots"];
  ASSERT_GE(shots.size(), 2u) << record["cut"].dump();
  const auto cut = out / record["cut"]["file"].get<std::string>();
  ASSERT_TRUE(std::filesystem::exists(cut));
  for (const json& s : shots) {
    const uint32_t middle = s["first"].get<uint32_t>() + s["frames"].get<uint32_t>() / 2;
    const std::string camera = s["camera"].get<std::string>();
    const std::string inCut = frameOf(cut, middle), inCamera = frameOf(out / ("sc_" + camera + ".mp4"), middle);
    EXPECT_LT(meanDifference(inCut, inCamera), 2.0) << camera << " at frame " << middle;
    if (camera != "master") {
      EXPECT_GT(meanDifference(inCut, frameOf(out / "sc_master.mp4", middle)), 4.0) << camera << " at frame " << middle;
    }
  }
  const json otio = json::parse(test::readFile(out / "sc_cut.otio"));
  const json& clips = otio["tracks"]["children"][0]["children"];
  ASSERT_EQ(clips.size(), shots.size());
  int64_t total = 0;
  for (size_t k = 0; k < clips.size(); ++k) {
    const std::string url = clips[k]["media_reference"]["target_url"].get<std::string>();
    EXPECT_EQ(url, "sc_" + shots[k]["camera"].get<std::string>() + ".mp4");
    EXPECT_TRUE(std::filesystem::exists(out / url)) << url;
    EXPECT_EQ(clips[k]["source_range"]["start_time"]["value"].get<double>(), shots[k]["first"].get<double>());
    EXPECT_EQ(clips[k]["source_range"]["duration"]["value"].get<double>(), shots[k]["frames"].get<double>());
    EXPECT_EQ(clips[k]["media_reference"]["available_range"]["duration"]["value"].get<double>(), record["frames"].get<double>());
    total += clips[k]["source_range"]["duration"]["value"].get<int64_t>();
  }
  EXPECT_EQ(total, record["frames"].get<int64_t>());
  const std::string edl = test::readFile(out / "sc_cut.edl");
  for (size_t k = 0; k < shots.size(); ++k) {
    const std::string number = std::to_string(k + 1);
    EXPECT_NE(edl.find(std::string(3 - std::min<size_t>(3, number.size()), '0') + number + "  AX"), std::string::npos) << edl;
  }
  EXPECT_NE(edl.find("* FROM CLIP NAME: sc_master.mp4"), std::string::npos) << edl;
}

}  // namespace

// The edit: the master first, then each line's speaker in their single within the lead of the
// line's start (unless the line before was too short to cut away from), a listener inside long
// lines, no shot under the minimum; straight, leading, lagging and J/L cuts alike.
TEST(Scene, TheFirstCutFollowsTheSpeakerAndNeverHoldsAShotUnderTheMinimum) {
  const std::vector<std::vector<double>> scenes = {
      {3.0, 2.5, 4.0, 1.8}, {0.6, 3.0, 0.8, 0.9, 2.2}, {8.0, 2.0, 12.0}, {2.0}, {1.0, 1.0, 1.0, 1.0, 1.0, 1.0}, {6.5, 0.5, 6.5}};
  for (size_t people : {2, 3})
    for (const auto& lengths : scenes)
      for (double lead : {0.0, 0.3, -0.25})
        for (double jl : {0.0, 0.5}) {
          CutCase c = cutCase(people, lengths, 0.4, 0.5);
          CutOptions o;
          o.lead = lead;
          o.jl = jl;
          const std::string what = std::to_string(people) + " people, " + std::to_string(lengths.size()) + " lines, lead " +
                                   std::to_string(lead) + ", jl " + std::to_string(jl);
          const std::vector<CutShot> cut = jobs::firstCut(c.scene, c.timeline, {}, c.frames, o);
          expectAWholeCut(c, cut, o, what);
          if (HasFailure()) return;
          for (size_t l = 0; l < lengths.size(); ++l) {
            const size_t speaker = c.scene.lines[l].speaker;
            const size_t single = 1 + speaker;  // coverageShots: master, then the singles in cast order
            ASSERT_EQ(c.scene.shots[single].subject, speaker);
            // Where the picture should go to the speaker, and whether the edit had room for it.
            double at = c.timeline[l].start - lead;
            if (jl > 0 && l > 0) at = l % 2 ? c.timeline[l].start + jl : c.timeline[l - 1].end - jl;
            const uint32_t frame = uint32_t(std::llround(at * c.scene.fps));
            bool roomy = at >= o.establish && lengths[l] >= o.minShot;
            for (const CutShot& s : cut) roomy &= !(s.first < frame && frame - s.first < uint32_t(o.minShot * c.scene.fps) && s.shot != single);
            if (!roomy) continue;
            EXPECT_EQ(shotAt(cut, frame), single) << what << ": line " << l << " at frame " << frame;
          }
        }
  // A 12 s line cuts to the listener inside it, on the listener's nod when it has one, and back.
  CutCase c = cutCase(2, {3.0, 12.0, 3.0}, 0.4, 0.5);
  const std::vector<std::vector<double>> nods = {{7.2}, {}};
  const std::vector<CutShot> cut = jobs::firstCut(c.scene, c.timeline, nods, c.frames, CutOptions{});
  expectAWholeCut(c, cut, CutOptions{}, "reaction");
  EXPECT_EQ(shotAt(cut, uint32_t(7.3 * c.scene.fps)), 1u) << "the listener (a) on their nod, inside b's line";
  EXPECT_EQ(shotAt(cut, uint32_t(14.0 * c.scene.fps)), 2u) << "back on b before b's line ends";
}

TEST(Scene, DefaultMarksStandAtConversationalDistanceFacingEachOther) {
  const std::vector<jobs::Mark> two = jobs::defaultMarks(2);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_NEAR(glm::distance(two[0].at, two[1].at), 1.2f, 1e-5f);
  EXPECT_NEAR(glm::dot(facingVector(two[0]), glm::normalize(two[1].at - two[0].at)), 1.0f, 1e-5f);
  EXPECT_NEAR(glm::dot(facingVector(two[1]), glm::normalize(two[0].at - two[1].at)), 1.0f, 1e-5f);
  const std::vector<jobs::Mark> three = jobs::defaultMarks(3);
  ASSERT_EQ(three.size(), 3u);
  glm::vec2 centre(0.0f);
  for (const jobs::Mark& m : three) centre += m.at / 3.0f;
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(glm::distance(three[i].at, three[(i + 1) % 3].at), 1.2f, 1e-4f) << i;
    EXPECT_NEAR(glm::dot(facingVector(three[i]), glm::normalize(centre - three[i].at)), 1.0f, 1e-4f) << i;
  }
  // The first two stand in front, as with two: the first on the cameras' left.
  EXPECT_LT(three[0].at.x, three[1].at.x);
  EXPECT_GT(three[0].at.y, three[2].at.y);
}

TEST(Scene, TheTimelinePlacesLinesWithNaturalGapsExplicitStartsAndOverlaps) {
  json scene = twoPeople();
  const std::vector<double> durations{4.0, 11.0, 4.0};
  const std::vector<jobs::PlacedLine> a = jobs::placeLines(parsed(scene), durations);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_DOUBLE_EQ(a[0].start, 0.0);
  for (size_t i = 1; i < 3; ++i) {
    const double gap = a[i].start - a[i - 1].end;
    EXPECT_GE(gap, 0.3) << i;
    EXPECT_LE(gap, 0.6) << i;
    EXPECT_DOUBLE_EQ(a[i].end - a[i].start, durations[i]);
  }
  EXPECT_NE(a[1].start - a[0].end, a[2].start - a[1].end) << "every gap is drawn, not one constant";
  // The same seed gives the same gaps; another seed other gaps.
  EXPECT_DOUBLE_EQ(jobs::placeLines(parsed(scene), durations)[2].start, a[2].start);
  scene["seed"] = 7;
  EXPECT_NE(jobs::placeLines(parsed(scene), durations)[2].start, a[2].start);
  // An explicit start, and a negative gap: the next line overlaps the one before.
  scene["lines"][1]["start"] = 2.5;
  scene["lines"][2]["gap"] = -1.5;
  const std::vector<jobs::PlacedLine> b = jobs::placeLines(parsed(scene), durations);
  EXPECT_DOUBLE_EQ(b[1].start, 2.5);
  EXPECT_DOUBLE_EQ(b[2].start, b[1].end - 1.5);
}

TEST(Scene, BadScenesNameTheField) {
  struct Case {
    std::function<void(json&)> edit;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {[](json& s) { s["lines"][1]["speaker"] = "carl"; }, "scene.lines[1] (id \"l2\").speaker: \"carl\" is not in the cast"},
      {[](json& s) { s["cast"].erase(1); }, "scene.cast: expected an array of two to four people"},
      {[](json& s) { s["cast"][1]["id"] = "anna"; }, "scene.cast[1].id: \"anna\" is in the cast twice"},
      {[](json& s) { s["cast"][0]["mark"] = json::array({0, 0}); }, "scene.cast[0] (id \"anna\").facing: required with a mark"},
      {[](json& s) {
         s["cast"][0]["mark"] = json::array({0, 0});
         s["cast"][0]["facing"] = 90;
       },
       "scene.cast: give every person a mark, or none"},
      {[](json& s) {
         s["lines"][1]["start"] = 1;
         s["lines"][1]["gap"] = 1;
       },
       "scene.lines[1] (id \"l2\"): give a start or a gap, not both"},
      {[](json& s) { s["width"] = 161; }, "scene.width: the cameras write H.264 (yuv420p), which needs an even width and height"},
      {[](json& s) { s["lines"][0]["colour"] = "red"; }, "scene.lines[0].colour: unknown field"},
      {[](json& s) { s["lines"][0].erase("audio"); }, "scene.lines[0].audio: required"},
      {[](json& s) { s["lines"][2]["gap"] = "soon"; }, "scene.lines[2] (id \"l3\").gap: expected a number"},
      {[](json& s) { s["style"] = "loud"; }, "scene.style: expected calm, default or animated"},
      {[](json& s) { s.erase("id"); }, "scene.id: required"},
      {[](json& s) { s["cast"][0]["id"] = std::string(1000000, 'a'); }, "scene.cast[0].id: expected 1 to 64 letters"},
  };
  for (const Case& c : cases) {
    json scene = twoPeople();
    c.edit(scene);
    EXPECT_NE(parseError(scene).find(c.expect), std::string::npos) << "expected: " << c.expect << "\n got: " << parseError(scene);
  }
  // A job is a scene or lines, never both.
  const auto dir = test::scratchDir("scene_bad");
  std::ofstream(dir / "both.json") << json{{"version", 1}, {"scene", twoPeople()}, {"lines", {{{"id", "a"}, {"audio", "x.wav"}}}}}.dump();
  try {
    jobs::loadJob(dir / "both.json");
    ADD_FAILURE() << "a job with a scene and lines was accepted";
  } catch (const jobs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("a job is either a scene or lines"), std::string::npos) << e.what();
  }
}

// In every camera where two people are seen, the first stays on the left of the frame and the
// second on the right (the 180-degree rule), the master sees everyone whole from the waist up,
// a single centres its subject, and nobody stands inside another.
TEST(Scene, EveryCameraKeepsEachPersonOnTheirSideOfTheLine) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(valid);
  const jobs::Character mannequin = jobs::loadCharacter(std::nullopt);
  const jobs::Character avatar = jobs::loadCharacter(valid);
  for (const std::vector<const jobs::Character*>& people :
       {std::vector<const jobs::Character*>{&mannequin, &avatar}, std::vector<const jobs::Character*>{&avatar, &mannequin},
        std::vector<const jobs::Character*>{&mannequin, &avatar, &mannequin}}) {
    const std::vector<jobs::Mark> marks = jobs::defaultMarks(people.size());
    std::vector<jobs::Staged> cast;
    std::vector<std::string> ids;
    for (size_t i = 0; i < people.size(); ++i) {
      cast.push_back(jobs::stage(*people[i], marks[i]));
      ids.push_back("p" + std::to_string(i));
      EXPECT_NEAR(cast[i].feet.y, 0.0f, 1e-3f) << "soles on the floor";
      EXPECT_GT(cast[i].height, 1.4f);
    }
    for (size_t i = 0; i < cast.size(); ++i)
      for (size_t j = 0; j < i; ++j)
        EXPECT_GT(glm::distance(glm::vec2(cast[i].feet.x, cast[i].feet.z), glm::vec2(cast[j].feet.x, cast[j].feet.z)),
                  cast[i].radius + cast[j].radius)
            << people.size() << " people: " << i << " and " << j << " overlap";
    const std::vector<jobs::Shot> shots = jobs::coverageShots(ids);
    EXPECT_EQ(shots.size(), people.size() == 2 ? 5u : 4u);
    for (const jobs::Shot& shot : shots) {
      const render::Camera camera = jobs::shotCamera(shot, cast, 16.0f / 9.0f);
      const std::string what = std::to_string(people.size()) + " people, " + shot.id;
      std::vector<jobs::ScreenPoint> head;
      for (const jobs::Staged& s : cast) head.push_back(jobs::project(camera, eyes(s)));
      if (shot.kind == jobs::Shot::Kind::Master) {
        for (size_t i = 0; i < cast.size(); ++i) {
          for (const glm::vec3& p : {cast[i].crown, cast[i].feet + glm::vec3(0.0f, 0.5f * cast[i].height, 0.0f)}) {
            const jobs::ScreenPoint sp = jobs::project(camera, p);
            EXPECT_TRUE(sp.inFront && std::abs(sp.ndc.x) < 1.0f && std::abs(sp.ndc.y) < 1.0f) << what << ": person " << i << " not in frame";
          }
        }
      }
      if (shot.kind == jobs::Shot::Kind::Single) {
        ASSERT_TRUE(head[shot.subject].inFront) << what;
        EXPECT_LT(std::abs(head[shot.subject].ndc.x), 0.35f) << what;
        EXPECT_GT(head[shot.subject].ndc.y, 0.0f) << what << ": eyes in the upper half";
        EXPECT_LT(head[shot.subject].ndc.y, 0.7f) << what;
      }
      // The first two people's sides, wherever both are in front of the lens.
      if (head[0].inFront && head[1].inFront) {
        EXPECT_LT(head[0].ndc.x, head[1].ndc.x) << what << ": the first person crossed to the right";
      }
    }
  }
}

// prosody plan lists a task per camera; prosody bake renders each camera's MP4, the scene's length
// with its mixed sound, and the timeline beside them; a task index renders one camera alone.
TEST(Scene, ATwoPersonSceneBakesEveryCameraWithItsSound) {
  const auto dir = test::scratchDir("scene_bake");
  json scene = twoPeople();
  scene["width"] = 96;
  scene["height"] = 54;
  scene["fps"] = 10;
  scene["samples"] = 1;
  scene["lines"].erase(2);
  scene["lines"][1]["audio"] = test::sharedData("video/grid/grid_lbax4n.mpg").string();
  PROSODY_REQUIRE_DATA(std::filesystem::path(scene["lines"][1]["audio"].get<std::string>()));
  std::ofstream(dir / "scene.json") << json{{"version", 1}, {"outDir", "out"}, {"scene", scene}}.dump(1);
  const auto plan = test::runProsody({"plan", (dir / "scene.json").string()});
  ASSERT_EQ(plan.exitCode, 0) << plan.err;
  EXPECT_EQ(plan.out, "0\tmaster\n1\tsingle_anna\n2\tsingle_ben\n3\tover_ben_anna\n4\tover_anna_ben\n5\tcut\n");
  const auto one = test::runProsody({"bake", (dir / "scene.json").string(), "--task-index", "3", "-q"});
  ASSERT_EQ(one.exitCode, 0) << one.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out/sc_over_ben_anna.mp4"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/sc_master.mp4")) << "a task renders its camera alone";
  const std::string alone = test::readFile(dir / "out/sc_over_ben_anna.mp4");
  const auto all = test::runProsody({"bake", (dir / "scene.json").string(), "-q"});
  ASSERT_EQ(all.exitCode, 0) << all.err;
  EXPECT_TRUE(test::readFile(dir / "out/sc_over_ben_anna.mp4") == alone) << "a camera rendered alone and with the others: the same bytes";
  const json record = json::parse(test::readFile(dir / "out/sc.scene.json"));
  const double gap = record["lines"][1]["start"].get<double>() - record["lines"][0]["end"].get<double>();
  EXPECT_GE(gap, 0.3);
  EXPECT_LE(gap, 0.6);
  const double seconds = record["seconds"].get<double>();
  EXPECT_NEAR(seconds, record["lines"][1]["end"].get<double>() + 0.5, 0.01);
  for (const char* camera : {"master", "single_anna", "single_ben", "over_ben_anna", "over_anna_ben"}) {
    const auto mp4 = dir / "out" / (std::string("sc_") + camera + ".mp4");
    ASSERT_TRUE(std::filesystem::exists(mp4)) << camera;
    const std::string streams = test::commandOutput("ffprobe -v error -show_entries stream=codec_type,duration -of csv=p=0 '" + mp4.string() + "'");
    EXPECT_NE(streams.find("video"), std::string::npos) << camera << ": " << streams;
    EXPECT_NE(streams.find("audio"), std::string::npos) << camera << ": " << streams;
    const std::string duration = test::commandOutput("ffprobe -v error -select_streams v:0 -show_entries stream=duration -of csv=p=0 '" + mp4.string() + "'");
    EXPECT_NEAR(std::stod(duration), seconds, 0.15) << camera;
  }
  const auto status = test::runProsody({"status", (dir / "scene.json").string()});
  EXPECT_EQ(status.exitCode, 0) << status.out;
  EXPECT_NE(status.out.find("5 cameras and the cut: 6 done, 0 missing"), std::string::npos) << status.out;
  expectTheCutIsItsCameras(dir / "out", record);
}

// The renderer of a scene's camera under the validation layer: silent, and the frame's people
// where the staging put them.
TEST(Scene, ASceneRendersUnderTheValidationLayerWithoutAMessage) {
  json scene = twoPeople();
  scene["width"] = 64;
  scene["height"] = 36;
  scene["fps"] = 5;
  scene["lines"].erase(1);
  scene["lines"].erase(1);
  const jobs::DialogueScene s = parsed(scene);
  const auto dir = test::scratchDir("scene_validation");
  jobs::SceneShotRequest req;
  req.out = dir / "master.mp4";
  req.validation = true;
  const jobs::SceneShotResult r = jobs::renderSceneShot(s, 0, req);
  EXPECT_EQ(r.validationMessages, 0u);
  EXPECT_GT(r.frames, 10u);
  ASSERT_EQ(r.cast.size(), 2u);
  EXPECT_NEAR(glm::distance(r.cast[0].feet, r.cast[1].feet), 1.2f, 0.05f);
  EXPECT_TRUE(std::filesystem::exists(req.out));
}

// The listener listens: nods in the speaker's pauses and at phrase ends, 1 to 4 per 10 s of the
// other's speech, never two within the cooldown, a mouth that stays shut while the other speaks
// and eyes on the speaker; the speaker's mouth moves in its own lines, and it looks away as a turn
// begins and back before it ends.
TEST(Scene, TheListenerNodsInTheSpeakersPausesWithItsMouthShut) {
  json scene = twoPeople();
  scene["width"] = 64;
  scene["height"] = 36;
  scene["fps"] = 10;
  scene["samples"] = 1;
  const jobs::DialogueScene s = parsed(scene);
  const auto dir = test::scratchDir("scene_listening");
  jobs::SceneShotRequest req;
  req.out = dir / "master.mp4";
  const jobs::SceneShotResult r = jobs::renderSceneShot(s, 0, req);
  ASSERT_EQ(r.backchannelNods.size(), 2u);
  ASSERT_EQ(r.aperture.size(), 2u);
  const double fps = 10.0;
  for (size_t listener = 0; listener < 2; ++listener) {
    double otherSpeech = 0.0;
    std::vector<std::pair<double, double>> theirs, own;
    for (size_t l = 0; l < s.lines.size(); ++l) {
      if (s.lines[l].speaker == listener) own.emplace_back(r.timeline[l].start, r.timeline[l].end);
      if (s.lines[l].speaker != listener) {
        theirs.emplace_back(r.timeline[l].start, r.timeline[l].end);
        otherSpeech += r.timeline[l].end - r.timeline[l].start;
      }
    }
    const std::vector<double>& nods = r.backchannelNods[listener];
    const double per10 = 10.0 * double(nods.size()) / otherSpeech;
    EXPECT_GE(per10, 1.0) << "listener " << listener << ": " << nods.size() << " nods in " << otherSpeech << " s of the other's speech";
    EXPECT_LE(per10, 4.0) << "listener " << listener;
    for (size_t k = 0; k < nods.size(); ++k) {
      if (k > 0) {
        EXPECT_GE(nods[k] - nods[k - 1], 3.0 - 1e-9) << "listener " << listener << ": nods inside the cooldown";
      }
      // In (or at the end of) one of the other's lines, and not in the listener's own.
      EXPECT_TRUE(std::any_of(theirs.begin(), theirs.end(), [&](auto span) { return nods[k] > span.first && nods[k] <= span.second + 0.25; }))
          << "listener " << listener << ": a nod at " << nods[k] << " s outside the other's lines";
      EXPECT_FALSE(std::any_of(own.begin(), own.end(), [&](auto span) { return nods[k] > span.first + 0.25 && nods[k] < span.second; }))
          << "listener " << listener << ": nodding along to its own line";
    }
    // The mouth: shut while the other speaks (but for the 0.1 s the lip sync reads ahead), open in its own lines.
    size_t openWhileListening = 0, openWhileSpeaking = 0, listeningFrames = 0;
    for (size_t f = 0; f < r.aperture[listener].size(); ++f) {
      const double t = double(f) / fps;
      const bool speaking = std::any_of(own.begin(), own.end(), [&](auto span) { return t > span.first - 0.1 && t < span.second + 0.1; });
      if (speaking) {
        openWhileSpeaking += r.aperture[listener][f] > 0.05f;
      } else {
        ++listeningFrames;
        openWhileListening += r.aperture[listener][f] > 0.05f;
      }
    }
    EXPECT_EQ(openWhileListening, 0u) << "listener " << listener << ": the mouth opened in " << openWhileListening << " of " << listeningFrames
                                      << " frames of listening";
    EXPECT_GT(openWhileSpeaking, 10u) << "listener " << listener << ": the mouth never opened in its own lines";
    // The gaze: on the speaker while listening (within 10 degrees in at least 90% of the frames);
    // away as its own turns of 2 s or more begin, and back on the listener by their last second.
    ASSERT_EQ(r.gazeAway.size(), 2u);
    const std::vector<float>& away = r.gazeAway[listener];
    size_t onSpeaker = 0, listened = 0;
    for (size_t f = 0; f < away.size(); ++f) {
      const double t = double(f) / fps;
      if (std::any_of(theirs.begin(), theirs.end(), [&](auto span) { return t >= span.first && t < span.second; })) {
        ++listened;
        onSpeaker += away[f] < 10.0f;
      }
    }
    EXPECT_GE(double(onSpeaker), 0.9 * double(listened)) << "listener " << listener;
    for (const auto& [start, end] : own) {
      if (end - start < 2.0) continue;
      float most = 0.0f;
      for (size_t f = size_t(start * fps); f < away.size() && double(f) / fps < start + 1.5; ++f) most = std::max(most, away[f]);
      EXPECT_GT(most, 15.0f) << "speaker " << listener << ": no look away as its turn at " << start << " s begins";
      for (size_t f = size_t((end - 1.0) * fps); f < away.size() && double(f) / fps < end; ++f)
        EXPECT_LT(away[f], 1.0f) << "speaker " << listener << ": not back on the listener at " << double(f) / fps << " s";
    }
  }
}
