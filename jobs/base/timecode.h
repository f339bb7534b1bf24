// Frame rates and SMPTE timecode as editorial knows them: 29.97 means 30000/1001; timecode at the
// NTSC rates 29.97 and 59.94 is drop-frame by default and non-drop when written with ':', at 23.976
// always non-drop (SMPTE ST 12-1).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace prosody::jobs {

struct FrameRate {
  int64_t num = 30, den = 1;
  double value() const { return double(num) / double(den); }
  // Frames of a timecode second: 30 for 29.97, 24 for 23.976, 25 for 25.
  int nominal() const { return int((num + den / 2) / den); }
  bool ntsc() const { return den == 1001; }
  // Drop-frame exists (and is the default): 29.97 and 59.94 (and their multiples), not 23.976.
  bool dropFrame() const { return ntsc() && nominal() % 30 == 0; }
  std::string text() const;  // "30", "30000/1001", "25/2"
  bool operator==(const FrameRate&) const = default;
};

// "30", "25", "12.5", "24000/1001"; the decimals 23.976 (23.98), 29.97, 47.952, 59.94 and 119.88
// mean their /1001 rates. Throws Error(Usage) "<what>: expected ..." for anything else or outside 1..240.
FrameRate parseFrameRate(std::string_view text, const std::string& what = "--fps");
// The rational a double made by parseFrameRate (or an integer) came from: 29.97002997... -> 30000/1001.
FrameRate frameRateOf(double fps);

// A frame count from midnight, shown as HH:MM:SS:FF, or HH:MM:SS;FF when drop-frame.
struct Timecode {
  int64_t frame = 0;  // frames since 00:00:00:00 at the rate
  FrameRate rate;
  bool dropFrame = false;
  std::string text() const;
  Timecode plus(int64_t frames) const { return Timecode{frame + frames, rate, dropFrame}; }
  // The 32-bit SMPTE time-and-flags word (BCD digits, drop-frame flag in bit 6) of OpenEXR's
  // timeCode attribute and of OpenImageIO's smpte:TimeCode; the user bits word is 0.
  uint32_t smpteTimeAndFlags() const;
};

// "HH:MM:SS:FF" (non-drop) or "HH:MM:SS;FF" ("." and "," also mean drop-frame) at `rate`: hours < 24,
// frames < nominal(). The separator decides, as SMPTE ST 12-1 writes it: 29.97 non-drop is legal (its
// labels run 3.6 s an hour behind the wall clock); a drop-frame code at a rate without drop-frame
// (25, 23.976) is refused, and a dropped label (00:01:00;00) does not exist. Throws Error(Usage)
// naming `what` and the value.
Timecode parseTimecode(std::string_view text, FrameRate rate, const std::string& what = "--start-timecode");
// Frame 0 in the rate's usual convention, for a line without a start timecode: drop-frame at 29.97
// and 59.94, non-drop elsewhere.
inline Timecode midnight(FrameRate rate) { return Timecode{0, rate, rate.dropFrame()}; }

}  // namespace prosody::jobs
