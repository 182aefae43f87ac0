#include "pipeline/enrollment.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <stdexcept>
#include <utility>

namespace eriface {
namespace {

FapFrame make(std::initializer_list<std::pair<int, float>> entries) {
  FapFrame f;
  for (auto [n, v] : entries) f.set(n, v);
  return f;
}

// 0 -> 1 over [0, 1], smooth at both ends.
double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

}  // namespace

const std::vector<EnrollmentStep>& enrollmentSteps() {
  // Each target moves the FAPs of one expression at a size a visitor reaches without
  // strain (FAPU; within the range the default model was trained on). The lips' outer
  // contour (51-60) follows the inner one, as on a real mouth.
  static const std::vector<EnrollmentStep> steps = {
      {"neutral", "do as I do: a still, neutral face", FapFrame{}},
      {"smile", "do as I do: smile",
       make({{3, 100},
             {4, -50},
             {5, -30},
             {6, 180},
             {7, 180},
             {53, 170},
             {54, 170},
             {12, 320},
             {13, 320},
             {59, 290},
             {60, 290},
             {21, 220},
             {22, 220},
             {41, 280},
             {42, 280}})},
      {"open_mouth", "do as I do: open your mouth", make({{3, 600}, {5, -60}, {52, -50}})},
      {"brows_up", "do as I do: raise your brows",
       make({{31, 260}, {32, 260}, {33, 280}, {34, 280}, {35, 220}, {36, 220}, {19, -120}, {20, -120}})},
      {"frown", "do as I do: frown",
       make({{31, -240},
             {32, -240},
             {33, -200},
             {34, -200},
             {35, -110},
             {36, -110},
             {37, 150},
             {38, 150},
             {21, 120},
             {22, 120}})},
      {"eyes_closed", "do as I do: close your eyes", make({{19, 1024}, {20, 1024}})},
      {"wink_left", "do as I do: wink", make({{19, 1024}})},
      {"wink_right", "do as I do: wink", make({{20, 1024}})},
      {"corners_down", "do as I do: corners of the mouth down",
       make({{12, -220}, {13, -220}, {59, -200}, {60, -200}, {5, 60}, {52, 50}})},
      {"lips_pressed", "do as I do: press your lips together",
       make({{4, 100}, {5, 100}, {51, 90}, {52, 90}, {6, -60}, {7, -60}, {53, -60}, {54, -60}})},
  };
  return steps;
}

EnrollmentPlan makeEnrollmentPlan(const std::vector<std::string>& names, double holdS) {
  EnrollmentPlan plan;
  if (holdS != 0) {
    if (!(holdS >= 1 && holdS <= 6))
      throw std::invalid_argument("enrollment: " + std::to_string(holdS) + " s per expression, expected 1-6 s");
    plan.timing.holdS = holdS;
    plan.timing.settleS = std::min(plan.timing.settleS, holdS / 2);
  }
  const auto& all = enrollmentSteps();
  if (names.empty()) {
    plan.steps = all;
    return plan;
  }
  plan.steps.push_back(all.front());  // the neutral step comes first: the others are measured against it
  for (const std::string& n : names) {
    const auto it = std::find_if(all.begin(), all.end(), [&](const EnrollmentStep& s) { return s.name == n; });
    if (it == all.end()) {
      std::string known;
      for (const auto& s : all) known += (known.empty() ? "" : ", ") + s.name;
      throw std::invalid_argument("enrollment: unknown expression \"" + n + "\" (known: " + known + ")");
    }
    if (it->name != "neutral") plan.steps.push_back(*it);
  }
  return plan;
}

EnrollmentCue enrollmentCue(const EnrollmentPlan& plan, double t) {
  EnrollmentCue c;
  const EnrollmentTiming& tm = plan.timing;
  const double step = tm.stepS();
  if (t < 0) t = 0;
  const double s = std::floor(t / step);
  if (s >= static_cast<double>(plan.steps.size())) {
    c.step = static_cast<int>(plan.steps.size());
    return c;
  }
  c.step = static_cast<int>(s);
  const double u = t - s * step;  // seconds into the step
  c.leftS = step - u;
  if (u < tm.rampS)
    c.weight = smoothstep(u / tm.rampS);
  else if (u < tm.rampS + tm.holdS)
    c.weight = 1;
  else
    c.weight = smoothstep((step - u) / tm.rampS);
  c.accept = u >= tm.rampS + tm.settleS && u <= tm.rampS + tm.holdS - tm.tailS;
  return c;
}

std::vector<int> enrollmentFaps(const EnrollmentPlan& plan) {
  std::vector<int> faps;
  for (int n = 1; n <= kNumFaps; ++n)
    for (const auto& s : plan.steps)
      if (s.target.has(n)) {
        faps.push_back(n);
        break;
      }
  return faps;
}

void enrollmentShown(const EnrollmentPlan& plan, const EnrollmentCue& cue, FapFrame& out) {
  for (const auto& s : plan.steps)
    for (int n = 1; n <= kNumFaps; ++n)
      if (s.target.has(n)) out.set(n, 0);
  if (cue.step < 0 || cue.step >= static_cast<int>(plan.steps.size())) return;
  const FapFrame& t = plan.steps[static_cast<size_t>(cue.step)].target;
  for (int n = 1; n <= kNumFaps; ++n)
    if (t.has(n)) out.set(n, static_cast<float>(cue.weight * t.get(n)));
}

const char* enrollmentEndName(EnrollmentEnd e) {
  switch (e) {
    case EnrollmentEnd::Running:
      return "running";
    case EnrollmentEnd::Done:
      return "done";
    case EnrollmentEnd::NoFace:
      return "no face";
    case EnrollmentEnd::NotFollowing:
      return "not following";
    case EnrollmentEnd::NoNeutral:
      return "no neutral face";
    case EnrollmentEnd::Cancelled:
      return "cancelled";
  }
  return "?";
}

EnrollmentRecorder::EnrollmentRecorder(const EnrollmentPlan& plan, size_t inputs, int featureCount, double fps,
                                       const EnrollmentParams& p)
    : plan_(plan), p_(p), inputs_(inputs), featureCount_(featureCount), faps_(enrollmentFaps(plan)) {
  if (plan.steps.empty() || plan.steps.front().target.mask.any())
    throw std::invalid_argument("enrollment: the plan must start with the neutral step");
  if (featureCount < 0 || static_cast<size_t>(featureCount) > inputs)
    throw std::invalid_argument("enrollment: more features than inputs");
  capacity_ = static_cast<size_t>(std::ceil(plan.durationS() * fps)) + 1;
  z_.assign(capacity_ * inputs_, 0);
  labels_.assign(capacity_ * faps_.size(), 0);
  step_.assign(capacity_, 0);
  stepCount_.assign(plan.steps.size(), 0);
  taken_.assign(plan.steps.size(), 0);
  neutralMean_.assign(inputs_, 0);
  scratch_.assign(static_cast<size_t>(std::ceil(plan.timing.stepS() * fps)) + 2, 0);
  neutralSd_.assign(inputs_, 1);
  last_.assign(inputs_, 0);
}

void EnrollmentRecorder::reset() {
  count_ = current_ = stepBegin_ = 0;
  std::fill(stepCount_.begin(), stepCount_.end(), 0);
  std::fill(taken_.begin(), taken_.end(), uint8_t{0});
  lastT_ = noFaceS_ = 0;
  haveLast_ = haveLastZ_ = false;
  end_ = EnrollmentEnd::Running;
}

int EnrollmentRecorder::stepsTaken() const {
  int n = 0;
  for (uint8_t t : taken_) n += t;
  return n;
}

double EnrollmentRecorder::stepMedian(size_t j) {
  // Over the current step's frames, in the scratch sized for a step at construction.
  const size_t n = static_cast<size_t>(count_ - stepBegin_);
  for (size_t i = 0; i < n; ++i) scratch_[i] = z(stepBegin_ + static_cast<int>(i))[j];
  const auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(scratch_.begin(), mid, scratch_.begin() + static_cast<std::ptrdiff_t>(n));
  return *mid;
}

void EnrollmentRecorder::closeStep(int s) {
  const size_t si = static_cast<size_t>(s);
  bool ok = stepCount_[si] >= p_.minFramesPerStep;
  const size_t d = inputs_;
  const size_t n = static_cast<size_t>(count_ - stepBegin_);
  // Medians, not means: a blink or a glance in a few of a step's frames must not decide it.
  if (ok && s == 0) {
    // The neutral step: per input, its median and its spread (1.4826 x the median absolute
    // deviation: the sd of normal noise).
    for (size_t j = 0; j < d; ++j) {
      neutralMean_[j] = stepMedian(j);
      for (size_t i = 0; i < n; ++i)
        scratch_[i] =
            static_cast<int32_t>(std::lround(std::fabs(z(stepBegin_ + static_cast<int>(i))[j] - neutralMean_[j])));
      const auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(n / 2);
      std::nth_element(scratch_.begin(), mid, scratch_.begin() + static_cast<std::ptrdiff_t>(n));
      // Floors: 0.1 of a whitened feature (Q12), 10 FAPU (Q4).
      const double floor = j < static_cast<size_t>(featureCount_) ? 410.0 : 160.0;
      neutralSd_[j] = std::max(floor, 1.4826 * *mid);
    }
  } else if (ok) {
    // Changed from neutral: the step's median lies minChangeSd of the neutral's spreads
    // from the neutral's median in some input.
    double most = 0;
    if (taken_[0] != 0)
      for (size_t j = 0; j < d; ++j) most = std::max(most, std::fabs(stepMedian(j) - neutralMean_[j]) / neutralSd_[j]);
    ok = most > p_.minChangeSd;
  }
  taken_[si] = ok ? 1 : 0;
  if (!ok) {
    count_ = stepBegin_;  // the step's frames are dropped
    stepCount_[si] = 0;
  }
  stepBegin_ = count_;
}

EnrollmentEnd EnrollmentRecorder::feed(double t, bool face, std::span<const int32_t> zin) {
  if (end_ != EnrollmentEnd::Running) return end_;
  const EnrollmentCue cue = enrollmentCue(plan_, t);
  const int nSteps = static_cast<int>(plan_.steps.size());
  while (current_ < cue.step && current_ < nSteps) {
    closeStep(current_);
    ++current_;
    // Three expressions in a row not copied: the visitor is not following.
    if (current_ >= 4 && !taken_[static_cast<size_t>(current_ - 1)] && !taken_[static_cast<size_t>(current_ - 2)] &&
        !taken_[static_cast<size_t>(current_ - 3)])
      return end_ = EnrollmentEnd::NotFollowing;
  }
  if (cue.step >= nSteps) return end_ = stepsTaken() >= p_.minSteps ? EnrollmentEnd::Done : EnrollmentEnd::NotFollowing;

  const double dt = haveLast_ ? std::max(0.0, t - lastT_) : 0.0;
  noFaceS_ = face ? 0.0 : noFaceS_ + dt;
  if (noFaceS_ > p_.maxNoFaceS) return end_ = EnrollmentEnd::NoFace;

  // Settled: the generic estimates (z after the features, Q4) barely change from the last frame.
  face = face && zin.size() == inputs_;
  bool settled = false;
  if (face && haveLastZ_) {
    double m = 0;
    for (size_t i = static_cast<size_t>(featureCount_); i < inputs_; ++i) m += std::abs(zin[i] - last_[i]) / 16.0;
    const size_t n = inputs_ - static_cast<size_t>(featureCount_);
    settled = n == 0 || m / static_cast<double>(n) <= p_.maxMotionFapu;
  }
  if (face) std::copy(zin.begin(), zin.end(), last_.begin());
  haveLastZ_ = face;
  lastT_ = t;
  haveLast_ = true;

  if (!(cue.accept && face && settled) || static_cast<size_t>(count_) >= capacity_) return end_;
  const size_t i = static_cast<size_t>(count_);
  std::copy(zin.begin(), zin.end(), z_.begin() + static_cast<std::ptrdiff_t>(i * inputs_));
  enrollmentShown(plan_, cue, shown_);
  for (size_t f = 0; f < faps_.size(); ++f) labels_[i * faps_.size() + f] = shown_.get(faps_[f]);
  step_[i] = cue.step;
  ++stepCount_[static_cast<size_t>(cue.step)];
  ++count_;
  return end_;
}

}  // namespace eriface
