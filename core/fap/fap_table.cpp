// The FAP table of ISO/IEC 14496-2 Annex C: name, unit, direction and feature point of each FAP.
#include "fap/fap_table.hpp"

#include <array>
#include <stdexcept>
#include <string>

namespace eriface {
namespace {

using U = FapUnit;
using D = FapDir;
constexpr bool B = true;    // bidirectional
constexpr bool Un = false;  // unidirectional

constexpr std::array<FapInfo, kNumFaps> kFaps = {{
    {1, "viseme", U::None, Un, D::None, {0, 0}, 1},
    {2, "expression", U::None, Un, D::None, {0, 0}, 1},
    {3, "open_jaw", U::MNS, Un, D::Down, {2, 1}, 2},
    {4, "lower_t_midlip", U::MNS, B, D::Down, {2, 2}, 2},
    {5, "raise_b_midlip", U::MNS, B, D::Up, {2, 3}, 2},
    {6, "stretch_l_cornerlip", U::MW, B, D::Left, {2, 4}, 2},
    {7, "stretch_r_cornerlip", U::MW, B, D::Right, {2, 5}, 2},
    {8, "lower_t_lip_lm", U::MNS, B, D::Down, {2, 6}, 2},
    {9, "lower_t_lip_rm", U::MNS, B, D::Down, {2, 7}, 2},
    {10, "raise_b_lip_lm", U::MNS, B, D::Up, {2, 8}, 2},
    {11, "raise_b_lip_rm", U::MNS, B, D::Up, {2, 9}, 2},
    {12, "raise_l_cornerlip", U::MNS, B, D::Up, {2, 4}, 2},
    {13, "raise_r_cornerlip", U::MNS, B, D::Up, {2, 5}, 2},
    {14, "thrust_jaw", U::MNS, Un, D::Forward, {2, 1}, 2},
    {15, "shift_jaw", U::MW, B, D::Right, {2, 1}, 2},
    {16, "push_b_lip", U::MNS, B, D::Forward, {2, 3}, 2},
    {17, "push_t_lip", U::MNS, B, D::Forward, {2, 2}, 2},
    {18, "depress_chin", U::MNS, B, D::Up, {2, 10}, 2},
    {19, "close_t_l_eyelid", U::IRISD, B, D::Down, {3, 1}, 3},
    {20, "close_t_r_eyelid", U::IRISD, B, D::Down, {3, 2}, 3},
    {21, "close_b_l_eyelid", U::IRISD, B, D::Up, {3, 3}, 3},
    {22, "close_b_r_eyelid", U::IRISD, B, D::Up, {3, 4}, 3},
    {23, "yaw_l_eyeball", U::AU, B, D::Left, {3, 5}, 3},
    {24, "yaw_r_eyeball", U::AU, B, D::Left, {3, 6}, 3},
    {25, "pitch_l_eyeball", U::AU, B, D::Down, {3, 5}, 3},
    {26, "pitch_r_eyeball", U::AU, B, D::Down, {3, 6}, 3},
    {27, "thrust_l_eyeball", U::ES, B, D::Forward, {3, 5}, 3},
    {28, "thrust_r_eyeball", U::ES, B, D::Forward, {3, 6}, 3},
    {29, "dilate_l_pupil", U::IRISD, B, D::Growing, {3, 5}, 3},
    {30, "dilate_r_pupil", U::IRISD, B, D::Growing, {3, 6}, 3},
    {31, "raise_l_i_eyebrow", U::ENS, B, D::Up, {4, 1}, 4},
    {32, "raise_r_i_eyebrow", U::ENS, B, D::Up, {4, 2}, 4},
    {33, "raise_l_m_eyebrow", U::ENS, B, D::Up, {4, 3}, 4},
    {34, "raise_r_m_eyebrow", U::ENS, B, D::Up, {4, 4}, 4},
    {35, "raise_l_o_eyebrow", U::ENS, B, D::Up, {4, 5}, 4},
    {36, "raise_r_o_eyebrow", U::ENS, B, D::Up, {4, 6}, 4},
    {37, "squeeze_l_eyebrow", U::ES, B, D::Right, {4, 1}, 4},
    {38, "squeeze_r_eyebrow", U::ES, B, D::Left, {4, 2}, 4},
    {39, "puff_l_cheek", U::ES, B, D::Left, {5, 1}, 5},
    {40, "puff_r_cheek", U::ES, B, D::Right, {5, 2}, 5},
    {41, "lift_l_cheek", U::ENS, Un, D::Up, {5, 3}, 5},
    {42, "lift_r_cheek", U::ENS, Un, D::Up, {5, 4}, 5},
    {43, "shift_tongue_tip", U::MW, B, D::Right, {6, 1}, 6},
    {44, "raise_tongue_tip", U::MNS, B, D::Up, {6, 1}, 6},
    {45, "thrust_tongue_tip", U::MW, B, D::Forward, {6, 1}, 6},
    {46, "raise_tongue", U::MNS, B, D::Up, {6, 2}, 6},
    {47, "tongue_roll", U::AU, Un, D::ConcaveUp, {6, 3}, 6},
    {48, "head_pitch", U::AU, B, D::Down, {7, 1}, 7},
    {49, "head_yaw", U::AU, B, D::Left, {7, 1}, 7},
    {50, "head_roll", U::AU, B, D::Right, {7, 1}, 7},
    {51, "lower_t_midlip_o", U::MNS, B, D::Down, {8, 1}, 8},
    {52, "raise_b_midlip_o", U::MNS, B, D::Up, {8, 2}, 8},
    {53, "stretch_l_cornerlip_o", U::MW, B, D::Left, {8, 3}, 8},
    {54, "stretch_r_cornerlip_o", U::MW, B, D::Right, {8, 4}, 8},
    {55, "lower_t_lip_lm_o", U::MNS, B, D::Down, {8, 5}, 8},
    {56, "lower_t_lip_rm_o", U::MNS, B, D::Down, {8, 6}, 8},
    {57, "raise_b_lip_lm_o", U::MNS, B, D::Up, {8, 7}, 8},
    {58, "raise_b_lip_rm_o", U::MNS, B, D::Up, {8, 8}, 8},
    {59, "raise_l_cornerlip_o", U::MNS, B, D::Up, {8, 3}, 8},
    {60, "raise_r_cornerlip_o", U::MNS, B, D::Up, {8, 4}, 8},
    {61, "stretch_l_nose", U::ENS, B, D::Left, {9, 1}, 9},
    {62, "stretch_r_nose", U::ENS, B, D::Right, {9, 2}, 9},
    {63, "raise_nose", U::ENS, B, D::Up, {9, 3}, 9},
    {64, "bend_nose", U::ENS, B, D::Right, {9, 3}, 9},
    {65, "raise_l_ear", U::ENS, B, D::Up, {10, 1}, 10},
    {66, "raise_r_ear", U::ENS, B, D::Up, {10, 2}, 10},
    {67, "pull_l_ear", U::ENS, B, D::Left, {10, 3}, 10},
    {68, "pull_r_ear", U::ENS, B, D::Right, {10, 4}, 10},
}};

// Points per FDP group 2..11 (ISO/IEC 14496-2 Annex C feature point set: 84 in all).
constexpr std::array<int, 12> kGroupSize = {0, 0, 14, 14, 6, 4, 4, 1, 10, 15, 10, 6};

constexpr std::array<FdpId, kNumFdps> makeFdps() {
  std::array<FdpId, kNumFdps> out{};
  int n = 0;
  for (int g = 2; g <= 11; ++g)
    for (int i = 1; i <= kGroupSize[static_cast<size_t>(g)]; ++i)
      out[static_cast<size_t>(n++)] = FdpId{static_cast<uint8_t>(g), static_cast<uint8_t>(i)};
  return out;
}
constexpr std::array<FdpId, kNumFdps> kFdps = makeFdps();

static_assert(
    [] {
      for (size_t i = 0; i < kFaps.size(); ++i)
        if (kFaps[i].number != static_cast<int>(i) + 1) return false;
      return true;
    }(),
    "FAP table must be in order");

}  // namespace

const FapInfo& fapInfo(int number) {
  if (number < 1 || number > kNumFaps) throw std::out_of_range("FAP " + std::to_string(number) + " is outside 1-68");
  return kFaps[static_cast<size_t>(number - 1)];
}

std::span<const FapInfo> allFaps() { return kFaps; }

int fapByName(std::string_view name) {
  for (const auto& f : kFaps)
    if (f.name == name) return f.number;
  return 0;
}

MirroredFap mirrorFap(int number) {
  const FapInfo& f = fapInfo(number);
  std::string partner(f.name);
  // "_l_" <-> "_r_" inside the name.
  size_t at = partner.find("_l_");
  if (at != std::string::npos) {
    partner[at + 1] = 'r';
  } else if ((at = partner.find("_r_")) != std::string::npos) {
    partner[at + 1] = 'l';
  }
  const int p = partner == f.name ? number : fapByName(partner);
  if (p == 0) throw std::logic_error("mirrorFap: no partner for " + std::string(f.name));
  const FapDir mine = f.plusDir, theirs = fapInfo(p).plusDir;
  const auto horizontal = [](FapDir d) { return d == FapDir::Left || d == FapDir::Right; };
  // The mirror turns the partner's +Left into +Right: the value carries over when this
  // FAP's positive direction is the mirror image of the partner's, and flips otherwise.
  const int sign = horizontal(mine) && mine == theirs ? -1 : 1;
  return {p, sign};
}

std::span<const FdpId> allFdps() { return kFdps; }

int fdpGroupSize(int group) { return (group >= 2 && group <= 11) ? kGroupSize[static_cast<size_t>(group)] : 0; }

int fdpDenseIndex(FdpId id) {
  if (id.index < 1 || id.index > fdpGroupSize(id.group)) return -1;
  int base = 0;
  for (int g = 2; g < id.group; ++g) base += kGroupSize[static_cast<size_t>(g)];
  return base + id.index - 1;
}

}  // namespace eriface
