// The two FAP → morph schemes. Left and right are the face's own (MPEG-4's l/r, ARKit's
// Left/Right, VALID's L/R: all +x on an avatar facing +z). The eyelid closures are set by
// definition (close_t_*_eyelid 1024 = the lid travels the whole opening, IRISD0); every other
// rule is fitted on the avatar's geometry (full = 0).
#include "face/morph_schemes.hpp"

#include <array>

namespace eriface {
namespace {

constexpr float kLidClosed = 1024;

constexpr MorphRule kArkit[] = {
    {"jawOpen", 3, +1, 0},
    {"jawForward", 14, +1, 0},
    {"jawLeft", 15, -1, 0},  // shift_jaw + is toward the face's right
    {"jawRight", 15, +1, 0},
    {"mouthSmileLeft", 12, +1, 0},
    {"mouthSmileRight", 13, +1, 0},
    {"mouthFrownLeft", 12, -1, 0},
    {"mouthFrownRight", 13, -1, 0},
    {"mouthStretchLeft", 6, +1, 0},
    {"mouthStretchRight", 7, +1, 0},
    {"mouthUpperUpLeft", 4, -1, 0},  // lower_t_midlip - is up
    {"mouthUpperUpRight", 4, -1, 0},
    {"mouthLowerDownLeft", 5, -1, 0},  // raise_b_midlip - is down
    {"mouthLowerDownRight", 5, -1, 0},
    {"mouthPucker", 16, +1, 0, 0.5f},
    {"mouthPucker", 17, +1, 0, 0.5f},
    {"eyeBlinkLeft", 19, +1, kLidClosed},
    {"eyeBlinkRight", 20, +1, kLidClosed},
    {"eyeWideLeft", 19, -1, 0},
    {"eyeWideRight", 20, -1, 0},
    {"eyeSquintLeft", 21, +1, 0},
    {"eyeSquintRight", 22, +1, 0},
    {"browInnerUp", 31, +1, 0, 0.5f},
    {"browInnerUp", 32, +1, 0, 0.5f},
    {"browOuterUpLeft", 35, +1, 0},
    {"browOuterUpRight", 36, +1, 0},
    {"browDownLeft", 31, -1, 0, 0.5f},
    {"browDownLeft", 37, +1, 0, 0.5f},
    {"browDownRight", 32, -1, 0, 0.5f},
    {"browDownRight", 38, +1, 0, 0.5f},
    {"cheekSquintLeft", 41, +1, 0},
    {"cheekSquintRight", 42, +1, 0},
};

constexpr MorphRule kValid[] = {
    {"MouthOpen_h", 3, +1, 0},
    {"JawFront_h", 14, +1, 0},
    {"Ljaw_h", 15, -1, 0},
    {"Rjaw_h", 15, +1, 0},
    {"LsmileClose_h", 12, +1, 0},
    {"RsmileClose_h", 13, +1, 0},
    {"LmouthSad_h", 12, -1, 0},
    {"RmouthSad_h", 13, -1, 0},
    {"LlipUp_h", 4, -1, 0},
    {"RlipUp_h", 4, -1, 0},
    {"LlipDown_h", 5, -1, 0},
    {"RlipDown_h", 5, -1, 0},
    {"Kiss_h", 16, +1, 0, 0.5f},
    {"Kiss_h", 17, +1, 0, 0.5f},
    {"LeyeClose_h", 19, +1, kLidClosed},
    {"ReyeClose_h", 20, +1, kLidClosed},
    {"LeyeOpen_h", 19, -1, 0},
    {"ReyeOpen_h", 20, -1, 0},
    {"LlowLid_h", 21, +1, 0},
    {"RlowLid_h", 22, +1, 0},
    {"LbrowUp_h", 31, +1, 0, 0.5f},  // inner brow; the middle of the brow shares both
    {"LbrowUp_h", 33, +1, 0, 0.5f},
    {"RbrowUp_h", 32, +1, 0, 0.5f},
    {"RbrowUp_h", 34, +1, 0, 0.5f},
    {"LLbrowUp_h", 35, +1, 0, 0.5f},  // outer brow
    {"LLbrowUp_h", 33, +1, 0, 0.5f},
    {"RRbrowUp_h", 36, +1, 0, 0.5f},
    {"RRbrowUp_h", 34, +1, 0, 0.5f},
    {"LbrowDown_h", 31, -1, 0, 0.5f},  // lowered and drawn in
    {"LbrowDown_h", 37, +1, 0, 0.5f},
    {"RbrowDown_h", 32, -1, 0, 0.5f},
    {"RbrowDown_h", 38, +1, 0, 0.5f},
    {"LLbrowDown_h", 35, -1, 0},
    {"RRbrowDown_h", 36, -1, 0},
};

constexpr MorphScheme kArkitScheme{"arkit", kArkit};
constexpr MorphScheme kValidScheme{"valid", kValid};
constexpr std::array<const MorphScheme*, 2> kSchemes{&kArkitScheme, &kValidScheme};

}  // namespace

const MorphScheme& arkitScheme() { return kArkitScheme; }
const MorphScheme& validScheme() { return kValidScheme; }
std::span<const MorphScheme* const> morphSchemes() { return kSchemes; }

const MorphScheme* morphSchemeNamed(std::string_view name) {
  for (const MorphScheme* s : kSchemes)
    if (s->name == name) return s;
  return nullptr;
}

}  // namespace eriface
