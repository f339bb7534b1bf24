// The first cut of a dialogue scene (dialogue_scene.h). Conventions from dialogue editing: open
// wide to give the geography, cut to whoever starts talking, show the listener during a long
// speech, and let J- and L-cuts carry the sound across the picture cut (Murch, In the Blink of an
// Eye, 2001; Thompson and Bowen, Grammar of the Edit, 2009).
#include "jobs/runner/dialogue_scene.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace prosody::jobs {
namespace {

std::optional<size_t> singleOf(const DialogueScene& scene, size_t person) {
  for (size_t s = 0; s < scene.shots.size(); ++s)
    if (scene.shots[s].kind == Shot::Kind::Single && scene.shots[s].subject == person) return s;
  return std::nullopt;
}

// Whom a line is said to: with two people the other; with more, the next line's speaker, else the
// previous one's, else the first other person.
size_t addressee(const DialogueScene& scene, size_t line) {
  const size_t speaker = scene.lines[line].speaker;
  if (line + 1 < scene.lines.size() && scene.lines[line + 1].speaker != speaker)
    return scene.lines[line + 1].speaker;
  if (line > 0 && scene.lines[line - 1].speaker != speaker) return scene.lines[line - 1].speaker;
  return speaker == 0 ? 1 : 0;
}

struct Candidate {
  double at = 0.0;
  size_t shot = 0;
  // A cut to a line's speaker: kept (moved later if it must be) where a reaction is dropped.
  bool speaker = false;
  double latest = 0.0;  // a speaker cut moved later than this is dropped
  std::string why;
};

// The line's speaker cut: straight at its start less the lead; with J/L cuts, lines 1, 3, ... are
// J-cuts (their sound first, the picture jl later) and 2, 4, ... L-cuts (the picture jl before the
// previous line's sound ends).
double speakerCutAt(std::span<const PlacedLine> timeline, size_t line, const CutOptions& o) {
  double at = timeline[line].start - o.lead;
  if (o.jl > 0.0 && line > 0)
    at = line % 2 == 1 ? timeline[line].start + o.jl
                       : std::min(timeline[line].start, timeline[line - 1].end) - o.jl;
  return at;
}

std::vector<Candidate> candidates(const DialogueScene& scene, std::span<const PlacedLine> timeline,
                                  std::span<const std::vector<double>> nods, const CutOptions& o) {
  std::vector<Candidate> c;
  for (size_t l = 0; l < scene.lines.size(); ++l) {
    const PlacedLine& p = timeline[l];
    const std::optional<size_t> speaker = singleOf(scene, scene.lines[l].speaker);
    if (!speaker) continue;
    const std::string id = scene.lines[l].id;
    c.push_back({speakerCutAt(timeline, l, o), *speaker, true, p.end - o.minShot, "line " + id});
    if (p.end - p.start < o.reactionAfter) continue;
    const size_t listener = addressee(scene, l);
    const std::optional<size_t> reaction = singleOf(scene, listener);
    if (!reaction) continue;
    // On the listener's first nod far enough inside the line, else half way through it; held
    // at least the minimum shot.
    const double hold = std::max(o.reaction, o.minShot);
    const double earliest = p.start + o.minShot, last = p.end - o.minShot - hold;
    if (last < earliest) continue;
    double at = p.start + (p.end - p.start - hold) / 2.0;
    if (listener < nods.size())
      for (double nod : nods[listener])
        if (nod - 0.3 >= earliest && nod - 0.3 <= last) {
          at = nod - 0.3;  // a beat before the nod, so it is seen whole
          break;
        }
    bool crossed = false;  // another line starting under the reaction: its own cut takes the picture
    for (size_t k = 0; k < timeline.size(); ++k)
      crossed |= k != l && timeline[k].start > p.start && timeline[k].start < at + hold + o.minShot;
    if (crossed) continue;
    c.push_back({at, *reaction, false, 0.0, "reaction to " + id});
    c.push_back({at + hold, *speaker, false, 0.0, "line " + id});
  }
  std::stable_sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) { return a.at < b.at; });
  return c;
}

}  // namespace

std::vector<CutShot> firstCut(const DialogueScene& scene, std::span<const PlacedLine> timeline,
                              std::span<const std::vector<double>> nods, uint32_t frames,
                              const CutOptions& o) {
  const double fps = scene.fps, end = double(frames) / fps;
  const double minShot = std::max(o.minShot, 1.0 / fps), establish = std::max(o.establish, minShot);
  struct Cut {
    double at;
    size_t shot;
    std::string why;
  };
  std::vector<Cut> cuts{{0.0, 0, "opening"}};  // shot 0 is the master
  for (Candidate c : candidates(scene, timeline, nods, o)) {
    if (c.shot == cuts.back().shot) continue;
    const double earliest = std::max(cuts.size() == 1 ? establish : 0.0, cuts.back().at + minShot);
    if (c.at < earliest) {
      if (!c.speaker || earliest > c.latest) continue;
      c.at = earliest;
    }
    if (end - c.at < minShot) break;
    cuts.push_back({c.at, c.shot, c.why});
  }
  std::vector<CutShot> out;
  for (size_t k = 0; k < cuts.size(); ++k) {
    const auto first = uint32_t(std::llround(cuts[k].at * fps));
    const uint32_t next = k + 1 < cuts.size() ? uint32_t(std::llround(cuts[k + 1].at * fps)) : frames;
    out.push_back({cuts[k].shot, first, next - first, cuts[k].why});
  }
  return out;
}

}  // namespace prosody::jobs
