// The trainer on a small synthetic problem: ERIs made of known patterns whose weights are
// the FAP values. It must learn them, give the FAPs of one face region one gamma (one group
// of shared kernel evaluations on the device), train FAPs with the same targets once, and
// give the same model bytes however its threads are scheduled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "eri/model.hpp"
#include "train/trainer.hpp"
#include "util/rng.hpp"

using namespace eriface;

namespace {

struct Problem {
  CanonicalGeometry g;
  std::vector<uint16_t> mask;
  std::vector<TrainSample> samples;
  TrainConfig cfg;
};

// Upper-face pattern (a brow-like band) weighted by FAP 31, lower-face patterns (a mouth
// band and a chin band) weighted by FAP 12 = FAP 13 and, as a step, by FAP 3: a sharp
// target whose own best gamma differs from the smooth corner's (without sharing the lower
// face would need two groups).
Problem makeProblem() {
  Problem p;
  p.mask = makeMask(p.g);
  Rng r(7);
  for (int seq = 0; seq < 6; ++seq)
    for (int i = 0; i < 40; ++i) {
      const double brow = r.uniform(-1, 1), jaw = r.uniform(0, 1), corner = r.uniform(-1, 1);
      TrainSample s;
      s.sequence = seq;
      for (uint16_t px : p.mask) {
        const int y = px / p.g.width;
        double v = 1.0 + 0.01 * r.uniform(-1, 1);
        if (y >= 18 && y < 24) v += 0.2 * brow;
        if (y >= 52 && y < 58) v += 0.3 * corner;
        if (y >= 66 && y < 74) v -= 0.25 * jaw;
        s.eri.push_back(static_cast<float>(v));
      }
      s.target = {static_cast<float>(jaw > 0.5 ? 300 : 0), static_cast<float>(200 * corner), static_cast<float>(200 * corner),
                  static_cast<float>(150 * brow)};
      p.samples.push_back(std::move(s));
    }
  p.cfg.faps = {3, 12, 13, 31};
  p.cfg.regions = {{"upper face", 0, 42, {31}, false}, {"lower face", 38, p.g.height, {3, 12, 13}, true}};
  p.cfg.svrSamples = 240;
  return p;
}

std::string bytesOf(const EriModel& m, const std::string& name) {
  const auto path = std::filesystem::temp_directory_path() / name;
  writeModelFile(path.string(), m);
  std::ifstream in(path, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  return b;
}

}  // namespace

TEST(Trainer, LearnsThePatternsWithOneGammaPerRegionAndTwinFapsOnce) {
  Problem p = makeProblem();
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  EXPECT_EQ(m.groups.size(), 2u) << "one gamma, so one group of kernel evaluations, per face region";
  const SvrFap* f12 = nullptr;
  const SvrFap* f13 = nullptr;
  for (const auto& g : m.groups)
    for (const auto& f : g.faps) {
      if (f.fap == 12) f12 = &f;
      if (f.fap == 13) f13 = &f;
    }
  ASSERT_TRUE(f12 && f13);
  EXPECT_EQ(f12->coefQ, f13->coefQ) << "FAPs with the same targets share one SVR";
  EXPECT_EQ(f12->bias, f13->bias);

  // The model follows the targets on its training ERIs (fixed-point engine).
  EriEngine engine(m);
  std::vector<float> out(m.faps().size());
  std::vector<int16_t> eri(p.mask.size());
  double se[4] = {}, var[4] = {}, mean[4] = {};
  for (const auto& s : p.samples)
    for (size_t f = 0; f < 4; ++f) mean[f] += s.target[f] / static_cast<double>(p.samples.size());
  const auto faps = m.faps();
  for (const auto& s : p.samples) {
    for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(s.eri[k] * 4096));
    engine.estimate(eri, out);
    for (size_t f = 0; f < 4; ++f) {
      const size_t at = static_cast<size_t>(std::find(faps.begin(), faps.end(), p.cfg.faps[f]) - faps.begin());
      se[f] += (out[at] - s.target[f]) * (out[at] - s.target[f]);
      var[f] += (s.target[f] - mean[f]) * (s.target[f] - mean[f]);
    }
  }
  // The smooth targets within 10 % of their variance, the step (FAP 3, at the region's
  // shared gamma) within 20 %.
  for (size_t f = 0; f < 4; ++f)
    EXPECT_LT(se[f], (f == 0 ? 0.2 : 0.1) * var[f]) << "FAP " << p.cfg.faps[f] << ": too much variance unexplained";
}

TEST(Trainer, GivesTheSameModelEveryTime) {
  Problem p = makeProblem();
  TrainReport r1, r2;
  const EriModel a = trainModel(p.g, p.mask, p.samples, p.cfg, r1);
  const EriModel b = trainModel(p.g, p.mask, p.samples, p.cfg, r2);
  EXPECT_EQ(bytesOf(a, "eriface-trainer-a.erim"), bytesOf(b, "eriface-trainer-b.erim"));
}
