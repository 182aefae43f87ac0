// Enrollment's pure parts: the plan's timing, the recorder's choice of frames and steps, and
// the personal model's fixed-point arithmetic and file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "eri/model.hpp"
#include "eri/personal.hpp"
#include "pipeline/enrollment.hpp"
#include "tiny_model.hpp"
#include "util/alloc_count.hpp"
#include "util/rng.hpp"

namespace eriface {
namespace {

TEST(Enrollment, TheCueRampsHoldsAndAcceptsOnlyTheSettledPartOfEachStep) {
  const EnrollmentPlan plan = makeEnrollmentPlan();
  ASSERT_EQ(plan.steps.front().name, "neutral");
  EXPECT_GE(plan.steps.size(), 9u);
  EXPECT_NEAR(plan.durationS(), 30.0, 1.0);  // about half a minute
  const EnrollmentTiming& t = plan.timing;
  const double s1 = t.stepS();  // the smile's start
  EXPECT_EQ(enrollmentCue(plan, s1 + 0.001).step, 1);
  EXPECT_LT(enrollmentCue(plan, s1 + 0.001).weight, 0.01);
  EXPECT_FALSE(enrollmentCue(plan, s1 + t.rampS + 0.1).accept);  // not yet settled
  const EnrollmentCue hold = enrollmentCue(plan, s1 + t.rampS + t.settleS + 0.1);
  EXPECT_TRUE(hold.accept);
  EXPECT_DOUBLE_EQ(hold.weight, 1.0);
  EXPECT_NEAR(hold.leftS, t.stepS() - t.rampS - t.settleS - 0.1, 1e-9);
  EXPECT_FALSE(enrollmentCue(plan, s1 + t.rampS + t.holdS + 0.1).accept);  // on the way back
  EXPECT_EQ(enrollmentCue(plan, plan.durationS() + 0.01).step, static_cast<int>(plan.steps.size()));

  FapFrame shown;
  enrollmentShown(plan, hold, shown);
  EXPECT_FLOAT_EQ(shown.get(12), plan.steps[1].target.get(12));
  EXPECT_TRUE(shown.has(19));  // every FAP of the plan is set, 0 where the step does not move it
  EXPECT_FLOAT_EQ(shown.get(19), 0);
  const std::vector<int> faps = enrollmentFaps(plan);
  for (int f : {3, 12, 13, 19, 20, 31, 32, 37, 38}) EXPECT_NE(std::find(faps.begin(), faps.end(), f), faps.end()) << f;
}

TEST(Enrollment, APlanOfNamedStepsStartsNeutralAndRefusesUnknownNamesAndHolds) {
  const EnrollmentPlan p = makeEnrollmentPlan({"smile", "frown"}, 3);
  ASSERT_EQ(p.steps.size(), 3u);
  EXPECT_EQ(p.steps[0].name, "neutral");
  EXPECT_EQ(p.steps[2].name, "frown");
  EXPECT_DOUBLE_EQ(p.timing.holdS, 3);
  try {
    makeEnrollmentPlan({"smile", "sneeze"});
    FAIL() << "an unknown step was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sneeze"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("open_mouth"), std::string::npos);  // lists the known ones
  }
  EXPECT_THROW(makeEnrollmentPlan({}, 0.5), std::invalid_argument);
  EXPECT_THROW(makeEnrollmentPlan({}, 9), std::invalid_argument);
}

// A visitor seen through fake features: each step moves its own feature direction by the
// weight of the cue `delay` seconds ago (times `gain`), plus noise; the generic estimates
// follow the features.
struct FakeVisitor {
  explicit FakeVisitor(const EnrollmentPlan& p) : plan(p) {}
  const EnrollmentPlan& plan;
  double gain = 1, delay = 0.4, noise = 30;
  std::vector<int> frozenSteps;  // steps this visitor does not copy
  Rng rng{7, 1};
  static constexpr int K = 8;
  std::vector<int32_t> z = std::vector<int32_t>(K + 2, 0);
  std::vector<float> generic = std::vector<float>(2, 0.0f);

  void at(double t) {
    const EnrollmentCue c = enrollmentCue(plan, t - delay);
    double w = c.weight * gain;
    if (std::find(frozenSteps.begin(), frozenSteps.end(), c.step) != frozenSteps.end()) w = 0;
    for (int j = 0; j < K; ++j) {
      const double dir = (c.step > 0 && (c.step - 1) % K == j) ? 2000.0 : 0.0;
      z[static_cast<size_t>(j)] = static_cast<int32_t>(
          std::lround(w * dir + noise * (rng.uniform() + rng.uniform() + rng.uniform() - 1.5) * 2));
    }
    generic[0] = static_cast<float>(z[0] / 10.0);
    generic[1] = static_cast<float>(z[1] / 10.0);
    z[K] = personalFapQ4(generic[0]);
    z[K + 1] = personalFapQ4(generic[1]);
  }
};

EnrollmentEnd replay(EnrollmentRecorder& rec, FakeVisitor& v, const EnrollmentPlan& plan, double noFaceFrom = 1e9,
                     double noFaceTo = 1e9) {
  EnrollmentEnd e = EnrollmentEnd::Running;
  for (int i = 0; e == EnrollmentEnd::Running; ++i) {
    const double t = i / 24.0;
    v.at(t);
    const bool face = !(t >= noFaceFrom && t < noFaceTo);
    e = rec.feed(t, face, v.z);
    if (t > plan.durationS() + 2) break;
  }
  return e;
}

TEST(Enrollment, TheRecorderTakesSettledFramesAndDropsAStepTheVisitorDidNotCopy) {
  const EnrollmentPlan plan = makeEnrollmentPlan();
  FakeVisitor v(plan);
  v.frozenSteps = {4};
  EnrollmentRecorder rec(plan, FakeVisitor::K + 2, FakeVisitor::K, 24.0);
  const uint64_t before = threadHeapAllocations();
  const EnrollmentEnd e = replay(rec, v, plan);
  EXPECT_EQ(threadHeapAllocations(), before) << "the recorder allocated on the frame path";
  EXPECT_EQ(e, EnrollmentEnd::Done);
  const int nSteps = static_cast<int>(plan.steps.size());
  EXPECT_EQ(rec.stepsTaken(), nSteps - 1);
  EXPECT_FALSE(rec.stepTaken(4));
  EXPECT_EQ(rec.stepFrames(4), 0);
  // Each taken step: its settled window (hold - settle - tail) at 24 fps, minus none.
  const EnrollmentTiming& t = plan.timing;
  const int window = static_cast<int>((t.holdS - t.settleS - t.tailS) * 24);
  for (int s = 0; s < nSteps; ++s) {
    if (s == 4) continue;
    EXPECT_GE(rec.stepFrames(s), window - 2) << s;
    EXPECT_LE(rec.stepFrames(s), window + 2) << s;
  }
  // The labels are the shown FAPs at full weight: each step's lip corner (0 where it does
  // not move it).
  const auto& faps = rec.faps();
  const size_t f12 = static_cast<size_t>(std::find(faps.begin(), faps.end(), 12) - faps.begin());
  for (int i = 0; i < rec.frames(); ++i)
    EXPECT_FLOAT_EQ(rec.label(i)[f12], plan.steps[static_cast<size_t>(rec.step(i))].target.get(12));
}

TEST(Enrollment, AVisitorWhoLeavesOrDoesNotMoveEndsIt) {
  const EnrollmentPlan plan = makeEnrollmentPlan();
  {
    FakeVisitor v(plan);
    EnrollmentRecorder rec(plan, FakeVisitor::K + 2, FakeVisitor::K, 24.0);
    EXPECT_EQ(replay(rec, v, plan, 8.0, 20.0), EnrollmentEnd::NoFace);
  }
  {
    FakeVisitor v(plan);
    v.frozenSteps = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    EnrollmentRecorder rec(plan, FakeVisitor::K + 2, FakeVisitor::K, 24.0);
    double endT = 0;
    EnrollmentEnd e = EnrollmentEnd::Running;
    for (int i = 0; e == EnrollmentEnd::Running && i < 24 * 40; ++i) {
      endT = i / 24.0;
      v.at(endT);
      e = rec.feed(endT, true, v.z);
    }
    EXPECT_EQ(e, EnrollmentEnd::NotFollowing);
    EXPECT_LT(endT, 5 * plan.timing.stepS());  // told after three expressions, not at the end
  }
  {
    // A short absence (a second) is not leaving.
    FakeVisitor v(plan);
    EnrollmentRecorder rec(plan, FakeVisitor::K + 2, FakeVisitor::K, 24.0);
    EXPECT_EQ(replay(rec, v, plan, 8.0, 9.0), EnrollmentEnd::Done);
  }
}

PersonalModel randomPersonal(const EriModel& m, Rng& r) {
  PersonalModel p;
  p.modelKey = personalModelKey(m);
  p.featureCount = 4;
  p.inputFaps = m.faps();
  for (int fap : m.faps()) {
    PersonalOutput o;
    o.fap = fap;
    o.shift = 20 + static_cast<int>(r.uniformInt(0, 6));
    o.bias = static_cast<float>(r.uniform(-50, 50));
    for (size_t j = 0; j < p.inputs(); ++j)
      o.weightQ.push_back(static_cast<int32_t>(r.uniformInt(-(1 << 23), 1 << 23)));
    p.outputs.push_back(o);
  }
  return p;
}

EriModel tinyModel() { return modelOfFaps({3, 12, 19}, 6); }

TEST(PersonalModel, FixedPointMatchesItsFloatTwinWithinTheInputsRounding) {
  const EriModel m = tinyModel();
  Rng r(11, 2);
  const PersonalModel p = randomPersonal(m, r);
  PersonalApplier a(m, p);
  std::vector<int16_t> feat(6);
  std::vector<float> faps(3), out(3), featReal(4);
  double worst = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    for (auto& f : feat) f = static_cast<int16_t>(r.uniformInt(-20000, 20000));
    for (auto& f : faps) f = static_cast<float>(r.uniform(-1500, 1500));
    for (int j = 0; j < 4; ++j) featReal[static_cast<size_t>(j)] = feat[static_cast<size_t>(j)] / 4096.0f;
    out = faps;
    const uint64_t before = threadHeapAllocations();
    a.apply(feat, out);
    ASSERT_EQ(threadHeapAllocations(), before);
    for (size_t o = 0; o < p.outputs.size(); ++o) {
      const PersonalOutput& po = p.outputs[o];
      const float ref = applyPersonalFloat(po, p, featReal, faps);
      // Bound: each FAP input is rounded to 1/16 FAPU (half a step: 1/32), times its
      // weight per FAPU; the features enter exactly; plus the float result's rounding.
      double bound = 0;
      for (size_t j = 4; j < p.inputs(); ++j) bound += std::ldexp(std::abs(double(po.weightQ[j])), 4 - po.shift) / 32;
      bound += 1e-6 * std::fabs(ref) + 1e-3;
      const double err = std::fabs(out[o] - ref);
      worst = std::max(worst, err / bound);
      ASSERT_LE(err, bound) << "FAP " << po.fap << " trial " << trial;
    }
  }
  EXPECT_GT(worst, 0.0);  // the inputs' rounding shows: the bound is not vacuous
}

TEST(PersonalModel, TheFileRoundTripsAndRefusesCorruptionAndAnotherModel) {
  const EriModel m = tinyModel();
  Rng r(5, 3);
  PersonalModel p = randomPersonal(m, r);
  p.frames = 321;
  p.expressions = 9;
  const std::string bytes = encodePersonal(p);
  const PersonalModel q = decodePersonal(bytes, "x.erip");
  EXPECT_EQ(q.modelKey, p.modelKey);
  EXPECT_EQ(q.frames, 321);
  ASSERT_EQ(q.outputs.size(), p.outputs.size());
  EXPECT_EQ(q.outputs[1].weightQ, p.outputs[1].weightQ);
  EXPECT_EQ(q.outputs[2].shift, p.outputs[2].shift);

  auto message = [](const std::string& b) {
    try {
      decodePersonal(b, "state/personal.erip");
    } catch (const PersonalModelError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(bytes.substr(0, 10)).find("truncated"), std::string::npos);
  EXPECT_NE(message("XXXX" + bytes.substr(4)).find("magic"), std::string::npos);
  std::string flipped = bytes;
  flipped[40] = static_cast<char>(flipped[40] ^ 0x10);
  EXPECT_NE(message(flipped).find("CRC"), std::string::npos);
  EXPECT_NE(message(flipped).find("state/personal.erip"), std::string::npos);
  EXPECT_NE(message(bytes.substr(0, bytes.size() - 9) + bytes.substr(bytes.size() - 4)).find("state/personal.erip"),
            std::string::npos);
  // Every truncation is refused with a message, never a crash.
  for (size_t n = 0; n < bytes.size(); n += 7) EXPECT_NE(message(bytes.substr(0, n)), "accepted") << n;

  // A personal model applies to the generic model it was fitted on only.
  EriModel generic = readModelFile(ERIFACE_DEFAULT_MODEL);
  PersonalModel forDefault;
  forDefault.modelKey = personalModelKey(generic);
  forDefault.featureCount = 4;
  EXPECT_NO_THROW(PersonalApplier(generic, forDefault));
  generic.groups[0].faps[0].bias += 1;
  try {
    PersonalApplier(generic, forDefault);
    FAIL() << "a personal model of another generic model was accepted";
  } catch (const PersonalModelError& e) {
    EXPECT_NE(std::string(e.what()).find("enroll again"), std::string::npos);
  }
}

}  // namespace
}  // namespace eriface
