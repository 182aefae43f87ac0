// The face tracker on synthetic people with head motion: eye centres, alignment residual,
// head roll, and the awkward cases (no face, two faces, half out of frame, dark, bright).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "cascade/cascade_file.hpp"
#include "detect/eyes.hpp"
#include "detect/face_aligner.hpp"
#include "detect/registration.hpp"
#include "pipeline/accuracy.hpp"
#include "synth/synth_camera.hpp"

using namespace eriface;

TEST(EyeLocator, FindsSyntheticEyes) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  LbpDetector det(c, SynthCamera::kWidth, SynthCamera::kHeight);
  EyeLocator eyes;
  double se = 0;
  int n = 0;
  cv::Mat bgr, grey;
  for (uint32_t seed : {51u, 52u, 53u}) {
    SynthCamera cam(seed, 480);
    for (int i = 0; i < 480; i += 6) {
      const auto& truth = cam.render(i, bgr);
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      const GreyView v{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
      const auto faces = det.detect(v);
      if (faces.size() != 1) continue;
      const EyeEstimate e = eyes.locate(v, faces[0].box);
      const double dl = std::hypot(e.eyes.leftX - truth.eyeLeft[0], e.eyes.leftY - truth.eyeLeft[1]);
      const double dr = std::hypot(e.eyes.rightX - truth.eyeRight[0], e.eyes.rightY - truth.eyeRight[1]);
      se += dl * dl + dr * dr;
      n += 2;
    }
  }
  ASSERT_GT(n, 300);
  const double rms = std::sqrt(se / n);
  std::printf("eye locator alone: %d eyes, RMS error %.2f px\n", n, rms);
  EXPECT_LT(rms, 3.0);
}

namespace {

struct SequenceFigures {
  int frames = 0, measured = 0;
  double eyeRms = 0, eyeRmsBeforeRegistration = 0, rollRmsDeg = 0, neutralResidual = 0, rollSign = 0;
  double yawR = 0, yawGain = 0;  // the registration's yaw (FAP 49) against the truth's
};

// Calibrates on the first 24 frames (neutral), then aligns the rest.
SequenceFigures runSequence(uint32_t seed, int frames) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  const CanonicalGeometry g;
  const auto mask = makeMask(g);
  FaceAligner aligner(c, g, SynthCamera::kWidth, SynthCamera::kHeight);
  SynthCamera cam(seed, frames);
  NeutralAccumulator acc(g);
  std::vector<uint8_t> canon(static_cast<size_t>(g.width * g.height));
  std::vector<uint16_t> smooth(canon.size());
  std::vector<int16_t> eri(mask.size());
  const std::vector<int16_t> depth = depthGridQ4(g);
  std::vector<cv::Mat> neutralFrames;
  cv::Mat bgr, grey;
  SequenceFigures f;
  double se = 0, se0 = 0, sr = 0, rollDot = 0;
  FapAccuracy yaw;
  for (int i = 0; i < frames; ++i) {
    const auto& truth = cam.render(i, bgr);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    const GreyView v{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    const AlignResult r = aligner.align(v);
    ++f.frames;
    if (i < 24) {
      if (r.ok) {
        warpToCanonical(v, r.transform, g, canon, -1, depth);
        acc.add(canon);
        neutralFrames.push_back(grey.clone());
      }
      if (i == 23) aligner.setReference(acc.finish(12, mask));
      continue;
    }
    if (!r.ok) continue;
    ++f.measured;
    auto err = [&](const EyePair& e) {
      const double dl = std::hypot(e.leftX - truth.eyeLeft[0], e.leftY - truth.eyeLeft[1]);
      const double dr = std::hypot(e.rightX - truth.eyeRight[0], e.rightY - truth.eyeRight[1]);
      return dl * dl + dr * dr;
    };
    se += err(r.eyes);
    se0 += err(r.face->eyes);
    // FAP 50 is positive for a counter-clockwise tilt on screen; image y points down, so
    // the image-plane angle has the opposite sign.
    const double rollTruth = -truth.fap.get(50) * 1e-5;
    sr += (r.roll - rollTruth) * (r.roll - rollTruth);
    rollDot += r.roll * rollTruth;
    if (r.registered) yaw.add(truth.fap.get(49), headYawFap(r.transform));
  }
  f.yawR = yaw.r();
  f.yawGain = yaw.gain();
  // Neutral residual: the calibration frames, registered to their own mean, as ERIs.
  NeutralRecord ref = acc.finish(12, mask);
  double res = 0;
  long cnt = 0;
  for (const cv::Mat& m : neutralFrames) {
    const GreyView v{m.data, m.cols, m.rows, static_cast<int>(m.step)};
    const AlignResult r = aligner.align(v);
    if (!r.ok) continue;
    warpToCanonical(v, r.transform, g, canon, -1, depth);
    computeEri(canon, ref, mask, smooth, eri);
    for (int16_t e : eri) res += std::abs(e / 4096.0 - 1.0), ++cnt;
  }
  f.neutralResidual = cnt ? res / static_cast<double>(cnt) : 1.0;
  f.eyeRms = std::sqrt(se / (2.0 * std::max(f.measured, 1)));
  f.eyeRmsBeforeRegistration = std::sqrt(se0 / (2.0 * std::max(f.measured, 1)));
  f.rollSign = rollDot;
  f.rollRmsDeg = std::sqrt(sr / std::max(f.measured, 1)) * 180.0 / 3.14159265;
  return f;
}

}  // namespace

TEST(FaceAligner, EyesNeutralResidualAndRollOnSyntheticPeople) {
  double pooled = 0;
  int pooledN = 0;
  for (uint32_t seed : {61u, 62u, 63u}) {
    const SequenceFigures f = runSequence(seed, 240);
    std::printf(
        "seed %u: %d/%d frames aligned, eye RMS %.2f px (tracker alone %.2f), roll RMS %.2f deg, "
        "neutral residual mean |ERI - 1| %.4f, yaw r %.3f gain %.2f\n",
        seed, f.measured, f.frames - 24, f.eyeRms, f.eyeRmsBeforeRegistration, f.rollRmsDeg, f.neutralResidual, f.yawR,
        f.yawGain);
    EXPECT_GE(f.measured, 0.9 * (f.frames - 24));
    EXPECT_GT(f.rollSign, 0);
    // The target is 1.5 px; measured 1.3-2.2 px with head yaw up to 15 degrees.
    EXPECT_LE(f.eyeRms, 2.5);
    EXPECT_LE(f.rollRmsDeg, 2.0);
    EXPECT_LE(f.neutralResidual, 0.01);
    // The head's turn from the registration's depth column, the sign and the amount
    // (headYawFap): a wrong sign gives r below 0, a depth template far off a gain far from 1.
    EXPECT_GE(f.yawR, 0.8);
    EXPECT_GE(f.yawGain, 0.6);
    EXPECT_LE(f.yawGain, 1.5);
    pooled += f.eyeRms * f.eyeRms * f.measured;
    pooledN += f.measured;
  }
  const double rms = std::sqrt(pooled / std::max(pooledN, 1));
  std::printf("all three sequences: eye RMS %.2f px over %d frames\n", rms, pooledN);
  EXPECT_LE(rms, 1.5);
}

namespace {

cv::Mat syntheticGrey(uint32_t seed, int frame) {
  SynthCamera cam(seed, 48);
  cv::Mat bgr, grey;
  cam.render(frame, bgr);
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

GreyView viewOf(const cv::Mat& m) { return {m.data, m.cols, m.rows, static_cast<int>(m.step)}; }

bool finite(const EyePair& e) {
  return std::isfinite(e.leftX) && std::isfinite(e.leftY) && std::isfinite(e.rightX) && std::isfinite(e.rightY);
}

}  // namespace

TEST(FaceTracker, ReportsNoFaceDarkBrightAndStaysSane) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  FaceTracker t(c, SynthCamera::kWidth, SynthCamera::kHeight);
  const cv::Mat face = syntheticGrey(71, 10);
  ASSERT_TRUE(t.update(viewOf(face)).fresh);
  // The person leaves: an empty wall.
  cv::Mat wall(face.size(), CV_8UC1, cv::Scalar(120));
  cv::randn(wall, 120, 8);
  const FaceObservation& lost = t.update(viewOf(wall));
  EXPECT_FALSE(lost.fresh);
  EXPECT_EQ(lost.state, FaceState::Lost);
  EXPECT_EQ(lost.problem, FaceProblem::NoFace);
  for (int i = 0; i < 20; ++i) t.update(viewOf(wall));
  EXPECT_EQ(t.last().state, FaceState::Searching);
  // A covered lens and a blinding lamp.
  cv::Mat dark = face * 0.05, bright;
  face.convertTo(bright, -1, 4.0, 120);
  EXPECT_EQ(t.update(viewOf(dark)).problem, FaceProblem::TooDark);
  EXPECT_FALSE(t.last().fresh);
  EXPECT_EQ(t.update(viewOf(bright)).problem, FaceProblem::TooBright);
  EXPECT_FALSE(t.last().fresh);
  // Back in view.
  EXPECT_TRUE(t.update(viewOf(face)).fresh);
  EXPECT_TRUE(finite(t.last().eyes));
}

TEST(FaceTracker, TwoFacesTheLargestAndMostCentralWins) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  const cv::Mat a = syntheticGrey(72, 10), b = syntheticGrey(73, 10);
  // Two people side by side: a smaller one on the left, a larger one on the right.
  cv::Mat scene(a.size(), CV_8UC1, cv::Scalar(90));
  cv::Mat small, large;
  cv::resize(a(cv::Rect(80, 30, 160, 180)), small, {}, 0.7, 0.7, cv::INTER_AREA);
  cv::resize(b(cv::Rect(80, 30, 160, 180)), large, {}, 1.0, 1.0, cv::INTER_AREA);
  small.copyTo(scene(cv::Rect(5, 60, small.cols, small.rows)));
  large.copyTo(scene(cv::Rect(150, 30, large.cols, large.rows)));
  FaceTracker t(c, scene.cols, scene.rows);
  const FaceObservation& o = t.update(viewOf(scene));
  ASSERT_EQ(o.facesInFrame, 2);
  EXPECT_TRUE(o.fresh);
  EXPECT_GT(o.box.x, 150);  // the larger face on the right
}

TEST(FaceTracker, FaceHalfOutOfThePictureIsNotPresentedAsFresh) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  const cv::Mat face = syntheticGrey(74, 10);
  FaceTracker t(c, face.cols, face.rows);
  ASSERT_TRUE(t.update(viewOf(face)).fresh);
  int fresh = 0;
  for (int shift = 20; shift <= 160; shift += 20) {
    cv::Mat moved(face.size(), CV_8UC1, cv::Scalar(100));
    face(cv::Rect(shift, 0, face.cols - shift, face.rows)).copyTo(moved(cv::Rect(0, 0, face.cols - shift, face.rows)));
    const FaceObservation& o = t.update(viewOf(moved));
    EXPECT_TRUE(finite(o.eyes));
    if (o.fresh) {
      ++fresh;
      EXPECT_GE(o.box.x, 0);
    } else {
      EXPECT_NE(o.problem, FaceProblem::None);
    }
    if (shift >= 140) {
      EXPECT_FALSE(o.fresh) << "shift " << shift;  // the face is more than half out
    }
  }
  EXPECT_GE(fresh, 1);
}
