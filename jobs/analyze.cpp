#include "jobs/analyze.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "animation/audio/loudness.h"
#include "jobs/audio_decode.h"
#include "jobs/error.h"
#include "jobs/output.h"

namespace prosody::jobs {

audio::AnalysisMode parseAnalysisMode(const std::string& name) {
  if (name == "robust") return audio::AnalysisMode::Robust;
  if (name == "faithful") return audio::AnalysisMode::Faithful;
  throw Error(Exit::Usage, "--mode " + name + ": expected faithful or robust");
}

void writeFeatureTable(const std::filesystem::path& path, const audio::FeatureTrack& track, const std::string& audioName) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const audio::FeatureSettings& s = track.settings;
  std::ostringstream out;
  out.precision(6);
  if (ext == ".json") {
    nlohmann::ordered_json doc;
    doc["audio"] = audioName;
    doc["mode"] = std::string(audio::modeName(s.mode));
    doc["fps"] = s.fps;
    doc["sampleRate"] = track.sampleRate;
    doc["frameCount"] = track.frames.size();
    doc["window"] = {{"samples", s.fftSize}, {"endOffsetSeconds", track.windowEndOffsetSeconds}};
    if (s.mode == audio::AnalysisMode::Faithful) doc["polls"] = {{"rate", s.browserFrameRate}, {"renderQuantum", s.renderQuantum}};
    size_t speechFrames = 0;
    for (const audio::FeatureFrame& f : track.frames) speechFrames += f.speech;
    // Faithful mode reports the detector; only the robust mode's cues are gated by it.
    doc["voiceActivity"] = {{"gates", s.mode == audio::AnalysisMode::Robust && s.voiceActivity},
                            {"speechSeconds", double(speechFrames) / s.fps}};
    doc["pitchBaselineHz"] = track.pitchBaselineHz;
    doc["loudnessGain"] = track.loudnessGain;
    doc["thresholds"] = {{"movingAverageFrames", s.movingAverageFrames}, {"peakRatio", s.peakRatio},
                         {"emphasisRatio", s.emphasisRatio},             {"onsetRise", s.onsetRise},
                         {"pauseRms", s.pauseRms},                       {"pauseSeconds", s.pauseSeconds},
                         {"speechThreshold", s.speechThreshold},         {"phraseBreakSeconds", s.phraseBreakSeconds}};
    nlohmann::ordered_json frames = nlohmann::ordered_json::array();
    for (size_t i = 0; i < track.frames.size(); ++i) {
      const audio::FeatureFrame& f = track.frames[i];
      frames.push_back({{"frame", i}, {"time", double(i) / s.fps}, {"rms", f.rms}, {"loudness", f.loudness}, {"rmsAverage", f.rmsAverage},
                        {"envelope", f.envelope}, {"peak", f.peak}, {"emphasis", f.emphasis}, {"pitchHz", f.pitchHz},
                        {"voiced", f.voiced}, {"pitchConfidence", f.pitchConfidence}, {"semitones", f.semitones},
                        {"low", f.low}, {"mid", f.mid}, {"high", f.high}, {"broadband", f.broadband},
                        {"pause", f.pause}, {"phraseBreak", f.phraseBreak}, {"speechProbability", f.speechProbability},
                        {"speech", f.speech}});
      if (s.mode == audio::AnalysisMode::Faithful)
        frames.back()["bandBytes"] = {{"low", f.bandBytes[0]}, {"mid", f.bandBytes[1]}, {"high", f.bandBytes[2]}};
    }
    doc["frames"] = std::move(frames);
    out << doc.dump(1) << "\n";
  } else if (ext == ".csv") {
    out << "frame,time,rms,loudness,rmsAverage,envelope,peak,emphasis,pitchHz,voiced,pitchConfidence,semitones,low,mid,high,"
           "broadband,pause,phraseBreak,speechProbability,speech\n";
    for (size_t i = 0; i < track.frames.size(); ++i) {
      const audio::FeatureFrame& f = track.frames[i];
      out << i << ',' << double(i) / s.fps << ',' << f.rms << ',' << f.loudness << ',' << f.rmsAverage << ',' << f.envelope << ',' << f.peak << ','
          << f.emphasis << ',' << f.pitchHz << ',' << f.voiced << ',' << f.pitchConfidence << ',' << f.semitones << ','
          << f.low << ',' << f.mid << ',' << f.high << ',' << f.broadband << ',' << f.pause << ',' << f.phraseBreak << ','
          << f.speechProbability << ',' << f.speech << '\n';
    }
  } else {
    throw Error(Exit::Usage, "--out " + path.string() + ": expected a .json or .csv file");
  }
  const std::string text = out.str();
  writeFileAtomically(path, text.data(), text.size());
}

int runAnalyze(const AnalyzeOptions& o) {
  if (!(o.fps >= 1.0 && o.fps <= 240.0)) throw Error(Exit::Usage, "--fps: expected 1..240 frames per second");
  const std::filesystem::path out(o.out);
  std::string ext = out.extension().string();
  if (ext != ".json" && ext != ".csv") throw Error(Exit::Usage, "--out " + o.out + ": expected a .json or .csv file");
  if (!o.plot.empty() && std::filesystem::path(o.plot).extension() != ".png")
    throw Error(Exit::Usage, "--plot " + o.plot + ": expected a .png file");
  if (o.contextRate != 44100 && o.contextRate != 48000) throw Error(Exit::Usage, "--context-rate: expected 44100 or 48000");
  if (!(o.pollRate >= o.fps && o.pollRate <= 1000.0)) throw Error(Exit::Usage, "--poll-rate: expected the frame rate .. 1000 polls per second");
  DecodedAudio decoded = decodeAudio(o.audio, o.contextRate);
  audio::FeatureSettings settings;
  settings.mode = o.mode;
  settings.fps = o.fps;
  settings.browserFrameRate = o.pollRate;
  if (o.mode == audio::AnalysisMode::Faithful) toWebAudioPcm16(decoded);
  const auto t0 = std::chrono::steady_clock::now();
  const audio::FeatureTrack track = audio::analyzeFeatures(
      decoded.mono, decoded.sampleRate, audio::frameCountFor(decoded.mono.size(), decoded.sampleRate, o.fps), settings);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string name = std::filesystem::path(o.audio).filename().string();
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

}  // namespace prosody::jobs
