// The feature timeline, drawn on a Canvas (jobs/review/canvas.h: rectangles, lines, text in DejaVu Sans
// from Debian's fonts-dejavu-core). Four panels share one time axis, so a reader can line up a peak
// mark with the speech detector, the waveform, the pitch and the spectrum above and below it.

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "jobs/base/error.h"
#include "jobs/media/output.h"
#include "jobs/review/canvas.h"
#include "jobs/review/feature_table.h"

namespace prosody::jobs {
namespace {

constexpr Color kBackground{1.0f, 1.0f, 1.0f}, kPanel{0.975f, 0.975f, 0.98f}, kGrid{0.86f, 0.86f, 0.88f},
    kText{0.15f, 0.15f, 0.18f}, kWave{0.72f, 0.78f, 0.88f}, kRms{0.10f, 0.30f, 0.70f}, kAverage{0.95f, 0.55f, 0.10f},
    kPeak{0.95f, 0.55f, 0.10f}, kEmphasis{0.85f, 0.10f, 0.15f}, kPitch{0.10f, 0.55f, 0.25f},
    kPause{0.90f, 0.90f, 0.92f}, kBreak{0.95f, 0.95f, 0.965f}, kLow{0.55f, 0.20f, 0.60f}, kMid{0.10f, 0.55f, 0.60f},
    kHigh{0.85f, 0.45f, 0.10f}, kNoSpeech{0.985f, 0.93f, 0.88f}, kSpeech{0.20f, 0.45f, 0.75f};

struct Panel {
  int top, bottom;
  double lo, hi;  // value range
  int y(double v) const { return bottom - static_cast<int>(std::lround((std::clamp(v, lo, hi) - lo) / (hi - lo) * (bottom - top))); }
};

std::string format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

}  // namespace

namespace {

constexpr int kLeft = 150, kRight = 30;

// The timeline's time axis: seconds across the plot, from kLeft.
struct TimelineAxis {
  double duration = 0.0, fps = 30.0;
  int plotWidth = 0;
  int x(double seconds) const { return kLeft + static_cast<int>(std::lround(seconds / duration * plotWidth)); }
  int frameX(size_t i) const { return x(double(i) / fps); }
};

// Panels, non-speech and pause shading (behind everything), the time ticks and their labels.
void drawFrame(Canvas& c, const TimelineAxis& ax, const audio::FeatureTrack& track, std::span<const Panel* const> panels) {
  const auto& frames = track.frames;
  const Panel &voice = *panels[0], &ampPanel = *panels[1], &pitch = *panels[2], &bands = *panels[3];
  const double duration = ax.duration;
  for (const Panel* p : panels) c.rect(kLeft, p->top, kLeft + ax.plotWidth, p->bottom, kPanel);
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].speech) c.rect(ax.frameX(i), voice.top, ax.frameX(i + 1), voice.bottom, kNoSpeech);
    if (!frames[i].pause && !frames[i].phraseBreak && frames[i].speech) continue;
    for (const Panel* p : {&ampPanel, &pitch, &bands})
      c.rect(ax.frameX(i), p->top, ax.frameX(i + 1), p->bottom, frames[i].pause ? kPause : (frames[i].speech ? kBreak : kNoSpeech));
  }
  const double tick = duration > 60 ? 5.0 : (duration > 20 ? 2.0 : 1.0);
  for (double t = 0.0; t <= duration + 1e-9; t += tick) {
    for (const Panel* p : panels) c.line(ax.x(t), p->top, ax.x(t), p->bottom, kGrid);
    c.line(ax.x(t), bands.bottom, ax.x(t), bands.bottom + 6, kText);
    c.text(ax.x(t) - 8, bands.bottom + 24, format(tick < 1.0 ? "%.1f" : "%.0f", t), 14, kText);
  }
  c.text(kLeft + ax.plotWidth / 2 - 40, bands.bottom + 50, "time (s)", 16, kText);
}

// Voice activity: the speech probability, filled where the frame is speech; the decision line at 0.5.
void drawVoice(Canvas& c, const TimelineAxis& ax, const audio::FeatureTrack& track, const Panel& voice) {
  const auto& frames = track.frames;
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].speech) c.rect(ax.frameX(i), voice.y(frames[i].speechProbability), ax.frameX(i + 1), voice.bottom, kWave);
  for (size_t i = 1; i < frames.size(); ++i)
    c.line(ax.frameX(i - 1), voice.y(frames[i - 1].speechProbability), ax.frameX(i), voice.y(frames[i].speechProbability), kSpeech);
  c.line(kLeft, voice.y(0.5), kLeft + ax.plotWidth, voice.y(0.5), kGrid);
  c.text(8, voice.top + 18, "speech", 15, kText);
  c.text(8, voice.top + 36, "probability", 13, kSpeech);
  c.text(8, voice.top + 52, track.settings.mode == audio::AnalysisMode::Robust && track.settings.voiceActivity ? "(gates cues)" : "(reported)",
         12, kText);
  c.text(kLeft - 36, voice.top + 12, "1", 12, kText);
}

// The waveform as a min/max band per pixel column, scaled to the panel's upper range; thresholds,
// loudness, its moving average, peak and emphasis marks.
void drawAmplitude(Canvas& c, const TimelineAxis& ax, const audio::FeatureTrack& track, std::span<const float> samples, const Panel& ampPanel) {
  const auto& frames = track.frames;
  const double sampleRate = track.sampleRate;
  const int mid = (ampPanel.top + ampPanel.bottom) / 2, half = (ampPanel.bottom - ampPanel.top) / 2;
  for (int px = 0; px < ax.plotWidth; ++px) {
    const auto s0 = static_cast<size_t>(double(px) / ax.plotWidth * ax.duration * sampleRate);
    const auto s1 = std::min(samples.size(), static_cast<size_t>(double(px + 1) / ax.plotWidth * ax.duration * sampleRate));
    float lo = 0.0f, hi = 0.0f;
    for (size_t s = s0; s < s1; ++s) lo = std::min(lo, samples[s]), hi = std::max(hi, samples[s]);
    c.line(kLeft + px, mid - static_cast<int>(hi * float(half)), kLeft + px, mid - static_cast<int>(lo * float(half)), kWave);
  }
  c.line(kLeft, ampPanel.y(track.settings.pauseRms), kLeft + ax.plotWidth, ampPanel.y(track.settings.pauseRms), kGrid);
  for (size_t i = 1; i < frames.size(); ++i) {
    c.line(ax.frameX(i - 1), ampPanel.y(frames[i - 1].rmsAverage), ax.frameX(i), ampPanel.y(frames[i].rmsAverage), kAverage);
    c.line(ax.frameX(i - 1), ampPanel.y(frames[i - 1].loudness), ax.frameX(i), ampPanel.y(frames[i].loudness), kRms);
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].peak) c.rect(ax.frameX(i) - 1, ampPanel.top, ax.frameX(i) + 2, ampPanel.top + 10, kPeak);
    if (frames[i].emphasis) c.rect(ax.frameX(i) - 2, ampPanel.top + 12, ax.frameX(i) + 3, ampPanel.top + 28, kEmphasis);
  }
  c.text(8, ampPanel.top + 18, "amplitude", 15, kText);
  c.text(8, ampPanel.top + 40, track.settings.mode == audio::AnalysisMode::Robust ? "loudness" : "RMS", 14, kRms);
  c.text(8, ampPanel.top + 58, "moving avg", 14, kAverage);
  c.text(8, ampPanel.top + 76, "| peak", 14, kPeak);
  c.text(8, ampPanel.top + 94, "| emphasis", 14, kEmphasis);
  c.text(8, ampPanel.top + 112, "shaded: pause", 13, kText);
  c.text(8, ampPanel.top + 128, "tinted: no speech", 13, kText);
  c.text(kLeft - 36, ampPanel.y(track.settings.pauseRms) + 5, format("%.2f", track.settings.pauseRms), 12, kText);
  c.text(kLeft - 36, ampPanel.top + 12, format("%.2f", ampPanel.hi), 12, kText);
}

// Pitch: semitones about the baseline, dots for voiced frames.
void drawPitch(Canvas& c, const TimelineAxis& ax, const audio::FeatureTrack& track, const Panel& pitch) {
  const auto& frames = track.frames;
  for (int st : {-12, -6, 0, 6, 12}) {
    c.line(kLeft, pitch.y(st), kLeft + ax.plotWidth, pitch.y(st), st == 0 ? kText : kGrid);
    c.text(kLeft - 36, pitch.y(st) + 5, format("%+.0f", st), 12, kText);
  }
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].voiced) c.rect(ax.frameX(i) - 2, pitch.y(frames[i].semitones) - 2, ax.frameX(i) + 2, pitch.y(frames[i].semitones) + 2, kPitch);
  c.text(8, pitch.top + 18, "pitch", 15, kText);
  c.text(8, pitch.top + 40, "semitones", 14, kPitch);
  c.text(8, pitch.top + 58, "vs baseline", 14, kPitch);
  c.text(8, pitch.top + 76, format("%.0f Hz", track.pitchBaselineHz), 14, kPitch);
}

// Bands, each scaled to its own clip maximum so all three read.
void drawBands(Canvas& c, const TimelineAxis& ax, const audio::FeatureTrack& track, const Panel& bands) {
  const auto& frames = track.frames;
  auto maxOf = [&](float audio::FeatureFrame::*m) {
    float v = 1e-12f;
    for (const auto& f : frames) v = std::max(v, f.*m);
    return v;
  };
  const std::pair<float audio::FeatureFrame::*, Color> series[] = {
      {&audio::FeatureFrame::low, kLow}, {&audio::FeatureFrame::mid, kMid}, {&audio::FeatureFrame::high, kHigh}};
  for (const auto& [member, color] : series) {
    const float top = maxOf(member);
    for (size_t i = 1; i < frames.size(); ++i)
      c.line(ax.frameX(i - 1), bands.y(frames[i - 1].*member / top), ax.frameX(i), bands.y(frames[i].*member / top), color);
  }
  c.text(8, bands.top + 18, "bands", 15, kText);
  c.text(8, bands.top + 40, "low <500 Hz", 13, kLow);
  c.text(8, bands.top + 58, "mid <2 kHz", 13, kMid);
  c.text(8, bands.top + 76, "high", 13, kHigh);
  c.text(8, bands.top + 94, "(each / max)", 12, kText);
}

}  // namespace

void writeTimeline(const std::filesystem::path& path, const audio::FeatureTrack& track, std::span<const float> samples,
                   const std::string& title) {
  const auto& frames = track.frames;
  const double fps = track.settings.fps;
  const double duration = double(frames.size()) / fps;
  const int plotWidth = std::clamp(static_cast<int>(duration * 110.0), 900, 7000);
  const int width = kLeft + plotWidth + kRight, height = 880;
  Canvas c(width, height, kBackground);
  const TimelineAxis ax{duration, fps, plotWidth};
  c.text(kLeft, 30, title + "   (" + std::string(audio::modeName(track.settings.mode)) + " mode, " + format("%.2f s", duration) +
                        ", " + format("%.0f fps", fps) + ", pitch baseline " + format("%.0f Hz", track.pitchBaselineHz) + ")",
         20, kText);
  const Panel voice{60, 110, 0.0, 1.0}, amp{130, 390, 0.0, 0.0}, pitch{420, 620, -12.0, 12.0}, bands{650, 820, 0.0, 1.0};
  double rmsTop = 0.2;
  for (const auto& f : frames) rmsTop = std::max(rmsTop, double(f.loudness));
  const Panel ampPanel{amp.top, amp.bottom, 0.0, std::min(1.0, rmsTop * 1.1)};
  const Panel* panels[] = {&voice, &ampPanel, &pitch, &bands};
  drawFrame(c, ax, track, panels);
  drawVoice(c, ax, track, voice);
  drawAmplitude(c, ax, track, samples, ampPanel);
  drawPitch(c, ax, track, pitch);
  drawBands(c, ax, track, bands);
  c.writePng(path);
}

}  // namespace prosody::jobs
