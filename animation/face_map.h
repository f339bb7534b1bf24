// Which of a character's morph targets show each viseme and the blinks, found once from the names and
// expressions the file carries. Detection order (first that gives a mouth wins):
//   1. VRM expressions: 1.0 presets aa ih ou ee oh, 0.x blend-shape groups a i u e o (binds, not names);
//   2. Oculus / ReadyPlayerMe "viseme_aa" or VRChat "vrc.v_aa" names;
//   3. Microsoft Rocketbox / VALID names ("AE_AA_h", "MPB_Up_h", ...; teeth "t_*" shapes follow);
//   4. ARKit blendshapes (jawOpen, mouthClose, mouthFunnel, mouthPucker, mouthStretch*, ...);
//   5. a lone "mouthOpen"-like target;
//   6. no mouth morphs but a jaw bone: the jaw rotates with the aperture.
// A map from the job or --viseme-map (viseme -> morph names and weights) then replaces the entries
// it names; the visemes it leaves out keep what detection found.
// The tables (animation/README.md, "Face map") are our own starting weights after the research's section 3.1.
//
// The brows are found on their own, whatever scheme the mouth has (first that gives a raise wins):
//   1. a map's "browRaise" entry;
//   2. ARKit browInnerUp, browOuterUpLeft / Right;
//   3. Rocketbox / VALID LbrowUp_h, RbrowUp_h (inner), LLbrowUp_h, RRbrowUp_h (outer);
//   4. VRM expressions or morph targets whose names say brow and up or raise ("Brow_Up", "browsRaise");
//   5. joints named for a brow ("brow.L", "Eyebrow_R", "BrowInner"): they rise along the character's up.
// VRM's "surprised" is left alone: it opens the eyes and the mouth as well.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "animation/lipsync.h"

namespace prosody::anim {

struct MorphBind {
  int32_t channel = -1;  // index into the character's morph channels
  float weight = 1.0f;   // channel weight at full viseme weight
};

// A named expression from the file (VRM): what it sets when fully on.
struct Expression {
  std::string name;  // preset name as the file spells it ("aa", "a", "blink", "blink_l", ...)
  std::vector<MorphBind> binds;
};

// A user's map: viseme name ("aa", "PP", ..., "blinkLeft" / "blinkRight", "browRaise") -> morph names, weights.
using VisemeMapSpec = std::vector<std::pair<std::string, std::vector<std::pair<std::string, float>>>>;

struct FaceMap {
  std::string scheme = "none";  // "vrm", "oculus", "rocketbox", "arkit", "open", "jaw", "none"; "map" with a map
  std::array<std::vector<MorphBind>, kVisemeCount> visemes;
  std::vector<MorphBind> blinkLeft, blinkRight;
  // Eyes moved by expressions instead of bones (VRM lookAt type "expression"): lookUp, lookDown,
  // lookLeft, lookRight (0.x: lookup ...), full at lookRangeDegrees (up, down, left, right) off the
  // head's forward, as the file's lookAt range maps say (VRM's default: 90).
  std::array<std::vector<MorphBind>, 4> look;
  std::array<float, 4> lookRangeDegrees{90.0f, 90.0f, 90.0f, 90.0f};
  bool jaw = false;  // no mouth morphs: lip sync turns the jaw bone
  // The brows: what a full raise sets, or the brow joints that rise instead.
  std::string browScheme = "none";  // "map", "arkit", "rocketbox", "expression", "names", "bones", "none"
  std::vector<MorphBind> browRaise;
  std::vector<int32_t> browJoints;
  bool hasBrows() const { return !browRaise.empty() || !browJoints.empty(); }
  bool hasMouthMorphs() const;  // some viseme binds a morph target
  bool hasMouth() const;        // morphs or the jaw
  bool hasLook() const;
};

// `channels`: the character's morph channel names ("mesh.target" tails are matched too).
// Throws std::invalid_argument naming the entry for a map with an unknown viseme or morph name.
// `joints`: the skeleton's joint names, for brow joints.
FaceMap resolveFaceMap(std::span<const std::string> channels, std::span<const Expression> expressions = {},
                       const VisemeMapSpec& map = {}, bool hasJawBone = false, std::span<const std::string> joints = {});

// Morph weights for one frame: each bound channel gets the sum over visemes of viseme weight x bind
// weight, clamped to 0..1. Channels no viseme binds keep their value (blinks, expressions).
void applyVisemes(const FaceMap& map, const VisemeWeights& visemes, std::span<float> weights);

}  // namespace prosody::anim
