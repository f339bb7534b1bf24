#include "animation/gestures.h"

namespace prosody::anim {

const std::vector<Gesture>& gesturePool() {
  // Negative x raises an arm hanging down forwards; +z swings the left arm out, -z the right.
  static const std::vector<Gesture> kPool = {
      {"palmRaise",
       {{Bone::RightUpperArm, {-18, 0, -6}}, {Bone::RightLowerArm, {-55, 10, 0}}, {Bone::RightHand, {0, 0, -20}}}},
      {"forwardLean", {{Bone::Spine, {3, 0, 0}}, {Bone::Chest, {3, 0, 0}}, {Bone::Head, {-2, 0, 0}}}},
      {"point",
       {{Bone::RightUpperArm, {-50, 8, -4}}, {Bone::RightLowerArm, {-25, 0, 0}}, {Bone::Chest, {0, 4, 0}}}},
      {"spread",
       {{Bone::LeftUpperArm, {-22, 0, 18}}, {Bone::RightUpperArm, {-22, 0, -18}}, {Bone::LeftLowerArm, {-45, 0, 0}},
        {Bone::RightLowerArm, {-45, 0, 0}}}},
      {"shrug",
       {{Bone::LeftShoulder, {0, 0, 9}}, {Bone::RightShoulder, {0, 0, -9}}, {Bone::LeftLowerArm, {-30, 0, 0}},
        {Bone::RightLowerArm, {-30, 0, 0}}, {Bone::Head, {-3, 0, 2}}}},
  };
  return kPool;
}

}  // namespace prosody::anim
