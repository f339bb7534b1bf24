// `prosody motion-report`: the method's measured targets for the performance on real speech, one
// row per clip, as a Markdown table. Pure computation (no rendering), so it runs in seconds.
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <complex>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "animation/audio/loudness.h"
#include "animation/review_metrics.h"
#include "animation/rig.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/cli/commands.h"
#include "jobs/runner/params_json.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/output.h"
#include "jobs/review/actor_track.h"
#include "jobs/runner/render_line.h"

namespace prosody::jobs {
namespace {

struct ClipReport {
  std::string name;
  double seconds = 0.0, speechSeconds = 0.0;
  int gestures = 0, maxGesturesIn10s = 0, nods = 0, peakOnsets = 0, pauses = 0, pausesNeutral = 0;
  double minNodGap = 0.0, worstPauseDegrees = 0.0, highPowerShare = 0.0, fastFrameShare = 0.0;
  // The statistics `prosody track` gives for footage, from the render's own poses.
  double pitchSd = 0.0, yawSd = 0.0, rollSd = 0.0, speedMedian = 0.0, speed90 = 0.0, browSd = 0.0;
  int browRaises = 0, raisesNearAccent = 0, raisesInPauses = 0, accents = 0;
  int weightShifts = 0, longPauses = 0, longPausesShifted = 0, shiftFramesInSpeech = 0;
};

// Head pitch (> 0 down), yaw and roll in degrees per frame, from the head's turn since the base pose
// in the character's frame (its rotation vector: small angles, no Euler order to choose).
std::array<std::vector<float>, 3> headAngles(const Character& c, const anim::Performance& p, const std::vector<glm::quat>& head) {
  std::array<std::vector<float>, 3> out;
  const anim::HumanoidRig& rig = p.rig();
  if (head.empty()) return out;
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::localToModel(c.skeleton, p.basePose(), model);
  const glm::quat base = anim::rotationOf(model[size_t(rig[anim::Bone::Head])]), facing = characterFacing(c, rig);
  for (const glm::quat& q : head) {
    const glm::dvec3 r = anim::turnDegrees(q, base, facing);
    for (int a = 0; a < 3; ++a) out[size_t(a)].push_back(float(r[a]));
  }
  return out;
}

// Head orientation per frame in model space, from the full pose (all layers).
std::vector<glm::quat> headTrack(const Character& c, const anim::Performance& p) {
  const anim::HumanoidRig rig = humanoidRig(c);
  std::vector<glm::quat> out;
  if (!rig.has(anim::Bone::Head)) return out;
  std::vector<anim::Transform> local(c.skeleton.size());
  std::vector<float> w(c.morphChannels.size());
  std::vector<glm::mat4> model(c.skeleton.size());
  anim::Performance::Scratch scratch;
  for (uint32_t f = 0; f < p.frameCount(); ++f) {
    p.evaluate(f, local, w, scratch);
    anim::localToModel(c.skeleton, local, model);
    out.push_back(anim::rotationOf(model[size_t(rig[anim::Bone::Head])]));
  }
  return out;
}

ClipReport measure(const std::string& audioPath, const Character& character, double fps, const anim::PerformanceParams& params) {
  const DecodedAudio audio = decodeAudio(audioPath);
  PlanOptions o;
  o.fps = fps;
  o.params = params;
  o.gazeTarget = glm::vec3(glm::inverse(frameCamera(character, CameraPreset::Medium, 16.0f / 9.0f).view)[3]);
  const LinePlan plan = planLine(character, audio, o);
  const anim::Performance& p = *plan.performance;
  const auto& frames = plan.features.frames;

  ClipReport r;
  r.name = std::filesystem::path(audioPath).filename().string();
  r.seconds = audio.seconds();
  for (size_t i = 0; i < frames.size(); ++i) {
    r.speechSeconds += frames[i].speech ? 1.0 / fps : 0.0;
    r.peakOnsets += frames[i].peak && (i == 0 || !frames[i - 1].peak);
  }
  std::vector<double> nodTimes;
  for (const anim::PerformanceEvent& e : p.events())
    if (e.kind == "nod") nodTimes.push_back(e.start);
  const PerformanceChecks checks = checkPerformance(p, fps);
  r.gestures = checks.counts.count("gesture") ? checks.counts.at("gesture") : 0;
  r.nods = int(nodTimes.size());
  r.maxGesturesIn10s = checks.maxGesturesIn10s;
  r.pauses = checks.pauses;
  r.pausesNeutral = checks.pausesNeutral;
  r.worstPauseDegrees = checks.worstPauseDegrees;
  r.minNodGap = nodTimes.size() > 1 ? 1e9 : 0.0;
  for (size_t i = 1; i < nodTimes.size(); ++i) r.minNodGap = std::min(r.minNodGap, nodTimes[i] - nodTimes[i - 1]);

  // Head angular velocity (deg/s) per frame, its share of power above 3 Hz, and how often it
  // exceeds 10 deg/s.
  const std::vector<glm::quat> head = headTrack(character, p);
  std::vector<glm::vec3> omega;
  for (size_t i = 1; i < head.size(); ++i) {
    // In double, and by atan2 of the vector part: acos of w near 1 in float quantises small steps
    // (0.02 degrees a frame) into noise, which read as head power above 3 Hz on a still head.
    glm::dquat d = glm::dquat(head[i]) * glm::inverse(glm::dquat(head[i - 1]));
    if (d.w < 0.0) d = -d;
    const glm::dvec3 v(d.x, d.y, d.z);
    const double s = glm::length(v), angle = 2.0 * std::atan2(s, d.w);
    omega.push_back(glm::vec3(s > 0.0 ? v / s * glm::degrees(angle) * fps : glm::dvec3(0.0)));
  }
  if (!omega.empty()) {
    size_t fast = 0;
    for (const glm::vec3& w : omega) fast += glm::length(w) > 10.0f;
    r.fastFrameShare = double(fast) / double(omega.size());
    std::vector<float> axes[3];
    for (const glm::vec3& w : omega)
      for (int a = 0; a < 3; ++a) axes[a].push_back(w[a]);
    const std::span<const float> curves[3] = {axes[0], axes[1], axes[2]};
    r.highPowerShare = anim::powerShareAbove(curves, fps, 3.0);
    std::vector<float> speed;
    for (const glm::vec3& w : omega) speed.push_back(glm::length(w));
    r.speedMedian = audio::quantile(speed, 0.5);
    r.speed90 = audio::quantile(speed, 0.9);
  }
  const auto angles = headAngles(character, p, head);
  r.pitchSd = anim::standardDeviation(angles[0]);
  r.yawSd = anim::standardDeviation(angles[1]);
  r.rollSd = anim::standardDeviation(angles[2]);
  r.browSd = anim::standardDeviation(p.browWeight());

  std::vector<float> semitones;
  std::vector<uint8_t> voiced;
  for (const audio::FeatureFrame& fr : frames) {
    semitones.push_back(fr.semitones);
    voiced.push_back(fr.voiced);
  }
  const std::vector<uint32_t> accents = anim::pitchAccents(semitones, voiced, fps);
  r.accents = int(accents.size());
  const auto pausedAt = [&](double t) { return frames[std::min(frames.size() - 1, size_t(std::lround(t * fps)))].pause; };
  for (const anim::PerformanceEvent& e : p.events()) {
    if (e.kind == "brow") {
      ++r.browRaises;
      bool near = false;
      for (uint32_t a : accents) near = near || std::abs(double(a) / fps - e.peak) <= 0.2 + 1e-9;
      r.raisesNearAccent += near;
      r.raisesInPauses += pausedAt(e.start);
    }
    if (e.kind == "weightShift") ++r.weightShifts;
  }
  const std::span<const float> shift = p.weightShift();
  bool spoken = false;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].pause) spoken = true;
    if (!frames[i].pause && i > 0 && i < shift.size() && shift[i] != shift[i - 1]) ++r.shiftFramesInSpeech;
    if (!frames[i].pause || (i > 0 && frames[i - 1].pause) || !spoken) continue;
    size_t end = i;
    while (end < frames.size() && frames[end].pause) ++end;
    if (double(end - i) / fps < 0.7) continue;
    ++r.longPauses;
    bool shifted = false;
    for (size_t j = i + 1; j < end && j < shift.size(); ++j) shifted = shifted || shift[j] != shift[j - 1];
    r.longPausesShifted += shifted;
  }
  return r;
}

std::filesystem::path makeTemporaryFolder(const std::string& stem) {
  std::string t = (std::filesystem::temp_directory_path() / (stem + "-XXXXXX")).string();
  if (!::mkdtemp(t.data())) throw Error(Exit::IoErr, t + ": cannot make a temporary folder: " + std::strerror(errno));
  return t;
}

// The render tracked as footage is: the line rendered close-up at `size` pixels square with the
// same character, style and seed, then `prosody track`'s tracker over the video.
FaceStatistics trackedRender(const std::string& audioPath, const std::optional<std::filesystem::path>& character,
                             const anim::PerformanceParams& params, const std::string& style, uint32_t size) {
  const std::filesystem::path dir = makeTemporaryFolder("prosody-motion-report");
  const std::filesystem::path video = dir / "render.mp4";
  RenderRequest req;
  req.audio = audioPath;
  req.outputs = {video.string()};
  req.character = character;
  req.width = req.height = size;
  req.camera = CameraPreset::Closeup;
  req.params = params;
  req.style = style;
  try {
    renderLine(req);
    const FaceStatistics st = faceStatistics(trackActor(video));
    std::filesystem::remove_all(dir);
    return st;
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    throw;
  }
}

}  // namespace

int runMotionReport(const MotionReportOptions& o) {
  const std::vector<std::string>& audioFiles = o.audio;
  const std::string& style = o.style;
  const anim::PerformanceParams params = loadParams(style, o.params);  // a bad style or file fails before any clip is measured
  if (audioFiles.empty()) throw Error(Exit::Usage, "motion-report: give one or more audio files");
  const std::optional<std::filesystem::path> characterPath = o.character.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.character);
  const Character character = loadCharacter(characterPath);
  std::ostringstream md;
  md << "| clip | length (s) | speech (s) | gestures | per 10 s of speech | most in any 10 s | nods | closest nods (s) | "
        "nods per peak | pauses > 300 ms neutral within 1 s | head power above 3 Hz | frames head > 10 deg/s |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  double totalGestures = 0.0, totalSpeech = 0.0;
  std::vector<ClipReport> reports;
  for (const std::string& file : audioFiles) {
    const ClipReport& r = reports.emplace_back(measure(file, character, 30.0, params));
    char row[512];
    std::snprintf(row, sizeof(row), "| %s | %.1f | %.1f | %d | %.2f | %d | %d | %.2f | %.2f | %d/%d (worst %.2f deg) | %.1f%% | %.1f%% |\n",
                  r.name.c_str(), r.seconds, r.speechSeconds, r.gestures, r.speechSeconds > 0 ? 10.0 * r.gestures / r.speechSeconds : 0.0,
                  r.maxGesturesIn10s, r.nods, r.minNodGap, r.peakOnsets ? double(r.nods) / r.peakOnsets : 0.0, r.pausesNeutral,
                  r.pauses, r.worstPauseDegrees, 100.0 * r.highPowerShare, 100.0 * r.fastFrameShare);
    md << row;
    totalGestures += r.gestures;
    totalSpeech += r.speechSeconds;
  }
  md << "\n| clip | head pitch SD (deg) | yaw SD | roll SD | head speed median / 90% (deg/s) | brow raises per 10 s of speech | "
        "raises within 200 ms of a pitch accent | raises in pauses | brow weight SD | weight shifts | pauses >= 0.7 s with a shift | "
        "shifting frames in speech |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ClipReport& r : reports) {
    char row[512];
    std::snprintf(row, sizeof(row), "| %s | %.2f | %.2f | %.2f | %.1f / %.1f | %.2f | %d/%d | %d | %.3f | %d | %d/%d | %d |\n", r.name.c_str(),
                  r.pitchSd, r.yawSd, r.rollSd, r.speedMedian, r.speed90, r.speechSeconds > 0 ? 10.0 * r.browRaises / r.speechSeconds : 0.0,
                  r.raisesNearAccent, r.browRaises, r.raisesInPauses, r.browSd, r.weightShifts, r.longPausesShifted, r.longPauses,
                  r.shiftFramesInSpeech);
    md << row;
  }
  if (o.track) {
    md << "\n| clip | tracked render: head pitch SD (deg) | yaw SD | roll SD | head speed median / 90% (deg/s) | brow height SD (/ inter-ocular) | "
          "brow raises per 10 s | frames with a face |\n"
          "|---|---|---|---|---|---|---|---|\n";
    for (const std::string& file : audioFiles) {
      const FaceStatistics st = trackedRender(file, characterPath, params, style, o.trackSize);
      char row[512];
      std::snprintf(row, sizeof(row), "| %s | %.2f | %.2f | %.2f | %.1f / %.1f | %.3f | %.1f | %zu |\n", std::filesystem::path(file).filename().string().c_str(),
                    st.pitchSd, st.yawSd, st.rollSd, st.speedMedian, st.speed90, st.browSd, st.browRaisesPer10s, st.frames);
      md << row;
    }
  }
  char total[160];
  std::snprintf(total, sizeof(total), "\nAll clips: %.2f gestures per 10 s of speech (style %s, 30 fps, %s).\n",
                totalSpeech > 0 ? 10.0 * totalGestures / totalSpeech : 0.0, style.c_str(),
                o.character.empty() ? "built-in mannequin" : std::filesystem::path(o.character).filename().string().c_str());
  md << total;
  const std::string text = md.str();
  std::fputs(text.c_str(), stdout);
  if (!o.out.empty()) writeFileAtomically(o.out, text.data(), text.size());
  return 0;
}

Subcommand addMotionReportCommand(CLI::App& app) {
  auto s = std::make_shared<MotionReportOptions>();
  CLI::App* reportCmd = app.add_subcommand("motion-report", "measure the performance against the method's targets on speech clips");
  reportCmd->add_option("audio", s->audio, "speech clips")->required();
  reportCmd->add_option("--out", s->out, "also write the table to this Markdown file");
  reportCmd->add_option("--style", s->style, "performance style")->capture_default_str();
  reportCmd->add_option("--params", s->params, "params.json: parameter overrides on top of the style");
  reportCmd->add_option("--character", s->character, "a glTF/GLB/VRM character (default: the built-in mannequin)");
  reportCmd->add_flag("--track", s->track, "also render each clip close-up and measure the video with prosody track's tracker (a third table)");
  reportCmd->add_option("--track-size", s->trackSize, "pixels square of the tracked renders")->capture_default_str()->check(CLI::Range(64u, 2048u));
  return {reportCmd, [s] { return runMotionReport(*s); }};
}

}  // namespace prosody::jobs
