#include "animation/gestures.h"

namespace prosody::anim {

const std::vector<Gesture>& gesturePool() {
  // Negative x raises an arm hanging down forwards; +z swings the left arm out, -z the right. They
  // play from the base pose, whose elbows are already bent 15 degrees: the forearm pitches are what
  // it takes from there, and the point holds the hand at chest height.
  static const std::vector<Gesture> kPool = {
      {"palmRaise",
       {{Bone::RightUpperArm, {-24, 0, -12}}, {Bone::RightLowerArm, {-60, 12, 0}}, {Bone::RightHand, {0, 0, -25}}}},
      {"forwardLean", {{Bone::Spine, {3, 0, 0}}, {Bone::Chest, {3, 0, 0}}, {Bone::Head, {-2, 0, 0}}}},
      {"point",
       {{Bone::RightUpperArm, {-42, 10, -8}}, {Bone::RightLowerArm, {-26, 0, 0}}, {Bone::Chest, {0, 5, 0}}}},
      {"spread",
       {{Bone::LeftUpperArm, {-24, 0, 26}}, {Bone::RightUpperArm, {-24, 0, -26}}, {Bone::LeftLowerArm, {-46, 0, 0}},
        {Bone::RightLowerArm, {-46, 0, 0}}}},
      {"shrug",
       {{Bone::LeftShoulder, {0, 0, 9}}, {Bone::RightShoulder, {0, 0, -9}}, {Bone::LeftLowerArm, {-22, 0, 0}},
        {Bone::RightLowerArm, {-22, 0, 0}}, {Bone::Head, {-3, 0, 2}}}},
  };
  return kPool;
}

}  // namespace prosody::anim
