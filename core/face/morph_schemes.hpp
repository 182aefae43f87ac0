// FAPs → morph target weights, for avatars whose expressions are morph targets (glTF).
//
// A rule says that a morph's weight grows with one FAP on one side of zero and reaches 1 at
// `full` FAPU counts: weight = clamp(Σ share · max(0, sign · FAP / full), 0, 1). `full` 0
// means "fitted on the avatar": the most any vertex of the morph moves along the FAP's
// axis, in the avatar's own FAPU, so that a person's jaw dropping by a third of their
// mouth-nose distance drops the avatar's by a third of its own. Two schemes: the 52 ARKit
// blendshape names and the VALID avatars' own names (README "Avatars from glTF files").
#pragma once

#include <span>
#include <string_view>

namespace eriface {

struct MorphRule {
  std::string_view morph;  // the morph target's name
  int fap;                 // MPEG-4 FAP number
  int sign;                // +1: the FAP's + side drives the morph, -1: its - side
  float full;              // FAPU counts at weight 1; 0: fitted on the avatar's geometry
  float share = 1;         // this rule's part of the weight (two FAPs, one morph)
};

struct MorphScheme {
  std::string_view name;
  std::span<const MorphRule> rules;
};

const MorphScheme& arkitScheme();
const MorphScheme& validScheme();
std::span<const MorphScheme* const> morphSchemes();
// The scheme of that name, or null.
const MorphScheme* morphSchemeNamed(std::string_view name);

}  // namespace eriface
