// prosody track: the actor's face, head pose and mouth from a reference video, with the footage's
// own audio-to-mouth offset and, given a GRID word alignment, the mouth in its words and silences.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <unistd.h>

#include "jobs/base/error.h"
#include "jobs/base/stop.h"
#include "jobs/base/timecode.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/subcommands.h"
#include "jobs/review/actor_track.h"
#include "jobs/speech/phoneme_align.h"

namespace prosody::jobs {

int runTrack(const TrackOptions& o) {
  if (o.out.empty() && o.plot.empty()) throw Error(Exit::Usage, "track: give --out actor.json|actor.csv and/or --plot actor.png");
  if (!o.out.empty()) {
    std::string ext = std::filesystem::path(o.out).extension().string();
    if (ext != ".json" && ext != ".csv") throw Error(Exit::Usage, "--out " + o.out + ": expected a .json or .csv file");
  }
  const std::vector<AlignedWord> words = o.align.empty() ? std::vector<AlignedWord>{} : readGridAlign(o.align);
  const auto start = std::chrono::steady_clock::now();
  const bool tty = !o.quiet && ::isatty(STDERR_FILENO);
  // Tracked at the footage's own rate; --fps interpolates the measures to other frame times, as the
  // review does for a render's.
  const ActorTrack native = trackActor(o.reference, [&](uint32_t done, uint32_t total) {
    if (tty && (done % 10 == 0 || done == total)) std::fprintf(stderr, "\rtrack: %u/%u frames", done, total);
  });
  if (tty) std::fprintf(stderr, "\n");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const size_t tracked = native.frames.size();
  const ActorTrack track = resampleTrack(native, o.fps);  // as it is without --fps
  const AudioSync sync = audioSync(track, footageEnvelope(track));
  throwIfStopped(o.out.empty() ? o.plot : o.out);  // SIGINT/SIGTERM while tracking: 75, nothing written
  if (!o.out.empty()) writeActorTrack(o.out, track, sync);
  if (!o.plot.empty()) plotActorTrack(o.plot, track);
  std::printf("%s: %zu frames at %.3f fps (%ux%u), face in %.1f%%, %u detections, %.1f ms a frame\n", o.reference.c_str(), track.frames.size(),
              track.fps, track.width, track.height, 100.0 * track.faceShare(), track.detections, 1000.0 * seconds / double(std::max<size_t>(1, tracked)));
  const FaceStatistics st = faceStatistics(track);
  std::printf("head pitch / yaw / roll SD %.2f / %.2f / %.2f deg, head speed median %.1f, 90%% %.1f deg/s; brow height SD %.3f (/ inter-ocular), "
              "%.1f brow raises per 10 s\n",
              st.pitchSd, st.yawSd, st.rollSd, st.speedMedian, st.speed90, st.browSd, st.browRaisesPer10s);
  if (sync.measured)
    std::printf("audio to mouth: %+.0f ms (r = %.2f; %.2f at 0 ms); > 0: the mouth moves after the sound\n", sync.offsetMs, sync.r, sync.rAtZero);
  if (!words.empty()) {
    // The mouth in the aligned words against the silences before the first and after the last
    // (100 ms kept clear of each edge, where lips part and close around the sound). The two
    // silences are told apart: speakers often part their lips, or breathe in, before speaking.
    double sum[3] = {0, 0, 0};
    int count[3] = {0, 0, 0};
    for (size_t i = 0; i < track.frames.size(); ++i) {
      if (!track.frames[i].face) continue;
      const double t = track.frames[i].time;
      const bool word = std::any_of(words.begin(), words.end(), [&](const AlignedWord& w) { return t >= w.start && t < w.end; });
      const int k = word ? 0 : t < words.front().start - 0.1 ? 1 : t > words.back().end + 0.1 ? 2 : -1;
      if (k < 0) continue;
      sum[k] += track.smoothMouthOpen[i];
      ++count[k];
    }
    const auto mean = [&](int k) { return count[k] ? sum[k] / count[k] : 0.0; };
    std::printf("mouth opening (smoothed, / inter-ocular distance): %.3f in the %zu aligned words (%d frames), %.3f in the silence before (%d), "
                "%.3f in the silence after (%d)\n",
                mean(0), words.size(), count[0], mean(1), count[1], mean(2), count[2]);
  }
  return 0;
}

Subcommand addTrackCommand(CLI::App& app, const ProgressStyle& style) {
  auto s = std::make_shared<WithFps<TrackOptions>>(WithFps<TrackOptions>{{}, ""});
  TrackOptions& track = s->options;
  CLI::App* trackCmd = app.add_subcommand("track", "measure the actor in a reference video: face landmarks, head pose, mouth opening");
  trackCmd->add_option("--reference", track.reference, "the actor's video (any format ffmpeg reads)")->required();
  trackCmd->add_option("--out", track.out, "actor.json or actor.csv: per frame the face box, 68 landmarks, pitch/yaw/roll, mouth opening and width");
  trackCmd->add_option("--plot", track.plot, "actor.png: mouth opening and head pose against time");
  trackCmd->add_option("--align", track.align, "a GRID .align file: report the mouth in its words and silences");
  trackCmd->add_option("--fps", s->fps, "frames per second of the track: tracked at the video's own rate, pose and mouth interpolated to these frame times (default: the video's own)");
  return {trackCmd, [s, &style] {
            if (!s->fps.empty()) s->options.fps = parseFrameRate(s->fps).value();
            s->options.quiet = style.quiet;
            return runTrack(s->options);
          }};
}

}  // namespace prosody::jobs
