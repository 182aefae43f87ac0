// Reduced support sets: each SVR group of a trained model keeps at most a budget of its
// support vectors, and every FAP of the group gets new coefficients for them, fitted by
// regularised least squares to the full model's own outputs on a set of samples (a
// distillation: the reduced SVR approximates the trained one, not the labels again).
//
// Why: the engine's cost is one kernel value per support vector of a group (shared by its
// FAPs) times the group's feature count, and the trained ε-SVRs keep 5,000-11,000 support
// vectors per group: most of the device's SVR time. With the kernels of a few hundred to a
// couple of thousand centres the same functions are reproduced to a few FAPU (the report
// says how well, on samples the fit did not see).
#pragma once

#include <string>
#include <vector>

#include "eri/model.hpp"

namespace eriface {

struct ReduceConfig {
  std::vector<int> budgets;  // per group (model order); one value: every group; 0: keep all
  double ridge = 1e-4;       // lambda, relative to the mean diagonal of K^T K
  // How the centres are chosen from the group's support vectors: "importance" (the largest
  // sum over the group's FAPs of |coefficient| / the FAP's largest) or "spread" (evenly
  // over the stored order).
  std::string select = "importance";
  // Per group (model order; empty: none), support vectors always kept (they count toward
  // the budget): e.g. the real people's frames, few beside the synthetic ones and the
  // faces the kiosk will see.
  std::vector<std::vector<int>> keep;
};

struct ReduceFapReport {
  int fap = 0;
  double fitRmse = 0, heldOutRmse = 0;  // reduced against full, FAPU
  double outputSd = 0;                  // the full model's output spread on the held-out samples
};
struct ReduceGroupReport {
  int before = 0, after = 0;
  std::vector<ReduceFapReport> faps;
};

// `fit` and `heldOut`: feature vectors (m.basis.count floats each, the engine's projection
// of a frame: Q12 / 4096); `fitWeight` (empty: all 1) weighs each fit sample in the least
// squares. Throws std::invalid_argument on a budget list of the wrong length, too few
// samples, or more kept support vectors than the budget.
std::vector<ReduceGroupReport> reduceSupportSets(EriModel& m, const std::vector<std::vector<float>>& fit,
                                                 const std::vector<std::vector<float>>& heldOut,
                                                 const ReduceConfig& cfg, const std::vector<float>& fitWeight = {});

}  // namespace eriface
