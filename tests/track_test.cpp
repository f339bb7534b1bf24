// The actor's track on real footage nobody here made (GRID), and the review's comparison with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "animation/review_metrics.h"
#include "jobs/base/files.h"
#include "jobs/characters/character.h"
#include "jobs/characters/mannequin.h"
#include "jobs/review/actor_track.h"
#include "tests/support.h"

using namespace prosody;
using nlohmann::json;

namespace {

const char* kGrid[] = {"grid_id2_vcd_swwp2s", "grid_bbaf2n", "grid_brbk7n", "grid_lbax4n", "grid_lbbc2a", "grid_lwbsza"};

std::filesystem::path grid(const std::string& name) { return test::sharedData("video/grid/" + name + ".mpg"); }

bool ffmpeg(const std::string& args) { return std::system(("ffmpeg -v error -y " + args + " > /dev/null 2>&1").c_str()) == 0; }

}  // namespace

// GRID was recorded in sync: the actor's mouth follows the footage's own sound within one frame
// (40 ms) on every shared clip, with a face in every frame.
TEST(Track, GridActorsAreInSyncWithTheirOwnSound) {
  PROSODY_REQUIRE_DATA(grid(kGrid[0]));
  const auto dir = test::scratchDir("track_grid");
  for (const char* clip : kGrid) {
    const auto out = dir / (std::string(clip) + ".json");
    const auto r = test::runProsody({"track", "--reference", grid(clip).string(), "--out", out.string(), "-q"});
    ASSERT_EQ(r.exitCode, 0) << clip << ": " << r.err;
    const json t = json::parse(test::readFile(out));
    EXPECT_EQ(t["frames"].size(), 75u) << clip;  // 3 s at 25 fps
    EXPECT_GE(t["faceShare"].get<double>(), 0.95) << clip;
    ASSERT_TRUE(t["audioSync"].is_object()) << clip;
    EXPECT_LE(std::abs(t["audioSync"]["offsetMs"].get<double>()), 40.0) << clip << ": " << t["audioSync"].dump();
    EXPECT_GT(t["audioSync"]["r"].get<double>(), 0.2) << clip;
    const json& f = t["frames"][10];
    ASSERT_TRUE(f["face"].get<bool>()) << clip;
    EXPECT_EQ(f["landmarks"].size(), 68u);
    EXPECT_LT(t["detections"].get<int>(), 20) << clip << ": tracked between detections";
  }
}

// Against GRID's word alignment: the mouth opens in the words and is near closed once the
// sentence is over (the speaker's lips rest apart before it, so the silence before is not held to it).
TEST(Track, TheMouthOpensInTheAlignedWordsAndClosesAfter) {
  PROSODY_REQUIRE_DATA(grid(kGrid[0]));
  const auto align = test::sharedData("video/grid/grid_swwp2s.align");
  const auto dir = test::scratchDir("track_align");
  const auto r = test::runProsody({"track", "--reference", grid(kGrid[0]).string(), "--out", (dir / "t.csv").string(), "--plot",
                                   (dir / "t.png").string(), "--align", align.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  double words = 0, after = 0;
  ASSERT_EQ(std::sscanf(r.out.substr(r.out.find("mouth opening")).c_str(),
                        "mouth opening (smoothed, / inter-ocular distance): %lf in the %*d aligned words (%*d frames), %*f in the silence before (%*d), %lf",
                        &words, &after),
            2)
      << r.out;
  EXPECT_GT(words, 0.06) << r.out;
  EXPECT_LT(after, 0.03) << r.out;
  EXPECT_GT(words, 3.0 * after) << r.out;
  const std::string csv = test::readFile(dir / "t.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 76) << "a header and 75 frames";
  EXPECT_GT(std::filesystem::file_size(dir / "t.png"), 10000u);
}

// Footage without a usable face gives partial tracks and a note, never a crash: no face at all, a
// very dark clip, a face that leaves the frame; and a review against it still renders.
TEST(Track, FootageWithoutAFaceIsMarkedNotInvented) {
  PROSODY_REQUIRE_DATA(grid(kGrid[0]));
  const auto dir = test::scratchDir("track_noface");
  ASSERT_TRUE(ffmpeg("-f lavfi -i testsrc=size=320x240:rate=25:duration=2 -f lavfi -i sine=frequency=220:duration=2 -shortest '" +
                     (dir / "noface.mp4").string() + "'"));
  ASSERT_TRUE(ffmpeg("-i '" + grid(kGrid[0]).string() + "' -vf eq=brightness=-0.95 '" + (dir / "dark.mp4").string() + "'"));
  // The frame slides off the face from half way on.
  ASSERT_TRUE(ffmpeg("-i '" + grid(kGrid[0]).string() + "' -vf \"crop=180:288:'min(180,max(0,(t-1.5)*180))':0\" '" + (dir / "leaves.mp4").string() + "'"));
  for (const char* name : {"noface", "dark", "leaves"}) {
    const auto r = test::runProsody({"track", "--reference", (dir / (std::string(name) + ".mp4")).string(), "--out",
                                     (dir / (std::string(name) + ".json")).string()});
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    const json t = json::parse(test::readFile(dir / (std::string(name) + ".json")));
    size_t faces = 0;
    for (const json& f : t["frames"]) {
      faces += f["face"].get<bool>();
      if (!f["face"].get<bool>()) {
        EXPECT_FALSE(f.contains("landmarks")) << name;
      }
    }
    if (std::string(name) == "noface") {
      EXPECT_EQ(faces, 0u);
    }
    if (std::string(name) == "leaves") {
      EXPECT_GT(faces, 20u) << "the first half has the face";
      EXPECT_LT(faces, t["frames"].size()) << "the last frames have none";
    }
  }
  const auto review = test::runProsody({"render", "--reference", (dir / "noface.mp4").string(), "--out", (dir / "review.mp4").string(), "--width",
                                        "64", "--height", "48", "--events", (dir / "events.json").string(), "-q"});
  ASSERT_EQ(review.exitCode, 0) << review.err;
  const json face = json::parse(test::readFile(dir / "events.json"))["review"]["face"];
  EXPECT_FALSE(face["tracked"].get<bool>()) << face.dump();
  EXPECT_NE(face["note"].get<std::string>().find("face in 0%"), std::string::npos) << face.dump();
}

TEST(Track, AMissingLandmarkModelNamesThePackage) {
  PROSODY_REQUIRE_DATA(grid(kGrid[0]));
  const auto dir = test::scratchDir("track_model");
  ::setenv("PROSODY_FACE_LANDMARKS", (dir / "missing.dat").c_str(), 1);
  const auto r = test::runProsody({"track", "--reference", grid(kGrid[0]).string(), "--out", (dir / "t.json").string()});
  ::unsetenv("PROSODY_FACE_LANDMARKS");
  EXPECT_EQ(r.exitCode, 69) << r.err;
  EXPECT_NE(r.err.find("libdlib-data"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "t.json"));
  const auto bad = test::runProsody({"track", "--reference", grid(kGrid[0]).string(), "--out", (dir / "t.txt").string()});
  EXPECT_EQ(bad.exitCode, 64) << bad.err;
}

// The review compares the render with the actor's face: in the event log, with the render's mouth
// in step with the actor's on a GRID clip (audio-only lip sync).
TEST(Track, TheReviewMeasuresTheRenderAgainstTheActorsFace) {
  PROSODY_REQUIRE_DATA(grid("grid_lwbsza"));
  const auto dir = test::scratchDir("track_review");
  const auto r = test::runProsody({"render", "--reference", grid("grid_lwbsza").string(), "--out", (dir / "r.mp4").string(), "--width", "96",
                                   "--height", "64", "--events", (dir / "e.json").string(), "--review-sheet", (dir / "sheet.png").string(),
                                   "--overlay", "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json face = json::parse(test::readFile(dir / "e.json"))["review"]["face"];
  ASSERT_TRUE(face.contains("lipSync")) << face.dump();
  EXPECT_LE(std::abs(face["lipSync"]["offsetMs"].get<double>()), 60.0) << face.dump();
  EXPECT_GE(face["mouthCorrelation"].get<double>(), 0.5) << face.dump();
  EXPECT_GE(face["faceShare"].get<double>(), 0.95);
  for (const char* k : {"nodsPer10s", "headVelocity", "powerAbove3Hz", "brows"}) EXPECT_TRUE(face.contains(k)) << k;
  // The brows compared: the actor's height varies as a face's does (not 0, not a lost track), the
  // render's raises and the line's pitch accents counted (this sentence has none by the yardstick).
  const json& brows = face["brows"];
  EXPECT_GT(brows["actorHeightSd"].get<double>(), 0.002) << brows.dump();
  EXPECT_LT(brows["actorHeightSd"].get<double>(), 0.1) << brows.dump();
  EXPECT_GE(brows["raisesPer10s"]["render"].get<double>(), 0.0) << brows.dump();
  for (const char* k : {"pitchAccents", "raisesOnPitchAccents", "correlation", "bestCorrelation", "bestLagSeconds"}) EXPECT_TRUE(brows.contains(k)) << k;
}

// motion-report --track: the render measured as footage is. A line of speech moves the tracked head
// well above what the tracker reads on the same character rendered over silence (its floor), and
// the brows above theirs.
TEST(Track, MotionReportTracksItsRendersAboveTheTrackersFloor) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  const auto speech = test::sharedData("audio/cmu_arctic_aew_a0002_male_en.wav");
  PROSODY_REQUIRE_DATA(valid);
  PROSODY_REQUIRE_DATA(speech);
  const auto dir = test::scratchDir("track_motion_report");
  const auto silence = dir / "silence.wav";
  ASSERT_EQ(std::system(("ffmpeg -v error -y -f lavfi -i anullsrc=r=16000:cl=mono -t 3 '" + silence.string() + "'").c_str()), 0);
  const auto r = test::runProsody({"motion-report", "--track", "--track-size", "256", "--character", valid.string(), silence.string(), speech.string(), "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  ASSERT_NE(r.out.find("| clip | tracked render"), std::string::npos) << r.out;
  std::map<std::string, std::vector<double>> rows;
  for (const std::vector<std::string>& cells : test::markdownRows(r.out, "| clip | tracked render")) {
    ASSERT_GE(cells.size(), 8u) << cells.front();
    rows[cells[0].substr(1, cells[0].find(' ', 1) - 1)] = {std::stod(cells[1]), std::stod(cells[3]), std::stod(cells[5]), std::stod(cells[7])};
  }
  ASSERT_EQ(rows.size(), 2u) << r.out;
  const auto& still = rows.at("silence.wav");
  const auto& line = rows.at(speech.filename().string());
  EXPECT_GE(line[3], 115.0) << "a face in every frame but a few: " << r.out;
  EXPECT_GE(line[0], 2.0 * still[0]) << "head pitch SD: " << r.out;
  EXPECT_GE(line[1], 2.0 * still[1]) << "head roll SD: " << r.out;
  EXPECT_GT(line[2], still[2]) << "brow height SD: " << r.out;
}

// The issue's target for audio-only lip sync: on at least five of the six GRID clips the render's
// mouth is within 60 ms of the actor's and follows it with r >= 0.5 at lag 0; and each of those
// renders follows its own actor better than the other five (every GRID sentence has the same shape,
// so a stranger's mouth correlates too: 0.27 on average, jobs/review/README.md).
TEST(Track, TheRenderIsInSyncWithFiveOfTheSixGridActors) {
  PROSODY_REQUIRE_DATA(grid(kGrid[0]));
  const auto dir = test::scratchDir("track_grid_sync");
  std::vector<json> tracks;
  for (const char* clip : kGrid) {
    const auto out = dir / (std::string(clip) + ".json");
    const auto t = test::runProsody({"track", "--reference", grid(clip).string(), "--out", out.string(), "-q"});
    ASSERT_EQ(t.exitCode, 0) << clip << ": " << t.err;
    tracks.push_back(json::parse(test::readFile(out)));
    // The statistics it reports, on GRID's readers (still-ish faces reading a sentence): every
    // frame's brow height is a face's (0.2-0.7 inter-ocular distances over the eyes), and the head's
    // and brows' variation sits where the issue measured these speakers.
    EXPECT_NE(t.out.find("brow height SD"), std::string::npos) << t.out;
    for (const json& f : tracks.back()["frames"])
      if (f["face"].get<bool>()) {
        EXPECT_GT(f["browHeight"].get<double>(), 0.2) << clip << " frame " << f["frame"];
        EXPECT_LT(f["browHeight"].get<double>(), 0.7) << clip << " frame " << f["frame"];
      }
    const json& st = tracks.back()["statistics"];
    EXPECT_GT(st["headPitchSd"].get<double>(), 0.2) << clip << ": " << st.dump();
    EXPECT_LT(st["headPitchSd"].get<double>(), 2.0) << clip << ": " << st.dump();
    EXPECT_LT(st["headRollSd"].get<double>(), 2.0) << clip << ": " << st.dump();
    EXPECT_GT(st["browHeightSd"].get<double>(), 0.002) << clip << ": " << st.dump();
    EXPECT_LT(st["browHeightSd"].get<double>(), 0.05) << clip << ": " << st.dump();
  }
  // The actor's mouth at a render frame's time, linear between the footage's frames (25 fps).
  const auto actorMouth = [&](size_t a, double seconds) {
    const json& frames = tracks[a]["frames"];
    const double x = std::clamp(seconds * tracks[a]["fps"].get<double>(), 0.0, double(frames.size() - 1));
    const size_t i = size_t(x), j = std::min(i + 1, frames.size() - 1);
    return (1.0 - (x - double(i))) * frames[i]["mouthOpen"].get<double>() + (x - double(i)) * frames[j]["mouthOpen"].get<double>();
  };
  int inSync = 0;
  std::string summary;
  for (size_t c = 0; c < std::size(kGrid); ++c) {
    const auto events = dir / (std::string(kGrid[c]) + ".events.json");
    const auto r = test::runProsody({"render", "--reference", grid(kGrid[c]).string(), "--out", (dir / "r.mp4").string(), "--width", "96",
                                     "--height", "64", "--events", events.string(), "-q"});
    ASSERT_EQ(r.exitCode, 0) << kGrid[c] << ": " << r.err;
    const json face = json::parse(test::readFile(events))["review"]["face"];
    ASSERT_TRUE(face.contains("lipSync")) << kGrid[c] << ": " << face.dump();
    const double offset = face["lipSync"]["offsetMs"].get<double>(), mouthR = face["mouthCorrelation"].get<double>();
    // The render's aperture, from the lip sync alone, against each actor at lag 0.
    const auto visemes = dir / (std::string(kGrid[c]) + ".visemes.json");
    const auto l = test::runProsody({"lipsync", "--audio", grid(kGrid[c]).string(), "--out", visemes.string(), "-q"});
    ASSERT_EQ(l.exitCode, 0) << l.err;
    const json v = json::parse(test::readFile(visemes));
    const std::vector<float> aperture = v["aperture"].get<std::vector<float>>();
    const double fps = v["fps"].get<double>();
    double own = 0.0, bestStranger = -1.0;
    for (size_t a = 0; a < std::size(kGrid); ++a) {
      std::vector<float> mouth;
      for (size_t i = 0; i < aperture.size(); ++i) mouth.push_back(float(actorMouth(a, double(i) / fps)));
      const double rr = anim::pearson(mouth, aperture);
      if (a == c) own = rr;
      else bestStranger = std::max(bestStranger, rr);
    }
    EXPECT_NEAR(own, mouthR, 0.05) << kGrid[c] << ": the review's mouth correlation is the lip sync's aperture against the actor";
    const bool ok = std::abs(offset) <= 60.0 && mouthR >= 0.5 && own > bestStranger;
    inSync += ok;
    char line[200];
    std::snprintf(line, sizeof line, "%s: %+.0f ms, mouth r %.2f, best stranger %.2f%s\n", kGrid[c], offset, mouthR, bestStranger, ok ? "" : " (not in sync)");
    summary += line;
  }
  EXPECT_GE(inSync, 5) << summary;
}

// The review measures the head the performance nods: a character whose head joint is found only
// through the job's bone map is compared with the actor's head too (the review once looked the head
// up by name alone and said "the character has no head bone").
TEST(Track, TheReviewMeasuresTheHeadTheBoneMapNames) {
  PROSODY_REQUIRE_DATA(grid("grid_lwbsza"));
  const auto dir = test::scratchDir("track_bone_map");
  const std::vector<uint8_t> glb = test::editGlbJson(jobs::mannequinGlb(), [](json& doc) {
    for (json& node : doc["nodes"])
      if (node.value("name", "") == "head") node["name"] = "cranium";
  });
  jobs::writeFileAtomically(dir / "renamed.glb", glb.data(), glb.size());
  ASSERT_FALSE(jobs::humanoidRig(jobs::importCharacter(dir / "renamed.glb")).has(anim::Bone::Head)) << "the name alone must not find it";
  const std::string bones = R"({"head": "cranium"})";
  jobs::writeFileAtomically(dir / "bones.json", bones.data(), bones.size());
  const auto r = test::runProsody({"render", "--reference", grid("grid_lwbsza").string(), "--character", (dir / "renamed.glb").string(),
                                   "--bone-map", (dir / "bones.json").string(), "--out", (dir / "r.mp4").string(), "--width", "96",
                                   "--height", "64", "--events", (dir / "e.json").string(), "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json face = json::parse(test::readFile(dir / "e.json"))["review"]["face"];
  EXPECT_FALSE(face.contains("note")) << face.dump();
  for (const char* k : {"nodsPer10s", "headVelocity", "powerAbove3Hz"}) EXPECT_TRUE(face.contains(k)) << k << " " << face.dump();
}

// A track made once is reused at any rate (the review of footage already tracked): frame i shows the
// track's frame at or before i / fps, its measures interpolated towards the next where both have a
// face; faceless frames stay faceless, never invented.
TEST(Track, ATrackIsResampledAtAnyRate) {
  jobs::ActorTrack t;
  t.fps = 25.0;
  for (int i = 0; i < 75; ++i) {
    jobs::FaceFrame f;
    f.time = i / 25.0;
    f.face = i % 10 != 3;
    f.mouthOpen = f.face ? float(i) : 0.0f;
    t.frames.push_back(f);
  }
  const jobs::ActorTrack same = jobs::resampleTrack(t, 25.0);
  ASSERT_EQ(same.frames.size(), 75u);
  const jobs::ActorTrack fast = jobs::resampleTrack(t, 50.0);
  ASSERT_EQ(fast.frames.size(), 150u);
  ASSERT_EQ(fast.smoothMouthOpen.size(), 150u);
  EXPECT_DOUBLE_EQ(fast.fps, 50.0);
  for (size_t j = 0; j < fast.frames.size(); ++j) {
    const size_t k = j / 2;
    const bool between = j % 2 == 1 && k + 1 < 75 && t.frames[k].face && t.frames[k + 1].face;
    EXPECT_EQ(fast.frames[j].face, t.frames[k].face) << j;
    EXPECT_FLOAT_EQ(fast.frames[j].mouthOpen, between ? float(k) + 0.5f : t.frames[k].mouthOpen) << j;
    EXPECT_DOUBLE_EQ(fast.frames[j].time, double(j) / 50.0);
  }
  const jobs::ActorTrack slow = jobs::resampleTrack(t, 10.0);
  ASSERT_EQ(slow.frames.size(), 30u);
  EXPECT_FLOAT_EQ(slow.frames[7].mouthOpen, 17.5f);  // 0.7 s: half way from frame 17 to 18
  EXPECT_DOUBLE_EQ(slow.faceShare(), 1.0);            // every 2.5th frame (0, 2, 5, 7, ...) misses the faceless 3, 13, ...
  // 25 fps footage at 30 fps: no two samples repeat a value while the mouth keeps moving.
  const jobs::ActorTrack video = jobs::resampleTrack(t, 30.0);
  for (size_t j = 1; j < video.frames.size(); ++j)
    if (video.frames[j].face && video.frames[j - 1].face && t.frames[std::min<size_t>(74, j * 25 / 30 + 1)].face) {
      EXPECT_NE(video.frames[j].mouthOpen, video.frames[j - 1].mouthOpen) << j;
    }
}

// Two speakers side by side: the track follows one face from start to end (the largest at the
// first detection, then the one nearest the last), never jumping between them.
TEST(Track, TwoFacesAreFollowedOneAtATime) {
  PROSODY_REQUIRE_DATA(grid(kGrid[1]));
  const auto dir = test::scratchDir("track_two");
  const auto clip = dir / "two.mp4";
  ASSERT_TRUE(ffmpeg("-t 1.5 -i '" + grid(kGrid[1]).string() + "' -t 1.5 -i '" + grid(kGrid[3]).string() +
                     "' -filter_complex '[0:v][1:v]hstack' -an '" + clip.string() + "'"));
  const auto r = test::runProsody({"track", "--reference", clip.string(), "--out", (dir / "two.json").string(), "-q"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json t = json::parse(test::readFile(dir / "two.json"));
  ASSERT_GE(t["frames"].size(), 37u);
  const double width = t["width"].get<double>();
  double first = -1.0;
  size_t faces = 0;
  for (const json& f : t["frames"]) {
    if (!f["face"].get<bool>()) continue;
    ++faces;
    const double centre = f["box"][0].get<double>() + f["box"][2].get<double>() / 2.0;
    if (first < 0.0) first = centre;
    EXPECT_LT(std::abs(centre - first), width / 8.0) << "the box jumped to the other face";
  }
  EXPECT_GE(double(faces), 0.9 * double(t["frames"].size()));
}

// A profile view: the frontal detector finds no face, so every frame is marked faceless (never a
// guessed face) and the review says so in one note; a three-quarter view of the same head is tracked
// throughout, turned the way the camera was. The views are renders of the VALID avatar with the
// camera turned about it (--camera-turn), as a director matches the angle the actor was filmed from.
TEST(Track, AProfileIsMarkedFacelessAndAThreeQuarterViewIsTracked) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(valid);
  PROSODY_REQUIRE_DATA(grid(kGrid[3]));
  const auto dir = test::scratchDir("track_profile");
  const auto audio = dir / "line.wav";
  ASSERT_TRUE(ffmpeg("-t 1.5 -i '" + grid(kGrid[3]).string() + "' -vn '" + audio.string() + "'"));
  double frontYaw = 0.0;
  for (const char* turn : {"0", "30", "90"}) {
    const auto view = dir / (std::string("turn") + turn + ".mp4");
    const auto made = test::runProsody({"render", "--character", valid.string(), "--audio", audio.string(), "--camera", "closeup", "--camera-turn",
                                        turn, "--gaze", "0", "1.6", "3", "--width", "320", "--height", "240", "--out", view.string(), "-q"});
    ASSERT_EQ(made.exitCode, 0) << turn << ": " << made.err;
    const auto r = test::runProsody({"track", "--reference", view.string(), "--out", (dir / (std::string(turn) + ".json")).string(), "-q"});
    ASSERT_EQ(r.exitCode, 0) << turn << ": " << r.err;
    const json t = json::parse(test::readFile(dir / (std::string(turn) + ".json")));
    ASSERT_EQ(t["frames"].size(), 45u) << turn;
    size_t faces = 0;
    double yaw = 0.0;
    for (const json& f : t["frames"]) {
      if (!f["face"].get<bool>()) {
        EXPECT_FALSE(f.contains("landmarks")) << turn;
        continue;
      }
      ++faces;
      yaw += f["yaw"].get<double>();
    }
    if (std::string(turn) == "90") {
      EXPECT_EQ(faces, 0u) << "a profile is not a frontal face";
      continue;
    }
    EXPECT_EQ(faces, 45u) << turn;
    yaw /= double(std::max<size_t>(faces, 1));
    if (std::string(turn) == "0") frontYaw = yaw;
    // Turned 30 degrees towards its left, the head reads 30 degrees more yaw, within the generic
    // face model's error (it reads 45 here).
    if (std::string(turn) == "30") {
      EXPECT_NEAR(yaw - frontYaw, 30.0, 20.0);
    }
  }
  const auto review = test::runProsody({"render", "--audio", audio.string(), "--reference", (dir / "turn90.mp4").string(), "--width", "64",
                                        "--height", "48", "--out", (dir / "review.mp4").string(), "--events", (dir / "events.json").string(), "-q"});
  ASSERT_EQ(review.exitCode, 0) << review.err;
  const json face = json::parse(test::readFile(dir / "events.json"))["review"]["face"];
  EXPECT_FALSE(face["tracked"].get<bool>()) << face.dump();
  EXPECT_NE(face["note"].get<std::string>().find("a face in 0%"), std::string::npos) << face.dump();
}

// The synthetic check: a render of a human face (the VALID avatar, a scanned head the detector
// finds) used as the "actor" must give its own mouth and nods back. The review's render is the same
// performance (same character, audio and plan), so the truth is known: the mouth at lag 0 (r >= 0.85,
// offset within one frame), and the head's pitch velocity correlated at lag 0 with its best lag
// within 100 ms (the tracker's pitch jitters by about a degree a frame against 2-5 degree nods).
// Roll is not held to it: the tilts' 2-4 degrees drift too slowly to rise above that jitter in 3 s.
TEST(Track, ARenderUsedAsTheReferenceGivesItsOwnMouthAndNodsBack) {
  const auto valid = test::sharedData("characters/VALID_Black_M_1_Default.glb");
  PROSODY_REQUIRE_DATA(valid);
  PROSODY_REQUIRE_DATA(grid(kGrid[3]));
  const auto dir = test::scratchDir("track_synthetic");
  const auto actor = dir / "actor.mp4";
  const auto made = test::runProsody({"render", "--character", valid.string(), "--audio", grid(kGrid[3]).string(), "--camera", "closeup",
                                      "--width", "480", "--height", "360", "--out", actor.string(), "-q"});
  ASSERT_EQ(made.exitCode, 0) << made.err;
  const auto review = test::runProsody({"render", "--character", valid.string(), "--audio", grid(kGrid[3]).string(), "--reference", actor.string(),
                                        "--camera", "closeup", "--width", "240", "--height", "180", "--out", (dir / "review.mp4").string(),
                                        "--events", (dir / "events.json").string(), "-q"});
  ASSERT_EQ(review.exitCode, 0) << review.err;
  const json face = json::parse(test::readFile(dir / "events.json"))["review"]["face"];
  ASSERT_TRUE(face.contains("lipSync")) << "no comparison: " << face.dump();
  EXPECT_GE(face["faceShare"].get<double>(), 0.95) << face.dump();
  EXPECT_LE(std::abs(face["lipSync"]["offsetMs"].get<double>()), 34.0) << face.dump();
  EXPECT_GE(face["mouthCorrelation"].get<double>(), 0.85) << face.dump();
  EXPECT_GE(face["headVelocity"]["pitch"]["correlation"].get<double>(), 0.25) << face.dump();
  EXPECT_LE(std::abs(face["headVelocity"]["pitch"]["bestLagSeconds"].get<double>()), 0.1) << face.dump();
}
