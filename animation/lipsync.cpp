#include "animation/lipsync.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "animation/audio/loudness.h"

namespace prosody::anim {
namespace {

using audio::SpeechAnalysis;
using audio::SpeechFrame;
constexpr double kHop = SpeechAnalysis::kHopSeconds;
// A frame is voiced where its McLeod clarity reaches 0.6 (speech_frames.h): vowels and murmurs.
bool voiced(const SpeechFrame& f) { return f.clarity >= 0.6f; }

constexpr std::array<std::string_view, kVisemeCount> kNames = {"sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS",
                                                               "nn",  "RR", "aa", "E",  "I",  "O",  "U"};
// Jaw opening per shape, from the research's ARKit table (jawOpen values), aa = 1.
constexpr std::array<float, kVisemeCount> kAperture = {0.0f, 0.0f,  0.15f, 0.25f, 0.3f, 0.4f, 0.25f, 0.15f,
                                                       0.25f, 0.25f, 1.0f, 0.55f, 0.4f, 0.6f, 0.25f};

bool isVowel(Viseme v) { return v >= Viseme::aa; }
bool isClosure(Viseme v) { return v == Viseme::PP; }

// Vowel targets in speaker-normalised formant space (Lobanov z-scores of F1, F2), placed from the
// Peterson and Barney (1952) means of American English vowels: aa (AA, AH, AE) open and central,
// E (EH) mid front, I (IY, IH) close front, O (AO, OW) mid back, U (UW, UH) close back.
struct VowelTemplate {
  Viseme viseme;
  float z1, z2;
};
constexpr std::array<VowelTemplate, 5> kVowels = {{{Viseme::aa, 1.3f, -0.2f},
                                                   {Viseme::E, 0.4f, 0.8f},
                                                   {Viseme::I, -0.9f, 1.2f},
                                                   {Viseme::O, 0.4f, -1.1f},
                                                   {Viseme::U, -0.9f, -1.0f}}};

// One 100 Hz analysis frame's label: the dominant shape, its strength and the soft vowel weights.
struct Label {
  Viseme viseme = Viseme::Sil;
  float strength = 0.0f;
  VisemeWeights soft{};
};

// Activity at 100 Hz: above the threshold (and speech, when voice activity gates), runs under 50 ms
// dropped (clicks).
std::vector<uint8_t> activity(const SpeechAnalysis& s, bool voiceActivity) {
  const float threshold = activityThresholdDb(s);
  std::vector<uint8_t> on(s.frames.size());
  const bool gate = voiceActivity && s.speech.size() == on.size();
  for (size_t k = 0; k < on.size(); ++k) on[k] = s.frames[k].db > threshold && (!gate || s.speech[k]);
  for (size_t k = 0; k < on.size();) {
    size_t end = k;
    while (end < on.size() && on[end] == on[k]) ++end;
    if (on[k] && end - k < 5) std::fill(on.begin() + long(k), on.begin() + long(end), uint8_t(0));
    k = end;
  }
  return on;
}

float openness(const SpeechAnalysis& s, size_t k, const LipSyncSettings& settings) {
  const float x = (s.frames[k].db - (s.speechDb - settings.speechRangeDb)) / (settings.speechRangeDb - 6.0f);
  return std::clamp(x, 0.0f, 1.0f);
}

// Runs of one value in a label sequence.
struct Run {
  size_t begin, end;
};
std::vector<Run> runsOf(const std::vector<Label>& labels) {
  std::vector<Run> runs;
  for (size_t k = 0; k < labels.size();) {
    size_t end = k;
    while (end < labels.size() && labels[end].viseme == labels[k].viseme) ++end;
    runs.push_back({k, end});
    k = end;
  }
  return runs;
}

// Merges shapes held for less than their minimum into a neighbour, shortest first: the neighbour
// that shares the class (vowel with vowel), else the longer one. Silence of any length stays.
void mergeShortShapes(std::vector<Label>& labels, const LipSyncSettings& settings) {
  const auto minFrames = [&](Viseme v) {
    return size_t(std::lround((isClosure(v) ? settings.minClosureSeconds : settings.minShapeSeconds) / kHop));
  };
  // Each pass lengthens a short run or removes one; the cap only guards against a bug.
  for (size_t pass = 0; pass < labels.size() + 16; ++pass) {
    const std::vector<Run> runs = runsOf(labels);
    size_t pick = runs.size();
    for (size_t r = 0; r < runs.size(); ++r) {
      const Viseme v = labels[runs[r].begin].viseme;
      if (v == Viseme::Sil || runs[r].end - runs[r].begin >= minFrames(v)) continue;
      if (runs.size() == 1) break;
      if (pick == runs.size() || runs[r].end - runs[r].begin < runs[pick].end - runs[pick].begin) pick = r;
    }
    if (pick == runs.size()) return;
    const Run run = runs[pick];
    const Viseme self = labels[run.begin].viseme;
    const bool hasPrev = pick > 0 && labels[runs[pick - 1].begin].viseme != Viseme::Sil;
    const bool hasNext = pick + 1 < runs.size() && labels[runs[pick + 1].begin].viseme != Viseme::Sil;
    Viseme into = self;
    if (!hasPrev && !hasNext) {
      // Between two silences: a lone short shape. Keep it, but long enough to be seen.
      into = Viseme::Count;
    } else if (hasPrev && hasNext) {
      const Viseme p = labels[runs[pick - 1].begin].viseme, n = labels[runs[pick + 1].begin].viseme;
      const size_t lp = runs[pick - 1].end - runs[pick - 1].begin, ln = runs[pick + 1].end - runs[pick + 1].begin;
      if (isVowel(self) && isVowel(p) != isVowel(n)) into = isVowel(p) ? p : n;
      else into = lp >= ln ? p : n;
    } else {
      into = hasPrev ? labels[runs[pick - 1].begin].viseme : labels[runs[pick + 1].begin].viseme;
    }
    if (into == Viseme::Count) {
      // Widen the lone shape into the silence after it (before it at the end of the line).
      size_t need = minFrames(self) - (run.end - run.begin);
      for (size_t k = run.end; need > 0 && k < labels.size(); ++k, --need) labels[k] = labels[run.end - 1];
      for (size_t k = run.begin; need > 0 && k > 0; --need) labels[--k] = labels[run.begin];
      if (need > 0) return;  // the whole line is shorter than one shape
      continue;
    }
    // A consonant absorbed into a wider shape takes its shape, not its opening.
    const float scale = !isVowel(self) && !isClosure(self) && kAperture[size_t(into)] > kAperture[size_t(self)]
                            ? kAperture[size_t(self)] / kAperture[size_t(into)]
                            : 1.0f;
    for (size_t k = run.begin; k < run.end; ++k) {
      labels[k].viseme = into;
      labels[k].strength *= scale;
    }
  }
}

// Labels -> per-video-frame weights: one-pole attack/release per shape at 100 Hz, then sampled at
// each frame's time plus the lead.
VisemeTrack blend(std::vector<Label> labels, double fps, uint32_t frameCount, const LipSyncSettings& settings, std::string source) {
  mergeShortShapes(labels, settings);
  VisemeTrack track;
  track.fps = fps;
  track.source = std::move(source);

  const auto coefficient = [](double seconds) { return float(1.0 - std::exp(-kHop / seconds)); };
  const float attack = coefficient(settings.attackSeconds), closureAttack = coefficient(settings.closureAttackSeconds);
  const float release = coefficient(settings.releaseSeconds), silenceRelease = coefficient(settings.silenceReleaseSeconds);
  std::vector<VisemeWeights> smooth(labels.size());
  VisemeWeights state{};
  for (size_t k = 0; k < labels.size(); ++k) {
    VisemeWeights target{};
    const Label& l = labels[k];
    if (l.viseme != Viseme::Sil) {
      // A vowel carries 70%, its frame's soft vowel estimate the rest, so shapes lean toward their
      // neighbours in formant space; an anticipating consonant carries 60%, the coming vowel 40%.
      const bool vowel = isVowel(l.viseme);
      float softSum = 0.0f;
      for (float w : l.soft) softSum += w;
      const float main = softSum > 0.0f ? (vowel ? 0.7f : 0.6f) : 1.0f;
      target[size_t(l.viseme)] += main * l.strength;
      if (softSum > 0.0f)
        for (size_t v = 0; v < kVisemeCount; ++v) target[v] += (1.0f - main) * l.strength * l.soft[v] / softSum;
    }
    for (size_t v = 1; v < kVisemeCount; ++v) {
      const float a = target[v] > state[v] ? (isClosure(Viseme(v)) || Viseme(v) == Viseme::FF ? closureAttack : attack)
                      : l.viseme == Viseme::Sil ? silenceRelease : release;
      state[v] += a * (target[v] - state[v]);
      if (state[v] < 1e-3f && target[v] == 0.0f) state[v] = 0.0f;  // a follower decays forever
    }
    smooth[k] = state;
  }

  track.frames.resize(frameCount);
  track.aperture.resize(frameCount);
  track.openWeight.resize(frameCount);
  for (uint32_t i = 0; i < frameCount; ++i) {
    const double pos = (double(i) / fps + settings.leadSeconds) / kHop;
    VisemeWeights w{};
    if (!smooth.empty()) {
      const double clamped = std::clamp(pos, 0.0, double(smooth.size() - 1));
      const size_t k0 = size_t(clamped);
      const size_t k1 = std::min(k0 + 1, smooth.size() - 1);
      const float t = float(clamped - double(k0));
      for (size_t v = 0; v < kVisemeCount; ++v) w[v] = smooth[k0][v] + t * (smooth[k1][v] - smooth[k0][v]);
    }
    float sum = 0.0f;
    for (size_t v = 1; v < kVisemeCount; ++v) sum += w[v];
    if (sum > 1.0f)
      for (size_t v = 1; v < kVisemeCount; ++v) w[v] /= sum;
    float aperture = 0.0f, open = 0.0f;
    for (size_t v = 1; v < kVisemeCount; ++v) {
      aperture += w[v] * kAperture[v];
      if (!isClosure(Viseme(v))) open += w[v];
    }
    w[0] = std::max(0.0f, 1.0f - std::min(sum, 1.0f));
    track.frames[i] = w;
    track.aperture[i] = aperture;
    track.openWeight[i] = open;
  }

  for (const Run& r : runsOf(labels))
    track.cues.push_back({std::max(0.0, double(r.begin) * kHop - settings.leadSeconds), double(r.end) * kHop - settings.leadSeconds,
                          labels[r.begin].viseme});
  if (!track.cues.empty()) track.cues.front().start = 0.0;
  return track;
}

// Lobanov normalisation constants from the clip's voiced frames with both formants.
struct FormantNorm {
  float m1 = 500.0f, s1 = 150.0f, m2 = 1500.0f, s2 = 400.0f;  // generic adult values when too few frames
};
FormantNorm formantNorm(const SpeechAnalysis& s, const std::vector<uint8_t>& on) {
  double n = 0, a1 = 0, a2 = 0, q1 = 0, q2 = 0;
  for (size_t k = 0; k < s.frames.size(); ++k) {
    const SpeechFrame& f = s.frames[k];
    if (!on[k] || !voiced(f) || f.f1 <= 0.0f || f.f2 <= 0.0f) continue;
    n += 1;
    a1 += f.f1;
    a2 += f.f2;
    q1 += double(f.f1) * f.f1;
    q2 += double(f.f2) * f.f2;
  }
  FormantNorm out;
  if (n < 20) return out;
  out.m1 = float(a1 / n);
  out.m2 = float(a2 / n);
  out.s1 = float(std::sqrt(std::max(q1 / n - double(out.m1) * out.m1, 1.0)));
  out.s2 = float(std::sqrt(std::max(q2 / n - double(out.m2) * out.m2, 1.0)));
  out.s1 = std::max(out.s1, 60.0f);
  out.s2 = std::max(out.s2, 150.0f);
  return out;
}

VisemeWeights vowelWeights(const SpeechFrame& f, const FormantNorm& norm) {
  VisemeWeights w{};
  const float z1 = (f.f1 - norm.m1) / norm.s1, z2 = (f.f2 - norm.m2) / norm.s2;
  for (const VowelTemplate& t : kVowels) {
    const float d2 = (z1 - t.z1) * (z1 - t.z1) + (z2 - t.z2) * (z2 - t.z2);
    w[size_t(t.viseme)] = std::exp(-d2 / (2.0f * 0.6f * 0.6f));
  }
  return w;
}

// Stop closures (1 lips, 2 tongue tip, 3 tongue back): runs of 30-120 ms at least dipDb below the loudest frame in the 100 ms before, and
// quiet (15 dB under loud speech), that end in a burst: within 30 ms the level is back up by dipDb.
// A mere soft syllable has no such sudden release, so it keeps its own shape.
std::vector<uint8_t> closures(const SpeechAnalysis& s, const LipSyncSettings& settings) {
  const size_t n = s.frames.size(), reach = 10;
  std::vector<uint8_t> low(n, 0), dip(n, 0);
  const float threshold = activityThresholdDb(s);
  for (size_t k = 0; k < n; ++k) {
    float before = -200.0f;
    for (size_t j = k >= reach ? k - reach : 0; j < k; ++j) before = std::max(before, s.frames[j].db);
    low[k] = before > threshold && s.frames[k].db < before - settings.dipDb && s.frames[k].db < s.speechDb - 15.0f;
  }
  for (size_t k = 0; k < n;) {
    size_t end = k;
    while (end < n && low[end] == low[k]) ++end;
    if (low[k] && end - k >= 3 && end - k <= 12 && end < n) {
      float floor = 0.0f, burst = -200.0f;
      for (size_t j = k; j < end; ++j) floor = std::min(floor, s.frames[j].db);
      for (size_t j = end; j < std::min(n, end + 3); ++j) burst = std::max(burst, s.frames[j].db);
      if (burst >= floor + settings.dipDb && burst > threshold) {
        // Where the closure was, from the burst's spectrum (Stevens and Blumstein 1978): lips give a
        // diffuse, low burst; the tongue tip a high one (t, d); the back of the tongue a compact
        // mid-frequency one (k, g).
        const SpeechFrame& b = s.frames[end];
        const uint8_t place = b.centroidHz > 3500.0f ? 2 : b.centroidHz > 2000.0f ? 3 : 1;
        std::fill(dip.begin() + long(k), dip.begin() + long(end), place);
      }
    }
    k = end;
  }
  return dip;
}

// Quiet gaps shorter than holdGapSeconds inside speech: the mouth holds (relaxed) rather than closing.
void holdShortGaps(std::vector<Label>& labels, const std::vector<uint8_t>& on, const LipSyncSettings& settings) {
  const size_t maxGap = size_t(std::lround(settings.holdGapSeconds / kHop));
  for (size_t k = 0; k < labels.size();) {
    size_t end = k;
    while (end < labels.size() && on[end] == on[k]) ++end;
    if (!on[k] && k > 0 && end < labels.size() && end - k < maxGap)
      for (size_t j = k; j < end; ++j)
        if (labels[j].viseme == Viseme::Sil) {
          labels[j] = labels[k - 1];
          labels[j].strength *= 0.5f;
        }
    k = end;
  }
}

}  // namespace

std::string_view visemeName(Viseme v) { return kNames[size_t(v)]; }

bool visemeFromName(std::string_view name, Viseme& v) {
  for (size_t i = 0; i < kVisemeCount; ++i)
    if (kNames[i] == name) {
      v = Viseme(i);
      return true;
    }
  return false;
}

float visemeAperture(Viseme v) { return kAperture[size_t(v)]; }

bool visemesForPhone(std::string_view p, Viseme& first, Viseme& second) {
  struct Entry {
    std::string_view phone;
    Viseme a, b;
  };
  // ARPAbet (CMUdict's 39 phones) -> OVR, after the research's table (section 3.1).
  static constexpr Entry kTable[] = {
      {"P", Viseme::PP, Viseme::PP},  {"B", Viseme::PP, Viseme::PP},  {"M", Viseme::PP, Viseme::PP},
      {"F", Viseme::FF, Viseme::FF},  {"V", Viseme::FF, Viseme::FF},  {"TH", Viseme::TH, Viseme::TH},
      {"DH", Viseme::TH, Viseme::TH}, {"T", Viseme::DD, Viseme::DD},  {"D", Viseme::DD, Viseme::DD},
      {"K", Viseme::kk, Viseme::kk},  {"G", Viseme::kk, Viseme::kk},  {"NG", Viseme::kk, Viseme::kk},
      {"CH", Viseme::CH, Viseme::CH}, {"JH", Viseme::CH, Viseme::CH}, {"SH", Viseme::CH, Viseme::CH},
      {"ZH", Viseme::CH, Viseme::CH}, {"S", Viseme::SS, Viseme::SS},  {"Z", Viseme::SS, Viseme::SS},
      {"N", Viseme::nn, Viseme::nn},  {"L", Viseme::nn, Viseme::nn},  {"R", Viseme::RR, Viseme::RR},
      {"ER", Viseme::RR, Viseme::RR}, {"AA", Viseme::aa, Viseme::aa}, {"AH", Viseme::aa, Viseme::aa},
      {"AE", Viseme::E, Viseme::E},   {"EH", Viseme::E, Viseme::E},   {"IH", Viseme::I, Viseme::I},
      {"IY", Viseme::I, Viseme::I},   {"Y", Viseme::I, Viseme::I},    {"AO", Viseme::O, Viseme::O},
      {"UH", Viseme::U, Viseme::U},   {"UW", Viseme::U, Viseme::U},   {"W", Viseme::U, Viseme::U},
      {"AY", Viseme::aa, Viseme::I},  {"AW", Viseme::aa, Viseme::U},  {"EY", Viseme::E, Viseme::I},
      {"OW", Viseme::O, Viseme::U},   {"OY", Viseme::O, Viseme::I},   {"HH", Viseme::Count, Viseme::Count},
      {"SIL", Viseme::Sil, Viseme::Sil}};
  for (const Entry& e : kTable)
    if (e.phone == p) {
      first = e.a;
      second = e.b;
      return true;
    }
  return false;
}

VisemeTrack lipSyncFromAudio(const SpeechAnalysis& s, double fps, uint32_t frameCount, const LipSyncSettings& settings) {
  const std::vector<uint8_t> on = activity(s, settings.voiceActivity);
  const std::vector<uint8_t> dip = closures(s, settings);
  const FormantNorm norm = formantNorm(s, on);
  // A nasal murmur (m n ng), or the voice bar of a closure, is voiced with its power below 500 Hz:
  // the centroid falls well under the vowels' (350-700 Hz on GRID's speakers, about 200 Hz in an
  // "n"), and the lips are near closed. Against forced-aligned phones on four English clips, 0.6 of
  // the median finds 30% of the nasal frames and takes 2.5% of the vowel frames (animation/README.md, "Lip sync").
  std::vector<float> voicedCentroids;
  for (size_t k = 0; k < s.frames.size(); ++k)
    if (on[k] && voiced(s.frames[k])) voicedCentroids.push_back(s.frames[k].centroidHz);
  const float medianCentroid = audio::quantile(voicedCentroids, 0.5);
  std::vector<Label> labels(s.frames.size());
  Viseme lastVowel = Viseme::E;
  for (size_t k = 0; k < labels.size(); ++k) {
    const SpeechFrame& f = s.frames[k];
    Label& l = labels[k];
    if (!on[k]) continue;
    const float open = openness(s, k, settings);
    if (voiced(f) && f.centroidHz < settings.murmurCentroidRatio * medianCentroid) {
      l.viseme = Viseme::nn;
      l.strength = std::max(open, 0.3f);
    } else if (voiced(f) && f.f1 > 0.0f && f.f2 > 0.0f) {
      l.soft = vowelWeights(f, norm);
      l.viseme = Viseme(std::max_element(l.soft.begin(), l.soft.end()) - l.soft.begin());
      if (l.soft[size_t(l.viseme)] < 1e-3f) l.viseme = lastVowel;
      lastVowel = l.viseme;
      l.strength = std::max(open, 0.2f);
    } else if (voiced(f)) {
      l.viseme = lastVowel;  // voiced, formants unclear: hold the vowel
      l.strength = std::max(open, 0.2f);
    } else if (f.highShare > 0.45f && f.centroidHz > 4500.0f) {
      l.viseme = Viseme::SS;
      l.strength = std::max(open, 0.3f) * 0.8f;
    } else if (f.highShare > 0.25f && f.centroidHz > 2500.0f) {
      l.viseme = Viseme::CH;
      l.strength = std::max(open, 0.3f) * 0.8f;
    } else if (f.db < s.speechDb - 18.0f) {
      l.viseme = Viseme::FF;
      l.strength = 0.8f;
    } else {
      l.viseme = Viseme::DD;  // unvoiced and not fricative: a release or aspiration
      l.strength = std::max(open, 0.3f);
    }
  }
  holdShortGaps(labels, on, settings);
  for (size_t k = 0; k < labels.size(); ++k) {
    if (dip[k] == 1) labels[k] = {Viseme::PP, 1.0f, {}};
    if (dip[k] == 2) labels[k] = {Viseme::DD, 0.5f, {}};
    if (dip[k] == 3) labels[k] = {Viseme::kk, 0.5f, {}};
  }

  // A low burst out of silence (unvoiced, not fricative, diffuse and low as a labial release is) was
  // a "p" or "b": close the lips for the 60 ms before it.
  for (size_t k = 10; k < labels.size(); ++k) {
    if (!on[k] || on[k - 1]) continue;
    bool silentBefore = true;
    for (size_t j = k - 10; j < k; ++j) silentBefore = silentBefore && !on[j];
    const SpeechFrame& f = s.frames[k];
    if (silentBefore && f.clarity < 0.5f && f.highShare < 0.45f && f.centroidHz < 2000.0f)
      for (size_t j = k - 6; j < k; ++j) labels[j] = {Viseme::PP, 1.0f, {}};
  }
  return blend(std::move(labels), fps, frameCount, settings, "audio");
}

VisemeTrack lipSyncFromPhones(std::span<const PhoneTiming> phones, const SpeechAnalysis& s, double fps, uint32_t frameCount,
                              const LipSyncSettings& settings) {
  std::vector<Label> labels(s.frames.size());
  const auto at = [&](double t) { return size_t(std::clamp(std::lround(t / kHop), 0l, long(labels.size()))); };
  std::vector<uint8_t> voiced(labels.size(), 0);
  for (size_t p = 0; p < phones.size(); ++p) {
    Viseme a = Viseme::Sil, b = Viseme::Sil;
    if (!visemesForPhone(phones[p].phone, a, b) || a == Viseme::Sil) continue;
    if (a == Viseme::Count) {  // HH: the next vowel's shape, half open
      for (size_t q = p + 1; q < phones.size() && a == Viseme::Count; ++q) {
        Viseme x, y;
        if (visemesForPhone(phones[q].phone, x, y) && x != Viseme::Count && isVowel(x)) a = b = x;
      }
      if (a == Viseme::Count) a = b = Viseme::E;
    }
    const size_t begin = at(phones[p].start), end = at(phones[p].end);
    const size_t split = a == b ? end : begin + (end - begin) * 6 / 10;
    for (size_t k = begin; k < end; ++k) {
      const Viseme v = k < split ? a : b;
      const float open = openness(s, k, settings);
      labels[k].viseme = v;
      labels[k].strength = isClosure(v) ? 1.0f : isVowel(v) ? std::max(open, 0.4f) : std::max(open, 0.5f) * 0.8f;
      voiced[k] = 1;
    }
  }
  // Vowel anticipation (Rhubarb's rule): consonants that leave the lips free (t d k g n l s z h r)
  // already take on the next vowel's shape, up to 200 ms ahead of it.
  const size_t reach = size_t(std::lround(0.2 / kHop));
  for (size_t k = labels.size(); k-- > 0;) {
    const Viseme v = labels[k].viseme;
    if (!isVowel(v)) continue;
    for (size_t j = k; j-- > 0 && k - j <= reach;) {
      const Viseme c = labels[j].viseme;
      if (isVowel(c)) break;
      if (c == Viseme::Sil || c == Viseme::PP || c == Viseme::FF || c == Viseme::TH || c == Viseme::CH || c == Viseme::U) break;
      labels[j].soft = {};
      labels[j].soft[size_t(v)] = 1.0f;
    }
  }
  holdShortGaps(labels, voiced, settings);
  // The aligner may stretch a word over a pause; the audio knows better. Quiet runs longer than
  // holdGapSeconds close the mouth, keeping only a closure in their last 60 ms (before a "p").
  const std::vector<uint8_t> on = activity(s, settings.voiceActivity);
  const size_t maxGap = size_t(std::lround(settings.holdGapSeconds / kHop));
  for (size_t k = 0; k < labels.size();) {
    size_t end = k;
    while (end < labels.size() && on[end] == on[k]) ++end;
    if (!on[k] && end - k > maxGap)
      for (size_t j = k; j < end; ++j)
        if (!(labels[j].viseme == Viseme::PP && j + 6 >= end)) labels[j] = Label{};
    k = end;
  }
  return blend(std::move(labels), fps, frameCount, settings, "transcript");
}

std::vector<MouthCue> rhubarbCues(const VisemeTrack& track) {
  static constexpr std::array<char, kVisemeCount> kShape = {'X', 'A', 'G', 'B', 'B', 'B', 'B', 'B',
                                                            'H', 'E', 'D', 'C', 'B', 'E', 'F'};
  std::vector<MouthCue> out;
  for (const VisemeCue& c : track.cues) {
    const char shape = kShape[size_t(c.viseme)];
    if (!out.empty() && out.back().shape == shape) out.back().end = c.end;
    else out.push_back({c.start, c.end, shape});
  }
  return out;
}

std::vector<uint8_t> pauseFrames(const SpeechAnalysis& s, double fps, uint32_t frameCount, double minSeconds) {
  const std::vector<uint8_t> on = activity(s, true);
  std::vector<uint8_t> quiet(on.size(), 0);
  for (size_t k = 0; k < on.size();) {
    size_t end = k;
    while (end < on.size() && on[end] == on[k]) ++end;
    if (!on[k] && double(end - k) * kHop > minSeconds) std::fill(quiet.begin() + long(k), quiet.begin() + long(end), uint8_t(1));
    k = end;
  }
  std::vector<uint8_t> out(frameCount, 0);
  for (uint32_t i = 0; i < frameCount; ++i) {
    const size_t k = size_t(std::lround(double(i) / fps / kHop));
    out[i] = k < quiet.size() && quiet[k];
  }
  return out;
}

std::vector<float> speechEnvelope(const SpeechAnalysis& s, double fps, uint32_t frameCount) {
  std::vector<float> out(frameCount, 0.0f);
  const float reference = std::pow(10.0f, s.speechDb / 20.0f);
  for (uint32_t i = 0; i < frameCount; ++i) {
    const size_t k = size_t(std::lround(double(i) / fps / kHop));
    if (k < s.frames.size()) out[i] = std::min(1.0f, std::pow(10.0f, s.frames[k].db / 20.0f) / reference);
  }
  return out;
}

LipSyncMetrics measureLipSync(const VisemeTrack& track, std::span<const float> envelope, std::span<const uint8_t> pauses) {
  LipSyncMetrics m;
  const size_t n = track.frames.size();
  size_t closed = 0, all = 0, closedAll = 0;
  for (size_t i = 0; i < n && i < pauses.size(); ++i) {
    if (!pauses[i]) continue;
    const bool isClosed = track.openWeight[i] < 0.05f;
    ++all;
    closedAll += isClosed;
    const bool edge = i == 0 || !pauses[i - 1] || i + 1 >= pauses.size() || !pauses[i + 1];
    if (edge && i > 0 && i + 1 < std::min(n, pauses.size())) continue;  // the line's own start and end are no transition
    ++m.pauseFrames;
    closed += isClosed;
  }
  m.closedInPauses = m.pauseFrames ? double(closed) / double(m.pauseFrames) : 1.0;
  m.closedInPausesAll = all ? double(closedAll) / double(all) : 1.0;

  const size_t len = std::min(n, envelope.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < len; ++i) {
    ma += track.openWeight[i];
    mb += envelope[i];
  }
  if (len > 1) {
    ma /= double(len);
    mb /= double(len);
    double sab = 0, saa = 0, sbb = 0;
    for (size_t i = 0; i < len; ++i) {
      const double a = track.openWeight[i] - ma, b = envelope[i] - mb;
      sab += a * b;
      saa += a * a;
      sbb += b * b;
    }
    m.envelopeCorrelation = saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
  }

  // The dominant shape per frame (sil when nothing is above 0.1).
  std::vector<size_t> dominant(n, 0);
  for (size_t i = 0; i < n; ++i) {
    size_t best = 0;
    for (size_t v = 1; v < kVisemeCount; ++v)
      if (track.frames[i][v] > track.frames[i][best] || (best == 0 && track.frames[i][v] >= 0.1f)) best = v;
    dominant[i] = track.frames[i][best] >= 0.1f ? best : 0;
  }
  size_t flickers = 0;
  for (size_t i = 0; i < n;) {
    size_t end = i;
    while (end < n && dominant[end] == dominant[i]) ++end;
    ++m.shapeRuns;
    if (double(end - i) / track.fps < 0.06 && i > 0 && end < n) ++flickers;
    i = end;
  }
  m.flickerShare = m.shapeRuns ? double(flickers) / double(m.shapeRuns) : 0.0;
  return m;
}

}  // namespace prosody::anim
