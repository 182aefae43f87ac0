// MPEG-4 facial animation parameter (FAP) vocabulary: units, directions, feature points.
#pragma once

#include <array>
#include <cstdint>

#include "util/geometry.hpp"

namespace eriface {

// Facial Animation Parameter Units, measured on the neutral face (MPEG-4 Annex C).
enum class FapUnit : uint8_t { None, IRISD, ES, ENS, MNS, MW, AU };

// The + direction of a FAP.
enum class FapDir : uint8_t {
  None,
  Up,         // +y
  Down,       // -y
  Left,       // +x (the face's own left)
  Right,      // -x
  Forward,    // +z
  Growing,    // pupil dilation (scale)
  ConcaveUp,  // tongue roll
};

// The unit direction vector of a translational FAP's + direction.
constexpr Vec3 dirVector(FapDir d) {
  switch (d) {
    case FapDir::Up:
      return {0, 1, 0};
    case FapDir::Down:
      return {0, -1, 0};
    case FapDir::Left:
      return {1, 0, 0};
    case FapDir::Right:
      return {-1, 0, 0};
    case FapDir::Forward:
      return {0, 0, 1};
    default:
      return {0, 0, 0};
  }
}

// An MPEG-4 facial definition point, e.g. 2.1 (chin) is {2, 1}.
struct FdpId {
  uint8_t group = 0;
  uint8_t index = 0;
  constexpr bool valid() const { return group >= 2 && group <= 11 && index >= 1; }
  constexpr bool operator==(const FdpId&) const = default;
};

// The FAPU values of one neutral face, in model units per FAP unit
// (e.g. mns = MNS0 / 1024; au = 1e-5 rad).
struct Fapu {
  float irisd = 0, es = 0, ens = 0, mns = 0, mw = 0, au = 1e-5f;
  constexpr float of(FapUnit u) const {
    switch (u) {
      case FapUnit::IRISD:
        return irisd;
      case FapUnit::ES:
        return es;
      case FapUnit::ENS:
        return ens;
      case FapUnit::MNS:
        return mns;
      case FapUnit::MW:
        return mw;
      case FapUnit::AU:
        return au;
      default:
        return 0;
    }
  }
};

constexpr int kNumFaps = 68;  // FAP numbers are 1..68

}  // namespace eriface
