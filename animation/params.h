// Every number of the method, as one documented set of defaults (audio-driven-animation.txt), plus
// named styles that stay inside the method's ranges. Angles in degrees here because the method
// speaks degrees; the layers convert once.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace prosody::anim {

struct PerformanceParams {
  // Breathing: "a 4 second cycle, 1.5 s inhale, 2.5 s exhale, chest Y scale 1.0 to 1.02, halved
  // during speech, full in phrase breaks".
  double breathCycleSeconds = 4.0;
  double inhaleSeconds = 1.5;
  double breathScale = 0.02;
  double speechBreathFactor = 0.5;
  // Hip sway: "period 6 to 10 s, 1 to 2 degrees".
  double swayPeriodSeconds = 8.0;
  double swayDegrees = 1.5;
  // Nods: "2 to 5 degrees of forward pitch over 150 ms, back over 300 ms, 400 to 600 ms cooldown".
  double nodMinDegrees = 2.0, nodMaxDegrees = 5.0;
  double nodAttackSeconds = 0.15, nodReleaseSeconds = 0.30;
  double nodCooldownSeconds = 0.5;
  // "Apply generous smoothing to all continuous animations (head nod, tilt, ...): blend 0.05 to
  // 0.15", read at the 60 Hz the method polls its analyser at. The nod curve goes through a one-pole
  // filter with this blend per 30 fps frame (0.28 = 0.15 per 60 fps frame), its input scaled so the
  // nod still reaches its depth. 1 keeps the literal 150 ms smoothstep, whose velocity has 20% of its
  // power above 3 Hz: a head that follows syllables.
  double nodBlend = 0.28;
  double nodMinStrength = 1.3;  // peak ratio (RMS / moving average) that gives the smallest nod...
  double nodFullStrength = 2.5; // ...and the ratio that gives the deepest
  // "Once per stressed word or phrase rather than on every syllable": a peak nods only if it is
  // also loud for this line, at least this share of the 90th percentile of speech loudness.
  double nodStressLoudness = 0.9;
  // Tilts: "2 to 4 degrees when pitch rises against the baseline, the other way when it falls,
  // alternate, heavy smoothing (blend 0.05 to 0.1)".
  double tiltMinDegrees = 2.0, tiltMaxDegrees = 4.0;
  double tiltSemitones = 2.0;   // contour this far above/below the baseline counts as a rise/fall
  double tiltBlend = 0.08;      // per 30 fps frame
  // Pauses: "RMS below 0.05 for more than 300 ms returns the head to neutral with the same smoothing".
  double pauseBlend = 0.08;
  // Gestures: "ease in 100-200 ms, hold 300-500 ms, ease out 400-600 ms, one every 2 to 4 s; longer
  // for fast dialogue, shorter for slow".
  double gestureEaseInSeconds[2] = {0.10, 0.20};
  double gestureHoldSeconds[2] = {0.30, 0.50};
  double gestureEaseOutSeconds[2] = {0.40, 0.60};
  double gestureCooldownSeconds[2] = {2.0, 4.0};
  double gestureScale = 1.0;    // amplitude of the authored poses
  std::vector<double> gestureWeights = {1.0, 1.0, 1.0, 1.0, 1.0};  // palm raise, lean, point, spread, shrug
  // Brows: "pitch contour drives head tilt and eyebrow movement". A raise on a pitch accent: the
  // contour (voiced frames, lightly smoothed as the tilt's) at a local high that rose at least
  // browAccentSemitones above its low of the browAccentWindowSeconds before (about the smallest
  // excursion heard as a prominence, 1.5-2 semitones: 't Hart, Collier and Cohen 1990) and is at or
  // above the line's median. Weight from the rise (full at 4 semitones over the threshold), x
  // browEmphasisBoost where an emphasis point falls within 150 ms; the strongest accents win the
  // cooldown. Brief: onset browLeadSeconds before the accent's high, rise, hold, release (the
  // issue's 100-200 / - / 300-500 ms), eased as the nod is; done before any pause.
  double browAccentSemitones = 1.5;
  double browAccentWindowSeconds = 0.4;
  double browMinWeight = 0.45, browMaxWeight = 0.8;
  double browEmphasisBoost = 1.25;
  double browLeadSeconds = 0.1;
  double browRiseSeconds[2] = {0.10, 0.20};     // the stronger, the quicker
  double browHoldSeconds[2] = {0.10, 0.30};     // the stronger, the longer
  double browReleaseSeconds[2] = {0.30, 0.50};
  double browCooldownSeconds = 2.0;             // seconds of speech from one raise to the next
  double browMaxPer10Seconds = 4.5;             // of speech: more reads as surprise, not emphasis
  // The brow shapes' weight at a full raise. Above 1 it extrapolates a shape authored smaller than a
  // speaker's raise (VALID's full LbrowUp_h lifts the brows 0.025 inter-ocular distances, where an
  // expressive speaker's vary by 0.045 SD); up to 2.
  double browGain = 1.0;
  // Weight shifts: "a pause in speech triggers a weight shift". In every pause of at least
  // weightShiftMinPauseSeconds that follows speech the weight goes to the other leg: the hips slide
  // weightShiftMetres to the standing leg and drop weightShiftDegrees on the free side, the legs
  // lean so the feet stay planted, and the spine and neck take the roll back so the head stays
  // level; eased over min(weightShiftSeconds, the pause), then held to the next shift.
  double weightShiftMinPauseSeconds = 0.6;
  double weightShiftSeconds = 1.0;
  double weightShiftMetres = 0.02;
  double weightShiftDegrees = 2.0;
  // Head carriage: speakers carry the head in a posture of the moment, taken at the start of each
  // phrase and of each new point within one (an emphasis at least carriageHoldSeconds after the last
  // posture), and let it go in the pauses. A posture is a seeded draw of pitch, yaw and roll (the
  // roll alternating sides), eased with the tilt's heavy smoothing. Its size is not a fixed angle:
  // it is what brings the line's head pitch and roll standard deviations, with the nods, tilts and
  // sway, to headPitchSdDegrees and headRollSdDegrees, the statistics measured on real speakers'
  // footage (animation/README.md, "Styles"); it never takes motion away (0: no carriage) and stays under
  // carriageMaxDegrees. Yaw is carriageYawShare of the roll's size.
  double headPitchSdDegrees = 1.7;
  double headRollSdDegrees = 1.7;
  double carriageHoldSeconds = 2.0;
  double carriageMaxDegrees = 8.0;
  double carriageYawShare = 0.5;
  // Gaze: eyes on the target with small saccades.
  double saccadeDegrees = 1.5;
  double saccadeIntervalSeconds[2] = {0.6, 2.2};
  double headFollowsGaze = 0.25;  // share of the gaze direction the head turns, the rest is the eyes
  // A gesture that leans or turns the torso (a 100-200 ms ease-in) would swing the head with it,
  // faster than any nod. People hold the head steady in space and let it catch up: the head takes
  // the gesture's motion through the same one-pole smoothing as the nod, blend per 30 fps frame
  // (1: the head rides the torso as it moves).
  double headSteadyBlend = 0.28;
};

// "calm", "default", "animated". Throws std::invalid_argument naming the valid styles otherwise.
PerformanceParams styleParams(std::string_view style);
const std::vector<std::string>& styleNames();

}  // namespace prosody::anim
