// The synthetic person's performance: identity, and per frame the FAPs (truth) and the
// head's translation, all decided by a seed. Rendering lives in the program.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "face/avatar.hpp"
#include "fap/fap_frame.hpp"
#include "pipeline/enrollment.hpp"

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
// motion (rotation within +-15 degrees, translation within a few cm). A variation changes
// what it names and nothing else: the same person, expressions, blinks and timing.
struct SynthVariation {
  // Scales the head's rotation (yaw, pitch and roll): 1 the default people, 2 turns up to
  // about +-30 degrees, as real people turn in stills and clips.
  double headTurn = 1.0;
  // Winks every 2.5-5 s after the opening: one upper lid closes (75-100 %) for 0.5-0.9 s,
  // the other stays; the default people close both lids together only (blinks, expressions).
  bool winks = false;
};
std::vector<SynthFrame> synthPerformance(uint32_t seed, int frames, double fps, const SynthVariation& v = {});

// A visitor who copies the avatar through an enrollment (issue 21): the seed's person
// still and neutral for the opening of synthPerformance (kImitationLeadFrames at 24 fps),
// then each step of `plan` as the avatar shows it, `delayS` late and at `gain` of its size
// (each step's own delay and gain vary by +-20 % and +-10 % about them), blinking every few
// seconds, the head moving at 40 % of its usual range; then `freeFrames` of the person's
// own performance (synthPerformance's frames from there on).
struct ImitationParams {
  double gain = 1.0, delayS = 0.4;
};
inline constexpr int kImitationLeadFrames = 30;
std::vector<SynthFrame> imitationPerformance(uint32_t seed, const EnrollmentPlan& plan, const ImitationParams& ip,
                                             int freeFrames, double fps);

}  // namespace eriface
