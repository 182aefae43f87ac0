// `eriface eval`: per-FAP RMSE (FAPU), MAE and Pearson r of a model on labelled sequences.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_error.hpp"
#include "pipeline/accuracy.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "eri/engine.hpp"
#include "fap/fap_table.hpp"

namespace eriface {

int runEval(const EvalOptions& o) {
  if (o.dataDirs.empty()) throw UsageError("eval: at least one --data DIR is needed");
  EriModel m = readModelFile(o.model);
  EriEngine engine(m);
  const std::vector<int> faps = m.faps();
  std::vector<FapAccuracy> acc(faps.size());
  std::vector<float> est(faps.size());
  long frames = 0, noFace = 0;
  const Alignment align = o.align == "oracle" ? Alignment::Oracle : Alignment::Detector;
  forEachSequence(o.dataDirs, m.geometry, m.mask, align, m.hasFlow() ? &m.flow : nullptr, [&](size_t, LoadedSequence& s) {
    for (size_t i = 0; i < s.eriQ12.size(); ++i) {
      if (s.eriQ12[i].empty()) {  // no face: nothing estimated, nothing scored
        ++noFace;
        continue;
      }
      engine.estimate(s.eriQ12[i], est);
      for (size_t f = 0; f < faps.size(); ++f) acc[f].add(s.labels.frames[i].get(faps[f]), est[f]);
      ++frames;
    }
  });
  nlohmann::json out;
  out["frames"] = frames;
  out["frames_without_face"] = noFace;
  out["alignment"] = o.align;
  nlohmann::json fj = nlohmann::json::object();
  double rSum = 0;
  int rCount = 0;
  for (size_t f = 0; f < faps.size(); ++f) {
    const FapAccuracy& a = acc[f];
    if (faps[f] < 48 || faps[f] > 50) rSum += a.r(), ++rCount;  // head pose is not an expression
    fj[std::to_string(faps[f])] = {{"rmse", a.rmse()}, {"mae", a.mae()}, {"r", a.r()}};
  }
  out["faps"] = fj;
  out["mean_r"] = rCount == 0 ? 0.0 : rSum / rCount;
  if (o.json) {
    std::printf("%s\n", out.dump(1).c_str());
  } else {
    std::printf("%-24s %8s %8s %6s\n", "FAP", "RMSE", "MAE", "r");
    for (int fap : faps) {
      const auto& e = fj[std::to_string(fap)];
      std::printf("%2d %-21s %8.1f %8.1f %6.3f\n", fap, std::string(fapInfo(fap).name).c_str(), e["rmse"].get<double>(),
                  e["mae"].get<double>(), e["r"].get<double>());
    }
    std::printf("frames %ld (%ld more without a face), alignment %s, mean r %.3f (expression FAPs; head pose "
                "48-50 not included)\n",
                frames, noFace, o.align.c_str(), out["mean_r"].get<double>());
  }
  return 0;
}

int runModelInfo(const std::string& path) {
  EriModel m = readModelFile(path);
  std::printf("model %s (format version %u)\n", path.c_str(), EriModel::kVersion);
  std::printf("canonical face %dx%d, eyes at (%.0f, %.0f) and (%.0f, %.0f), %zu masked pixels\n", m.geometry.width,
              m.geometry.height, m.geometry.eyeRightX, m.geometry.eyeY, m.geometry.eyeLeftX, m.geometry.eyeY,
              m.mask.size());
  if (m.hasFlow()) {
    const FlowPatch& f = m.flow;
    std::printf("mouth flow: %dx%d patch at %.2f canonical px per pixel from (%.0f, %.0f); %d features (%dx%d cells of "
                "%d px, x and y); %d levels, window %d, %d iterations\n",
                f.width, f.height, f.step, f.u0, f.v0, f.dims(), f.cellsX(), f.cellsY(), f.pool, f.params.levels,
                f.params.window, f.params.iterations);
  }
  std::printf("eigen-ERIs: J = %d (over the ERI%s), variance kept %.1f %% (per-region thresholds up to %.1f %%)\n",
              m.basis.count, m.hasFlow() ? " and the mouth flow" : "", 100 * m.basis.varianceKept, 100 * m.basis.theta);
  std::printf("SVR (%s, RBF): %zu groups, %zu support vectors in all\n", m.svrType.c_str(), m.groups.size(),
              m.totalSupportVectors());
  for (const auto& g : m.groups) {
    std::printf("  gamma %.5f, %d shared support vectors:\n", g.gamma, g.count);
    for (const auto& f : g.faps)
      std::printf("    FAP %2d %-22s %5d support vectors, CV RMSE %.1f FAPU\n", f.fap,
                  std::string(fapInfo(f.fap).name).c_str(), f.supportVectors, f.cvRmse);
  }
  std::printf("training data: %s\n", m.summary.c_str());
  return 0;
}

}  // namespace eriface
