// `eriface eval`: per-FAP RMSE (FAPU), MAE and Pearson r of a model on labelled sequences.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "eri/engine.hpp"
#include "fap/fap_table.hpp"
#include "pipeline/accuracy.hpp"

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
  forEachSequence(o.dataDirs, m.geometry, m.mask, align, m.hasFlow() ? &m.flow : nullptr,
                  [&](size_t, LoadedSequence& s) {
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
    std::printf(
        "frames %ld (%ld more without a face), alignment %s, mean r %.3f (expression FAPs; head pose "
        "48-50 not included)\n",
        frames, noFace, o.align.c_str(), out["mean_r"].get<double>());
  }
  return 0;
}

}  // namespace eriface
