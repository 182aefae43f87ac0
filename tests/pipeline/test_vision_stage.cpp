// The vision stage on its own, called directly as `eriface run`'s vision thread calls it:
// calibration from the frames and from a saved record, holding the FAPs for a moment after
// the face is lost, the idle avatar, scoring against a known truth, and no allocation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "alloc_counter.hpp"
#include "cascade/cascade_file.hpp"
#include "enroll/personal_fit.hpp"
#include "eri/model.hpp"
#include "pipeline/prompt.hpp"
#include "pipeline/vision_stage.hpp"
#include "synth/synth_camera.hpp"
#include "synth/synth_script.hpp"
#include "util/alloc_count.hpp"

using namespace eriface;

namespace {

constexpr int64_t kFrameNs = 41666667;  // 24 fps

// A synthetic person's frames with their truth, rendered once for all the tests.
struct Clip {
  std::vector<cv::Mat> grey;
  std::vector<FapFrame> truth;
};

const Clip& clip() {
  static const Clip c = [] {
    Clip k;
    SynthCamera cam(205, 96);  // an evaluation identity, never used for training
    cv::Mat bgr;
    for (int i = 0; i < 96; ++i) {
      const auto& t = cam.render(i, bgr);
      cv::Mat g;
      cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
      k.grey.push_back(g);
      k.truth.push_back(t.fap);
    }
    return k;
  }();
  return c;
}

const EriModel& model() {
  static const EriModel m = readModelFile(ERIFACE_DEFAULT_MODEL);
  return m;
}

const LbpCascade& cascade() {
  static const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  return c;
}

VisionFrame frameAt(int i, int64_t timeNs, bool withTruth = false) {
  const cv::Mat& g = clip().grey[static_cast<size_t>(i)];
  VisionFrame f;
  f.image = {g.data, g.cols, g.rows, static_cast<int>(g.step)};
  f.sequence = static_cast<uint64_t>(i);
  f.captureNs = timeNs;
  f.timeNs = timeNs;
  f.truthIndex = withTruth ? i : -1;
  f.truth = withTruth ? &clip().truth[static_cast<size_t>(i)] : nullptr;
  return f;
}

FapMessage message(const VisionStage& s) {
  FapMessage m;
  s.sizeMessage(m);
  return m;
}

// Calibrates `s` on the clip's opening; returns the index of the first frame after it.
int calibrate(VisionStage& s, FapMessage& m) {
  s.startCalibration();
  for (int i = 0; i < 60; ++i)
    if (s.process(frameAt(i, i * kFrameNs), false, m) == VisionStage::Event::CalibrationAccepted) return i + 1;
  ADD_FAILURE() << "the calibration was not accepted in 60 frames";
  return 60;
}

}  // namespace

TEST(VisionStage, IdlesUntilCalibrated) {
  VisionStage s(model(), cascade(), 320, 240);
  FapMessage m = message(s);
  for (int i = 0; i < 10; ++i) {
    const int64_t t = 3000000000 + i * kFrameNs;
    EXPECT_EQ(s.process(frameAt(i, t), false, m), VisionStage::Event::None);
    FapFrame idle;
    idleFaps(static_cast<double>(t) * 1e-9, idle);
    EXPECT_FALSE(m.estimated);
    EXPECT_EQ(m.calibration, CalibrationState::Uncalibrated);
    for (int fap = 1; fap <= kNumFaps; ++fap) EXPECT_EQ(m.faps.get(fap), idle.get(fap)) << "FAP " << fap;
  }
  EXPECT_NE(m.face, FaceState::Searching) << "the synthetic face is in view";
}

TEST(VisionStage, CalibratesFromTheFramesThenEstimates) {
  VisionStage s(model(), cascade(), 320, 240);
  FapMessage m = message(s);
  const int next = calibrate(s, m);
  EXPECT_EQ(s.calibrator().state(), CalibrationState::Calibrated);
  EXPECT_EQ(s.calibrator().record().frames, 24);
  s.process(frameAt(next, next * kFrameNs), false, m);
  EXPECT_TRUE(m.estimated);
  EXPECT_EQ(m.calibration, CalibrationState::Calibrated);
  for (int fap : s.faps()) EXPECT_TRUE(m.faps.has(fap)) << "FAP " << fap;
  EXPECT_TRUE(m.faps.has(50)) << "head roll from the alignment";
}

TEST(VisionStage, AdoptsASavedCalibration) {
  VisionStage first(model(), cascade(), 320, 240);
  FapMessage m = message(first);
  const int next = calibrate(first, m);
  const NeutralRecord saved = first.calibrator().record();
  VisionStage second(model(), cascade(), 320, 240);
  second.adoptCalibration(saved);
  EXPECT_EQ(second.calibrator().state(), CalibrationState::Calibrated);
  FapMessage m2 = message(second);
  second.process(frameAt(next, 0), false, m2);
  EXPECT_TRUE(m2.estimated) << "no calibration needed";
  // A record without the mouth patch the model's flow needs is refused, and nothing changes.
  NeutralRecord noPatch = saved;
  noPatch.flowReference.clear();
  VisionStage third(model(), cascade(), 320, 240);
  EXPECT_THROW(third.adoptCalibration(noPatch), CalibrationError);
  EXPECT_EQ(third.calibrator().state(), CalibrationState::Uncalibrated);
}

TEST(VisionStage, HoldsTheLastFapsForHalfASecondWithoutAFace) {
  VisionStage s(model(), cascade(), 320, 240);
  FapMessage m = message(s);
  const int next = calibrate(s, m);
  int64_t t = next * kFrameNs;
  s.process(frameAt(next, t), false, m);
  ASSERT_TRUE(m.estimated);
  const FapFrame last = m.faps;
  const cv::Mat blank(240, 320, CV_8U, cv::Scalar(128));  // nobody there
  VisionFrame f;
  f.image = {blank.data, blank.cols, blank.rows, static_cast<int>(blank.step)};
  int held = 0;
  for (int k = 1; k <= 30; ++k) {
    f.timeNs = f.captureNs = t + k * kFrameNs;
    s.process(f, false, m);
    EXPECT_FALSE(m.estimated);
    if (k * kFrameNs < 500000000) {
      ++held;
      for (int fap = 1; fap <= kNumFaps; ++fap)
        EXPECT_EQ(m.faps.get(fap), last.get(fap)) << "frame " << k << " FAP " << fap;
    } else {
      FapFrame idle;
      idleFaps(static_cast<double>(f.timeNs) * 1e-9, idle);
      for (int fap = 1; fap <= kNumFaps; ++fap)
        EXPECT_EQ(m.faps.get(fap), idle.get(fap)) << "frame " << k << " FAP " << fap;
    }
  }
  EXPECT_EQ(held, 11);  // 11 frames of 41.7 ms fit in 500 ms
}

TEST(VisionStage, ScoresEstimatesAgainstAKnownTruth) {
  VisionStage s(model(), cascade(), 320, 240);
  FapMessage m = message(s);
  const int next = calibrate(s, m);
  long estimated = 0;
  for (int i = next; i < 96; ++i) {
    s.process(frameAt(i, i * kFrameNs, i % 2 == 0), false, m);  // every other frame has its truth
    if (m.estimated && i % 2 == 0) ++estimated;
  }
  ASSERT_GT(estimated, 20);
  for (const FapAccuracy& a : s.accuracy()) EXPECT_EQ(a.n, estimated);
  int count = 0;
  const double r = s.meanR(count);
  std::printf("mean r %.3f over %d FAPs on %ld frames\n", r, count, estimated);
  EXPECT_GT(count, 5);
  EXPECT_GT(r, 0.5) << "the default model follows a synthetic person it never saw";
  // The head's yaw is the registration's (its depth column), not the model's estimate.
  const std::vector<int> faps = model().faps();
  const auto yaw = std::find(faps.begin(), faps.end(), 49);
  ASSERT_NE(yaw, faps.end());
  const FapAccuracy& ya = s.accuracy()[static_cast<size_t>(yaw - faps.begin())];
  std::printf("head yaw (FAP 49): r %.3f\n", ya.r());
  EXPECT_GT(ya.r(), 0.8);
}

// MPEG-4's unidirectional FAPs (the jaw's opening, the cheeks' lift) reach the avatar at 0
// or above, whatever the engine reads; a bidirectional one keeps its sign. A model whose
// biases push the jaw, the cheeks and a lip corner far below zero shows it.
TEST(VisionStage, TheJawAndCheeksNeverGoPastTheNeutralTheOtherWay) {
  EriModel m = model();
  for (SvrGroup& g : m.groups)
    for (SvrFap& f : g.faps)
      if (f.fap == 3 || f.fap == 41 || f.fap == 42 || f.fap == 12) f.bias -= 5000;
  VisionStage s(m, cascade(), 320, 240);
  FapMessage msg = message(s);
  const int next = calibrate(s, msg);
  int estimated = 0;
  for (int i = next; i < next + 12; ++i) {
    s.process(frameAt(i, i * kFrameNs), false, msg);
    if (!msg.estimated) continue;
    ++estimated;
    EXPECT_EQ(msg.faps.get(3), 0.0f) << "frame " << i << ": open_jaw is unidirectional";
    EXPECT_EQ(msg.faps.get(41), 0.0f) << "frame " << i << ": lift_l_cheek is unidirectional";
    EXPECT_EQ(msg.faps.get(42), 0.0f) << "frame " << i << ": lift_r_cheek is unidirectional";
    EXPECT_LT(msg.faps.get(12), -1000.0f) << "frame " << i << ": raise_l_cornerlip goes both ways";
  }
  EXPECT_GT(estimated, 8);
}

TEST(VisionStage, FillsTheOverlayOnlyWhenAskedAndAllocatesNothing) {
  VisionStage s(model(), cascade(), 320, 240);
  FapMessage m = message(s);
  const int next = calibrate(s, m);
  s.process(frameAt(next, next * kFrameNs), true, m);  // warm: the first overlay frame
  EXPECT_TRUE(m.overlay);
  EXPECT_TRUE(m.faceFound);
  EXPECT_TRUE(m.hasEri);
  const cv::Mat& g = clip().grey[static_cast<size_t>(next)];
  EXPECT_TRUE(std::equal(m.camera.begin(), m.camera.end(), g.data)) << "the camera picture, copied";
  test::AllocationScope scope;
  for (int i = next + 1; i < 96; ++i) s.process(frameAt(i, i * kFrameNs, true), i % 3 == 0, m);
  EXPECT_EQ(scope.count(), 0u);
  s.process(frameAt(next, 96 * kFrameNs), false, m);
  EXPECT_FALSE(m.overlay);
  EXPECT_FALSE(m.hasEri);
}

// The prompt: what the visitor reads, and that it is repainted only when it changes.
TEST(VisitorPrompt, SaysWhatToDoAndChangesOnlyWhenTheStateDoes) {
  VisitorPrompt p;
  const int64_t s = 1000000000;
  EXPECT_TRUE(p.update(CalibrationState::Uncalibrated, CalibrationReject::None, false, s));
  EXPECT_STREQ(p.text(), "press the button with a neutral face to calibrate");
  EXPECT_FALSE(p.update(CalibrationState::Uncalibrated, CalibrationReject::None, false, s + 1));
  EXPECT_TRUE(p.update(CalibrationState::Collecting, CalibrationReject::None, false, s + 2));
  EXPECT_STREQ(p.text(), "look at the camera and keep still");
  EXPECT_TRUE(p.update(CalibrationState::Calibrated, CalibrationReject::None, false, s + 3));
  EXPECT_STREQ(p.text(), "calibrated");
  EXPECT_FALSE(p.update(CalibrationState::Calibrated, CalibrationReject::None, false, s + 2000000000));
  EXPECT_TRUE(p.update(CalibrationState::Calibrated, CalibrationReject::None, false, s + 3000000004));
  EXPECT_FALSE(p.visible()) << "\"calibrated\" goes after 3 s";
  EXPECT_TRUE(p.update(CalibrationState::Calibrated, CalibrationReject::None, true, s + 3100000000));
  EXPECT_STREQ(p.text(), "camera unavailable");
  // A refused calibration says why for 4 s; a second refusal for another reason repaints.
  EXPECT_TRUE(p.update(CalibrationState::Uncalibrated, CalibrationReject::Moving, false, 10 * s));
  EXPECT_STREQ(p.text(), "keep still while calibrating: press the button again");
  EXPECT_TRUE(p.update(CalibrationState::Uncalibrated, CalibrationReject::TooDark, false, 11 * s));
  EXPECT_STREQ(p.text(), "too dark to calibrate: more light, then press the button");
  EXPECT_TRUE(p.update(CalibrationState::Uncalibrated, CalibrationReject::TooDark, false, 15 * s + 1));
  EXPECT_STREQ(p.text(), "press the button with a neutral face to calibrate");
  // Painted over by the debug overlay: the caption comes back.
  p.invalidate();
  EXPECT_TRUE(p.update(CalibrationState::Uncalibrated, CalibrationReject::TooDark, false, 16 * s));
}

// Enrollment through the stage as the vision thread drives it: a synthetic visitor copies
// the avatar (at 80 % of its size, 0.4 s late); the stage calibrates, the avatar performs the
// plan (the message carries the plan's FAPs, not the visitor's), the recorder takes the
// settled frames, the end is reported; the personal model fitted from them is published and
// the estimates go through it. Nothing allocates on the frame path meanwhile.
TEST(VisionStage, EnrollsAVisitorWhoCopiesTheAvatarAndSwapsInTheirModel) {
  const EnrollmentPlan plan = makeEnrollmentPlan();
  const int free = 48;
  SynthCamera cam(212, imitationPerformance(212, plan, {0.8, 0.4}, free, 24.0));
  const int total = kImitationLeadFrames + static_cast<int>(std::ceil(plan.durationS() * 24)) + free;
  VisionStage s(model(), cascade(), SynthCamera::kWidth, SynthCamera::kHeight);
  FapMessage m = message(s);
  cv::Mat bgr, grey;
  auto frame = [&](int i) {
    cam.render(i, bgr);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    VisionFrame f;
    f.image = {grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    f.sequence = static_cast<uint64_t>(i);
    f.timeNs = f.captureNs = i * kFrameNs;
    return f;
  };
  // The visitor's neutral opening: the enrollment starts a few frames in, calibrates on it,
  // and the plan starts when the calibration is accepted (about the imitation's start).
  int i = 0;
  for (; i < 4; ++i) s.process(frame(i), false, m);
  s.startEnrollment();
  EXPECT_EQ(s.enrollPhase(), VisionStage::EnrollPhase::Calibrating);
  bool sawSmileShown = false, ended = false;
  uint64_t allocations = 0;
  for (; i < total && !ended; ++i) {
    const VisionFrame f = frame(i);
    const uint64_t before = threadHeapAllocations();
    const auto ev = s.process(f, false, m);
    allocations += threadHeapAllocations() - before;
    if (m.enrollStep == 1 && m.enrollLeftS > plan.timing.rampS + 0.05 && m.enrollLeftS < 1.5) {
      // Held: the avatar shows the plan's smile, whatever the visitor does.
      EXPECT_FLOAT_EQ(m.faps.get(12), plan.steps[1].target.get(12));
      sawSmileShown = true;
    }
    ended = ev == VisionStage::Event::EnrollmentEnded;
  }
  EXPECT_EQ(allocations, 0u) << "the frame path allocated during the enrollment";
  ASSERT_TRUE(ended);
  EXPECT_TRUE(sawSmileShown);
  EXPECT_EQ(m.enrollEnd, EnrollmentEnd::Done) << enrollmentEndName(m.enrollEnd);
  EXPECT_EQ(s.enrollPhase(), VisionStage::EnrollPhase::Off);
  EXPECT_GE(s.recorder().stepsTaken(), static_cast<int>(plan.steps.size()) - 1);

  const PersonalModel p = fitPersonal(s.personalLayout(), s.recorder());
  ASSERT_FALSE(p.empty());
  EXPECT_FALSE(s.personal().active());
  s.personal().publish(model(), p);
  EXPECT_TRUE(s.personal().active());
  // The visitor's free performance goes through the personal model: next to a stage with the
  // same neutral and the generic model alone, the smile (12) and the jaw (3) differ (the
  // personal model rescales them) on nearly every frame. (What it gains is measured on whole
  // performances by eval --enroll.)
  int n = 0, differ = 0;
  VisionStage g(model(), cascade(), SynthCamera::kWidth, SynthCamera::kHeight);
  g.adoptCalibration(s.calibrator().record());
  FapMessage mg = message(g);
  for (; i < total; ++i) {
    const VisionFrame f = frame(i);
    const uint64_t before = threadHeapAllocations();
    s.process(f, false, m);
    EXPECT_EQ(threadHeapAllocations(), before);
    g.process(f, false, mg);
    if (!m.estimated || !mg.estimated) continue;
    ++n;
    if (std::fabs(m.faps.get(12) - mg.faps.get(12)) > 1 && std::fabs(m.faps.get(3) - mg.faps.get(3)) > 1) ++differ;
  }
  ASSERT_GT(n, 24);
  EXPECT_GE(differ, n * 8 / 10) << differ << " of " << n;
}
