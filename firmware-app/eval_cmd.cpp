// `eriface eval`: per-FAP RMSE (FAPU), MAE and Pearson r of a model on labelled sequences.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "eri/engine.hpp"
#include "fap/fap_table.hpp"
#include "pipeline/accuracy.hpp"
#include "storage/storage.hpp"

namespace eriface {
namespace {

double eyeErrorPct(const EyePair& truth, const EyePair& found) {
  const double iod = std::hypot(truth.leftX - truth.rightX, truth.leftY - truth.rightY);
  const double l = std::hypot(found.leftX - truth.leftX, found.leftY - truth.leftY);
  const double r = std::hypot(found.rightX - truth.rightX, found.rightY - truth.rightY);
  return iod > 0 ? 50.0 * (l + r) / iod : 0.0;
}

void printSummary(const nlohmann::json& out, const std::vector<int>& faps, const std::string& align) {
  const nlohmann::json& fj = out["faps"];
  std::printf("%-24s %8s %8s %6s %6s\n", "FAP", "RMSE", "MAE", "r", "gain");
  for (int fap : faps) {
    if (!fj.contains(std::to_string(fap))) continue;
    const auto& e = fj[std::to_string(fap)];
    std::printf("%2d %-21s %8.1f %8.1f %6.3f %6.2f\n", fap, std::string(fapInfo(fap).name).c_str(),
                e["rmse"].get<double>(), e["mae"].get<double>(), e["r"].get<double>(), e["gain"].get<double>());
  }
  if (out.contains("eye_error_pct"))
    std::printf("eyes against meta.json's: mean %.1f %%, median %.1f %%, p90 %.1f %% of the inter-ocular distance\n",
                out["eye_error_pct"]["mean"].get<double>(), out["eye_error_pct"]["median"].get<double>(),
                out["eye_error_pct"]["p90"].get<double>());
  if (out.contains("winks"))
    std::printf(
        "winks (one upper lid closed, the other open): %ld frames, the closed lid's estimate above the open one's "
        "in %.0f %%, by a third of the labels' difference in %.0f %%; the estimates' difference %.2f of the "
        "labels'\n",
        out["winks"]["frames"].get<long>(), 100 * out["winks"]["closed_above_open"].get<double>(),
        100 * out["winks"]["closed_above_open_by_a_third"].get<double>(),
        out["winks"]["difference_ratio"].get<double>());
  std::printf(
      "frames %ld (%ld more without a face), alignment %s, mean r %.3f (expression FAPs; head pose "
      "48-50 not included)\n",
      out["frames"].get<long>(), out["frames_without_face"].get<long>(), align.c_str(), out["mean_r"].get<double>());
}

}  // namespace

int runEval(const EvalOptions& o) {
  if (o.dataDirs.empty()) throw UsageError("eval: at least one --data DIR is needed");
  if (o.enroll) return runEvalEnroll(o);
  EriModel m = readModelFile(o.model);
  EriEngine engine(m);
  const std::vector<int> faps = m.faps();
  std::vector<FapAccuracy> acc(faps.size());
  std::vector<float> est(faps.size());
  long frames = 0, noFace = 0;
  // The alignment's eye centres against meta.json's (the truth, or the teacher's), per frame:
  // the mean of the two eyes' distances in % of the inter-ocular distance.
  std::vector<double> eyeErr;
  WinkScore winks;
  const auto at = [&](int fap) { return static_cast<size_t>(std::find(faps.begin(), faps.end(), fap) - faps.begin()); };
  const size_t lidL = at(19), lidR = at(20);
  const size_t yawAt = at(49);
  std::string dump = "folder,frame,fap,label,estimate\n";
  // The whitened eigen-ERI features the SVRs see, per frame (to compare real people's with
  // the synthetic people's: how far outside the training distribution they fall).
  std::string featureCsv = "folder,frame";
  std::vector<int16_t> z(static_cast<size_t>(m.basis.count));
  for (int j = 0; j < m.basis.count; ++j) featureCsv += ",f" + std::to_string(j);
  featureCsv += '\n';
  // --inputs-out: one float32 row per scored frame, the model's FAPs' labels (NaN: not
  // labelled) then the input vector (ERI ratio, flow in patch pixels); the .tsv says which.
  std::string inputRows, inputIndex = "folder\tframe\treal\n";
  const auto addInputRow = [&](const LoadedSequence& s, size_t i) {
    std::vector<float> row;
    row.reserve(faps.size() + s.eriQ12[i].size());
    for (int fap : faps) row.push_back(s.labels.frames[i].has(fap) ? s.labels.frames[i].get(fap) : NAN);
    const size_t eri = m.mask.size();
    for (size_t k = 0; k < s.eriQ12[i].size(); ++k)
      row.push_back(static_cast<float>(s.eriQ12[i][k]) / (k < eri ? 4096.0f : static_cast<float>(kFlowOne)));
    inputRows.append(reinterpret_cast<const char*>(row.data()), row.size() * sizeof(float));
    inputIndex += s.dir + '\t' + std::to_string(i) + '\t' + (s.realPerson ? "1" : "0") + '\n';
  };
  const Alignment align = o.align == "oracle" ? Alignment::Oracle : Alignment::Detector;
  forEachSequence(o.dataDirs, m.geometry, m.mask, align, m.flows, m.light, [&](size_t, LoadedSequence& s) {
    for (size_t i = static_cast<size_t>(s.repeatedNeutral); i < s.eriQ12.size(); ++i) {
      if (s.eriQ12[i].empty()) {  // no face: nothing estimated, nothing scored
        ++noFace;
        continue;
      }
      engine.estimate(s.eriQ12[i], est);
      if (yawAt < faps.size() && s.yawFound[i]) est[yawAt] = *s.yawFound[i];  // as the device shows it
      if (!o.inputsOut.empty()) addInputRow(s, i);
      if (!o.featuresOut.empty()) {
        engine.project(s.eriQ12[i], z);
        featureCsv += s.dir + ',' + std::to_string(i);
        char buf[24];
        for (int16_t v : z) {
          std::snprintf(buf, sizeof buf, ",%.4f", v / 4096.0);
          featureCsv += buf;
        }
        featureCsv += '\n';
      }
      const FapFrame& truth = s.labels.frames[i];
      // Only the FAPs the frame's labels have (the teacher labels some).
      for (size_t f = 0; f < faps.size(); ++f) {
        if (!truth.has(faps[f])) continue;
        acc[f].add(truth.get(faps[f]), est[f]);
        if (!o.dump.empty())
          dump += s.dir + ',' + std::to_string(i) + ',' + std::to_string(faps[f]) + ',' +
                  std::to_string(truth.get(faps[f])) + ',' + std::to_string(est[f]) + '\n';
      }
      if (lidL < faps.size() && lidR < faps.size() && truth.has(19) && truth.has(20))
        winks.add(truth.get(19), truth.get(20), est[lidL], est[lidR]);
      ++frames;
      if (s.eyeTruth[i] && s.eyesFound[i]) eyeErr.push_back(eyeErrorPct(*s.eyeTruth[i], *s.eyesFound[i]));
    }
  });
  if (!o.dump.empty()) writeFileAtomically(o.dump, dump);
  if (!o.featuresOut.empty()) writeFileAtomically(o.featuresOut, featureCsv);
  if (!o.inputsOut.empty()) {
    // Built by appends: GCC 12's -O3 warns (-Wrestrict, a false positive) on `"" + std::string&&`.
    std::string header = "# faps ";
    for (std::size_t i = 0; i < faps.size(); ++i) {
      if (i > 0) header += ',';
      header += std::to_string(faps[i]);
    }
    header += " eri ";
    header += std::to_string(m.mask.size());
    header += " flow ";
    header += std::to_string(m.flowDims());
    header += '\n';
    header += inputIndex;
    writeFileAtomically(o.inputsOut + ".f32", inputRows);
    writeFileAtomically(o.inputsOut + ".tsv", header);
  }
  nlohmann::json out;
  out["frames"] = frames;
  out["frames_without_face"] = noFace;
  out["alignment"] = o.align;
  nlohmann::json fj = nlohmann::json::object();
  double rSum = 0;
  int rCount = 0;
  for (size_t f = 0; f < faps.size(); ++f) {
    const FapAccuracy& a = acc[f];
    if (a.n == 0) continue;                                     // not labelled in these folders
    if (faps[f] < 48 || faps[f] > 50) rSum += a.r(), ++rCount;  // head pose is not an expression
    fj[std::to_string(faps[f])] = {{"rmse", a.rmse()}, {"mae", a.mae()}, {"r", a.r()}, {"gain", a.gain()}};
  }
  out["faps"] = fj;
  out["mean_r"] = rCount == 0 ? 0.0 : rSum / rCount;
  if (!eyeErr.empty()) {
    std::sort(eyeErr.begin(), eyeErr.end());
    double sum = 0;
    long over10 = 0;
    for (double e : eyeErr) sum += e, over10 += e > 10 ? 1 : 0;
    out["eye_error_pct"] = {{"mean", sum / static_cast<double>(eyeErr.size())},
                            {"median", eyeErr[eyeErr.size() / 2]},
                            {"p90", eyeErr[eyeErr.size() * 9 / 10]},
                            {"over_10_pct", static_cast<double>(over10) / static_cast<double>(eyeErr.size())},
                            {"frames", eyeErr.size()}};
  }
  if (winks.n > 0)
    out["winks"] = {{"frames", winks.n},
                    {"closed_above_open", winks.aboveShare()},
                    {"closed_above_open_by_a_third", winks.aboveThirdShare()},
                    {"difference_ratio", winks.ratio()}};
  if (o.json)
    std::printf("%s\n", out.dump(1).c_str());
  else
    printSummary(out, faps, o.align);
  return 0;
}

}  // namespace eriface
