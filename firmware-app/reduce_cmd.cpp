// `eriface-tools reduce`: a trained model's SVR groups cut to a budget of support vectors
// each, refitted to the full model's outputs on frames of the given sequences (the frames
// the engine would see: the oracle's alignment, the model's own projection).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "cli_error.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "fap/fap_table.hpp"
#include "storage/storage.hpp"
#include "train/reduce.hpp"
#include "util/rng.hpp"

namespace eriface {

namespace {

// The alignment the model's training frames had (its summary says; models before the
// option were trained on meta.json's eye centres): the real people's frames are found among
// the support vectors, and the refit's frames aligned, the same way.
Alignment trainedAlignment(const EriModel& m) {
  const nlohmann::json summary = nlohmann::json::parse(m.summary.empty() ? "{}" : m.summary, nullptr, false);
  if (summary.is_object() && summary.contains("alignment") && summary["alignment"] == kDeviceAlignment)
    return Alignment::Detector;
  return Alignment::Oracle;
}

constexpr float kFeatureMax = 32767.0f / 4096.0f;

// The engine's features of one input, as floats (Q12 / 4096).
std::vector<float> featuresOf(EriEngine& engine, std::span<const int16_t> input, std::vector<int16_t>& z) {
  engine.project(input, z);
  std::vector<float> out(z.size());
  for (size_t j = 0; j < z.size(); ++j) out[j] = z[j] / 4096.0f;
  return out;
}

// Largest |fixed - float| over the samples: the reduced model's fixed point against its
// float twin.
double fixedAgainstFloat(const EriModel& m, const std::vector<std::vector<float>>& samples) {
  EriEngine engine(m);
  std::vector<int16_t> zq(static_cast<size_t>(m.basis.count));
  std::vector<float> fixed(m.faps().size()), ref(fixed.size());
  double worst = 0;
  for (const auto& z : samples) {
    for (size_t j = 0; j < z.size(); ++j) zq[j] = static_cast<int16_t>(std::lround(z[j] * 4096.0f));
    engine.predict(zq, fixed);
    predictFloat(m, z, ref);
    for (size_t k = 0; k < fixed.size(); ++k)
      worst = std::max(worst, static_cast<double>(std::fabs(fixed[k] - ref[k])));
  }
  return worst;
}

// The support vectors that are frames of --keep-data: each frame (and its mirror image) is
// projected exactly as the trainer projected it (float, clamped at +-7.99, Q10), which
// finds it among a group's support vectors when it is one. The frames also join the fit,
// weighted.
std::vector<std::vector<int>> keptSupportVectors(const EriModel& m, const ReduceOptions& o, const InputMirror& mirror,
                                                 std::vector<std::vector<float>>& fit, std::vector<float>& weights) {
  std::vector<std::vector<int>> keep(m.groups.size());
  if (o.keepDirs.empty()) return keep;
  std::vector<std::map<std::vector<int16_t>, int>> index(m.groups.size());
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    const SvrGroup& g = m.groups[gi];
    const auto F = static_cast<size_t>(g.featureCount);
    for (int s = 0; s < g.count; ++s) {
      const auto at = g.svQ10.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(s) * F);
      index[gi].emplace(std::vector<int16_t>(at, at + static_cast<std::ptrdiff_t>(F)), s);
    }
  }
  const size_t E = m.mask.size();
  std::vector<float> input(m.inputSize()), z(static_cast<size_t>(m.basis.count));
  std::vector<std::set<int>> found(m.groups.size());
  EriEngine engine(m);
  std::vector<int16_t> zq(z.size()), flipped(m.inputSize());
  forEachSequence(
      o.keepDirs, m.geometry, m.mask, trainedAlignment(m), m.flows, m.light, [&](size_t d, LoadedSequence& s) {
        std::fprintf(stderr, "reduce: kept [%zu/%zu] %s\n", d + 1, o.keepDirs.size(), o.keepDirs[d].c_str());
        for (size_t i = static_cast<size_t>(s.repeatedNeutral); i < s.eriQ12.size(); ++i) {
          if (s.eriQ12[i].empty()) continue;
          for (int copy = 0; copy < (o.mirror ? 2 : 1); ++copy) {
            for (size_t k = 0; k < input.size(); ++k) {
              const float v = copy ? mirror.sign[k] * s.eriQ12[i][mirror.from[k]] : s.eriQ12[i][k];
              input[k] = v / (k < E ? 4096.0f : static_cast<float>(kFlowOne));
              flipped[k] = static_cast<int16_t>(v);
            }
            projectFloat(m, input, z);
            for (size_t gi = 0; gi < m.groups.size(); ++gi) {
              const SvrGroup& g = m.groups[gi];
              std::vector<int16_t> key(static_cast<size_t>(g.featureCount));
              for (int j = 0; j < g.featureCount; ++j)
                key[static_cast<size_t>(j)] = static_cast<int16_t>(
                    std::lround(std::clamp(z[static_cast<size_t>(g.featureBegin + j)], -7.99f, 7.99f) * 1024));
              const auto it = index[gi].find(key);
              if (it != index[gi].end()) found[gi].insert(it->second);
            }
            fit.push_back(featuresOf(engine, flipped, zq));
            weights.push_back(o.keepWeight);
          }
        }
      });
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    keep[gi].assign(found[gi].begin(), found[gi].end());
    std::fprintf(stderr, "reduce: group %zu: %zu of its %d support vectors are --keep-data frames\n", gi,
                 keep[gi].size(), m.groups[gi].count);
  }
  return keep;
}

}  // namespace

int runReduce(const ReduceOptions& o) {
  EriModel m = readModelFile(o.model);
  if (o.budgets.size() != 1 && o.budgets.size() != m.groups.size())
    throw UsageError("reduce: --budget takes one value or " + std::to_string(m.groups.size()) +
                     " (one per SVR group of " + o.model + "), not " + std::to_string(o.budgets.size()));
  const InputMirror mirror(m.geometry, m.mask, m.flows);
  EriEngine engine(m);
  std::vector<int16_t> z(static_cast<size_t>(m.basis.count)), flipped(m.inputSize());
  std::vector<std::vector<float>> fit, heldOut;
  long kept = 0;
  Rng rng(20261217);
  auto take = [&](std::vector<std::vector<float>>& to, std::span<const int16_t> input) {
    to.push_back(featuresOf(engine, input, z));
    if (o.noise <= 0) return;
    std::vector<float> noisy = to.back();
    // Within the projection's range, as the device clamps it (Q12 in int16).
    for (float& v : noisy) v = std::clamp(v + static_cast<float>(o.noise * rng.normal()), -kFeatureMax, kFeatureMax);
    to.push_back(std::move(noisy));
  };
  auto use = [&](const std::vector<std::string>& dirs, Alignment how) {
    forEachSequence(dirs, m.geometry, m.mask, how, m.flows, m.light, [&](size_t d, LoadedSequence& s) {
      std::fprintf(stderr, "reduce: [%zu/%zu] %s\n", d + 1, dirs.size(), dirs[d].c_str());
      for (size_t i = static_cast<size_t>(s.repeatedNeutral); i < s.eriQ12.size(); i += static_cast<size_t>(o.every)) {
        if (s.eriQ12[i].empty()) continue;
        // Two of three samples fit, the third checks the fit.
        auto& to = kept++ % 3 == 2 ? heldOut : fit;
        take(to, s.eriQ12[i]);
        if (!o.mirror) continue;
        for (size_t k = 0; k < flipped.size(); ++k)
          flipped[k] = static_cast<int16_t>(mirror.sign[k] * s.eriQ12[i][mirror.from[k]]);
        take(to, flipped);
      }
    });
  };
  use(o.dataDirs, trainedAlignment(m));
  if (!o.detectorDirs.empty()) use(o.detectorDirs, Alignment::Detector);
  std::vector<float> weights(fit.size(), 1.0f);
  const std::vector<std::vector<int>> keep = keptSupportVectors(m, o, mirror, fit, weights);
  ReduceConfig cfg;
  if (o.keepSvs) cfg.keep = keep;
  cfg.budgets = o.budgets;
  cfg.ridge = o.ridge;
  cfg.select = o.select;
  std::fprintf(stderr, "reduce: %zu samples to fit, %zu to check\n", fit.size(), heldOut.size());
  const auto report = reduceSupportSets(m, fit, heldOut, cfg, weights);
  nlohmann::json groups = nlohmann::json::array();
  for (size_t gi = 0; gi < report.size(); ++gi) {
    const auto& r = report[gi];
    std::printf("group %zu: %d -> %d support vectors\n", gi, r.before, r.after);
    nlohmann::json faps = nlohmann::json::array();
    for (const auto& f : r.faps) {
      std::printf(
          "  FAP %2d %-22s reduced vs full: RMSE %.2f FAPU fitted, %.2f held out (full model's output sd %.1f)\n",
          f.fap, std::string(fapInfo(f.fap).name).c_str(), f.fitRmse, f.heldOutRmse, f.outputSd);
      faps.push_back({{"fap", f.fap}, {"fit_rmse", f.fitRmse}, {"held_out_rmse", f.heldOutRmse}, {"sd", f.outputSd}});
    }
    groups.push_back({{"before", r.before}, {"after", r.after}, {"faps", faps}});
  }
  const double worst = fixedAgainstFloat(m, heldOut);
  std::printf("fixed point against float on the held-out samples: largest difference %.3f FAPU\n", worst);
  nlohmann::json summary = nlohmann::json::parse(m.summary.empty() ? "{}" : m.summary, nullptr, false);
  if (summary.is_discarded() || !summary.is_object()) summary = nlohmann::json::object();
  summary["reduced"] = {{"budgets", o.budgets},
                        {"every", o.every},
                        {"ridge", o.ridge},
                        {"noise", o.noise},
                        {"detector_data", o.detectorDirs.size()},
                        {"keep_data", o.keepDirs.size()},
                        {"keep_weight", o.keepWeight},
                        {"keep_support_vectors", o.keepSvs},
                        {"select", o.select},
                        {"mirrored", o.mirror},
                        {"fit_samples", fit.size()},
                        {"held_out", heldOut.size()},
                        {"groups", groups},
                        {"fixed_vs_float_fapu", worst}};
  m.summary = summary.dump();
  writeModelFile(o.out, m);
  std::printf("reduce: wrote %s (%zu support vectors)\n", o.out.c_str(), m.totalSupportVectors());
  return 0;
}

}  // namespace eriface
