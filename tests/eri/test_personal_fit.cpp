// The personal model's fit on a visitor seen through fake inputs: the generic model sees
// this visitor's lid at half its size, and the lip corner mixed with the jaw, while the
// features see each cleanly. The fit must rescale the one and correct the other, and the
// fixed-point personal model must then follow what the avatar showed on frames it never saw.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "enroll/personal_fit.hpp"
#include "eri/personal.hpp"
#include "pipeline/enrollment.hpp"
#include "tiny_model.hpp"
#include "util/rng.hpp"

namespace eriface {
namespace {

EriModel twoFapModel() { return modelOfFaps({12, 19}, 6); }

struct Visitor {
  explicit Visitor(const EnrollmentPlan& p) : plan(p) {}
  const EnrollmentPlan& plan;
  Rng rng{3, 9};
  std::vector<int16_t> features = std::vector<int16_t>(6, 0);
  std::vector<float> generic = std::vector<float>(2, 0.0f);
  FapFrame shown;

  double noise(double s) { return s * (rng.uniform() + rng.uniform() + rng.uniform() - 1.5) * 2; }
  // The frame of the visitor copying the cue at `t` (`delay` s late), or of `free` FAPs.
  void see(const FapFrame& f) {
    const double jaw = f.get(3), corner = f.get(12), lid = f.get(19), brow = f.get(31);
    features[0] = static_cast<int16_t>(std::lround(4096 * corner / 300 + noise(200)));
    features[1] = static_cast<int16_t>(std::lround(4096 * lid / 1000 + noise(200)));
    features[2] = static_cast<int16_t>(std::lround(4096 * jaw / 600 + noise(200)));
    features[3] = static_cast<int16_t>(std::lround(4096 * brow / 300 + noise(200)));
    generic[0] = static_cast<float>(corner + 0.4 * jaw + noise(8));  // the jaw leaks into the corner
    generic[1] = static_cast<float>(0.5 * lid + noise(8));           // half the lid
  }
  void at(double t, double delay) {
    shown = FapFrame{};
    enrollmentShown(plan, enrollmentCue(plan, t - delay), shown);
    see(shown);
  }
};

TEST(PersonalFit, RescalesAWeakEstimateAndCorrectsALeakWhereTheFeaturesSeeIt) {
  const EriModel m = twoFapModel();
  const EnrollmentPlan plan = makeEnrollmentPlan();
  PersonalModel layout = personalLayout(m, 4);
  ASSERT_EQ(layout.inputs(), 6u);  // 4 features, FAPs 12 and 19
  PersonalApplier inputOf(m, layout);
  EnrollmentRecorder rec(plan, layout.inputs(), layout.featureCount, 24.0);
  Visitor v(plan);
  EnrollmentEnd e = EnrollmentEnd::Running;
  for (int i = 0; e == EnrollmentEnd::Running && i < 24 * 40; ++i) {
    v.at(i / 24.0, 0.3);
    e = rec.feed(i / 24.0, true, inputOf.input(v.features, v.generic));
  }
  ASSERT_EQ(e, EnrollmentEnd::Done);
  PersonalFitReport rep;
  const PersonalModel p = fitPersonal(layout, rec, {}, &rep);
  ASSERT_EQ(p.outputs.size(), 2u);
  EXPECT_GT(rep.seconds, 0.0);
  // The fake inputs see neither the right lid nor the lips' press: those two steps show no
  // change from neutral and are left out.
  EXPECT_EQ(rep.expressions, static_cast<int>(plan.steps.size()) - 2);
  for (size_t s = 0; s < plan.steps.size(); ++s)
    EXPECT_EQ(rec.stepTaken(static_cast<int>(s)),
              plan.steps[s].name != "wink_right" && plan.steps[s].name != "lips_pressed")
        << plan.steps[s].name;
  const PersonalOutput& corner = p.outputs[0].fap == 12 ? p.outputs[0] : p.outputs[1];
  const PersonalOutput& lid = p.outputs[0].fap == 19 ? p.outputs[0] : p.outputs[1];
  EXPECT_GT(corner.ridge, 0.0f) << "the leak needs the features";
  EXPECT_LT(corner.cvRmse, 0.5f * corner.rescaleCvRmse);
  EXPECT_LT(lid.cvRmse, 30.0f);  // 1024 FAPU closed: the rescale (or a ridge) finds the factor 2
  // The errors the journal reports are all measured on frames the model was not fitted on,
  // the same frames for each: the personal model's well below the generic estimate's.
  std::printf("cross-validated RMSE: personal %.1f, rescale %.1f, generic as it is %.1f FAPU\n", rep.cvRmse,
              rep.rescaleCvRmse, rep.genericCvRmse);
  EXPECT_LT(rep.cvRmse, 0.3 * rep.genericCvRmse);
  EXPECT_LE(rep.cvRmse, rep.rescaleCvRmse);

  // Frames it never saw: mixtures at other sizes, jaw and corner moving together.
  PersonalApplier apply(m, decodePersonal(encodePersonal(p), "personal model"));
  Rng r(17, 4);
  double seGeneric[2] = {0, 0}, sePersonal[2] = {0, 0};
  std::vector<float> out(2);
  for (int i = 0; i < 500; ++i) {
    FapFrame f;
    f.set(3, static_cast<float>(r.uniform(0, 500)));
    f.set(12, static_cast<float>(r.uniform(-200, 300)));
    f.set(19, static_cast<float>(r.uniform(0, 1000)));
    f.set(31, static_cast<float>(r.uniform(-200, 250)));
    v.see(f);
    out = v.generic;
    apply.apply(v.features, out);
    for (int k = 0; k < 2; ++k) {
      const double truth = f.get(k == 0 ? 12 : 19);
      seGeneric[k] += (v.generic[static_cast<size_t>(k)] - truth) * (v.generic[static_cast<size_t>(k)] - truth);
      sePersonal[k] += (out[static_cast<size_t>(k)] - truth) * (out[static_cast<size_t>(k)] - truth);
    }
  }
  for (int k = 0; k < 2; ++k)
    EXPECT_LT(std::sqrt(sePersonal[k] / 500), 0.3 * std::sqrt(seGeneric[k] / 500)) << (k == 0 ? "corner" : "lid");
}

TEST(PersonalFit, RefusesAnEnrollmentWithNothingToFit) {
  const EriModel m = twoFapModel();
  const EnrollmentPlan plan = makeEnrollmentPlan();
  const PersonalModel layout = personalLayout(m, 4);
  EnrollmentRecorder rec(plan, layout.inputs(), layout.featureCount, 24.0);
  EXPECT_THROW(fitPersonal(layout, rec), std::runtime_error);
  // A layout of another width than the recorder's.
  EnrollmentRecorder other(plan, layout.inputs() + 1, layout.featureCount, 24.0);
  EXPECT_THROW(fitPersonal(layout, other), std::runtime_error);
}

}  // namespace
}  // namespace eriface
