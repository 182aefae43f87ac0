// The synthetic person's performance: identity, and per frame the FAPs (truth) and the
// head's translation, all decided by a seed. Rendering lives in the program.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "face/avatar.hpp"
#include "fap/fap_frame.hpp"

namespace eriface {

// FAPs the synthetic performance drives; every label frame masks exactly these.
const std::vector<int>& synthFaps();

// A random person: proportions, skin, hair, brows and eyes.
AvatarParams randomIdentity(uint32_t seed);

struct SynthFrame {
  FapFrame fap;       // includes head rotation in 48-50
  Vec3 translation;   // head translation in cm
  std::string label;  // what the frame shows ("neutral", "joy", "mixed", ...)
};

// `frames` frames at `fps`: at least one second of still neutral, then the six
// expressions in a random order and mixed low-level FAP segments, with blinks and head
// motion (rotation within +-15 degrees, translation within a few cm).
std::vector<SynthFrame> synthPerformance(uint32_t seed, int frames, double fps);

}  // namespace eriface
