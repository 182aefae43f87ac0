// MPEG-4 facial animation parameter (FAP) vocabulary: units, directions, feature points.
#pragma once

#include <array>
#include <cstdint>

namespace eriface {

// A 3-vector in model units (the avatar uses centimetres; +x is the face's own left,
// +y up, +z out of the face toward the viewer).
struct Vec3 {
  float x = 0, y = 0, z = 0;
  constexpr Vec3 operator+(Vec3 o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(Vec3 o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator*(float s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3& operator+=(Vec3 o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr Vec3& operator-=(Vec3 o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
};
constexpr float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Facial Animation Parameter Units, measured on the neutral face (MPEG-4 Annex C).
enum class FapUnit : uint8_t { None, IRISD, ES, ENS, MNS, MW, AU };

// The + direction of a FAP.
enum class FapDir : uint8_t {
  None,
  Up,        // +y
  Down,      // -y
  Left,      // +x (the face's own left)
  Right,     // -x
  Forward,   // +z
  Growing,   // pupil dilation (scale)
  ConcaveUp, // tongue roll
};

// The unit direction vector of a translational FAP's + direction.
constexpr Vec3 dirVector(FapDir d) {
  switch (d) {
    case FapDir::Up: return {0, 1, 0};
    case FapDir::Down: return {0, -1, 0};
    case FapDir::Left: return {1, 0, 0};
    case FapDir::Right: return {-1, 0, 0};
    case FapDir::Forward: return {0, 0, 1};
    default: return {0, 0, 0};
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
      case FapUnit::IRISD: return irisd;
      case FapUnit::ES: return es;
      case FapUnit::ENS: return ens;
      case FapUnit::MNS: return mns;
      case FapUnit::MW: return mw;
      case FapUnit::AU: return au;
      default: return 0;
    }
  }
};

constexpr int kNumFaps = 68;  // FAP numbers are 1..68

}  // namespace eriface
