// The 68 MPEG-4 FAPs and 84 FDP feature points as data.
#pragma once

#include <span>
#include <string_view>

#include "fap/fap_types.hpp"

namespace eriface {

struct FapInfo {
  int number;             // 1..68
  std::string_view name;  // e.g. "open_jaw"
  FapUnit unit;
  bool bidirectional;
  FapDir plusDir;
  FdpId fdp;  // the feature point the FAP moves ({0,0} for FAP 1 and 2)
  int group;  // MPEG-4 FAP group 1..10 (1 = visemes and expressions)
};

// Returns the FAP with this number; throws std::out_of_range outside 1..68.
const FapInfo& fapInfo(int number);
// All 68, in FAP order.
std::span<const FapInfo> allFaps();
// Looks a FAP up by name; returns 0 when unknown.
int fapByName(std::string_view name);

// The face seen in a mirror (left and right swapped): the FAP whose value a mirrored face
// has in place of `number` ("raise_l_cornerlip" <-> "raise_r_cornerlip"; a FAP without a
// side is its own partner), and the sign to give that value: -1 where the mirror reverses
// the motion (head yaw and roll, shift_jaw, both eyeballs' yaw), +1 otherwise.
struct MirroredFap {
  int number;
  int sign;
};
MirroredFap mirrorFap(int number);

// The MPEG-4 feature points (groups 2..11), in order.
std::span<const FdpId> allFdps();
// Number of points in an FDP group (0 for an unknown group).
int fdpGroupSize(int group);
// A dense index 0..83 of a valid FDP, or -1.
int fdpDenseIndex(FdpId id);
constexpr int kNumFdps = 84;

}  // namespace eriface
