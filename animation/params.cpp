#include "animation/params.h"

#include <stdexcept>

namespace prosody::anim {

const std::vector<std::string>& styleNames() {
  static const std::vector<std::string> kNames = {"calm", "default", "animated"};
  return kNames;
}

PerformanceParams styleParams(std::string_view style) {
  PerformanceParams p;
  if (style == "default") return p;
  if (style == "calm") {  // the low ends of the method's ranges
    p.swayDegrees = 1.0;
    p.swayPeriodSeconds = 10.0;
    p.nodMinDegrees = 2.0;
    p.nodCooldownSeconds = 0.6;
    p.tiltMinDegrees = 2.0, p.tiltMaxDegrees = 2.5;
    p.tiltBlend = 0.05;
    p.gestureCooldownSeconds[0] = 3.0, p.gestureCooldownSeconds[1] = 4.0;
    p.gestureScale = 0.6;
    p.headSteadyBlend = 0.15;  // the head holds steadier over a gesturing torso
    // GRID's readers (animation/README.md, "Styles"): head pitch SD 0.69-0.76 degrees, roll 0.49-1.09. The
    // method's nods and tilts alone give more on running speech, so calm nods only on the line's
    // loudest stresses and tilts only on wide pitch swings.
    p.nodStressLoudness = 1.0;
    p.nodMaxDegrees = 2.0;
    p.tiltSemitones = 4.0;
    p.tiltMaxDegrees = 2.0;
    p.headPitchSdDegrees = 0.72;
    p.headRollSdDegrees = 0.8;
    p.browCooldownSeconds = 3.0;
    return p;
  }
  if (style == "animated") {  // the high ends
    p.swayDegrees = 2.0;
    p.swayPeriodSeconds = 6.0;
    p.nodMinDegrees = 3.0, p.nodMaxDegrees = 5.0;
    p.nodCooldownSeconds = 0.4;
    p.tiltMinDegrees = 3.0, p.tiltMaxDegrees = 4.0;
    p.tiltBlend = 0.1;
    p.gestureCooldownSeconds[0] = 2.0, p.gestureCooldownSeconds[1] = 3.0;
    p.gestureScale = 1.25;
    // Two expressive speakers (weekly addresses): head pitch SD 3.49-3.96 degrees, roll 3.33-4.70.
    p.headPitchSdDegrees = 3.6;
    p.headRollSdDegrees = 4.1;
    p.carriageHoldSeconds = 1.0;
    p.carriageMaxDegrees = 14.0;
    p.browCooldownSeconds = 1.5;
    p.browMaxWeight = 1.0;
    p.browMaxPer10Seconds = 5.0;
    return p;
  }
  throw std::invalid_argument("unknown style '" + std::string(style) + "'; expected calm, default or animated");
}

}  // namespace prosody::anim
