// The calibration state machine: accepted with a still, tracked face; rejected with the
// reason when there is no face, the face moves, or the picture is too dark; no allocation
// when a calibration is accepted.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "pipeline/calibration.hpp"

using namespace eriface;

namespace {

struct Feed {
  CanonicalGeometry g;
  std::vector<uint16_t> mask = makeMask(g);
  std::vector<uint8_t> canon = std::vector<uint8_t>(static_cast<size_t>(g.width * g.height), 120);
  FaceObservation face() const {
    FaceObservation o;
    o.state = FaceState::Tracking;
    o.problem = FaceProblem::None;
    o.fresh = true;
    o.faceLevel = 120;
    return o;
  }
};

CalibrationParams params() {
  CalibrationParams p;
  p.frames = 24;
  p.timeoutFrames = 60;
  return p;
}

}  // namespace

TEST(Calibrator, AcceptsAStillFaceWithoutAllocating) {
  Feed f;
  Calibrator c(f.g, f.mask, params());
  EXPECT_EQ(c.state(), CalibrationState::Uncalibrated);
  EXPECT_EQ(c.start(), Calibrator::Event::Started);
  const EyePair eyes{190, 100, 130, 100};
  test::AllocationScope scope;
  Calibrator::Event ev = Calibrator::Event::None;
  int n = 0;
  while (ev == Calibrator::Event::None && n < 100) ev = c.feed(f.face(), eyes, f.canon), ++n;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(ev, Calibrator::Event::Accepted);
  EXPECT_EQ(n, 24);
  EXPECT_EQ(c.state(), CalibrationState::Calibrated);
  EXPECT_EQ(c.record().frames, 24);
  EXPECT_NEAR(c.record().meanLevel, 120.0f, 0.5f);
}

// A flow model's calibrator also averages the mouth patch (still without allocating), and
// refuses a stored record that has none.
TEST(Calibrator, KeepsTheMouthPatchForTheFlow) {
  Feed f;
  const int patch = 72 * 52;
  Calibrator c(f.g, f.mask, params(), patch);
  c.start();
  const EyePair eyes{190, 100, 130, 100};
  std::vector<uint8_t> p(static_cast<size_t>(patch));
  test::AllocationScope scope;
  Calibrator::Event ev = Calibrator::Event::None;
  for (int n = 0; ev == Calibrator::Event::None && n < 100; ++n) {
    std::fill(p.begin(), p.end(), static_cast<uint8_t>(n % 2 ? 90 : 110));  // mean 100
    ev = c.feed(f.face(), eyes, f.canon, p);
  }
  EXPECT_EQ(scope.count(), 0u);
  ASSERT_EQ(ev, Calibrator::Event::Accepted);
  ASSERT_EQ(c.record().flowReference.size(), static_cast<size_t>(patch));
  EXPECT_EQ(c.record().flowReference[0], 100);
  NeutralRecord old = c.record();
  old.flowReference.clear();
  try {
    c.adopt(old);
    FAIL() << "a record without the mouth patch was adopted";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("flow patches"), std::string::npos) << e.what();
  }
}

TEST(Calibrator, NoFaceIsRejectedWithItsReason) {
  Feed f;
  Calibrator c(f.g, f.mask, params());
  c.start();
  FaceObservation none;
  none.fresh = false;
  none.problem = FaceProblem::NoFace;
  Calibrator::Event ev = Calibrator::Event::None;
  for (int i = 0; i < 60 && ev == Calibrator::Event::None; ++i) ev = c.feed(none, {}, f.canon);
  EXPECT_EQ(ev, Calibrator::Event::Rejected);
  EXPECT_EQ(c.lastReject(), CalibrationReject::NoFace);
  EXPECT_EQ(c.state(), CalibrationState::Uncalibrated);
  EXPECT_NE(std::string(calibrationPrompt(c.state(), c.lastReject())).find("no face"), std::string::npos);
}

TEST(Calibrator, AMovingFaceIsRejectedAndAnOldCalibrationKept) {
  Feed f;
  Calibrator c(f.g, f.mask, params());
  c.start();
  for (int i = 0; i < 24; ++i) c.feed(f.face(), {190, 100, 130, 100}, f.canon);
  ASSERT_EQ(c.state(), CalibrationState::Calibrated);
  c.start();
  Calibrator::Event ev = Calibrator::Event::None;
  for (int i = 0; i < 60 && ev == Calibrator::Event::None; ++i) {
    const float x = static_cast<float>((i % 2) * 8);  // 8 px jumps, eye distance 60
    ev = c.feed(f.face(), {190 + x, 100, 130 + x, 100}, f.canon);
  }
  EXPECT_EQ(ev, Calibrator::Event::Rejected);
  EXPECT_EQ(c.lastReject(), CalibrationReject::Moving);
  EXPECT_EQ(c.state(), CalibrationState::Calibrated);  // the previous one stays
}

TEST(Calibrator, TooDarkIsRejected) {
  Feed f;
  Calibrator c(f.g, f.mask, params());
  c.start();
  FaceObservation dim = f.face();
  dim.faceLevel = 12;
  Calibrator::Event ev = Calibrator::Event::None;
  for (int i = 0; i < 60 && ev == Calibrator::Event::None; ++i) ev = c.feed(dim, {190, 100, 130, 100}, f.canon);
  EXPECT_EQ(ev, Calibrator::Event::Rejected);
  EXPECT_EQ(c.lastReject(), CalibrationReject::TooDark);
}
