// `prosody lipsync` (the viseme track and Rhubarb mouth cues of one line) and `prosody lipsync-report`
// (the lip-sync targets measured on speech clips, one Markdown row each). No rendering.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "animation/audio/features.h"
#include "jobs/base/error.h"
#include "jobs/base/stop.h"
#include "jobs/base/files.h"
#include "jobs/base/timecode.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/subcommands.h"
#include "jobs/media/output.h"
#include "jobs/runner/bake.h"
#include "jobs/speech/lipsync_source.h"
#include "jobs/speech/phoneme_align.h"

namespace prosody::jobs {
namespace {

struct LineLipSync {
  audio::SpeechAnalysis speech;
  audio::FeatureTrack features;
  anim::VisemeTrack track;
  Alignment alignment;
  std::vector<uint8_t> pauses;
  anim::LipSyncMetrics metrics;
  double featureEnvelopeCorrelation = 0.0;
};

LineLipSync analyse(const std::string& audioPath, const std::string& transcript, double fps, double minAlignment = 0.0) {
  const DecodedAudio audio = decodeAudio(audioPath);
  LineLipSync out;
  const uint32_t frames = audio::frameCountFor(audio.mono.size(), audio.sampleRate, fps);
  audio::FeatureSettings settings;
  settings.fps = fps;
  out.speech = audio::analyzeSpeech(audio.mono, audio.sampleRate);
  out.features = audio::analyzeFeatures(audio.mono, audio.sampleRate, frames, settings, &out.speech);
  LipSyncChoice choice;
  choice.transcript = transcript;
  choice.minAlignment = minAlignment;
  choice.onMismatch = OnMismatch::Refuse;
  choice.file = audioPath;
  LipSyncSource mouth = chooseLipSync(audio.mono, audio.sampleRate, out.speech, fps, frames, choice);
  out.track = std::move(mouth.visemes);
  if (mouth.alignment) out.alignment = std::move(*mouth.alignment);
  out.pauses = anim::pauseFrames(out.speech, fps, frames);
  out.metrics = anim::measureLipSync(out.track, anim::speechEnvelope(out.speech, fps, frames), out.pauses);
  // Against the body layers' slower envelope (release 200 ms) too, for comparison.
  std::vector<float> envelope(frames);
  for (uint32_t i = 0; i < frames; ++i) envelope[i] = out.features.frames[i].envelope;
  out.featureEnvelopeCorrelation = anim::measureLipSync(out.track, envelope, out.pauses).envelopeCorrelation;
  return out;
}

nlohmann::json visemeJson(const LineLipSync& l, const std::string& audioPath) {
  using nlohmann::json;
  json names = json::array();
  for (size_t v = 0; v < anim::kVisemeCount; ++v) names.push_back(anim::visemeName(anim::Viseme(v)));
  json frames = json::array(), aperture = json::array();
  for (size_t i = 0; i < l.track.frames.size(); ++i) {
    json row = json::array();
    for (float w : l.track.frames[i]) row.push_back(round3(w));
    frames.push_back(std::move(row));
    aperture.push_back(round3(l.track.aperture[i]));
  }
  json cues = json::array();
  for (const anim::VisemeCue& c : l.track.cues) cues.push_back({{"start", round3(c.start)}, {"end", round3(c.end)}, {"viseme", anim::visemeName(c.viseme)}});
  json words = json::array();
  for (const AlignedWord& w : l.alignment.words) words.push_back({{"word", w.word}, {"start", round3(w.start)}, {"end", round3(w.end)}});
  json phones = json::array();
  for (const anim::PhoneTiming& p : l.alignment.phones) phones.push_back({{"phone", p.phone}, {"start", round3(p.start)}, {"end", round3(p.end)}});
  json pauses = json::array();  // the quiet runs > 200 ms the metrics judge, as [first, last] frames
  for (size_t i = 0; i < l.pauses.size(); ++i)
    if (l.pauses[i] && (i == 0 || !l.pauses[i - 1])) {
      size_t end = i;
      while (end + 1 < l.pauses.size() && l.pauses[end + 1]) ++end;
      pauses.push_back({i, end});
    }
  json doc = {{"audio", std::filesystem::path(audioPath).filename().string()},
                    {"fps", l.track.fps},
                    {"source", l.track.source},
                    {"visemes", names},
                    {"frames", frames},
                    {"aperture", aperture},
                    {"cues", cues},
                    {"words", words},
                    {"phones", phones},
                    {"alignment", l.alignment.words.empty() ? nlohmann::json() : nlohmann::json(alignmentJson(l.alignment.judged, true))},
                    {"pauseFrames", pauses},
                    {"metrics",
                     {{"pauseFrames", l.metrics.pauseFrames},
                      {"closedInPauses", round3(l.metrics.closedInPauses)},
                      {"closedInPausesWithEdges", round3(l.metrics.closedInPausesAll)},
                      {"envelopeCorrelation", round3(l.metrics.envelopeCorrelation)},
                      {"flickerShare", round3(l.metrics.flickerShare)}}}};
  return doc;
}

// Rhubarb's formats: TSV "start<TAB>shape" lines (the last cue's end as a final X), or its JSON.
std::string cueText(const std::vector<anim::MouthCue>& cues, bool json, const std::string& audioPath) {
  if (json) {
    nlohmann::json list = nlohmann::json::array();
    for (const anim::MouthCue& c : cues) list.push_back({{"start", round3(c.start)}, {"end", round3(c.end)}, {"value", std::string(1, c.shape)}});
    const nlohmann::json doc = {{"metadata", {{"soundFile", std::filesystem::path(audioPath).filename().string()},
                                              {"duration", cues.empty() ? 0.0 : round3(cues.back().end)}}},
                                {"mouthCues", list}};
    return doc.dump(2) + "\n";
  }
  std::ostringstream out;
  char line[64];
  for (const anim::MouthCue& c : cues) {
    std::snprintf(line, sizeof(line), "%.2f\t%c\n", c.start, c.shape);
    out << line;
  }
  if (!cues.empty() && cues.back().shape != 'X') {
    std::snprintf(line, sizeof(line), "%.2f\tX\n", cues.back().end);
    out << line;
  }
  return out.str();
}

void writeText(const std::string& path, const std::string& text) { writeFileAtomically(path, text.data(), text.size()); }

}  // namespace

int runLipSync(const LipSyncOptions& o) {
  const LineLipSync l = analyse(o.audio, o.transcript, o.fps, o.minAlignment);
  throwIfStopped(o.out.empty() ? o.cues : o.out);  // SIGINT/SIGTERM during the alignment: 75, nothing written
  if (!o.out.empty()) writeJsonAtomically(o.out, visemeJson(l, o.audio));
  if (!o.cues.empty()) writeText(o.cues, cueText(anim::rhubarbCues(l.track), std::filesystem::path(o.cues).extension() == ".json", o.audio));
  for (const std::string& w : l.alignment.guessed) std::fprintf(stderr, "prosody: transcript: \"%s\" is not in the dictionary; spelled by letter rules\n", w.c_str());
  if (!l.alignment.words.empty())
    std::printf("%s: transcript aligned, score %.2f (threshold %.2f; acoustic gap %.2f nats per speech frame, %.0f%% of words at implausible speed)\n",
                o.audio.c_str(), l.alignment.judged.score, kAlignmentThreshold, l.alignment.judged.acousticGap, 100.0 * l.alignment.judged.implausibleShare);
  std::printf("%s: %zu frames (%s), %zu shapes; pauses closed %.1f%% of %zu frames, opening-envelope r = %.2f, flicker %.1f%%\n",
              o.audio.c_str(), l.track.frames.size(), l.track.source.c_str(), l.track.cues.size(), 100.0 * l.metrics.closedInPauses,
              l.metrics.pauseFrames, l.metrics.envelopeCorrelation, 100.0 * l.metrics.flickerShare);
  return 0;
}

int runLipSyncReport(const std::vector<std::string>& audioFiles, const std::string& gridVideo, const std::string& gridAlign,
                     const std::string& out) {
  if (audioFiles.empty() && gridVideo.empty()) throw Error(Exit::Usage, "lipsync-report: give audio files and/or --grid VIDEO ALIGN");
  std::ostringstream md;
  md << "| clip | mode | length (s) | speech (s) | mouth closed, all frames | frames inside pauses > 200 ms | mouth closed there | with the pause edges | "
        "opening vs speech envelope (r) | vs 200 ms-release envelope (r) | shape runs | flickers < 60 ms |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto row = [&](const std::string& name, const LineLipSync& l) {
    size_t closed = 0, speech = 0;
    for (float w : l.track.openWeight) closed += w < 0.05f;
    for (const audio::FeatureFrame& f : l.features.frames) speech += f.speech;
    const double frames = double(std::max<size_t>(1, l.track.frames.size()));
    char text[512];
    std::snprintf(text, sizeof(text), "| %s | %s | %.1f | %.1f | %.1f%% | %zu | %.1f%% | %.1f%% | %.2f | %.2f | %zu | %.1f%% |\n", name.c_str(),
                  l.track.source.c_str(), double(l.track.frames.size()) / l.track.fps, double(speech) / l.track.fps, 100.0 * double(closed) / frames,
                  l.metrics.pauseFrames, 100.0 * l.metrics.closedInPauses, 100.0 * l.metrics.closedInPausesAll,
                  l.metrics.envelopeCorrelation, l.featureEnvelopeCorrelation, l.metrics.shapeRuns, 100.0 * l.metrics.flickerShare);
    md << text;
  };
  for (const std::string& file : audioFiles) row(std::filesystem::path(file).filename().string(), analyse(file, "", 30.0));

  if (!gridVideo.empty()) {
    const std::vector<AlignedWord> reference = readGridAlign(gridAlign);
    std::string transcript;
    for (const AlignedWord& w : reference) transcript += (transcript.empty() ? "" : " ") + w.word;
    const std::string name = std::filesystem::path(gridVideo).filename().string();
    row(name, analyse(gridVideo, "", 30.0));
    const LineLipSync aligned = analyse(gridVideo, transcript, 30.0);
    row(name, aligned);
    md << "\nWord onsets of \"" << transcript << "\" against " << std::filesystem::path(gridAlign).filename().string() << ":\n\n"
       << "| word | reference (s) | aligned (s) | error (ms) |\n|---|---|---|---|\n";
    double worst = 0.0;
    size_t within = 0;
    for (size_t i = 0; i < reference.size() && i < aligned.alignment.words.size(); ++i) {
      const double err = (aligned.alignment.words[i].start - reference[i].start) * 1000.0;
      worst = std::max(worst, std::abs(err));
      within += std::abs(err) <= 80.0;
      char text[256];
      std::snprintf(text, sizeof(text), "| %s | %.3f | %.3f | %+.0f |\n", reference[i].word.c_str(), reference[i].start,
                    aligned.alignment.words[i].start, err);
      md << text;
    }
    char summary[160];
    std::snprintf(summary, sizeof(summary), "\n%zu of %zu word onsets within 80 ms; worst %.0f ms.\n", within, reference.size(), worst);
    md << summary;
  }
  const std::string text = md.str();
  std::fputs(text.c_str(), stdout);
  if (!out.empty()) writeText(out, text);
  return 0;
}

Subcommand addLipSyncCommand(CLI::App& app) {
  struct State {
    LipSyncOptions lipsync;
    std::string lipsyncTranscriptFile, lipsyncFps = "30";
  };
  auto s = std::make_shared<State>();
  LipSyncOptions& lipsync = s->lipsync;
  CLI::App* lipsyncCmd = app.add_subcommand("lipsync", "write a line's per-frame visemes (JSON) and Rhubarb mouth cues (TSV/JSON)");
  lipsyncCmd->add_option("--audio", lipsync.audio, "the line's audio (any format ffmpeg reads)")->required();
  lipsyncCmd->add_option("--transcript", lipsync.transcript, "what the line says (English): phones aligned to the audio");
  lipsyncCmd->add_option("--transcript-file", s->lipsyncTranscriptFile, "the transcript from a text file");
  lipsyncCmd->add_option("--out", lipsync.out, "visemes.json: 15 Oculus viseme weights per frame, cues, words, metrics");
  lipsyncCmd->add_option("--cues", lipsync.cues, "mouth cues in Rhubarb's shapes A-H, X: cues.tsv or cues.json");
  lipsyncCmd->add_option("--fps", s->lipsyncFps, "frames per second (29.97 means 30000/1001)")->capture_default_str();
  lipsyncCmd->add_option("--min-alignment", lipsync.minAlignment, "refuse (exit 65) a transcript whose alignment scores below this (0 accepts any)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  return {lipsyncCmd, [s] {
            if (!s->lipsyncTranscriptFile.empty()) s->lipsync.transcript = readTranscriptFile(s->lipsyncTranscriptFile);
            if (s->lipsync.out.empty() && s->lipsync.cues.empty()) throw Error(Exit::Usage, "lipsync: give --out and/or --cues");
            s->lipsync.fps = parseFrameRate(s->lipsyncFps).value();
            return runLipSync(s->lipsync);
          }};
}

Subcommand addLipSyncReportCommand(CLI::App& app) {
  struct State {
    std::vector<std::string> lipsyncReportAudio, grid;
    std::string lipsyncReportOut;
  };
  auto s = std::make_shared<State>();
  CLI::App* lipsyncReportCmd = app.add_subcommand("lipsync-report", "measure lip sync against its targets on speech clips");
  lipsyncReportCmd->add_option("audio", s->lipsyncReportAudio, "speech clips");
  lipsyncReportCmd->add_option("--grid", s->grid, "a GRID video and its .align file: transcript alignment against the word timings")->expected(2);
  lipsyncReportCmd->add_option("--out", s->lipsyncReportOut, "also write the table to this Markdown file");
  return {lipsyncReportCmd, [s] {
            return runLipSyncReport(s->lipsyncReportAudio, s->grid.empty() ? "" : s->grid[0], s->grid.empty() ? "" : s->grid[1], s->lipsyncReportOut);
          }};
}

}  // namespace prosody::jobs
