// One frame of MPEG-4 FAPs, a sequence of them, and FAPU measured on a neutral face.
#pragma once

#include <array>
#include <bitset>
#include <string>
#include <vector>

#include "fap/fap_types.hpp"

namespace eriface {

// FAP 1: two visemes and their blend (ISO/IEC 14496-2).
struct VisemeParams {
  int select1 = 0, select2 = 0, blend = 0, def = 0;
};
// FAP 2: two of the six expressions with intensities 0..63.
struct ExpressionParams {
  int select1 = 0, intensity1 = 0, select2 = 0, intensity2 = 0, initFace = 0, def = 0;
};

struct FapFrame {
  std::bitset<kNumFaps + 1> mask;           // bit n = FAP n present (bit 0 unused)
  std::array<float, kNumFaps + 1> value{};  // in FAPU counts; index = FAP number
  VisemeParams viseme;
  ExpressionParams expression;

  void set(int fap, float v) {
    mask.set(static_cast<size_t>(fap));
    value[static_cast<size_t>(fap)] = v;
  }
  float get(int fap) const { return mask.test(static_cast<size_t>(fap)) ? value[static_cast<size_t>(fap)] : 0.0f; }
  bool has(int fap) const { return mask.test(static_cast<size_t>(fap)); }
};

struct FapSequence {
  std::string name = "eriface";
  double fps = 24.0;
  std::vector<FapFrame> frames;
};

// Positions of the FDP points that define the FAPU (MPEG-4 Annex C), on the neutral face.
struct FapuPoints {
  Vec3 p3_1, p3_3;  // left upper / lower eyelid
  Vec3 p3_5, p3_6;  // left / right pupil
  Vec3 p9_15;       // bottom of the nose
  Vec3 p2_2;        // inner upper lip, middle
  Vec3 p8_3, p8_4;  // outer lip corners, left / right
};
// IRISD0 = 3.1.y-3.3.y, ES0 = 3.5.x-3.6.x, ENS0 = 3.5.y-9.15.y, MNS0 = 9.15.y-2.2.y,
// MW0 = 8.3.x-8.4.x; each FAPU is its FAPU0 / 1024, AU = 1e-5 rad.
// Throws std::invalid_argument when a distance is not positive (not a neutral face).
Fapu computeFapu(const FapuPoints& p);

}  // namespace eriface
