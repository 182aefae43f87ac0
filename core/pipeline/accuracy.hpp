// Per-FAP accuracy of estimates against a truth: RMSE, MAE and Pearson r (one pass).
#pragma once

#include <algorithm>
#include <cmath>

namespace eriface {

struct FapAccuracy {
  double se = 0, ae = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  long n = 0;

  void add(double truth, double estimate) {
    const double d = estimate - truth;
    se += d * d;
    ae += std::fabs(d);
    sx += truth;
    sy += estimate;
    sxx += truth * truth;
    syy += estimate * estimate;
    sxy += truth * estimate;
    ++n;
  }
  double rmse() const { return n ? std::sqrt(se / n) : 0.0; }
  double mae() const { return n ? ae / n : 0.0; }
  // Pearson r is undefined when the truth or the estimate does not vary.
  bool rDefined() const { return n > 1 && varX() > 0 && varY() > 0; }
  double r() const {
    if (!rDefined()) return 0.0;
    const double m = static_cast<double>(n);
    return (sxy / m - sx / m * sy / m) / std::sqrt(varX() * varY());
  }
  // The least-squares slope of the estimate on the truth: 1 when the estimate moves as far
  // as the truth does.
  double gain() const {
    if (!rDefined()) return 0.0;
    const double m = static_cast<double>(n);
    return (sxy / m - sx / m * sy / m) / varX();
  }
  double sdTruth() const { return n ? std::sqrt(std::max(0.0, varX())) : 0.0; }

 private:
  double varX() const { return sxx / n - (sx / n) * (sx / n); }
  double varY() const { return syy / n - (sy / n) * (sy / n); }
};

// Winks: frames whose labels close one upper lid (FAP 19 or 20 above kClosed, in IRISD/1024)
// while the other stays open (below kOpen). How often the closed lid's estimate is above the
// open one's, above it by a third of the labels' difference, and the estimates' mean
// difference over the labels' (1: the avatar winks as far as the person).
struct WinkScore {
  static constexpr double kClosed = 600, kOpen = 200;
  long n = 0, above = 0, aboveThird = 0;
  double labelDiff = 0, estimateDiff = 0;

  void add(double left, double right, double estimateLeft, double estimateRight) {
    double side = 0;
    if (left > kClosed && right < kOpen) side = 1;
    if (right > kClosed && left < kOpen) side = -1;
    if (side == 0) return;
    const double dl = side * (left - right), de = side * (estimateLeft - estimateRight);
    ++n;
    above += de > 0 ? 1 : 0;
    aboveThird += de > dl / 3 ? 1 : 0;
    labelDiff += dl;
    estimateDiff += de;
  }
  double aboveShare() const { return n ? static_cast<double>(above) / static_cast<double>(n) : 0.0; }
  double aboveThirdShare() const { return n ? static_cast<double>(aboveThird) / static_cast<double>(n) : 0.0; }
  double ratio() const { return labelDiff > 0 ? estimateDiff / labelDiff : 0.0; }
};

}  // namespace eriface
