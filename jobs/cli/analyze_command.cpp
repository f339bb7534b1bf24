// `prosody analyze`: a line's audio features as a table and a timeline.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "animation/audio/features.h"
#include "jobs/base/error.h"
#include "jobs/base/stop.h"
#include "jobs/base/timecode.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/audio_decode.h"
#include "jobs/review/feature_table.h"

namespace prosody::jobs {

audio::AnalysisMode parseAnalysisMode(const std::string& name, const std::string& option) {
  if (name == "robust") return audio::AnalysisMode::Robust;
  if (name == "faithful") return audio::AnalysisMode::Faithful;
  throw Error(Exit::Usage, option + " " + name + ": expected faithful or robust");
}

int runAnalyze(const AnalyzeOptions& o) {
  if (!(o.fps >= 1.0 && o.fps <= 240.0)) throw Error(Exit::Usage, "--fps: expected 1..240 frames per second");
  const std::filesystem::path out(o.out);
  std::string ext = out.extension().string();
  if (ext != ".json" && ext != ".csv") throw Error(Exit::Usage, "--out " + o.out + ": expected a .json or .csv file");
  if (!o.plot.empty() && std::filesystem::path(o.plot).extension() != ".png")
    throw Error(Exit::Usage, "--plot " + o.plot + ": expected a .png file");
  if (o.contextRate != 44100 && o.contextRate != 48000) throw Error(Exit::Usage, "--context-rate: expected 44100 or 48000");
  // A page polls at requestAnimationFrame's 60 Hz, or at the frame rate where that is higher.
  const double pollRate = o.pollRate.value_or(std::max(60.0, o.fps));
  if (!(pollRate >= o.fps && pollRate <= 1000.0))
    throw Error(Exit::Usage, "--poll-rate: expected the frame rate (" + std::to_string(int(std::ceil(o.fps))) + ") .. 1000 polls per second");
  DecodedAudio decoded = decodeAudio(o.audio, o.contextRate);
  for (const std::string& w : decoded.warnings) std::fprintf(stderr, "prosody: note: %s\n", w.c_str());
  audio::FeatureSettings settings;
  settings.mode = o.mode;
  settings.fps = o.fps;
  settings.browserFrameRate = pollRate;
  if (o.mode == audio::AnalysisMode::Faithful) toWebAudioPcm16(decoded);
  const auto t0 = std::chrono::steady_clock::now();
  const audio::FeatureTrack track = audio::analyzeFeatures(
      decoded.mono, decoded.sampleRate, audio::frameCountFor(decoded.mono.size(), decoded.sampleRate, o.fps), settings);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string name = std::filesystem::path(o.audio).filename().string();
  throwIfStopped(out);  // SIGINT/SIGTERM during the analysis: 75, nothing written
  writeFeatureTable(out, track, name);
  if (!o.plot.empty()) writeTimeline(o.plot, track, decoded.mono, name);
  size_t voiced = 0, peaks = 0, emphasis = 0, pauses = 0, speech = 0;
  for (const audio::FeatureFrame& f : track.frames) {
    speech += f.speech;
    voiced += f.voiced;
    peaks += f.peak;
    emphasis += f.emphasis;
    pauses += f.pause;
  }
  std::fprintf(stderr,
               "analysed %s (%.2f s, %s) in %.3f s: %zu frames, %zu speech (%.1f s), %zu voiced, baseline %.0f Hz, %zu peak / "
               "%zu emphasis frames, %zu pause frames\n",
               name.c_str(), decoded.seconds(), std::string(audio::modeName(o.mode)).c_str(), seconds, track.frames.size(),
               speech, double(speech) / o.fps, voiced, track.pitchBaselineHz, peaks, emphasis, pauses);
  return 0;
}

Subcommand addAnalyzeCommand(CLI::App& app) {
  struct State {
    AnalyzeOptions analyze;
    std::string analyzeMode = "robust", analyzeFps = "30";
  };
  auto s = std::make_shared<State>();
  AnalyzeOptions& analyze = s->analyze;
  CLI::App* analyzeCmd = app.add_subcommand("analyze", "write the per-frame audio features as JSON or CSV, and a timeline PNG");
  analyzeCmd->add_option("--audio", analyze.audio, "the line's audio (any format ffmpeg reads)")->required();
  analyzeCmd->add_option("--out", analyze.out, "features.json or features.csv")->required();
  analyzeCmd->add_option("--plot", analyze.plot, "timeline.png: waveform, RMS, peaks, pitch, bands, pauses");
  analyzeCmd->add_option("--mode", s->analyzeMode, "faithful (Web Audio AnalyserNode) or robust")->capture_default_str();
  analyzeCmd->add_option("--fps", s->analyzeFps, "frames per second of the table (29.97 means 30000/1001)")->capture_default_str();
  analyzeCmd->add_option("--context-rate", analyze.contextRate, "the AudioContext's sample rate: 44100 or 48000")->capture_default_str();
  analyzeCmd->add_option("--poll-rate", analyze.pollRate, "faithful: how often a page polls the analyser (Hz; default 60, or the frame rate if higher)");
  return {analyzeCmd, [s] {
            s->analyze.mode = parseAnalysisMode(s->analyzeMode, "--mode");
            s->analyze.fps = parseFrameRate(s->analyzeFps).value();
            return runAnalyze(s->analyze);
          }};
}

}  // namespace prosody::jobs
