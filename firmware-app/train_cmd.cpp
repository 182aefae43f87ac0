// `eriface train`: labelled sequences -> .erim model (float training, quantised output),
// with an optional HTML report of the PCA and the SVRs.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "cli_error.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "fap/fap_table.hpp"
#include "image_file.hpp"
#include "storage/storage.hpp"
#include "train/trainer.hpp"

namespace eriface {
namespace {

void writeReport(const std::string& dir, const EriModel& m, const TrainReport& r) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  // Eigenvalue curves: cumulative variance against the number of eigen-ERIs, per region.
  {
    cv::Mat img(300, 500, CV_8UC3, cv::Scalar(255, 255, 255));
    const cv::Scalar colours[] = {cv::Scalar(180, 60, 20), cv::Scalar(20, 120, 200), cv::Scalar(40, 160, 40)};
    const int n = 160;
    for (size_t reg = 0; reg < r.regionEigenvalues.size(); ++reg) {
      const auto& ev = r.regionEigenvalues[reg];
      double total = 0;
      for (double v : ev) total += std::max(v, 0.0);
      double cum = 0;
      cv::Point prev(40, 260);
      const cv::Scalar c = colours[reg % 3];
      for (int i = 0; i < std::min<int>(n, static_cast<int>(ev.size())); ++i) {
        cum += std::max(ev[static_cast<size_t>(i)], 0.0);
        cv::Point p(40 + (i + 1) * 440 / n, 260 - static_cast<int>(220 * cum / total));
        cv::line(img, prev, p, c, 2, cv::LINE_AA);
        prev = p;
      }
      const int xJ = 40 + r.regionJ[reg] * 440 / n;
      cv::line(img, {xJ, 40}, {xJ, 260}, c, 1);
      // One legend line per region in its colour, low on the right where the curves are flat.
      cv::putText(img, r.regionNames[reg] + ": J = " + std::to_string(r.regionJ[reg]),
                  {300, 200 + 18 * static_cast<int>(reg)}, cv::FONT_HERSHEY_SIMPLEX, 0.42, c, 1, cv::LINE_AA);
    }
    const int yTheta = 260 - static_cast<int>(220 * m.basis.theta);
    cv::line(img, {40, yTheta}, {480, yTheta}, cv::Scalar(0, 0, 200), 1);
    cv::putText(img, "cumulative variance against J, per face region", {40, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "0", {34, 278}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0));
    cv::putText(img, std::to_string(n), {466, 278}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0));
    cv::rectangle(img, {40, 40}, {480, 260}, cv::Scalar(0, 0, 0));
    writeImageFile((fs::path(dir) / "eigenvalues.png").string(), img);
  }
  // The first eigen-ERIs as images (grey = 0, light = +, dark = -).
  {
    const auto& g = m.geometry;
    const int k = static_cast<int>(r.eigenEris.size());
    cv::Mat img(g.height * 3, g.width * 3 * std::max(k, 1), CV_8UC1, cv::Scalar(128));
    for (int e = 0; e < k; ++e) {
      cv::Mat one(g.height, g.width, CV_8UC1, cv::Scalar(128));
      float mx = 1e-6f;
      for (float v : r.eigenEris[static_cast<size_t>(e)]) mx = std::max(mx, std::fabs(v));
      for (size_t i = 0; i < m.mask.size(); ++i)
        one.data[m.mask[i]] = static_cast<uint8_t>(
            std::clamp(128.0f + 127.0f * r.eigenEris[static_cast<size_t>(e)][i] / mx, 0.0f, 255.0f));
      cv::resize(one, img(cv::Rect(e * g.width * 3, 0, g.width * 3, g.height * 3)), {g.width * 3, g.height * 3}, 0, 0,
                 cv::INTER_NEAREST);
    }
    writeImageFile((fs::path(dir) / "eigen-eris.png").string(), img);
  }
  // Predicted vs true (cross-validated) per FAP, and the CV error bars.
  std::string rows;
  for (const auto& f : r.faps) {
    cv::Mat img(220, 220, CV_8UC3, cv::Scalar(255, 255, 255));
    float lo = 0, hi = 1;
    for (float v : f.cvTrue) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    auto px = [&](float v) { return 10 + static_cast<int>(200 * (v - lo) / (hi - lo)); };
    cv::line(img, {10, 210}, {210, 10}, cv::Scalar(160, 160, 160));
    for (size_t i = 0; i < f.cvTrue.size(); ++i)
      cv::circle(img, {px(f.cvTrue[i]), 220 - px(f.cvPred[i])}, 1, cv::Scalar(180, 60, 20), cv::FILLED);
    cv::putText(img, "FAP " + std::to_string(f.fap), {12, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    const std::string name = "fap" + std::to_string(f.fap) + ".png";
    writeImageFile((fs::path(dir) / name).string(), img);
    char row[512];
    std::snprintf(row, sizeof row,
                  "<tr><td>%d %s</td><td>%.1f</td><td>%.4g</td><td>%.4g</td><td>%.3g</td><td>%.3g</td><td><img "
                  "src=\"%s\"></td></tr>\n",
                  f.fap, std::string(fapInfo(f.fap).name).c_str(), f.cvRmse, f.C, f.gamma, f.epsilon, f.nu,
                  name.c_str());
    rows += row;
  }
  {
    const int n = static_cast<int>(r.faps.size());
    cv::Mat img(260, std::max(200, 30 * n + 40), CV_8UC3, cv::Scalar(255, 255, 255));
    double mx = 1;
    for (const auto& f : r.faps) mx = std::max(mx, f.cvRmse);
    for (int i = 0; i < n; ++i) {
      const int h = static_cast<int>(200 * r.faps[static_cast<size_t>(i)].cvRmse / mx);
      cv::rectangle(img, {30 + 30 * i, 230 - h}, {50 + 30 * i, 230}, cv::Scalar(180, 60, 20), cv::FILLED);
      cv::putText(img, std::to_string(r.faps[static_cast<size_t>(i)].fap), {30 + 30 * i, 250}, cv::FONT_HERSHEY_SIMPLEX,
                  0.35, cv::Scalar(0, 0, 0));
    }
    cv::putText(img, "cross-validated RMSE per FAP (FAPU), max " + std::to_string(static_cast<int>(mx)), {30, 20},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    writeImageFile((fs::path(dir) / "cv-error.png").string(), img);
  }
  std::ostringstream html;
  html << "<!doctype html><html><head><meta charset=\"utf-8\"><title>eriface training report</title>"
          "<style>body{font-family:sans-serif}td{padding:2px 8px}</style></head><body>\n"
       << "<h1>eriface training report</h1>\n<p>J = " << r.J << " eigen-ERIs keep " << 100 * r.varianceKept
       << " % of the variance (per-region thresholds up to " << 100 * m.basis.theta << " %); "
       << m.totalSupportVectors() << " support vectors; SVR type " << m.svrType << ".</p>\n"
       << "<h2>Eigenvalues</h2><img src=\"eigenvalues.png\">\n<h2>First eigen-ERIs</h2><img src=\"eigen-eris.png\">\n"
       << "<h2>Cross-validation error</h2><img src=\"cv-error.png\">\n"
       << "<h2>Per FAP (predicted vs true, cross-validated)</h2><table><tr><th>FAP</th><th>CV RMSE</th><th>C</th>"
          "<th>gamma</th><th>epsilon</th><th>nu</th><th></th></tr>\n"
       << rows << "</table>\n<h2>Training data</h2><pre>" << m.summary << "</pre></body></html>\n";
  writeFileAtomically((fs::path(dir) / "index.html").string(), html.str());
}

// A region by field name (an aggregate initialiser by position broke when a field was
// added): a band of canonical rows, or with patch >= 0 that flow patch's features.
FaceRegion region(const std::string& name, const std::vector<int>& faps, int rowBegin, int rowEnd, int patch = -1) {
  FaceRegion r;
  r.name = name;
  r.faps = faps;
  r.rowBegin = rowBegin;
  r.rowEnd = rowEnd;
  r.flowPatch = patch;
  return r;
}

// The face regions (each its own eigen-ERI space) and the flow patches they measure.
std::vector<FaceRegion> faceRegions(const CanonicalGeometry& g, const TrainOptions& o, FlowPatches& flows) {
  const bool upperFlow = o.upperFlow;
  std::vector<FaceRegion> regions;
  // Canonical rows (eyes at row 30, mouth near row 55): the upper face to just below the
  // eyes, the lower face from the cheekbones down; they overlap by four rows. Lids and
  // brows regress on the upper face alone (the lower face's variation only hides theirs);
  // the jaw, mid lips, stretch and cheeks on both, whose co-occurring cues they use, and so
  // do head pitch and yaw. The lip corners regress on a box around the mouth (rows 44-59,
  // columns 18-45, symmetric about the midline for the mirror) and on the mouth's flow from
  // the neutral face: without the face's outline, chin and cheeks, whose ratio changes with
  // pose and light drown a corner's pixel of motion, and with the motion itself, which does
  // not depend on the lips' and skin's brightness the way the ratio does. The held-out
  // figures behind each choice are in docs/architecture.md.
  // The upper face's flow (brows and lids) works the same way for FAPs 19-22 and 31-38:
  // their regressors see the upper face's eigen-ERIs and the flow's.
  flows = {mouthFlowPatch()};
  const std::vector<int> upperFaps = {19, 20, 21, 22, 31, 32, 33, 34, 35, 36, 37, 38};
  regions.push_back(region("upper face", upperFlow ? std::vector<int>{} : upperFaps, 0, 42));
  if (upperFlow) {
    flows.push_back(upperFaceFlowPatch());
    regions.push_back(region("upper face flow", upperFaps, 0, 0, 1));
    regions.back().withPrevious = !o.upperFlowAlone;
  }
  // The mid upper lip and the stretch (4, 6, 7) regress with the lip corners on the mouth box
  // and its flow, or on the lower face (--lips-from); the jaw (3) on the mouth, the lower
  // face, or the lower face with every region's features, the mouth's flow among them
  // (--jaw-from whole-face, the lower face's other FAPs then too).
  std::vector<int> lower = {5, 41, 42, 48, 49}, mouth = {12, 13};
  for (int f : {4, 6, 7}) (o.lipsFrom == "mouth" ? mouth : lower).push_back(f);
  (o.jawFrom == "mouth" ? mouth : lower).push_back(3);
  std::sort(lower.begin(), lower.end());
  std::sort(mouth.begin(), mouth.end());
  regions.push_back(region("lower face", lower, 38, g.height));
  regions.back().allFeatures = true;
  regions.back().wholeFace = o.jawFrom == "whole-face";
  regions.push_back(region("mouth", {}, 44, 60));
  regions.back().colBegin = 18;
  regions.back().colEnd = 46;
  regions.push_back(region("mouth flow", mouth, 0, 0, 0));
  regions.back().withPrevious = true;  // the mouth box's eigen-ERIs and the flow's
  return regions;
}

// --linear-faps: "all" (every FAP whose SVR sees a flow region: empty), "upper-and-mouth"
// (the FAPs of the flow regions themselves: brows, lids and the mouth's, whose motion the
// patches cover; the jaw, the cheeks, the lower mid lip and head pose, on the whole face, are
// left to their SVRs), or a comma-separated list of the trained FAPs.
std::vector<int> linearFaps(const std::string& spec, const TrainConfig& cfg) {
  if (spec == "all") return {};
  std::vector<int> out;
  if (spec == "upper-and-mouth") {
    for (const FaceRegion& r : cfg.regions)
      if (r.isFlow()) out.insert(out.end(), r.faps.begin(), r.faps.end());
    if (out.empty()) throw UsageError("train: --linear-faps upper-and-mouth: no flow region has FAPs");
    return out;
  }
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    int f = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), f);
    if (ec != std::errc() || end != item.data() + item.size() ||
        std::find(cfg.faps.begin(), cfg.faps.end(), f) == cfg.faps.end())
      throw UsageError("train: --linear-faps: '" + item +
                       "' is not a trained FAP (give all, upper-and-mouth, or a list such as 12,13)");
    out.push_back(f);
  }
  if (out.empty()) throw UsageError("train: --linear-faps: an empty list (use --no-linear for none)");
  return out;
}

// --residual-share: "none", or FAP:SHARE,... over the trained FAPs, each share in (0, 1]. The
// default names FAPs a --faps list may leave out: it applies to those trained; a list the
// user gives must name trained FAPs only.
std::vector<std::pair<int, double>> residualShares(const std::string& spec, const std::vector<int>& faps) {
  std::vector<std::pair<int, double>> out;
  if (spec == "none") return out;
  const bool byDefault = spec == TrainOptions::kDefaultResidualShare;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    int f = 0;
    double share = 0;
    const size_t colon = item.find(':');
    const char* end = item.data() + item.size();
    const bool ok = colon != std::string::npos &&
                    std::from_chars(item.data(), item.data() + colon, f).ptr == item.data() + colon &&
                    std::from_chars(item.data() + colon + 1, end, share).ptr == end && share > 0 && share <= 1;
    const bool trained = std::find(faps.begin(), faps.end(), f) != faps.end();
    if (ok && !trained && byDefault) continue;
    if (!ok || !trained)
      throw UsageError("train: --residual-share: '" + item +
                       "' is not FAP:SHARE with a trained FAP and a share in (0, 1] (e.g. 31:0.5,33:0.75, or none)");
    for (const auto& [g, s] : out)
      if (g == f) throw UsageError("train: --residual-share: FAP " + std::to_string(f) + " is given twice");
    out.emplace_back(f, share);
  }
  if (out.empty() && !byDefault) throw UsageError("train: --residual-share: an empty list (use none for no change)");
  return out;
}

}  // namespace

int runTrain(const TrainOptions& o) {
  if (o.dataDirs.empty()) throw UsageError("train: at least one --data DIR is needed");
  if (o.svr != "epsilon" && o.svr != "nu") throw UsageError("train: --svr must be epsilon or nu");
  CanonicalGeometry g;
  const std::vector<uint16_t> mask = makeMask(g);
  std::vector<TrainSample> samples;
  std::vector<int> faps = defaultEngineFaps();
  faps.insert(faps.end(), enginePoseFaps().begin(), enginePoseFaps().end());
  if (!o.faps.empty()) {
    for (int f : o.faps)
      if (std::find(faps.begin(), faps.end(), f) == faps.end())
        throw UsageError("train: --faps: FAP " + std::to_string(f) + " is not one the engine estimates");
    faps = o.faps;
  }
  TrainConfig cfg;
  cfg.faps = faps;
  FlowPatches flows;
  cfg.regions = faceRegions(g, o, flows);
  std::string regionNames;
  for (const FaceRegion& r : cfg.regions) regionNames += (regionNames.empty() ? "" : ", ") + r.name;
  if (o.theta.size() != 1 && o.theta.size() != cfg.regions.size())
    throw UsageError("train: --theta takes one value or " + std::to_string(cfg.regions.size()) + " (" + regionNames +
                     "), not " + std::to_string(o.theta.size()));
  // --svr-samples: one value, or one per region with FAPs (those with SVRs), in order.
  std::vector<FaceRegion*> withSvrs;
  std::string svrNames;
  for (FaceRegion& r : cfg.regions)
    if (!r.faps.empty()) {
      svrNames += (withSvrs.empty() ? "" : ", ") + r.name;
      withSvrs.push_back(&r);
    }
  if (o.svrSamples.size() != 1 && o.svrSamples.size() != withSvrs.size())
    throw UsageError("train: --svr-samples takes one value or " + std::to_string(withSvrs.size()) + " (" + svrNames +
                     "), not " + std::to_string(o.svrSamples.size()));
  if (o.svrSamples.size() > 1)
    for (size_t r = 0; r < withSvrs.size(); ++r) withSvrs[r]->svrSamples = o.svrSamples[r];
  cfg.linearFaps = linearFaps(o.linearFaps, cfg);
  cfg.residualShare = residualShares(o.residualShare, cfg.faps);
  cfg.theta = *std::max_element(o.theta.begin(), o.theta.end());
  if (o.theta.size() > 1)
    for (size_t r = 0; r < cfg.regions.size(); ++r) cfg.regions[r].theta = o.theta[r];
  // Mirror augmentation: each frame also enters training mirrored (the canonical frame and
  // its mask are symmetric about the face's midline), with left and right FAPs swapped. A
  // mirrored person is another face with the light from the other side, and left and right
  // FAPs see the same number of examples. The mirror copy keeps its sequence number, so
  // cross-validation never sees a face's mirror image in another fold.
  const InputMirror mirror(g, mask, flows);
  const size_t E = mask.size();
  // A box region must be symmetric too, or a mirrored frame would move pixels in or out of it.
  for (const FaceRegion& r : cfg.regions)
    if (r.colEnd > 0 && r.colBegin + r.colEnd != g.width)
      throw std::logic_error("train: face region '" + r.name + "' is not symmetric about the midline");
  nlohmann::json sequences = nlohmann::json::array();
  const EriLight light = o.light == "median-halves" ? EriLight::MedianHalves : EriLight::None;
  const Alignment align = o.align == "oracle" ? Alignment::Oracle : Alignment::Detector;
  forEachSequence(o.dataDirs, g, mask, align, flows, light, [&](size_t d, LoadedSequence& s) {
    std::fprintf(stderr, "train: [%zu/%zu] %s: %zu frames, neutral residual %.4f\n", d + 1, o.dataDirs.size(),
                 o.dataDirs[d].c_str(), s.eriQ12.size(), s.neutralResidual);
    for (int copy = 0; copy < (o.mirror ? 2 : 1); ++copy)
      for (size_t i = static_cast<size_t>(s.repeatedNeutral); i < s.eriQ12.size(); ++i) {
        if (s.eriQ12[i].empty()) continue;  // no face in this frame (a real person's)
        TrainSample t;
        t.sequence = static_cast<int>(d);
        t.always = s.realPerson;
        t.eri.resize(mirror.from.size());
        for (size_t k = 0; k < t.eri.size(); ++k)
          t.eri[k] = (copy ? mirror.sign[k] * s.eriQ12[i][mirror.from[k]] : s.eriQ12[i][k]) /
                     (k < E ? 4096.0f : static_cast<float>(kFlowOne));
        for (int f : faps) {
          const MirroredFap mf = copy ? mirrorFap(f) : MirroredFap{f, 1};
          const FapFrame& label = s.labels.frames[i];
          // A FAP the frame does not label (the teacher's) trains on the synthetic people only.
          t.target.push_back(label.has(mf.number) ? static_cast<float>(mf.sign) * label.get(mf.number)
                                                  : std::numeric_limits<float>::quiet_NaN());
        }
        // A real person's frame counts `realWeight` times (the SVR's loss weighs it so): they
        // are few beside the synthetic people, and they are the faces the kiosk will see.
        for (int w = 1; w < (s.realPerson ? o.realWeight : 1); ++w) samples.push_back(t);
        samples.push_back(std::move(t));
      }
    sequences.push_back({{"dir", std::filesystem::path(o.dataDirs[d]).filename().string()},
                         {"frames", s.eriQ12.size()},
                         {"kind", s.realPerson ? "real (teacher labels)" : "synthetic"}});
  });
  cfg.maxJ = o.maxJ;
  cfg.svrSamples = o.svrSamples[0];
  cfg.gridSamples = o.gridSamples;
  cfg.svr = o.svr;
  cfg.whiten = o.whiten;
  cfg.linear = o.linear;
  cfg.linearRidge = o.linearRidge;
  cfg.linearRealShare = o.linearRealShare;
  cfg.linearEyes = o.linearEyes;
  cfg.linearLidsOwnSide = o.linearLidsOwnSide;
  cfg.linearMouth = o.linearMouth;
  cfg.progress = [](const std::string& s) { std::fprintf(stderr, "train: %s\n", s.c_str()); };
  TrainReport report;
  EriModel m = trainModel(g, mask, samples, cfg, report, flows);
  m.light = light;
  m.summary = nlohmann::json({{"sequences", sequences},
                              {"samples", samples.size()},
                              {"svr", o.svr},
                              {"theta", o.theta},
                              {"max_j", o.maxJ},
                              {"svr_samples", o.svrSamples},
                              {"grid_samples", o.gridSamples},
                              {"mirrored", o.mirror},
                              {"upper_face_flow", o.upperFlow},
                              {"upper_face_flow_alone", o.upperFlowAlone},
                              {"lips_from", o.lipsFrom},
                              {"jaw_from", o.jawFrom},
                              {"light", eriLightName(light)},
                              {"real_weight", o.realWeight},
                              {"whiten", o.whiten},
                              {"linear", o.linear ? nlohmann::json({{"ridge", o.linearRidge},
                                                                    {"real_share", o.linearRealShare},
                                                                    {"eyes_eri", o.linearEyes},
                                                                    {"lids_own_side", o.linearLidsOwnSide},
                                                                    {"mouth_eri", o.linearMouth},
                                                                    {"residual_share", o.residualShare}})
                                                  : nlohmann::json(false)},
                              {"alignment", o.align == "oracle" ? kOracleAlignment : kDeviceAlignment}})
                  .dump();
  auto parent = std::filesystem::path(o.out).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  writeModelFile(o.out, m);
  if (!o.reportDir.empty()) writeReport(o.reportDir, m, report);
  std::printf("train: wrote %s (J = %d, %.1f %% variance, %zu FAPs, %zu support vectors)\n", o.out.c_str(),
              m.basis.count, 100 * m.basis.varianceKept, m.faps().size(), m.totalSupportVectors());
  return 0;
}

}  // namespace eriface
