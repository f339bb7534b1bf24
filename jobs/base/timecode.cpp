// Drop-frame arithmetic after SMPTE ST 12-1: at 29.97 the labels ;00 and ;01 of every minute but
// each tenth are skipped (4 labels at 59.94), so the timecode keeps up with the wall clock to within
// a few frames a day.
#include "jobs/base/timecode.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "jobs/base/error.h"

namespace prosody::jobs {
namespace {

int64_t dropsPerMinute(const FrameRate& rate) { return rate.nominal() / 15; }  // 2 at 29.97, 4 at 59.94

int64_t framesPerDay(const FrameRate& rate, bool drop) {
  const int64_t n = rate.nominal();
  return drop ? (n * 600 - dropsPerMinute(rate) * 9) * 6 * 24 : n * 86400;
}

[[noreturn]] void badRate(const std::string& what, std::string_view text) {
  throw Error(Exit::Usage, what + ": expected frames per second 1..240 (30, 25, 29.97, 24000/1001), got \"" + std::string(text) + "\"");
}

bool parseNumber(std::string_view s, double& out) {
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(out);
}

}  // namespace

std::string FrameRate::text() const { return den == 1 ? std::to_string(num) : std::to_string(num) + "/" + std::to_string(den); }

FrameRate parseFrameRate(std::string_view text, const std::string& what) {
  FrameRate rate;
  if (const size_t slash = text.find('/'); slash != std::string_view::npos) {
    double num = 0, den = 0;
    if (!parseNumber(text.substr(0, slash), num) || !parseNumber(text.substr(slash + 1), den) || num != std::floor(num) ||
        den != std::floor(den) || den < 1 || num < 1 || num > 1e9 || den > 1e9)
      badRate(what, text);
    rate = FrameRate{int64_t(num), int64_t(den)};
  } else {
    double value = 0;
    if (!parseNumber(text, value) || !(value >= 1.0 && value <= 240.0)) badRate(what, text);
    rate = frameRateOf(value);
    for (const int n : {24, 30, 48, 60, 120})  // the NTSC decimals as people write them: 23.976, 23.98, 29.97
      if (std::abs(value - n * 1000.0 / 1001.0) < 0.005) rate = FrameRate{n * 1000, 1001};
  }
  if (!(rate.value() >= 1.0 && rate.value() <= 240.0)) badRate(what, text);
  return rate;
}

FrameRate frameRateOf(double fps) {
  if (!std::isfinite(fps) || fps <= 0) return FrameRate{};
  if (std::abs(fps - std::round(fps)) < 1e-9) return FrameRate{int64_t(std::llround(fps)), 1};
  for (const int64_t den : {1001, 2, 4, 5, 8, 10, 100, 1000}) {
    const double num = fps * double(den);
    if (std::abs(num - std::round(num)) < 1e-6 * double(den)) return FrameRate{std::llround(num), den};
  }
  return FrameRate{std::llround(fps * 1000000.0), 1000000};
}

std::string Timecode::text() const {
  const int64_t n = rate.nominal();
  int64_t f = frame % framesPerDay(rate, dropFrame);
  if (f < 0) f += framesPerDay(rate, dropFrame);
  if (dropFrame) {  // frame count -> label: put the skipped labels back
    const int64_t drop = dropsPerMinute(rate), per10 = n * 600 - drop * 9, perMinute = n * 60 - drop;
    const int64_t tens = f / per10, rest = f % per10;
    f += drop * 9 * tens + (rest > drop ? drop * ((rest - drop) / perMinute) : 0);
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d", int(f / (n * 3600)), int(f / (n * 60) % 60), int(f / n % 60),
                dropFrame ? ';' : ':', int(f % n));
  return buf;
}

uint32_t Timecode::smpteTimeAndFlags() const {
  const std::string label = text();  // HH:MM:SS?FF
  const auto digit = [&](size_t i) { return uint32_t(label[i] - '0'); };
  uint32_t frames = digit(9) * 10 + digit(10);
  uint32_t field = 0;
  if (rate.nominal() > 30) {  // ST 12-1 above 30 fps: the frame-pair number, the field flag telling the pair's halves
    field = frames % 2;
    frames /= 2;
  }
  uint32_t word = (frames % 10) | (frames / 10) << 4;
  if (dropFrame) word |= 1u << 6;
  word |= digit(7) << 8 | digit(6) << 12 | field << 15;
  word |= digit(4) << 16 | digit(3) << 20;
  word |= digit(1) << 24 | digit(0) << 28;
  return word;
}

Timecode parseTimecode(std::string_view text, FrameRate rate, const std::string& what) {
  const auto bad = [&](const std::string& why) {
    throw Error(Exit::Usage, what + ": " + why + ", got \"" + std::string(text) + "\"");
  };
  const bool wellFormed = text.size() == 11 && text[2] == ':' && text[5] == ':' &&
                          (text[8] == ':' || text[8] == ';' || text[8] == '.' || text[8] == ',');
  int v[4] = {0, 0, 0, 0};
  for (int i = 0; wellFormed && i < 4; ++i) {
    const char a = text[size_t(i) * 3], b = text[size_t(i) * 3 + 1];
    if (a < '0' || a > '9' || b < '0' || b > '9') bad("expected HH:MM:SS:FF (HH:MM:SS;FF drop-frame)");
    v[i] = (a - '0') * 10 + (b - '0');
  }
  if (!wellFormed) bad("expected HH:MM:SS:FF (HH:MM:SS;FF drop-frame)");
  const bool dropMark = text[8] != ':';
  const int n = rate.nominal();
  if (dropMark && !rate.dropFrame())
    bad("a drop-frame timecode (';') exists only at 29.97 and 59.94 fps, not at " + rate.text() + " fps");
  if (v[0] > 23 || v[1] > 59 || v[2] > 59) bad("expected hours 00-23, minutes and seconds 00-59");
  if (v[3] >= n) bad("expected frames 00-" + std::to_string(n - 1) + " at " + rate.text() + " fps");
  Timecode tc{0, rate, dropMark};  // as written: ':' is non-drop at any rate, ';' drop-frame (SMPTE ST 12-1)
  const int64_t minutes = v[0] * 60 + v[1];
  tc.frame = ((int64_t(v[0]) * 60 + v[1]) * 60 + v[2]) * n + v[3];
  if (tc.dropFrame) {
    const int64_t drop = dropsPerMinute(rate);
    if (v[1] % 10 != 0 && v[2] == 0 && v[3] < drop)
      bad("that label is skipped in drop-frame timecode (the first " + std::to_string(drop) + " of each minute but every tenth)");
    tc.frame -= drop * (minutes - minutes / 10);
  }
  return tc;
}

}  // namespace prosody::jobs
