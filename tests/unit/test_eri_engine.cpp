// The fixed-point ERI kernels against their float twins, the model format, and the
// no-allocation rule.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "alloc_counter.hpp"
#include "detect/registration.hpp"
#include "eri/canonical.hpp"
#include "eri/dot.hpp"
#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "util/rng.hpp"

using namespace eriface;

namespace {

// A textured grey test image (a smooth face-like pattern plus noise).
std::vector<uint8_t> testImage(int w, int h, uint32_t seed) {
  Rng r(seed);
  std::vector<uint8_t> img(static_cast<size_t>(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 120 + 60 * std::sin(x * 0.11) * std::cos(y * 0.07) + 30 * std::sin((x + y) * 0.31) + 8 * r.normal();
      img[static_cast<size_t>(y * w + x)] = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  return img;
}

// A model with random (untrained) contents of realistic sizes and ranges.
EriModel randomModel(uint32_t seed, int J = 24, int nsv = 300, int nfap = 5) {
  Rng r(seed);
  EriModel m;
  m.mask = makeMask(m.geometry);
  auto& b = m.basis;
  b.dims = static_cast<int>(m.mask.size());
  b.count = J;
  b.psiQ12.resize(static_cast<size_t>(b.dims));
  for (auto& v : b.psiQ12) v = static_cast<int16_t>(std::lround((1.0 + 0.05 * r.normal()) * 4096));
  b.basisQ14.resize(static_cast<size_t>(b.dims) * J);
  for (auto& v : b.basisQ14) v = static_cast<int16_t>(std::clamp(r.normal() * 4500.0, -16383.0, 16383.0));
  for (int j = 0; j < J; ++j) {
    // Unit-norm rows: scale = 1 / (norm of the quantised row).
    double n2 = 0;
    for (int i = 0; i < b.dims; ++i) n2 += std::pow(b.basisQ14[static_cast<size_t>(j) * b.dims + i], 2);
    b.basisScale.push_back(static_cast<float>(1.0 / std::sqrt(n2)));
    b.sigma.push_back(static_cast<float>(0.3 + 2.0 / (j + 1)));
    b.toFeature.push_back(Requant::of(65536.0 * b.basisScale.back() / b.sigma.back()));
  }
  for (int gi = 0; gi < 2; ++gi) {
    SvrGroup g;
    g.gamma = static_cast<float>((gi + 1) * 0.5 / J);
    g.gammaQ = Requant::of(g.gamma);
    g.featureBegin = gi == 0 ? 0 : J / 2;  // two groups on overlapping feature slices
    g.featureCount = gi == 0 ? J : J / 2;
    g.count = nsv;
    g.svQ10.resize(static_cast<size_t>(nsv) * static_cast<size_t>(g.featureCount));
    for (auto& v : g.svQ10) v = static_cast<int16_t>(std::lround(std::clamp(r.normal(), -7.9, 7.9) * 1024));
    for (int f = 0; f < nfap; ++f) {
      SvrFap sf;
      sf.fap = 3 + gi * nfap + f;
      std::vector<double> c(static_cast<size_t>(nsv));
      double mx = 0;
      for (auto& v : c) {
        v = r.uniform() < 0.3 ? 0 : 200 * r.normal();
        mx = std::max(mx, std::fabs(v));
      }
      sf.coefScale = static_cast<float>(mx / (1 << 23));
      for (double v : c) sf.coefQ.push_back(static_cast<int32_t>(std::lround(v / sf.coefScale)));
      sf.supportVectors = nsv;
      sf.bias = static_cast<float>(50 * r.normal());
      g.faps.push_back(sf);
    }
    m.groups.push_back(g);
  }
  m.summary = "{\"test\": true}";
  return m;
}

}  // namespace

TEST(Warp, FixedMatchesFloatWithinOneGreyLevel) {
  const int W = 320, H = 240;
  auto img = testImage(W, H, 3);
  GreyView v{img.data(), W, H, W};
  CanonicalGeometry g;
  std::vector<uint8_t> fixed(static_cast<size_t>(g.width * g.height));
  std::vector<float> ref(fixed.size());
  for (EyePair e : {EyePair{190, 100, 130, 104}, EyePair{175, 120, 150, 110}, EyePair{300, 20, 250, 60}}) {
    const Similarity s = similarityFor(g, e);
    warpToCanonical(v, s, g, fixed);
    warpToCanonicalFloat(v, s, g, ref);
    double worst = 0;
    for (size_t i = 0; i < fixed.size(); ++i)
      worst = std::max(worst, static_cast<double>(std::fabs(fixed[i] - ref[i])));
    // Bound: Q8 weights and Q16 coordinates give <= 1 grey level (measured ~0.6).
    EXPECT_LE(worst, 1.0);
  }
  // The eyes land on the canonical eye positions.
  const Similarity s = similarityFor(g, {190, 100, 130, 104});
  EXPECT_NEAR(s.a * g.eyeLeftX - s.b * g.eyeY + s.tx, 190, 1e-3);
  EXPECT_NEAR(s.b * g.eyeLeftX + s.a * g.eyeY + s.ty, 100, 1e-3);
}

TEST(Warp, TheDepthColumnMatchesFloatOnAGenericFace) {
  const int W = 320, H = 240;
  auto img = testImage(W, H, 3);
  GreyView v{img.data(), W, H, W};
  CanonicalGeometry g;
  const std::vector<int16_t> depth = depthGridQ4(g);
  // The generic face: the nose's tip stands out of the eyes' plane, the cheeks fall back.
  const float ed = static_cast<float>(g.eyeDistance()), mx = 0.5f * (g.eyeLeftX + g.eyeRightX);
  const float tip = canonicalDepth(g, mx, g.eyeY + 0.57f * ed), eye = canonicalDepth(g, g.eyeLeftX, g.eyeY);
  const float cheek = canonicalDepth(g, mx + ed, g.eyeY + 0.8f * ed);
  EXPECT_GT(tip - eye, 0.25f * ed);
  EXPECT_LT(cheek, eye);
  EXPECT_NEAR(canonicalDepth(g, mx - 7, g.eyeY + 5), canonicalDepth(g, mx + 7, g.eyeY + 5), 1e-4f);  // symmetric
  std::vector<uint8_t> fixed(static_cast<size_t>(g.width * g.height));
  std::vector<float> ref(fixed.size());
  for (float yaw : {-0.4f, 0.15f, 0.5f}) {
    Affine a = similarityFor(g, {190, 100, 130, 104});
    a.xz = yaw * a.xu;  // a turn along the face's horizontal axis
    a.yz = yaw * a.yu;
    warpToCanonical(v, a, g, fixed, -1, depth);
    warpToCanonicalFloat(v, a, g, ref, depth);
    double worst = 0;
    for (size_t i = 0; i < fixed.size(); ++i)
      worst = std::max(worst, static_cast<double>(std::fabs(fixed[i] - ref[i])));
    EXPECT_LE(worst, 1.0) << "yaw " << yaw;  // as without the column (Q12 column, Q4 depth)
    // The column read back as the sine of the turn.
    EXPECT_NEAR(yawOf(a), yaw, 1e-5f);
  }
  // A map with a depth column and no depth grid is refused, not warped without it.
  Affine a = similarityFor(g, {190, 100, 130, 104});
  a.xz = 0.2f;
  EXPECT_THROW(warpToCanonical(v, a, g, fixed), std::invalid_argument);
  EXPECT_THROW(warpToCanonicalFloat(v, a, g, ref), std::invalid_argument);
}

TEST(Eri, FixedMatchesFloatAndNeutralIsOne) {
  CanonicalGeometry g;
  auto mask = makeMask(g);
  auto neutral = testImage(g.width, g.height, 5);
  NeutralAccumulator acc(g);
  for (int i = 0; i < 24; ++i) acc.add(neutral);
  NeutralRecord rec = acc.finish(24, mask);
  std::vector<uint16_t> smooth(neutral.size());
  std::vector<int16_t> eri(mask.size());
  computeEri(neutral, rec, mask, smooth, eri);
  for (int16_t v : eri) {
    ASSERT_NEAR(v, kEriOne, 40);  // a still neutral face: ERI ~ 1 (within 1 %)
  }
  // An "expression": a different image; compare against the float twin.
  auto expr = testImage(g.width, g.height, 9);
  computeEri(expr, rec, mask, smooth, eri);
  std::vector<float> fExpr(expr.begin(), expr.end()), fNeutral(neutral.begin(), neutral.end()), ref(mask.size());
  computeEriFloat(fExpr, fNeutral, g, mask, ref);
  double worst = 0;
  for (size_t k = 0; k < mask.size(); ++k) worst = std::max(worst, std::fabs(eri[k] / 4096.0 - ref[k]));
  // Bound: rounding of the Q8.4 box average and of the Q20 reciprocal: <= 0.5 % of 1.0.
  EXPECT_LE(worst, 0.005) << worst;
  EXPECT_THROW(acc.finish(30, mask), CalibrationError);
}

TEST(EriModel, ProjectionAndSvrMatchFloat) {
  EriModel m = randomModel(11);
  EriEngine engine(m);
  Rng r(12);
  const size_t P = static_cast<size_t>(m.basis.dims), J = static_cast<size_t>(m.basis.count);
  std::vector<int16_t> eri(P), z(J);
  std::vector<float> eriF(P), zF(J), fix(m.faps().size()), ref(m.faps().size());
  double worstZ = 0, worstF = 0;
  for (int trial = 0; trial < 20; ++trial) {
    for (size_t i = 0; i < P; ++i) {
      eri[i] = static_cast<int16_t>(std::clamp(std::lround((1.0 + 0.15 * r.normal()) * 4096), 0L, 16384L));
      eriF[i] = eri[i] / 4096.0f;
    }
    engine.project(eri, z);
    projectFloat(m, eriF, zF);
    for (size_t j = 0; j < J; ++j) {
      if (std::fabs(zF[j]) < 7.9f) worstZ = std::max(worstZ, std::fabs(z[j] / 4096.0 - zF[j]));
    }
    // SVR from the same (quantised) features, against the float kernel with exp().
    for (size_t j = 0; j < J; ++j) zF[j] = z[j] / 4096.0f;
    engine.predict(z, fix);
    predictFloat(m, zF, ref);
    for (size_t f = 0; f < fix.size(); ++f) worstF = std::max(worstF, static_cast<double>(std::fabs(fix[f] - ref[f])));
  }
  // Projection: <= 1 LSB of Q12 from rounding, plus the Q15 basis rounding: 0.002.
  EXPECT_LE(worstZ, 0.002) << worstZ;
  // SVR: the kernel's 2.1e-6 per value times sum |coef| (~300 * 160): 0.1 FAPU, plus the
  // features' rounding from Q12 (what the float path sees) to Q10 and the coefficients'.
  // Measured 0.35 FAPU (2 FAPU was the bound with the old 6e-5 table).
  std::printf("SVR: largest fixed-float difference %.4f FAPU\n", worstF);
  EXPECT_LE(worstF, 0.6) << worstF;
}

// Linear terms beside the SVRs, over the input's flow features and (format 8) ERI pixels:
// the fixed path adds sum q x * scale over the Q9 flow and the Q12 ratios less 1; the float
// twin agrees, and the term adds what its weights say. The model gets the mouth's flow patch
// (zero basis entries there: the projection is as before).
TEST(EriModel, LinearTermsMatchFloatAndAddTheirWeightedFlow) {
  EriModel m = randomModel(21);
  m.flows = {mouthFlowPatch()};
  const size_t E = m.mask.size(), D = static_cast<size_t>(m.flowDims()), J = static_cast<size_t>(m.basis.count);
  const size_t P0 = static_cast<size_t>(m.basis.dims);
  std::vector<int16_t> basis(J * (P0 + D), 0);
  for (size_t j = 0; j < J; ++j)
    std::copy_n(m.basis.basisQ14.begin() + static_cast<std::ptrdiff_t>(j * P0), P0,
                basis.begin() + static_cast<std::ptrdiff_t>(j * (P0 + D)));
  m.basis.basisQ14 = basis;
  m.basis.dims = static_cast<int>(P0 + D);
  m.basis.psiQ12.resize(P0 + D, 0);
  const EriModel plain = m;
  Rng r(22);
  for (auto& g : m.groups)
    for (size_t f = 0; f < g.faps.size(); f += 2) {  // every other FAP of each group
      SvrFap& sf = g.faps[f];
      std::vector<double> v(D);
      double mx = 1e-12;
      for (double& x : v) mx = std::max(mx, std::fabs(x = 3 * r.normal()));
      sf.linearScale = static_cast<float>(mx / (1 << 23));
      for (double x : v) sf.linearQ.push_back(static_cast<int32_t>(std::lround(x / sf.linearScale)));
      if (f % 4 != 0) continue;  // and every fourth also ERI pixels: 300 of a band, up to the weights' bound
      sf.linearEriQ.assign(E, 0);
      for (size_t k = 0; k < 300; ++k)
        sf.linearEriQ[E / 3 + k] = static_cast<int32_t>(std::clamp(r.normal() * (1 << 22), -8388608.0, 8388608.0));
    }
  EriEngine engine(m), base(plain);
  const size_t F = m.faps().size();
  std::vector<int16_t> in(E + D), z(J);
  std::vector<float> inF(E + D), zF(J), fix(F), ref(F), without(F);
  double worstFloat = 0, worstTerm = 0;
  for (int trial = 0; trial < 20; ++trial) {
    for (size_t i = 0; i < E; ++i) {
      in[i] = static_cast<int16_t>(std::clamp(std::lround((1.0 + 0.15 * r.normal()) * 4096), 0L, 16384L));
      inF[i] = in[i] / 4096.0f;
    }
    for (size_t i = E; i < E + D; ++i) {
      in[i] = static_cast<int16_t>(std::clamp(std::lround(2.0 * r.normal() * kFlowOne), -6144L, 6144L));
      inF[i] = static_cast<float>(in[i]) / kFlowOne;
    }
    engine.estimate(in, fix);
    base.estimate(in, without);
    engine.project(in, z);
    for (size_t j = 0; j < J; ++j) zF[j] = z[j] / 4096.0f;
    predictFloat(m, zF, ref);
    addLinearFloat(m, inF, ref);
    size_t out = 0;
    for (const auto& g : m.groups)
      for (const auto& sf : g.faps) {
        double term = 0;
        for (size_t i = 0; i < sf.linearQ.size(); ++i)
          term += sf.linearQ[i] * static_cast<double>(sf.linearScale) * inF[E + i];
        for (size_t i = 0; i < sf.linearEriQ.size(); ++i)
          term += sf.linearEriQ[i] * static_cast<double>(sf.linearScale) * (inF[i] - 1.0);
        worstTerm = std::max(worstTerm, std::fabs(fix[out] - without[out] - term));
        worstFloat = std::max(worstFloat, static_cast<double>(std::fabs(fix[out] - ref[out])));
        ++out;
      }
  }
  // The term itself is exact in int64 but for the float output's rounding (values ~1e3:
  // 1e-4); the SVR part keeps ProjectionAndSvrMatchFloat's bound.
  EXPECT_LE(worstTerm, 0.01) << worstTerm;
  EXPECT_LE(worstFloat, 0.6) << worstFloat;
  std::stringstream ss;
  writeModel(ss, m);
  std::istringstream is(ss.str());
  const EriModel back = readModel(is, "lin.erim");
  EXPECT_EQ(back.groups[0].faps[0].linearQ, m.groups[0].faps[0].linearQ);
  EXPECT_EQ(back.groups[0].faps[0].linearScale, m.groups[0].faps[0].linearScale);
  ASSERT_FALSE(m.groups[0].faps[0].linearEriQ.empty());
  EXPECT_EQ(back.groups[0].faps[0].linearEriQ, m.groups[0].faps[0].linearEriQ);
  EXPECT_FALSE(back.groups[0].faps[1].hasLinear());
  // Format 7 holds flow weights only.
  EXPECT_THROW(encodeModel(m, 7), std::invalid_argument);
}

TEST(EriModel, InferenceAllocatesNothing) {
  EriModel m = randomModel(13);
  EriEngine engine(m);
  std::vector<int16_t> eri(static_cast<size_t>(m.basis.dims), 4096);
  std::vector<float> out(m.faps().size());
  engine.estimate(eri, out);
  CanonicalGeometry g;
  auto mask = makeMask(g);
  auto img = testImage(320, 240, 1);
  GreyView v{img.data(), 320, 240, 320};
  std::vector<uint8_t> canon(static_cast<size_t>(g.width * g.height));
  NeutralAccumulator acc(g);
  acc.add(canon);
  NeutralRecord rec = acc.finish(1, mask);
  std::vector<uint16_t> smooth(canon.size());
  std::vector<int16_t> e(mask.size());
  test::AllocationScope scope;
  for (int i = 0; i < 5; ++i) {
    warpToCanonical(v, similarityFor(g, {190, 100, 130, 104}), g, canon);
    computeEri(canon, rec, mask, smooth, e);
    engine.estimate(eri, out);
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(EriModel, RoundTripAndCorruptFiles) {
  EriModel m = randomModel(14, 8, 40, 2);
  ASSERT_EQ(m.groups[0].featureCount, 8);
  std::stringstream ss;
  writeModel(ss, m);
  const std::string bytes = ss.str();
  std::istringstream in(bytes);
  EriModel back = readModel(in, "m.erim");
  EXPECT_EQ(back.basis.basisQ14, m.basis.basisQ14);
  EXPECT_EQ(back.groups[1].faps[0].coefQ, m.groups[1].faps[0].coefQ);
  EXPECT_EQ(back.faps(), m.faps());
  auto errorOf = [](std::string b) {
    std::istringstream i(b);
    try {
      readModel(i, "bad.erim");
    } catch (const ModelError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string badMagic = bytes;
  badMagic[0] = 'X';
  EXPECT_NE(errorOf(badMagic).find("bad.erim: wrong magic"), std::string::npos);
  std::string badVersion = bytes;
  badVersion[4] = 9;
  EXPECT_NE(errorOf(badVersion).find("version 9"), std::string::npos);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x20;
  EXPECT_NE(errorOf(flipped).find("CRC mismatch"), std::string::npos);
  EXPECT_NE(errorOf(bytes.substr(0, bytes.size() / 3)).find("bad.erim"), std::string::npos);
  EXPECT_NE(errorOf(bytes.substr(0, 6)).find("not an eriface model"), std::string::npos);
  // Values the fixed-point kernels' bounds rest on, in a file whose CRC is right.
  auto written = [](const EriModel& bad) {
    std::stringstream o;
    writeModel(o, bad);
    return o.str();
  };
  EriModel shortLinear = m;
  shortLinear.groups[0].faps[0].linearQ = {1, 2, 3};
  shortLinear.groups[0].faps[0].linearScale = 1e-6f;
  EXPECT_NE(errorOf(written(shortLinear)).find("3 linear weights for 0 flow features"), std::string::npos);
  EriModel shortEri = m;
  shortEri.groups[0].faps[0].linearEriQ = {1, 2};
  EXPECT_NE(
      errorOf(written(shortEri)).find("2 linear ERI weights for " + std::to_string(m.mask.size()) + " mask pixels"),
      std::string::npos);
  EriModel bigEri = m;
  bigEri.groups[0].faps[0].linearEriQ.assign(m.mask.size(), 0);
  bigEri.groups[0].faps[0].linearEriQ[5] = -(1 << 23) - 1;
  EXPECT_NE(errorOf(written(bigEri)).find("a linear ERI weight outside +-2^23"), std::string::npos);
  EriModel nanLinear = m;
  nanLinear.groups[0].faps[0].linearScale = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(errorOf(written(nanLinear)).find("linear scale nan out of range"), std::string::npos);
  // Format 7 and 6 files (no ERI weights; no linear terms) are still read.
  {
    std::istringstream i7(encodeModel(m, 7));
    EXPECT_EQ(readModel(i7, "v7.erim").groups[1].faps[0].coefQ, m.groups[1].faps[0].coefQ);
    std::string v6 = encodeModel(m, 6);
    std::istringstream i6(v6);
    const EriModel old = readModel(i6, "v6.erim");
    EXPECT_EQ(old.groups[1].faps[0].coefQ, m.groups[1].faps[0].coefQ);
    EXPECT_THROW(encodeModel(shortLinear, 6), std::invalid_argument);
  }
  EriModel farSv = m;
  farSv.groups[0].svQ10[3] = 9000;
  EXPECT_NE(errorOf(written(farSv)).find("a support vector outside +-8"), std::string::npos);
  EriModel bigCoef = m;
  bigCoef.groups[1].faps[0].coefQ[2] = (1 << 23) + 1;
  EXPECT_NE(errorOf(written(bigCoef)).find("a coefficient outside +-2^23"), std::string::npos);
  // Every field the device computes with, not only the bounds above: each of these passed
  // the reader before (a negative kernel multiplier crashed predict(); NaNs reached .fap).
  const auto refused = [&](const char* what, const std::function<void(EriModel&)>& spoil, const std::string& msg) {
    EriModel bad = m;
    spoil(bad);
    const std::string e = errorOf(written(bad));
    EXPECT_NE(e.find(msg), std::string::npos) << what << ": " << e;
    EXPECT_NE(e.find("bad.erim"), std::string::npos) << what << ": " << e;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  refused(
      "negative gamma multiplier", [](EriModel& b) { b.groups[0].gammaQ.mult = -(1 << 30); }, "kernel width");
  refused(
      "gamma NaN", [&](EriModel& b) { b.groups[1].gamma = nan; }, "kernel width");
  refused(
      "gamma shift 200", [](EriModel& b) { b.groups[0].gammaQ.shift = 200; }, "kernel width");
  refused(
      "feature shift 200", [](EriModel& b) { b.basis.toFeature[3].shift = 200; }, "feature requantiser");
  refused(
      "small feature multiplier", [](EriModel& b) { b.basis.toFeature[1].mult = 5; }, "feature requantiser");
  refused(
      "feature multiplier -2^31", [](EriModel& b) { b.basis.toFeature[2].mult = std::numeric_limits<int32_t>::min(); },
      "feature requantiser");
  refused(
      "eye NaN", [&](EriModel& b) { b.geometry.eyeLeftX = nan; }, "canonical eye positions");
  refused(
      "eye outside", [](EriModel& b) { b.geometry.eyeY = 1e9f; }, "canonical eye positions");
  refused(
      "mask radius 0", [](EriModel& b) { b.geometry.maskRx = 0; }, "face mask ellipse");
  refused(
      "basis scale NaN", [&](EriModel& b) { b.basis.basisScale[2] = nan; }, "not a positive number");
  refused(
      "sigma negative", [](EriModel& b) { b.basis.sigma[0] = -1; }, "not a positive number");
  refused(
      "coefficient scale NaN", [&](EriModel& b) { b.groups[0].faps[1].coefScale = nan; }, "out of range");
  refused(
      "bias 1e30", [](EriModel& b) { b.groups[1].faps[0].bias = 1e30f; }, "out of range");
  refused(
      "duplicated FAP", [](EriModel& b) { b.groups[1].faps[0].fap = b.groups[0].faps[0].fap; }, "has two SVRs");
  refused(
      "SVR type", [](EriModel& b) { b.svrType = "linear"; }, "unknown SVR type");
  refused(
      "theta 7", [](EriModel& b) { b.basis.theta = 7; }, "outside 0-1");
  refused(
      "eigenvalue inf",
      [](EriModel& b) {
        b.basis.eigenvalues = {1, std::numeric_limits<float>::infinity()};
      },
      "eigenvalue");
}

TEST(ExpTable, ErrorWithinTheStatedBound) {
  // Every t in Q20 from 0 to 16 in steps of 2^-20 * 37 (all fractions between entries),
  // through the kernel the engine uses.
  double worst = 0;
  for (int64_t tq = 0; tq < (int64_t{16} << 20); tq += 37)
    worst = std::max(worst, std::fabs(expQ22(tq) / 4194304.0 - std::exp(-static_cast<double>(tq) / 1048576.0)));
  std::printf("exp table: largest error %.3g\n", worst);
  // Stated: <= 1.9e-6 interpolation + 1e-9 table rounding + 1.2e-7 (Q22 rounding).
  EXPECT_LE(worst, 2.1e-6);
  EXPECT_EQ(expQ22(0), 1 << 22);
  EXPECT_EQ(expQ22(int64_t{16} << 20), 0);
  EXPECT_EQ(expQ22(int64_t{40} << 20), 0);
  EXPECT_EQ(expTable().size(), 4097u);
}

TEST(Dot, SimdEqualsScalarAtTheLimits) {
  Rng r(21);
  for (size_t n : {1u, 3u, 4u, 5u, 7u, 8u, 9u, 12u, 31u, 32u, 33u, 40u, 80u, 99u, 190u, 3024u}) {
    std::vector<int16_t> a(n), b(n);
    for (size_t i = 0; i < n; ++i) {
      a[i] = static_cast<int16_t>(r.uniformInt(-16383, 16383));
      b[i] = static_cast<int16_t>(r.uniformInt(-16383, 16383));
    }
    EXPECT_EQ(dot(a.data(), b.data(), n), dotScalar(a.data(), b.data(), n)) << n;
    // Worst case: every product at its largest, same sign.
    std::fill(a.begin(), a.end(), int16_t{16383});
    std::fill(b.begin(), b.end(), int16_t{-16383});
    EXPECT_EQ(dot(a.data(), b.data(), n), -static_cast<int64_t>(n) * 16383 * 16383) << n;
  }
}
