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
    p.nodMinDegrees = 2.0, p.nodMaxDegrees = 3.0;
    p.nodCooldownSeconds = 0.6;
    p.tiltMinDegrees = 2.0, p.tiltMaxDegrees = 2.5;
    p.tiltBlend = 0.05;
    p.gestureCooldownSeconds[0] = 3.0, p.gestureCooldownSeconds[1] = 4.0;
    p.gestureScale = 0.7;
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
    return p;
  }
  throw std::invalid_argument("unknown style '" + std::string(style) + "'; expected calm, default or animated");
}

}  // namespace prosody::anim
