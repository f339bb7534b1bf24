#include "jobs/review/feature_table.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "animation/audio/loudness.h"
#include "jobs/base/error.h"
#include "jobs/base/files.h"
#include "jobs/media/output.h"

namespace prosody::jobs {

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
    writeJsonAtomically(path, doc);
    return;
  }
  if (ext == ".csv") {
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

}  // namespace prosody::jobs
