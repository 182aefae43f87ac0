// `eriface model info`: what a model file holds.
#include <algorithm>
#include <cstdio>

#include "commands.hpp"
#include "eri/model.hpp"
#include "fap/fap_table.hpp"

namespace eriface {

int runModelInfo(const std::string& path) {
  EriModel m = readModelFile(path);
  std::printf("model %s (format version %u)\n", path.c_str(), m.formatVersion);
  std::printf("canonical face %dx%d, eyes at (%.0f, %.0f) and (%.0f, %.0f), %zu masked pixels\n", m.geometry.width,
              m.geometry.height, m.geometry.eyeRightX, m.geometry.eyeY, m.geometry.eyeLeftX, m.geometry.eyeY,
              m.mask.size());
  std::printf("light normalisation of the ERI: %s\n", eriLightName(m.light));
  for (size_t k = 0; k < m.flows.size(); ++k) {
    const FlowPatch& f = m.flows[k];
    std::printf(
        "flow patch %zu: %dx%d patch at %.2f canonical px per pixel from (%.0f, %.0f); %d features (%dx%d cells of "
        "%d px, x and y); %d levels, window %d, %d iterations\n",
        k, f.width, f.height, f.step, f.u0, f.v0, f.dims(), f.cellsX(), f.cellsY(), f.pool, f.params.levels,
        f.params.window, f.params.iterations);
  }
  std::printf("eigen-ERIs: J = %d (over the ERI%s), variance kept %.1f %% (per-region thresholds up to %.1f %%)\n",
              m.basis.count, m.hasFlow() ? " and the flow" : "", 100 * m.basis.varianceKept, 100 * m.basis.theta);
  std::printf("SVR (%s, RBF): %zu groups, %zu support vectors in all\n", m.svrType.c_str(), m.groups.size(),
              m.totalSupportVectors());
  for (const auto& g : m.groups) {
    std::printf("  gamma %.5f, %d shared support vectors over features %d-%d:\n", g.gamma, g.count, g.featureBegin,
                g.featureBegin + g.featureCount - 1);
    for (const auto& f : g.faps) {
      const auto nonZero = [](const std::vector<int32_t>& q) {
        return std::count_if(q.begin(), q.end(), [](int32_t v) { return v != 0; });
      };
      const auto linear = nonZero(f.linearQ), eri = nonZero(f.linearEriQ);
      std::string term;
      if (linear || eri) term = ", and a linear term on " + std::to_string(linear) + " flow features";
      if (eri) term += " and " + std::to_string(eri) + " ERI pixels";
      std::printf("    FAP %2d %-22s %5d support vectors, CV RMSE %.1f FAPU%s\n", f.fap,
                  std::string(fapInfo(f.fap).name).c_str(), f.supportVectors, f.cvRmse, term.c_str());
    }
  }
  std::printf("training data: %s\n", m.summary.c_str());
  return 0;
}

}  // namespace eriface
