// The mouth's dense flow: known motions recovered, the pooled features against their float
// twin, no allocation per frame, the model's flow section and the engine on flow inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include "alloc_counter.hpp"
#include "eri/engine.hpp"
#include "eri/flow.hpp"
#include "eri/frame_input.hpp"
#include "util/rng.hpp"

using namespace eriface;

namespace {

// A smooth random texture (sums of sinusoids), sampled at (x - dx(x, y), y - dy(x, y)):
// the reference moved by the field d.
template <class Field>
std::vector<uint8_t> texture(int w, int h, Field d) {
  std::vector<uint8_t> img(static_cast<size_t>(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto [dx, dy] = d(static_cast<float>(x), static_cast<float>(y));
      const double u = x - dx, v = y - dy;
      const double s = 128 + 40 * std::sin(u * 0.31 + 0.7) * std::cos(v * 0.23) + 30 * std::sin((u + 1.7 * v) * 0.19) +
                       20 * std::cos(u * 0.11 - v * 0.37);
      img[static_cast<size_t>(y * w + x)] = static_cast<uint8_t>(std::clamp(std::lround(s), 0L, 255L));
    }
  return img;
}

// Mean flow error over the interior (a margin of `m` pixels), against the field d.
template <class Field>
double interiorError(const std::vector<float>& f, int w, int h, int m, Field d) {
  const size_t n = static_cast<size_t>(w * h);
  double e = 0;
  int k = 0;
  for (int y = m; y < h - m; ++y)
    for (int x = m; x < w - m; ++x, ++k) {
      const auto [dx, dy] = d(static_cast<float>(x), static_cast<float>(y));
      const size_t o = static_cast<size_t>(y * w + x);
      e += std::hypot(f[o] - dx, f[n + o] - dy);
    }
  return e / k;
}

}  // namespace

TEST(Flow, RecoversTranslations) {
  const int W = 72, H = 52;
  DenseFlow flow(W, H);
  const auto ref = texture(W, H, [](float, float) { return std::pair{0.0f, 0.0f}; });
  flow.setReference(ref);
  std::vector<float> f(2 * W * H);
  // Sub-pixel, a few pixels (the coarse level's job), and none at all.
  for (auto [dx, dy] :
       {std::pair{0.4f, -0.3f}, std::pair{-1.3f, 0.8f}, std::pair{2.6f, -1.9f}, std::pair{0.0f, 0.0f}}) {
    auto field = [&](float, float) { return std::pair{dx, dy}; };
    flow.compute(texture(W, H, field), f);
    // Bound: 0.1 px mean end-point error inside a 10-pixel margin (measured 0.015-0.018).
    EXPECT_LT(interiorError(f, W, H, 10, field), 0.1) << dx << ", " << dy;
  }
}

TEST(Flow, RecoversASmoothDeformation) {
  const int W = 72, H = 52;
  DenseFlow flow(W, H);
  flow.setReference(texture(W, H, [](float, float) { return std::pair{0.0f, 0.0f}; }));
  // A lip corner's kind of motion: the right half rises, more towards the edge.
  auto field = [](float x, float) { return std::pair{0.0f, x > 36 ? -0.05f * (x - 36) : 0.0f}; };
  std::vector<float> f(2 * W * H);
  flow.compute(texture(W, H, field), f);
  // Bound: 0.15 px mean (the window averages across the kink at x = 36; measured ~0.06).
  EXPECT_LT(interiorError(f, W, H, 10, field), 0.15);
  // And it is the motion itself: the rising side moves (-1.08 measured), the still side not.
  const size_t n = static_cast<size_t>(W * H);
  EXPECT_LT(f[n + 26 * W + 60], -0.9f);  // at x = 60 the truth is -1.2
  EXPECT_NEAR(f[n + 26 * W + 15], 0.0f, 0.15f);
}

TEST(Flow, ComputeAllocatesNothing) {
  FlowPatch p;
  DenseFlow flow(p);
  const auto ref = texture(p.width, p.height, [](float, float) { return std::pair{0.0f, 0.0f}; });
  const auto img = texture(p.width, p.height, [](float, float) { return std::pair{0.7f, 0.2f}; });
  std::vector<float> f(2 * static_cast<size_t>(p.width * p.height));
  std::vector<int16_t> feat(static_cast<size_t>(p.dims()));
  test::AllocationScope scope;
  flow.setReference(ref);
  for (int i = 0; i < 3; ++i) {
    flow.compute(img, f);
    flowFeatures(p, f, feat);
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Flow, FeaturesPoolClampAndMatchTheFloatTwin) {
  FlowPatch p;
  const size_t n = static_cast<size_t>(p.width * p.height);
  std::vector<float> f(2 * n);
  Rng r(5);
  for (auto& v : f) v = static_cast<float>(3 * r.normal());
  f[static_cast<size_t>(p.rowBegin * p.width + p.colBegin)] = 100;  // clamps at kFlowClamp after pooling
  std::vector<int16_t> q(static_cast<size_t>(p.dims()));
  std::vector<float> ref(q.size());
  flowFeatures(p, f, q);
  flowFeaturesFloat(p, f, ref);
  double worst = 0;
  for (size_t i = 0; i < q.size(); ++i) worst = std::max(worst, std::fabs(q[i] / double{kFlowOne} - ref[i]));
  EXPECT_LE(worst, 0.5 / kFlowOne + 1e-6);  // rounding to Q9 only
  EXPECT_FLOAT_EQ(ref[0], kFlowClamp);
  // Cell (1, 0) of the x plane: the mean of its 2x2 pixels.
  const size_t o = static_cast<size_t>(p.rowBegin * p.width + p.colBegin + 2);
  EXPECT_NEAR(ref[1], std::clamp(0.25f * (f[o] + f[o + 1] + f[o + p.width] + f[o + p.width + 1]), -12.0f, 12.0f), 1e-5);
  // The y plane follows the x plane.
  const size_t y0 = n + static_cast<size_t>(p.rowBegin * p.width + p.colBegin);
  EXPECT_NEAR(ref[static_cast<size_t>(p.cellsX() * p.cellsY())],
              std::clamp(0.25f * (f[y0] + f[y0 + 1] + f[y0 + p.width] + f[y0 + p.width + 1]), -12.0f, 12.0f), 1e-5);
}

TEST(Flow, PatchMapsOntoTheCanonicalMouth) {
  FlowPatch p;
  EXPECT_EQ(p.check(), "");
  EXPECT_EQ(p.dims(), 2 * 28 * 16);
  // Canonical -> camera: scale 2, offset (10, 20). Patch centre (36, 26) is canonical (32, 53).
  const Affine c(2, 0, 10, 0, 2, 20);
  const Affine a = p.toCamera(c);
  EXPECT_FLOAT_EQ(a.xu * 36 + a.xv * 26 + a.tx, 2 * 32 + 10);
  EXPECT_FLOAT_EQ(a.yu * 36 + a.yv * 26 + a.ty, 2 * 53 + 20);
  FlowPatch bad = p;
  bad.colEnd = 80;
  EXPECT_NE(bad.check(), "");
  EXPECT_THROW(DenseFlow(8, 8, FlowParams{}), std::invalid_argument);  // too small for 2 levels
  FlowParams zero;
  zero.window = 0;
  EXPECT_THROW(DenseFlow(72, 52, zero), std::invalid_argument);
}

TEST(Flow, FrameInputNeedsTheNeutralPatches) {
  CanonicalGeometry g;
  const auto mask = makeMask(g);
  const FlowPatches p = {mouthFlowPatch(), upperFaceFlowPatch()};
  FrameInput in(g, mask, p);
  EXPECT_EQ(in.inputSize(), mask.size() + static_cast<size_t>(p[0].dims() + p[1].dims()));
  EXPECT_EQ(in.patchPixels(), flowPixels(p));
  NeutralRecord r;
  r.meanQ8.assign(static_cast<size_t>(g.width * g.height), 100 * 256);
  finalizeNeutral(r, mask);
  try {
    in.setNeutral(r);
    FAIL() << "a record without the flow patches was accepted";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("no flow patches"), std::string::npos) << e.what();
  }
  r.flowReference.assign(static_cast<size_t>(p[0].width * p[0].height), 100);  // the mouth's only
  EXPECT_THROW(in.setNeutral(r), CalibrationError);
  r.flowReference.assign(static_cast<size_t>(flowPixels(p)), 100);
  EXPECT_NO_THROW(in.setNeutral(r));
}

// Both patches of a frame: each one's features are those of its own flow from its own
// neutral patch (the patches' pixels and features are laid out one after another), and the
// upper face's patch sees a brow-sized upward shift of the upper face.
TEST(Flow, FrameInputMeasuresEachPatchOnItsOwn) {
  CanonicalGeometry g;
  const auto mask = makeMask(g);
  const FlowPatches p = {mouthFlowPatch(), upperFaceFlowPatch()};
  FrameInput in(g, mask, p);
  // A camera frame at twice the canonical scale: the neutral texture, then the same moved up
  // by 4 camera pixels (2 canonical) everywhere.
  const int W = 160, H = 200;
  const Affine where{2, 0, 16, 0, 2, 20};
  const auto neutral = texture(W, H, [](float, float) { return std::pair{0.0f, 0.0f}; });
  const auto moved = texture(W, H, [](float, float) { return std::pair{0.0f, -4.0f}; });
  in.warp(GreyView{neutral.data(), W, H, W}, where);
  NeutralRecord r;
  r.meanQ8.assign(static_cast<size_t>(g.width * g.height), 100 * 256);
  finalizeNeutral(r, mask);
  r.flowReference.assign(in.patch().begin(), in.patch().end());
  in.setNeutral(r);
  std::vector<int16_t> out(in.inputSize());
  in.compute(GreyView{moved.data(), W, H, W}, where, out);
  const size_t E = mask.size();
  size_t at = E;
  for (size_t k = 0; k < p.size(); ++k) {
    DenseFlow alone(p[k]);
    std::vector<uint8_t> ref(
        r.flowReference.begin() + static_cast<std::ptrdiff_t>(k == 0 ? 0 : p[0].width * p[0].height),
        r.flowReference.begin() + static_cast<std::ptrdiff_t>(k == 0 ? p[0].width * p[0].height : flowPixels(p)));
    alone.setReference(ref);
    std::vector<float> xy(static_cast<size_t>(2 * p[k].width * p[k].height));
    alone.compute(in.patch(k), xy);
    std::vector<int16_t> feat(static_cast<size_t>(p[k].dims()));
    flowFeatures(p[k], xy, feat);
    for (size_t i = 0; i < feat.size(); ++i) ASSERT_EQ(out[at + i], feat[i]) << "patch " << k << " feature " << i;
    // The y components (the second half): the face moved up 2 canonical pixels, which is
    // 2 / step patch pixels.
    double meanY = 0;
    for (size_t i = feat.size() / 2; i < feat.size(); ++i) meanY += feat[i] / static_cast<double>(kFlowOne);
    meanY /= static_cast<double>(feat.size() / 2);
    EXPECT_NEAR(meanY, -2.0 / p[k].step, 0.15 * 2.0 / p[k].step) << "patch " << k;
    at += feat.size();
  }
}

// A model whose last basis vectors read the flow features only; the engine's projection
// against the float twin, and the file round trip of the flow section.
TEST(Flow, ModelWithFlowProjectsLikeTheFloatTwinAndRoundTrips) {
  EriModel m;
  m.mask = makeMask(m.geometry);
  m.flows = {mouthFlowPatch(), upperFaceFlowPatch()};
  m.light = EriLight::MedianHalves;
  const size_t E = m.mask.size(), P = m.inputSize();
  auto& b = m.basis;
  b.dims = static_cast<int>(P);
  b.count = 12;
  Rng r(9);
  b.psiQ12.resize(P);
  for (size_t i = 0; i < P; ++i)
    b.psiQ12[i] = static_cast<int16_t>(i < E ? std::lround((1 + 0.05 * r.normal()) * 4096)
                                             : std::lround(0.5 * r.normal() * kFlowOne));
  b.basisQ14.assign(P * 12, 0);
  for (int j = 0; j < 12; ++j) {
    const bool flowRow = j >= 8;
    double n2 = 0;
    for (size_t i = flowRow ? E : 0; i < (flowRow ? P : E); ++i) {
      const auto v = static_cast<int16_t>(std::clamp(r.normal() * 4500.0, -16383.0, 16383.0));
      b.basisQ14[static_cast<size_t>(j) * P + i] = v;
      n2 += static_cast<double>(v) * v;
    }
    b.basisScale.push_back(static_cast<float>(1 / std::sqrt(n2)));
    b.sigma.push_back(static_cast<float>(flowRow ? 2.0 : 0.1));
    b.toFeature.push_back(
        Requant::of(65536.0 * b.basisScale.back() * (flowRow ? 4096.0 / kFlowOne : 1.0) / b.sigma.back()));
  }
  SvrGroup g;
  g.gamma = 0.05f;
  g.gammaQ = Requant::of(g.gamma);
  g.featureBegin = 6;
  g.featureCount = 6;  // two ERI features and four flow features
  g.count = 3;
  g.svQ10.assign(18, 0);
  SvrFap f;
  f.fap = 12;
  f.coefQ = {1 << 20, -(1 << 19), 1 << 18};
  f.coefScale = 1e-4f;
  f.supportVectors = 3;
  g.faps.push_back(f);
  m.groups.push_back(g);

  EriEngine engine(m);
  std::vector<int16_t> in(P);
  std::vector<float> inF(P);
  std::vector<int16_t> z(12);
  std::vector<float> zf(12);
  double worst = 0;
  for (int t = 0; t < 20; ++t) {
    for (size_t i = 0; i < P; ++i) {
      const double v = i < E ? std::clamp(1 + 0.1 * r.normal(), 0.0, 4.0) : std::clamp(2 * r.normal(), -12.0, 12.0);
      in[i] = static_cast<int16_t>(std::lround(v * (i < E ? 4096 : kFlowOne)));
      inF[i] = static_cast<float>(in[i]) / static_cast<float>(i < E ? 4096 : kFlowOne);
    }
    engine.project(in, z);
    projectFloat(m, inF, zf);
    for (int j = 0; j < 12; ++j)
      worst = std::max(worst, std::fabs(z[static_cast<size_t>(j)] / 4096.0 - zf[static_cast<size_t>(j)]));
  }
  std::printf("largest fixed-float feature difference %.2e\n", worst);
  // Bound: the requantisation's rounding, 2^-12 per feature plus the >> 16 (measured 4.3e-4).
  EXPECT_LT(worst, 2e-3);

  std::stringstream ss;
  writeModel(ss, m);
  const EriModel back = readModel(ss, "flow.erim");
  EXPECT_EQ(back.flowDims(), m.flowDims());
  EXPECT_EQ(back.light, EriLight::MedianHalves);
  ASSERT_EQ(back.flows.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(back.flows[k].width, m.flows[k].width);
    EXPECT_EQ(back.flows[k].rowEnd, m.flows[k].rowEnd);
    EXPECT_FLOAT_EQ(back.flows[k].step, m.flows[k].step);
    EXPECT_FLOAT_EQ(back.flows[k].v0, m.flows[k].v0);
    EXPECT_EQ(back.flows[k].params.levels, m.flows[k].params.levels);
  }
  // A flow section that disagrees with the basis's size is refused by name.
  EriModel broken = m;
  broken.flows[1].pool = 4;
  std::stringstream bs;
  writeModel(bs, broken);
  try {
    (void)readModel(bs, "broken.erim");
    FAIL() << "a model whose flow patch has another feature count was read";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.erim"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("flow"), std::string::npos) << e.what();
  }
}

// A feature window with bounds far apart (a corrupt model's) is refused before its sides
// are computed: their difference would overflow (found by fuzz_model).
TEST(FlowPatch, AWindowWithFarApartBoundsIsRefusedWithoutOverflow) {
  FlowPatch p;
  p.colBegin = 1929464320;
  p.colEnd = -889115647;
  EXPECT_EQ(p.check(), "feature window outside the patch");
  FlowPatch q;
  q.rowBegin = 2000000000;
  q.rowEnd = -2000000000;
  EXPECT_EQ(q.check(), "feature window outside the patch");
  FlowPatch r;
  r.colEnd = r.colBegin;  // empty
  EXPECT_FALSE(r.check().empty());
  EXPECT_TRUE(FlowPatch{}.check().empty());
}
