// Enrollment (issue 21): the avatar performs a short sequence of expressions, the visitor
// copies each, and the frames taken once the face has settled are labelled with the FAPs
// the avatar showed. Pure logic: the plan and its timing (what the avatar shows at a time,
// and whether a frame there counts), and the recorder that keeps the accepted frames in
// memory sized once (the vision thread feeds it; it allocates nothing per frame).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "fap/fap_frame.hpp"

namespace eriface {

struct EnrollmentStep {
  std::string name;    // "smile"
  std::string prompt;  // what the visitor reads under the avatar
  FapFrame target;     // the avatar's FAPs at full intensity (empty: neutral)
};

// Every step: the avatar moves into the expression (`rampS`), holds it (`holdS`) and moves
// back (`rampS`). A frame counts from `settleS` after the hold begins to `tailS` before it
// ends: a visitor copies 200-600 ms late and takes about as long again to get there.
struct EnrollmentTiming {
  double rampS = 0.4, holdS = 2.2, settleS = 0.8, tailS = 0.05;
  double stepS() const { return 2 * rampS + holdS; }
};

struct EnrollmentPlan {
  std::vector<EnrollmentStep> steps;
  EnrollmentTiming timing;
  double durationS() const { return static_cast<double>(steps.size()) * timing.stepS(); }
};

// The names of the built-in steps, in the default order: neutral, smile, open mouth,
// brows up, frown, eyes closed, wink left, wink right, corners down, lips pressed.
const std::vector<EnrollmentStep>& enrollmentSteps();
// The plan of the named steps (empty: all) at `holdS` seconds each (0: the default).
// Throws std::invalid_argument naming an unknown step or a hold outside 1-6 s.
EnrollmentPlan makeEnrollmentPlan(const std::vector<std::string>& names = {}, double holdS = 0);

// Where the plan is at `t` seconds from its start.
struct EnrollmentCue {
  int step = 0;         // plan.steps index; plan.steps.size(): finished
  double weight = 0;    // the avatar's intensity of the step's target, 0..1
  bool accept = false;  // a frame now counts (the settled part of the hold)
  double leftS = 0;     // seconds left in this step (the prompt's countdown)
};
EnrollmentCue enrollmentCue(const EnrollmentPlan& plan, double t);
// The FAPs the avatar shows at the cue (every FAP any step moves is set, 0 when still).
void enrollmentShown(const EnrollmentPlan& plan, const EnrollmentCue& cue, FapFrame& out);
// The FAPs some step of the plan moves, ascending.
std::vector<int> enrollmentFaps(const EnrollmentPlan& plan);

struct EnrollmentParams {
  int minFramesPerStep = 10;  // a step with fewer accepted frames is not taken
  int minSteps = 6;           // fewer steps taken (neutral included): the enrollment fails
  float maxMotionFapu = 20;   // mean |change| of the generic expression estimates per frame, still counts as settled
  double maxNoFaceS = 3;      // this long without a face: the visitor left
  double minChangeSd = 4;     // a step counts only if its median input lies this many of the
                              // neutral step's spreads from the neutral's median in some input
};

enum class EnrollmentEnd : uint8_t { Running, Done, NoFace, NotFollowing, NoNeutral, Cancelled };
const char* enrollmentEndName(EnrollmentEnd e);

// The accepted frames: per frame, its step, its integer input (the personal model's z:
// PersonalApplier::input()) and the shown FAPs of the plan's FAPs. Capacity for every
// frame of the plan at `fps`.
class EnrollmentRecorder {
 public:
  EnrollmentRecorder(const EnrollmentPlan& plan, size_t inputs, int featureCount, double fps,
                     const EnrollmentParams& p = {});
  void reset();
  // One frame at `t` seconds from the plan's start; `face`: a fresh estimate of a tracked
  // face this frame; `z` its integer input (the eigen-ERI features, Q12, then the generic
  // estimates of the expression FAPs, Q4: PersonalApplier::input()). Returns the state:
  // Running, or how it ended.
  EnrollmentEnd feed(double t, bool face, std::span<const int32_t> z);
  EnrollmentEnd end() const { return end_; }
  // Ends it from outside (no neutral face to start from, a new calibration).
  void abort(EnrollmentEnd why) { end_ = why; }
  const EnrollmentPlan& plan() const { return plan_; }
  size_t inputs() const { return inputs_; }
  int frames() const { return count_; }
  // Frame i's step, input and labels (enrollmentFaps(plan) order).
  int step(int i) const { return step_[static_cast<size_t>(i)]; }
  std::span<const int32_t> z(int i) const { return {z_.data() + static_cast<size_t>(i) * inputs_, inputs_}; }
  std::span<const float> label(int i) const {
    return {labels_.data() + static_cast<size_t>(i) * faps_.size(), faps_.size()};
  }
  const std::vector<int>& faps() const { return faps_; }
  // Per step: frames taken, and whether it was taken (enough settled frames, changed from neutral).
  int stepFrames(int s) const { return stepCount_[static_cast<size_t>(s)]; }
  bool stepTaken(int s) const { return taken_[static_cast<size_t>(s)] != 0; }
  int stepsTaken() const;

 private:
  void closeStep(int s);
  double stepMedian(size_t input);

  EnrollmentPlan plan_;
  EnrollmentParams p_;
  size_t inputs_;
  int featureCount_;
  std::vector<int> faps_;
  size_t capacity_;
  std::vector<int32_t> z_;
  std::vector<float> labels_;
  std::vector<int> step_;
  std::vector<int> stepCount_;
  std::vector<uint8_t> taken_;
  std::vector<double> neutralMean_, neutralSd_;  // per input, over the first (neutral) step: median, spread
  std::vector<int32_t> scratch_;                 // a step's values of one input
  std::vector<int32_t> last_;                    // the last frame's z
  FapFrame shown_;
  int count_ = 0, current_ = 0, stepBegin_ = 0;
  double lastT_ = 0, noFaceS_ = 0;
  bool haveLast_ = false, haveLastZ_ = false;
  EnrollmentEnd end_ = EnrollmentEnd::Running;
};

}  // namespace eriface
