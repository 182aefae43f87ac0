// The One Euro filter (Casiez, Roussel & Vogel, CHI 2012): a low-pass whose cut-off rises
// with the signal's speed, so a still FAP stops jittering while a blink or a jaw drop
// passes with little lag. One per FAP; no allocation.
#pragma once

#include <cmath>

namespace eriface {

struct OneEuroParams {
  float minCutoff = 1.5f;  // Hz: smoothing of a still signal (lower = smoother)
  float beta = 0.02f;      // how fast the cut-off rises with speed (FAPU/s); higher = less lag
  float dCutoff = 1.0f;    // Hz: smoothing of the speed estimate
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroParams& p = {}) : p_(p) {}
  void reset() { have_ = false; }
  // x sampled dt seconds after the previous sample.
  float filter(float x, float dt) {
    if (!have_ || !(dt > 0)) {
      have_ = true;
      x_ = x;
      dx_ = 0;
      return x;
    }
    const float dx = (x - x_) / dt;
    dx_ += alpha(p_.dCutoff, dt) * (dx - dx_);
    const float cutoff = p_.minCutoff + p_.beta * std::abs(dx_);
    x_ += alpha(cutoff, dt) * (x - x_);
    return x_;
  }

 private:
  static float alpha(float cutoff, float dt) {
    const float tau = 1.0f / (6.2831853f * cutoff);
    return 1.0f / (1.0f + tau / dt);
  }
  OneEuroParams p_;
  bool have_ = false;
  float x_ = 0, dx_ = 0;
};

}  // namespace eriface
