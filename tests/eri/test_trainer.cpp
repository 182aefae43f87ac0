// The trainer on a small synthetic problem: ERIs made of known patterns whose weights are
// the FAP values. It must learn them, give the FAPs of one face region one gamma (one group
// of shared kernel evaluations on the device), train FAPs with the same targets once, and
// give the same model bytes however its threads are scheduled; a region can be a box.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "eri/engine.hpp"
#include "train/reduce.hpp"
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
// The fixed-point engine over every sample (E ERI entries, then flow features): FAP `fap`'s
// squared error against target `target` as a share of the targets' energy (their mean is ~0).
double engineErrorShare(const EriModel& m, const std::vector<TrainSample>& samples, int E, int fap, size_t target) {
  EriEngine engine(m);
  const auto faps = m.faps();
  const size_t at = static_cast<size_t>(std::find(faps.begin(), faps.end(), fap) - faps.begin());
  std::vector<float> out(faps.size());
  std::vector<int16_t> in(m.inputSize());
  double se = 0, var = 0;
  for (const auto& s : samples) {
    for (size_t k = 0; k < in.size(); ++k)
      in[k] = static_cast<int16_t>(std::lround(s.eri[k] * (static_cast<int>(k) < E ? 4096 : kFlowOne)));
    engine.estimate(in, out);
    se += (out[at] - s.target[target]) * (out[at] - s.target[target]);
    var += s.target[target] * s.target[target];
  }
  return se / var;
}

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
      s.target = {static_cast<float>(jaw > 0.5 ? 300 : 0), static_cast<float>(200 * corner),
                  static_cast<float>(200 * corner), static_cast<float>(150 * brow)};
      p.samples.push_back(std::move(s));
    }
  p.cfg.faps = {3, 12, 13, 31};
  p.cfg.regions = {{"upper face", 0, 42, {31}, false}, {"lower face", 38, p.g.height, {3, 12, 13}, true}};
  p.cfg.svrSamples = 240;
  return p;
}

// The lip corner's motion (FAP 12's label / 200) as a flow patch's features: y motion in the
// patch's four image-left columns, noise elsewhere, appended to the sample's input.
void appendCornerFlow(const FlowPatch& fp, float corner, Rng& r, TrainSample& s) {
  const int D = fp.dims();
  for (int k = 0; k < D; ++k) {
    const bool yCornerCell = k >= D / 2 && (k - D / 2) % fp.cellsX() < 4;  // y motion at the image-left end
    s.eri.push_back((yCornerCell ? -2.0f * corner : 0.0f) + 0.05f * static_cast<float>(r.normal()));
  }
}

// makeProblem with the corner taken out of the ERI and put into the mouth patch's flow, and
// the regions of a model that measures it: upper face, lower face, mouth box, mouth flow
// (the lip corners' region, with the box's eigen-ERIs).
Problem makeFlowProblem(const FlowPatch& fp) {
  Problem p = makeProblem();
  Rng r(11);
  for (auto& s : p.samples) {
    for (size_t k = 0; k < p.mask.size(); ++k)  // no corner in the ERI
      if (p.mask[k] / p.g.width >= 52 && p.mask[k] / p.g.width < 58)
        s.eri[k] = 1.0f + 0.01f * static_cast<float>(r.uniform(-1, 1));
    appendCornerFlow(fp, s.target[1] / 200.0f, r, s);
  }
  p.cfg.regions = {{"upper face", 0, 42, {31}, false},
                   {"lower face", 38, p.g.height, {3}, true},
                   {"mouth", 50, 60, {}, false, 0, 20, 44},
                   {"mouth flow", 0, 0, {12, 13}, false}};
  p.cfg.regions[3].flowPatch = 0;
  p.cfg.regions[3].withPrevious = true;
  return p;
}

// Within 5.5 columns and 3.5 rows of an eye's centre `cx`: the trainer's box of the eye's pixels.
bool inEyeBox(const CanonicalGeometry& g, uint16_t px, float cx) {
  const float x = static_cast<float>(px % g.width) + 0.5f, y = static_cast<float>(px / g.width) + 0.5f;
  return std::fabs(x - cx) <= 5.5f && std::fabs(y - g.eyeY) <= 3.5f;
}

// The ERI of a face whose eyes close by `left` and `right` (0-1): each eye's box raised by
// 0.6 a unit, over noise of sd 0.02.
void appendEyesEri(const Problem& p, double left, double right, Rng& r, TrainSample& s) {
  for (uint16_t px : p.mask) {
    double v = 1.0 + 0.02 * r.normal();
    if (inEyeBox(p.g, px, p.g.eyeLeftX)) v += 0.6 * left;
    if (inEyeBox(p.g, px, p.g.eyeRightX)) v += 0.6 * right;
    s.eri.push_back(static_cast<float>(v));
  }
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
  EXPECT_EQ(encodeModel(a), encodeModel(b));
}

TEST(Trainer, ABoxRegionSeesOnlyItsOwnPixels) {
  Problem p = makeProblem();
  p.cfg.regions = {{"upper face", 0, 42, {31}, false},
                   {"lower face", 38, p.g.height, {3}, true},
                   {"mouth", 50, 60, {12, 13}, false, 0, 20, 44}};
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  ASSERT_EQ(report.regionJ.size(), 3u);
  const int begin = report.regionJ[0] + report.regionJ[1], count = report.regionJ[2];
  ASSERT_GT(count, 0);
  // The box's eigen-ERIs are zero outside rows 50-59, columns 20-43, and not inside.
  const int P = m.basis.dims;
  for (int j = begin; j < begin + count; ++j) {
    int inside = 0;
    for (int i = 0; i < P; ++i) {
      const int y = m.mask[static_cast<size_t>(i)] / m.geometry.width,
                x = m.mask[static_cast<size_t>(i)] % m.geometry.width;
      const int16_t q = m.basis.basisQ14[static_cast<size_t>(j) * P + i];
      if (y >= 50 && y < 60 && x >= 20 && x < 44)
        inside += q != 0;
      else
        ASSERT_EQ(q, 0) << "eigen-ERI " << j << " reaches pixel (" << x << ", " << y << ") outside the box";
    }
    EXPECT_GT(inside, 0);
  }
  // The corners' group uses the box's features alone; the jaw's sees the regions before it.
  bool sawCorner = false, sawJaw = false;
  for (const auto& g : m.groups)
    for (const auto& f : g.faps) {
      if (f.fap == 12) {
        sawCorner = true;
        EXPECT_EQ(g.featureBegin, begin);
        EXPECT_EQ(g.featureCount, count);
      }
      if (f.fap == 3) {
        sawJaw = true;
        EXPECT_EQ(g.featureBegin, 0);
        EXPECT_EQ(g.featureCount, begin);
      }
    }
  EXPECT_TRUE(sawCorner && sawJaw);
  // And the corner is still learned from the box (fixed-point engine, training ERIs).
  EriEngine engine(m);
  const auto faps = m.faps();
  const size_t at = static_cast<size_t>(std::find(faps.begin(), faps.end(), 12) - faps.begin());
  std::vector<float> out(faps.size());
  std::vector<int16_t> eri(p.mask.size());
  double se = 0, var = 0;
  for (const auto& s : p.samples) {
    for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(s.eri[k] * 4096));
    engine.estimate(eri, out);
    se += (out[at] - s.target[1]) * (out[at] - s.target[1]);
    var += s.target[1] * s.target[1];  // the corner's targets have mean ~0
  }
  EXPECT_LT(se, 0.1 * var);
}

// Two flow patches (the mouth's, the upper face's): a region of the second patch reads that
// patch's features only, and a brow carried by them alone (the ERI's brow rows are noise)
// is learned through the fixed-point engine.
TEST(Trainer, ASecondFlowPatchIsItsOwnRegion) {
  Problem p = makeProblem();
  const FlowPatches fp = {mouthFlowPatch(), upperFaceFlowPatch()};
  const int D0 = fp[0].dims(), D1 = fp[1].dims(), E = static_cast<int>(p.mask.size()), P = E + D0 + D1;
  Rng r(12);
  for (auto& s : p.samples) {
    for (size_t k = 0; k < p.mask.size(); ++k)
      if (p.mask[k] / p.g.width >= 18 && p.mask[k] / p.g.width < 24)
        s.eri[k] = 1.0f + 0.01f * static_cast<float>(r.uniform(-1, 1));
    for (int k = 0; k < D0; ++k) s.eri.push_back(0.05f * static_cast<float>(r.normal()));
    const float brow = s.target[3] / 150.0f;
    for (int k = 0; k < D1; ++k)  // the upper patch's y components move with the brow
      s.eri.push_back((k >= D1 / 2 ? -2.0f * brow : 0.0f) + 0.05f * static_cast<float>(r.normal()));
  }
  p.cfg.regions = {{"upper face", 0, 42, {}, false},
                   {"upper face flow", 0, 0, {31}, false},
                   {"lower face", 38, p.g.height, {3, 12, 13}, true},
                   {"mouth flow", 0, 0, {}, false}};
  p.cfg.regions[1].flowPatch = 1;
  p.cfg.regions[1].withPrevious = true;
  p.cfg.regions[3].flowPatch = 0;
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report, fp);
  ASSERT_EQ(m.flows.size(), 2u);
  ASSERT_EQ(m.basis.dims, P);
  const int upperBegin = report.regionJ[0], upperCount = report.regionJ[1];
  ASSERT_GT(upperCount, 0);
  for (int j = upperBegin; j < upperBegin + upperCount; ++j)
    for (int i = 0; i < E + D0; ++i)  // the ERI's pixels and the mouth patch's features
      ASSERT_EQ(m.basis.basisQ14[static_cast<size_t>(j) * static_cast<size_t>(P) + static_cast<size_t>(i)], 0)
          << j << ", " << i;
  // A region naming a patch that was not measured is refused.
  FaceRegion bad = p.cfg.regions[3];
  bad.flowPatch = 2;
  TrainConfig badCfg = p.cfg;
  badCfg.regions.push_back(bad);
  report = {};
  EXPECT_THROW(trainModel(p.g, p.mask, p.samples, badCfg, report, fp), std::invalid_argument);
  // Through the fixed-point engine, FAP 31's squared error is under a tenth of its energy.
  EXPECT_LT(engineErrorShare(m, p.samples, E, 31, 3), 0.1);
}

// The mouth's flow as a region: its eigenvectors read the flow features only, the corner's
// group sees the box's features and the flow's, and a corner carried by the flow alone
// (the box's pixels are noise here) is learned through the fixed-point engine.
TEST(Trainer, AFlowRegionLearnsFromTheFlowFeatures) {
  const FlowPatch fp;
  Problem p = makeFlowProblem(fp);
  const int D = fp.dims(), E = static_cast<int>(p.mask.size());
  TrainReport report;
  EXPECT_THROW(trainModel(p.g, p.mask, p.samples, p.cfg, report), std::invalid_argument);  // inputs != mask size
  report = {};
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report, std::span<const FlowPatch>(&fp, 1));
  ASSERT_EQ(report.regionJ.size(), 4u);
  ASSERT_EQ(m.flowDims(), D);
  ASSERT_EQ(m.basis.dims, E + D);
  const int boxBegin = report.regionJ[0] + report.regionJ[1];
  const int flowBegin = boxBegin + report.regionJ[2], flowCount = report.regionJ[3];
  ASSERT_GT(flowCount, 0);
  for (int j = 0; j < m.basis.count; ++j)
    for (int i = 0; i < E + D; ++i) {
      const bool flowRow = j >= flowBegin, flowInput = i >= E;
      if (flowRow != flowInput) {
        ASSERT_EQ(m.basis.basisQ14[static_cast<size_t>(j) * (E + D) + i], 0) << j << ", " << i;
      }
    }
  bool sawCorner = false;
  for (const auto& g : m.groups)
    for (const auto& f : g.faps)
      if (f.fap == 12) {
        sawCorner = true;
        EXPECT_EQ(g.featureBegin, boxBegin);
        EXPECT_EQ(g.featureCount, report.regionJ[2] + flowCount);
      }
  EXPECT_TRUE(sawCorner);
  EXPECT_LT(engineErrorShare(m, p.samples, E, 12, 1), 0.1);
}

// A FAP of a flow region gets a linear term on the flow features. A face whose motion is
// as in training but whose ERI is unlike any the training saw (a real face's texture and
// shading against synthetic ones) then still gets the motion's value, where the SVR alone,
// whose kernel sees the ERI's eigen-ERIs too, falls back towards its bias (its kernel values
// all shrink away from the support vectors). On faces like the training's both fit.
TEST(Trainer, ALinearTermOnTheFlowHoldsWhenTheEriIsUnlikeTheTrainings) {
  const FlowPatch fp;
  Problem p = makeFlowProblem(fp);
  const int E = static_cast<int>(p.mask.size());
  Rng r(12);
  // FAP 12 of a face with this corner motion whose mouth box's ERI is 1 + `texture` x noise.
  auto corner12 = [&](const EriModel& m, float corner, float texture) {
    TrainSample s;
    Rng t(5);
    for (uint16_t px : p.mask) {
      const int y = px / p.g.width, x = px % p.g.width;
      const bool box = y >= 50 && y < 60 && x >= 20 && x < 44;
      s.eri.push_back(1.0f + (box ? texture * static_cast<float>(t.normal()) : 0.0f));
    }
    appendCornerFlow(fp, corner, r, s);
    std::vector<int16_t> in(m.inputSize());
    for (size_t k = 0; k < in.size(); ++k)
      in[k] = static_cast<int16_t>(std::lround(s.eri[k] * (static_cast<int>(k) < E ? 4096 : kFlowOne)));
    EriEngine engine(m);
    std::vector<float> out(m.faps().size());
    engine.estimate(in, out);
    const auto faps = m.faps();
    return out[static_cast<size_t>(std::find(faps.begin(), faps.end(), 12) - faps.begin())];
  };
  TrainReport with, without;
  const EriModel lin = trainModel(p.g, p.mask, p.samples, p.cfg, with, std::span<const FlowPatch>(&fp, 1));
  p.cfg.linear = false;
  const EriModel svr = trainModel(p.g, p.mask, p.samples, p.cfg, without, std::span<const FlowPatch>(&fp, 1));
  for (const auto& g : lin.groups)
    for (const auto& f : g.faps) EXPECT_EQ(f.hasLinear(), f.fap == 12 || f.fap == 13) << f.fap;
  for (const auto& g : svr.groups)
    for (const auto& f : g.faps) EXPECT_FALSE(f.hasLinear()) << f.fap;
  for (const auto& f : with.faps) EXPECT_EQ(f.linearFeatures > 0, f.fap == 12 || f.fap == 13) << f.fap;
  EXPECT_LT(engineErrorShare(lin, p.samples, E, 12, 1), 0.1);
  EXPECT_LT(engineErrorShare(svr, p.samples, E, 12, 1), 0.1);
  for (float texture : {0.0f, 0.1f, 0.2f, 0.4f})
    std::printf("corner 0.8, mouth texture %.1f: with the linear term %.0f, SVR alone %.0f (label 160)\n", texture,
                corner12(lin, 0.8f, texture), corner12(svr, 0.8f, texture));
  EXPECT_NEAR(corner12(lin, 0.8f, 0.0f), 160.0f, 30.0f);
  EXPECT_NEAR(corner12(svr, 0.8f, 0.0f), 160.0f, 30.0f);
  const float linFar = corner12(lin, 0.8f, 0.4f), svrFar = corner12(svr, 0.8f, 0.4f);
  EXPECT_GT(linFar, 110.0f);
  EXPECT_LT(svrFar, 80.0f);
}

// TrainConfig::residualShare scales the SVR's part of a FAP with a linear term and nothing
// else: the same training with FAP 12 at half its SVR (and FAP 3, which has no linear term,
// listed too) gives FAP 12 the same coefficients at half their scale, its estimate through
// the engine halfway between the linear term's and the whole model's, and FAP 3 unchanged.
TEST(Trainer, AResidualShareScalesTheSvrBesideTheLinearTermOnly) {
  const FlowPatch fp;
  Problem p = makeFlowProblem(fp);
  const int E = static_cast<int>(p.mask.size());
  TrainReport a, b;
  const EriModel whole = trainModel(p.g, p.mask, p.samples, p.cfg, a, std::span<const FlowPatch>(&fp, 1));
  p.cfg.residualShare = {{12, 0.5}, {3, 0.5}};
  const EriModel half = trainModel(p.g, p.mask, p.samples, p.cfg, b, std::span<const FlowPatch>(&fp, 1));
  ASSERT_EQ(whole.groups.size(), half.groups.size());
  for (size_t gi = 0; gi < whole.groups.size(); ++gi)
    for (size_t f = 0; f < whole.groups[gi].faps.size(); ++f) {
      const SvrFap &w = whole.groups[gi].faps[f], &h = half.groups[gi].faps[f];
      EXPECT_EQ(w.coefQ, h.coefQ) << w.fap;
      EXPECT_EQ(w.bias, h.bias) << w.fap;
      EXPECT_FLOAT_EQ(h.coefScale, w.fap == 12 ? 0.5f * w.coefScale : w.coefScale) << w.fap;
    }
  // The linear term alone: the SVR's share taken to nothing (the engine's sum without it).
  EriModel none = half;
  for (auto& g : none.groups)
    for (auto& f : g.faps)
      if (f.fap == 12) f.coefScale = 0;
  EriEngine ew(whole), eh(half), en(none);
  const auto faps = whole.faps();
  const size_t k12 = static_cast<size_t>(std::find(faps.begin(), faps.end(), 12) - faps.begin()),
               k3 = static_cast<size_t>(std::find(faps.begin(), faps.end(), 3) - faps.begin());
  std::vector<float> ow(faps.size()), oh(faps.size()), on(faps.size());
  double moved = 0;
  for (size_t i = 0; i < p.samples.size(); i += 7) {
    std::vector<int16_t> in(whole.inputSize());
    for (size_t k = 0; k < in.size(); ++k)
      in[k] = static_cast<int16_t>(
          std::lround(p.samples[i].eri[k] * (static_cast<int>(k) < E ? 4096.0f : static_cast<float>(kFlowOne))));
    ew.estimate(in, ow);
    eh.estimate(in, oh);
    en.estimate(in, on);
    EXPECT_NEAR(oh[k12], 0.5f * (ow[k12] + on[k12]), 0.5f) << i;
    EXPECT_EQ(oh[k3], ow[k3]) << i;
    moved = std::max(moved, static_cast<double>(std::fabs(ow[k12] - on[k12])));
  }
  EXPECT_GT(moved, 5.0);  // the SVR's part is not nothing here, so the halving is seen
}

// The upper lids' linear terms also read the ERI's pixels over the eyes (TrainConfig::
// linearEyes): a lid that closes raises its eye's ratios, here the only cue (the flow is
// noise), each eye on its own (a wink). The weights land on the eye boxes' mask pixels
// alone, and the fixed-point engine follows each lid; without them the term has none.
TEST(Trainer, TheUpperLidsLinearTermsReadTheEyesPixels) {
  Problem p;
  p.mask = makeMask(p.g);
  const FlowPatch fp = upperFaceFlowPatch();
  Rng r(31);
  const auto inBox = [&](uint16_t px, float cx) { return inEyeBox(p.g, px, cx); };
  for (int seq = 0; seq < 6; ++seq)
    for (int i = 0; i < 40; ++i) {
      const double left = r.uniform(0, 1) < 0.4 ? r.uniform(0, 1) : 0,
                   right = r.uniform(0, 1) < 0.4 ? r.uniform(0, 1) : 0;
      TrainSample s;
      s.sequence = seq;
      appendEyesEri(p, left, right, r, s);
      for (int k = 0; k < fp.dims(); ++k) s.eri.push_back(0.05f * static_cast<float>(r.normal()));
      s.target = {static_cast<float>(1000 * left), static_cast<float>(1000 * right)};
      p.samples.push_back(std::move(s));
    }
  p.cfg.faps = {19, 20};
  p.cfg.regions = {{"upper face", 0, 42, {}, false}, {"upper face flow", 0, 0, {19, 20}, false}};
  p.cfg.regions[1].flowPatch = 0;
  p.cfg.regions[1].withPrevious = true;
  p.cfg.svrSamples = 240;
  const int E = static_cast<int>(p.mask.size());
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report, std::span<const FlowPatch>(&fp, 1));
  int lids = 0;
  for (const auto& g : m.groups)
    for (const auto& f : g.faps) {
      ASSERT_EQ(f.linearEriQ.size(), p.mask.size()) << f.fap;
      for (size_t k = 0; k < p.mask.size(); ++k)
        if (f.linearEriQ[k] != 0) {
          ASSERT_TRUE(inBox(p.mask[k], p.g.eyeLeftX) || inBox(p.mask[k], p.g.eyeRightX)) << k;
        }
      ++lids;
    }
  EXPECT_EQ(lids, 2);
  EXPECT_LT(engineErrorShare(m, p.samples, E, 19, 0), 0.1);
  EXPECT_LT(engineErrorShare(m, p.samples, E, 20, 1), 0.1);
  p.cfg.linearEyes = false;
  report = {};
  const EriModel flowOnly = trainModel(p.g, p.mask, p.samples, p.cfg, report, std::span<const FlowPatch>(&fp, 1));
  for (const auto& g : flowOnly.groups)
    for (const auto& f : g.faps) EXPECT_TRUE(f.linearEriQ.empty()) << f.fap;
}

// Each upper lid's linear term reads its own side only (TrainConfig::linearLidsOwnSide):
// trained on faces that, like the real people, close both eyes together (the left eye's
// darkening and the right's always equal, and the flow's cells on both sides alike), a
// lid's weights stay off the other eye's pixels and the other side's flow cells, and a
// wink (one eye's cue alone) then moves its own lid far more than the other. With both
// eyes' features (the flag off) the ridge shares each lid's weight between the two eyes and
// the wink closes both.
TEST(Trainer, AnUpperLidsLinearTermReadsItsOwnSideSoThatAWinkClosesOneEye) {
  Problem p;
  p.mask = makeMask(p.g);
  const FlowPatch fp = upperFaceFlowPatch();
  const int E = static_cast<int>(p.mask.size());
  const float mid = 0.5f * (p.g.eyeLeftX + p.g.eyeRightX);
  const auto inBox = [&](uint16_t px, float cx) { return inEyeBox(p.g, px, cx); };
  const auto cellU = [&](int d) {
    return fp.u0 + fp.step * (static_cast<float>(fp.colBegin + (d % fp.cellsX()) * fp.pool) + 0.5f * fp.pool);
  };
  // One face: each eye's closing darkens (raises) its box and pulls its side's flow cells
  // in the lids' rows down.
  Rng r(37);
  auto face = [&](double left, double right, int seq) {
    TrainSample s;
    s.sequence = seq;
    appendEyesEri(p, left, right, r, s);
    for (int k = 0; k < fp.dims(); ++k) {
      const bool y = k >= fp.dims() / 2;
      const double closing = cellU(k) > mid ? left : right;
      s.eri.push_back(static_cast<float>(0.05 * r.normal() + (y ? 1.5 * closing : 0)));
    }
    s.target = {static_cast<float>(1000 * left), static_cast<float>(1000 * right)};
    return s;
  };
  for (int seq = 0; seq < 6; ++seq)
    for (int i = 0; i < 40; ++i) {
      const double both = r.uniform(0, 1) < 0.4 ? r.uniform(0, 1) : 0;
      p.samples.push_back(face(both, both, seq));
    }
  p.cfg.faps = {19, 20};
  p.cfg.regions = {{"upper face", 0, 42, {}, false}, {"upper face flow", 0, 0, {19, 20}, false}};
  p.cfg.regions[1].flowPatch = 0;
  p.cfg.regions[1].withPrevious = true;
  p.cfg.svrSamples = 240;
  p.cfg.residualShare = {{19, 0.25}, {20, 0.25}};  // the lids' estimate mostly the linear term's
  const std::vector<TrainSample> wink = {face(1, 0, 99), face(1, 0, 99), face(1, 0, 99)};
  auto winkGap = [&](const EriModel& m) {  // mean (FAP 19 - FAP 20) on the wink, FAPU
    EriEngine engine(m);
    const auto faps = m.faps();
    const size_t at19 = static_cast<size_t>(std::find(faps.begin(), faps.end(), 19) - faps.begin());
    const size_t at20 = static_cast<size_t>(std::find(faps.begin(), faps.end(), 20) - faps.begin());
    std::vector<float> out(faps.size());
    std::vector<int16_t> in(m.inputSize());
    double gap = 0;
    for (const auto& s : wink) {
      for (size_t k = 0; k < in.size(); ++k)
        in[k] = static_cast<int16_t>(std::lround(s.eri[k] * (static_cast<int>(k) < E ? 4096 : kFlowOne)));
      engine.estimate(in, out);
      gap += out[at19] - out[at20];
    }
    return gap / static_cast<double>(wink.size());
  };
  TrainReport report;
  const EriModel own = trainModel(p.g, p.mask, p.samples, p.cfg, report, std::span<const FlowPatch>(&fp, 1));
  for (const auto& g : own.groups)
    for (const auto& f : g.faps) {
      ASSERT_EQ(f.linearEriQ.size(), p.mask.size()) << f.fap;
      ASSERT_EQ(f.linearQ.size(), static_cast<size_t>(fp.dims())) << f.fap;
      const float ownEye = f.fap == 19 ? p.g.eyeLeftX : p.g.eyeRightX;
      const float otherEye = f.fap == 19 ? p.g.eyeRightX : p.g.eyeLeftX;
      int onOwn = 0;
      for (size_t k = 0; k < p.mask.size(); ++k) {
        if (inBox(p.mask[k], otherEye)) {
          EXPECT_EQ(f.linearEriQ[k], 0) << "FAP " << f.fap << " pixel " << k;
        }
        onOwn += inBox(p.mask[k], ownEye) && f.linearEriQ[k] != 0;
      }
      EXPECT_GT(onOwn, 0) << f.fap;
      for (int d = 0; d < fp.dims(); ++d)
        if (f.fap == 19 ? cellU(d) < mid : cellU(d) > mid) {
          EXPECT_EQ(f.linearQ[static_cast<size_t>(d)], 0) << f.fap << " " << d;
        }
    }
  EXPECT_LT(engineErrorShare(own, p.samples, E, 19, 0), 0.1);
  EXPECT_LT(engineErrorShare(own, p.samples, E, 20, 1), 0.1);
  const double ownGap = winkGap(own);
  p.cfg.linearLidsOwnSide = false;
  report = {};
  const EriModel both = trainModel(p.g, p.mask, p.samples, p.cfg, report, std::span<const FlowPatch>(&fp, 1));
  const double bothGap = winkGap(both);
  EXPECT_GT(ownGap, 500) << "a wink's closed lid over its open one, own side";
  EXPECT_LT(bothGap, 0.5 * ownGap) << "both eyes' features share the weight: the wink closes both";
}

// The linear terms that read the mouth's flow also read the ERI's pixels over the mouth and
// chin (TrainConfig::linearMouth): here a lip corner's only cue is a darkening below the
// nose (the flow is noise). The weights land in the mouth's box alone (columns within 0.75
// eye distances of the midline, rows 0.58-1.92 eye distances below the eyes), the engine
// follows the corner, and the upper face's FAP, whose term reads no mouth flow, gets none
// of them; without linearMouth the corner's term has no pixels either.
TEST(Trainer, TheMouthsLinearTermsReadTheMouthsPixels) {
  Problem p;
  p.mask = makeMask(p.g);
  const FlowPatches flows = {mouthFlowPatch(), upperFaceFlowPatch()};
  const int D = flowDims(flows);
  Rng r(37);
  const float d = static_cast<float>(p.g.eyeDistance()), cx = 0.5f * (p.g.eyeLeftX + p.g.eyeRightX);
  const auto inMouthBox = [&](uint16_t px) {
    const float x = static_cast<float>(px % p.g.width) + 0.5f, y = static_cast<float>(px / p.g.width) + 0.5f;
    return x >= cx - 0.75f * d && x < cx + 0.75f * d && y >= p.g.eyeY + 7.0f / 12 * d && y < p.g.eyeY + 23.0f / 12 * d;
  };
  const auto cue = [&](uint16_t px) {  // the darkening: lips' height, near the midline
    const float x = static_cast<float>(px % p.g.width) + 0.5f, y = static_cast<float>(px / p.g.width) + 0.5f;
    return std::fabs(x - cx) < 8 && y > 52 && y < 60;
  };
  for (int seq = 0; seq < 6; ++seq)
    for (int i = 0; i < 40; ++i) {
      const double corner = r.uniform(0, 1) < 0.5 ? r.uniform(0, 1) : 0;
      TrainSample s;
      s.sequence = seq;
      for (uint16_t px : p.mask)
        s.eri.push_back(static_cast<float>(1.0 + 0.02 * r.normal() - (cue(px) ? 0.5 * corner : 0)));
      for (int k = 0; k < D; ++k) s.eri.push_back(0.05f * static_cast<float>(r.normal()));
      s.target = {static_cast<float>(200 * corner), static_cast<float>(20 * r.normal())};
      p.samples.push_back(std::move(s));
    }
  p.cfg.faps = {12, 31};
  p.cfg.regions = {{"mouth flow", 0, 0, {12}, false}, {"upper face flow", 0, 0, {31}, false}};
  p.cfg.regions[0].flowPatch = 0;
  p.cfg.regions[1].flowPatch = 1;
  p.cfg.svrSamples = 240;
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report, flows);
  int mouthPixels = 0;
  for (uint16_t px : p.mask) mouthPixels += inMouthBox(px) ? 1 : 0;
  EXPECT_EQ(mouthPixels, 1118);  // the box within the 64 x 80 face's mask
  for (const auto& g : m.groups)
    for (const auto& f : g.faps) {
      if (f.fap == 31) {
        EXPECT_TRUE(f.linearEriQ.empty()) << "the brow's term reads no mouth pixel";
        continue;
      }
      ASSERT_EQ(f.linearEriQ.size(), p.mask.size());
      int weighted = 0;
      for (size_t k = 0; k < p.mask.size(); ++k)
        if (f.linearEriQ[k] != 0) {
          ASSERT_TRUE(inMouthBox(p.mask[k])) << k;
          ++weighted;
        }
      EXPECT_GT(weighted, 1000);
    }
  EXPECT_LT(engineErrorShare(m, p.samples, static_cast<int>(p.mask.size()), 12, 0), 0.15);
  p.cfg.linearMouth = false;
  report = {};
  const EriModel flowOnly = trainModel(p.g, p.mask, p.samples, p.cfg, report, flows);
  for (const auto& g : flowOnly.groups)
    for (const auto& f : g.faps) EXPECT_TRUE(f.linearEriQ.empty()) << f.fap;
}

// One person's recording (a single sequence) still cross-validates: by blocks of frames.
TEST(Trainer, OneSequenceCrossValidatesByBlocksOfFrames) {
  Problem p = makeProblem();
  for (auto& s : p.samples) s.sequence = 0;
  TrainReport report;
  trainModel(p.g, p.mask, p.samples, p.cfg, report);
  ASSERT_FALSE(report.faps.empty());
  for (const auto& f : report.faps) {
    EXPECT_LT(f.cvRmse, 1e6) << "FAP " << f.fap;
    EXPECT_FALSE(f.cvTrue.empty()) << "FAP " << f.fap;
  }
}

TEST(Trainer, ARegionTrainsItsSvrsOnItsOwnNumberOfSamples) {
  // The upper face's SVR on 60 of the 240 samples, the lower face's on all: the first can
  // have at most 60 support vectors, and its support vectors must still be the features of
  // the samples it was trained on (they are looked up through that region's own subsample).
  Problem p = makeProblem();
  p.cfg.regions[0].svrSamples = 60;
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  ASSERT_EQ(m.groups.size(), 2u);
  const SvrGroup* upper = nullptr;
  const SvrGroup* lower = nullptr;
  for (const auto& g : m.groups) (g.faps[0].fap == 31 ? upper : lower) = &g;
  ASSERT_TRUE(upper && lower);
  EXPECT_LE(upper->count, 60);
  EXPECT_GT(lower->count, 60) << "the lower face keeps the whole subsample";
  // Each of the upper group's support vectors is one of the 60 samples' features.
  std::vector<float> z(static_cast<size_t>(m.basis.count));
  int found = 0;
  for (int s = 0; s < upper->count; ++s) {
    for (int k = 0; k < 240; k += 4) {  // spread(240, 60): every 4th sample
      projectFloat(m, p.samples[static_cast<size_t>(k)].eri, z);
      bool same = true;
      for (int j = 0; j < upper->featureCount && same; ++j)
        same = std::abs(std::lround(std::clamp(z[static_cast<size_t>(upper->featureBegin + j)], -7.99f, 7.99f) * 1024) -
                        upper->svQ10[static_cast<size_t>(s * upper->featureCount + j)]) <= 1;
      if (same) {
        ++found;
        break;
      }
    }
  }
  EXPECT_EQ(found, upper->count);
  // And the model still learns the brow from its quarter of the data (fixed-point engine).
  EriEngine engine(m);
  std::vector<float> out(m.faps().size());
  std::vector<int16_t> eri(p.mask.size());
  const auto faps = m.faps();
  const size_t at = static_cast<size_t>(std::find(faps.begin(), faps.end(), 31) - faps.begin());
  double se = 0, var = 0;
  for (const auto& s : p.samples) {
    for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(s.eri[k] * 4096));
    engine.estimate(eri, out);
    se += (out[at] - s.target[3]) * (out[at] - s.target[3]);
    var += s.target[3] * s.target[3];
  }
  EXPECT_LT(se, 0.1 * var);
}

TEST(Trainer, AFapNotLabelledInSomeFramesLearnsFromTheOthersOnly) {
  // Two sequences (a "real person" labelled by the teacher) do not label the brow: NaN. Had
  // the trainer taken NaN (or 0) as a target, the brow would come out wrong there.
  Problem p = makeProblem();
  for (auto& s : p.samples)
    if (s.sequence >= 4) s.target[3] = std::numeric_limits<float>::quiet_NaN(), s.always = true;
  TrainReport report;
  const EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  EriEngine engine(m);
  std::vector<float> out(m.faps().size());
  std::vector<int16_t> eri(p.mask.size());
  const auto faps = m.faps();
  const size_t brow = static_cast<size_t>(std::find(faps.begin(), faps.end(), 31) - faps.begin());
  // On the unlabelled frames the brow still follows its pattern (learnt from the others):
  // the truth is the weight the pattern was drawn with, recovered from the targets of the
  // same pattern in makeProblem (150 x brow), so compare against a fresh problem's labels.
  const Problem truth = makeProblem();
  double se = 0, var = 0;
  int n = 0;
  for (size_t i = 0; i < p.samples.size(); ++i) {
    if (p.samples[i].sequence < 4) continue;
    for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(p.samples[i].eri[k] * 4096));
    engine.estimate(eri, out);
    const double t = truth.samples[i].target[3];
    se += (out[brow] - t) * (out[brow] - t);
    var += t * t;
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(se, 0.15 * var) << "the brow on frames that did not label it";
  for (const auto& g : m.groups)
    for (const auto& f : g.faps) EXPECT_TRUE(std::isfinite(f.bias)) << "FAP " << f.fap;
}

TEST(Trainer, AFapLabelledNowhereIsAClearError) {
  Problem p = makeProblem();
  for (auto& s : p.samples) s.target[3] = std::numeric_limits<float>::quiet_NaN();
  TrainReport report;
  try {
    trainModel(p.g, p.mask, p.samples, p.cfg, report);
    FAIL() << "trained a FAP without a single label";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("FAP 31 is labelled in no frame"), std::string::npos) << e.what();
  }
}

// A trained model's groups cut to half their support vectors, refitted to the full model's
// outputs: the reduced model follows the full one on samples the fit did not see, its
// fixed point agrees with its float twin, and it still learns the patterns.
TEST(Reduce, HalfTheSupportVectorsFollowTheFullModel) {
  Problem p = makeProblem();
  TrainReport report;
  EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  // The engine's features of every sample, and a second set from new faces of the same kind.
  EriEngine engine(m);
  std::vector<int16_t> eri(p.mask.size()), z(static_cast<size_t>(m.basis.count));
  auto features = [&](const std::vector<TrainSample>& set) {
    std::vector<std::vector<float>> out;
    for (const auto& s : set) {
      for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(s.eri[k] * 4096));
      engine.project(eri, z);
      std::vector<float> f(z.size());
      for (size_t j = 0; j < z.size(); ++j) f[j] = z[j] / 4096.0f;
      out.push_back(std::move(f));
    }
    return out;
  };
  const auto fit = features(p.samples);
  Problem other = makeProblem();  // the same seed: rebuild with different draws below
  Rng r(99);
  for (auto& s : other.samples)
    for (float& v : s.eri) v += static_cast<float>(0.01 * r.uniform(-1, 1));
  const auto heldOut = features(other.samples);

  const EriModel full = m;
  std::vector<int> budgets;
  for (const auto& g : m.groups) budgets.push_back(std::max(2, g.count / 2));
  ReduceConfig cfg;
  cfg.budgets = budgets;
  cfg.ridge = 1e-7;
  const auto rep = reduceSupportSets(m, fit, heldOut, cfg);
  ASSERT_EQ(rep.size(), m.groups.size());
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    EXPECT_EQ(m.groups[gi].count, budgets[gi]);
    EXPECT_EQ(rep[gi].after, budgets[gi]);
    EXPECT_EQ(rep[gi].before, full.groups[gi].count);
    EXPECT_EQ(m.groups[gi].svQ10.size(), static_cast<size_t>(budgets[gi] * m.groups[gi].featureCount));
    for (const auto& f : rep[gi].faps) {
      std::printf("group %zu FAP %d: %d -> %d support vectors, held-out RMSE %.2f FAPU (output sd %.1f)\n", gi, f.fap,
                  rep[gi].before, rep[gi].after, f.heldOutRmse, f.outputSd);
      EXPECT_LT(f.heldOutRmse, 0.1 * f.outputSd + 1.0) << "FAP " << f.fap;
    }
  }
  // Fixed point against float on the reduced model, and the patterns still learnt.
  EriEngine reduced(m);
  std::vector<float> fixed(m.faps().size()), ref(fixed.size());
  std::vector<int16_t> zq(z.size());
  double worst = 0;
  for (const auto& f : heldOut) {
    for (size_t j = 0; j < f.size(); ++j) zq[j] = static_cast<int16_t>(std::lround(f[j] * 4096));
    reduced.predict(zq, fixed);
    predictFloat(m, f, ref);
    for (size_t k = 0; k < fixed.size(); ++k)
      worst = std::max(worst, static_cast<double>(std::fabs(fixed[k] - ref[k])));
  }
  EXPECT_LT(worst, 2.0) << "FAPU";
  EXPECT_LT(engineErrorShare(m, p.samples, static_cast<int>(p.mask.size()), 12, 1), 0.15);
  EXPECT_LT(engineErrorShare(m, p.samples, static_cast<int>(p.mask.size()), 31, 3), 0.15);
  // The reduced model survives its own file format.
  EXPECT_EQ(encodeModel(decodeModel(encodeModel(m), "reduced")), encodeModel(m));
}

TEST(Reduce, RefusesABudgetListOfTheWrongLengthAndTooFewSamples) {
  Problem p = makeProblem();
  TrainReport report;
  EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  const std::vector<std::vector<float>> few(3, std::vector<float>(static_cast<size_t>(m.basis.count), 0.f));
  ReduceConfig cfg;
  cfg.budgets = {1, 1, 1};
  EXPECT_THROW(reduceSupportSets(m, few, few, cfg), std::invalid_argument);
  cfg.budgets = {m.groups[0].count - 1};
  EXPECT_THROW(reduceSupportSets(m, few, few, cfg), std::invalid_argument);  // 3 samples for many centres
  cfg.budgets = {2};
  cfg.select = "random";
  EXPECT_THROW(reduceSupportSets(m, few, few, cfg), std::invalid_argument);
  const std::vector<std::vector<float>> wrong(10, std::vector<float>(static_cast<size_t>(m.basis.count) + 1, 0.f));
  cfg.select = "importance";
  EXPECT_THROW(reduceSupportSets(m, wrong, wrong, cfg), std::invalid_argument);
}

// Centres chosen "spread" fill the budget besides the kept ones, without taking a kept one
// twice.
TEST(Reduce, SpreadFillsTheBudgetBesidesTheKeptSupportVectors) {
  Problem p = makeProblem();
  TrainReport report;
  EriModel m = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  EriEngine engine(m);
  std::vector<int16_t> eri(p.mask.size()), z(static_cast<size_t>(m.basis.count));
  std::vector<std::vector<float>> fit;
  for (const auto& s : p.samples) {
    for (size_t k = 0; k < eri.size(); ++k) eri[k] = static_cast<int16_t>(std::lround(s.eri[k] * 4096));
    engine.project(eri, z);
    fit.emplace_back(z.begin(), z.end());
    for (float& v : fit.back()) v /= 4096.0f;
  }
  ReduceConfig cfg;
  cfg.select = "spread";
  cfg.ridge = 1e-7;
  for (const auto& g : m.groups) {
    ASSERT_GE(g.count, 3);
    // Nearly all of them: an even spread over all would land on a kept one.
    cfg.budgets.push_back(std::min(g.count - 1, static_cast<int>(fit.size()) / 2));
    cfg.keep.push_back({0, 1});  // the first two of each group
  }
  const EriModel full = m;
  reduceSupportSets(m, fit, fit, cfg);
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    EXPECT_EQ(m.groups[gi].count, cfg.budgets[gi]);
    const size_t F = static_cast<size_t>(m.groups[gi].featureCount);
    for (size_t k = 0; k < 2; ++k)  // kept, and first in the stored order
      EXPECT_TRUE(std::equal(full.groups[gi].svQ10.begin() + static_cast<std::ptrdiff_t>(k * F),
                             full.groups[gi].svQ10.begin() + static_cast<std::ptrdiff_t>((k + 1) * F),
                             m.groups[gi].svQ10.begin() + static_cast<std::ptrdiff_t>(k * F)));
  }
}

// Greedy centres (rounds of refitting and adding the support vectors that best explain the
// rest) follow the full model on new faces at least as well as the largest coefficients do
// with a fifth of the support vectors, and keep the ones they must.
TEST(Reduce, GreedyCentresFollowTheFullModelBetterThanTheLargestCoefficients) {
  Problem p = makeProblem();
  TrainReport report;
  const EriModel trained = trainModel(p.g, p.mask, p.samples, p.cfg, report);
  EriEngine engine(trained);
  std::vector<int16_t> eri(p.mask.size()), z(static_cast<size_t>(trained.basis.count));
  Rng r(7);
  auto features = [&](double jitter) {
    std::vector<std::vector<float>> out;
    for (const auto& s : p.samples) {
      for (size_t k = 0; k < eri.size(); ++k)
        eri[k] = static_cast<int16_t>(std::lround((s.eri[k] + jitter * r.uniform(-1, 1)) * 4096));
      engine.project(eri, z);
      out.emplace_back(z.begin(), z.end());
      for (float& v : out.back()) v /= 4096.0f;
    }
    return out;
  };
  const auto fit = features(0), heldOut = features(0.01);
  double total[2] = {0, 0};
  for (int how = 0; how < 2; ++how) {
    EriModel m = trained;
    ReduceConfig cfg;
    cfg.select = how ? "greedy" : "importance";
    cfg.ridge = 1e-7;
    for (const auto& g : m.groups) {
      cfg.budgets.push_back(std::max(3, g.count / 5));
      cfg.keep.push_back({g.count - 1});  // the last of each group
    }
    const auto rep = reduceSupportSets(m, fit, heldOut, cfg);
    for (size_t gi = 0; gi < m.groups.size(); ++gi) {
      EXPECT_EQ(m.groups[gi].count, cfg.budgets[gi]);
      const size_t F = static_cast<size_t>(m.groups[gi].featureCount);
      const auto last = trained.groups[gi].svQ10.end() - static_cast<std::ptrdiff_t>(F);
      EXPECT_TRUE(
          std::equal(last, trained.groups[gi].svQ10.end(), m.groups[gi].svQ10.end() - static_cast<std::ptrdiff_t>(F)))
          << cfg.select << ": group " << gi << " lost the support vector it must keep";
      for (const auto& f : rep[gi].faps) total[how] += f.heldOutRmse / (f.outputSd + 1e-9);
    }
  }
  std::printf("held-out RMSE over the output sd, summed over the FAPs: importance %.3f, greedy %.3f\n", total[0],
              total[1]);
  EXPECT_LT(total[1], total[0]);
}
