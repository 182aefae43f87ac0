// A small deterministic random generator (PCG32) whose streams are the same on every
// platform and standard library (std::normal_distribution is not).
#pragma once

#include <cmath>
#include <cstdint>

namespace eriface {

class Rng {
 public:
  explicit Rng(uint64_t seed, uint64_t stream = 54) : inc_((stream << 1u) | 1u) {
    next();
    state_ += seed;
    next();
  }
  uint32_t next() {
    uint64_t old = state_;
    state_ = old * 6364136223846793005ULL + inc_;
    auto xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    auto rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
  }
  // Uniform in [0, 1).
  double uniform() { return (next() >> 8) * (1.0 / 16777216.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int uniformInt(int lo, int hiInclusive) { return lo + static_cast<int>(uniform() * (hiInclusive - lo + 1)); }
  // Standard normal (Box-Muller).
  double normal() {
    double u1 = uniform(), u2 = uniform();
    if (u1 < 1e-12) u1 = 1e-12;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_ = 0, inc_;
};

}  // namespace eriface
