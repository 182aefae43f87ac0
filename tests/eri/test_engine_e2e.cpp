// The whole fixed-point ERI engine (warp, ERI, projection, SVR) against its float twin on
// synthetic frames with the default model: the largest FAP difference must stay within 2 %
// of that FAP's range over the evaluation frames. The mouth's flow is a float kernel on
// both paths; the fixed path quantises its features to Q9, the float path does not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "eri/frame_input.hpp"
#include "synth/synth_camera.hpp"

using namespace eriface;

TEST(EngineEndToEnd, FixedPointFollowsTheFloatReference) {
  const EriModel m = readModelFile(ERIFACE_DEFAULT_MODEL);
  const CanonicalGeometry& g = m.geometry;
  const auto faps = m.faps();
  EriEngine engine(m);
  const int frames = 192;
  SynthCamera cam(203, frames);  // an evaluation identity, never used for training
  FrameInput input(m);
  NeutralAccumulator acc(g, input.patchPixels());
  std::vector<float> canonF(static_cast<size_t>(g.width * g.height)), neutralF(canonF.size(), 0.0f);
  const size_t P = m.inputSize(), E = m.mask.size(), J = static_cast<size_t>(m.basis.count);
  std::vector<int16_t> eri(P);
  std::vector<float> eriF(P), zF(J), fixedOut(faps.size()), floatOut(faps.size());
  std::vector<double> worst(faps.size(), 0), lo(faps.size(), 1e9), hi(faps.size(), -1e9);
  NeutralRecord rec;
  cv::Mat bgr, grey;
  for (int i = 0; i < frames; ++i) {
    const auto& truth = cam.render(i, bgr);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    GreyView v{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    const Similarity s = similarityFor(g, {truth.eyeLeft[0], truth.eyeLeft[1], truth.eyeRight[0], truth.eyeRight[1]});
    input.warp(v, s);
    warpToCanonicalFloat(v, s, g, canonF);
    if (i < 24) {
      acc.add(input.canonical(), input.patch());
      for (size_t k = 0; k < canonF.size(); ++k) neutralF[k] += canonF[k] / 24.0f;
      if (i == 23) {
        rec = acc.finish(24, m.mask);
        input.setNeutral(rec);
      }
      continue;
    }
    input.computeWarped(eri);
    engine.estimate(eri, fixedOut);
    computeEriFloat(canonF, neutralF, g, m.mask, std::span<float>(eriF).first(E));
    if (m.light == EriLight::MedianHalves) EriLightNormaliser::applyFloat(g, m.mask, std::span<float>(eriF).first(E));
    for (size_t k = 0, at = E; k < m.flows.size(); at += static_cast<size_t>(m.flows[k].dims()), ++k)
      flowFeaturesFloat(m.flows[k], input.flowField(k),
                        std::span<float>(eriF).subspan(at, static_cast<size_t>(m.flows[k].dims())));
    projectFloat(m, eriF, zF);
    for (auto& z : zF) z = std::clamp(z, -7.99f, 7.99f);
    predictFloat(m, zF, floatOut);
    addLinearFloat(m, eriF, floatOut);
    for (size_t f = 0; f < faps.size(); ++f) {
      worst[f] = std::max(worst[f], static_cast<double>(std::fabs(fixedOut[f] - floatOut[f])));
      lo[f] = std::min(lo[f], static_cast<double>(truth.fap.get(faps[f])));
      hi[f] = std::max(hi[f], static_cast<double>(truth.fap.get(faps[f])));
    }
  }
  for (size_t f = 0; f < faps.size(); ++f) {
    const double range = std::max(hi[f] - lo[f], 100.0);
    std::printf("FAP %2d: largest fixed-float difference %.2f FAPU = %.2f %% of its range %.0f\n", faps[f], worst[f],
                100 * worst[f] / range, range);
    EXPECT_LE(worst[f], 0.02 * range) << "FAP " << faps[f];
  }
}

// Features far from every support vector (a badly aligned face, a stranger's lighting):
// the kernel arithmetic must not overflow (UBSan checks it) and still follow the float path.
TEST(EngineEndToEnd, ExtremeFeaturesStayInRangeAndFollowTheFloatReference) {
  const EriModel m = readModelFile(ERIFACE_DEFAULT_MODEL);
  EriEngine engine(m);
  const size_t J = static_cast<size_t>(m.basis.count), F = m.faps().size();
  std::vector<int16_t> z(J);
  std::vector<float> zf(J), fixed(F), ref(F);
  for (int sign : {1, -1}) {
    for (size_t j = 0; j < J; ++j) {
      z[j] = static_cast<int16_t>(sign * ((j % 2) ? 32767 : -32767));
      zf[j] = z[j] / 4096.0f;  // features are Q12
    }
    engine.predict(z, fixed);
    predictFloat(m, zf, ref);
    for (size_t k = 0; k < F; ++k) {
      ASSERT_TRUE(std::isfinite(fixed[k]));
      EXPECT_NEAR(fixed[k], ref[k], 2.0 + 1e-3 * std::abs(ref[k])) << "FAP " << m.faps()[k];
    }
  }
}
