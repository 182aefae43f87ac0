#include "pipeline/prompt.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace eriface {

bool VisitorPrompt::update(CalibrationState s, CalibrationReject r, bool cameraLost, int64_t now) {
  if (s == CalibrationState::Calibrated && lastState_ == CalibrationState::Collecting) calibratedAt_ = now;
  if (r != CalibrationReject::None && r != lastReject_) rejectedAt_ = now;
  lastState_ = s;
  lastReject_ = r;
  Caption want = Caption::None;
  if (cameraLost)
    want = Caption::NoCamera;
  else if (s == CalibrationState::Collecting)
    want = Caption::KeepStill;
  else if (r != CalibrationReject::None && now - rejectedAt_ < kRejectedForNs)
    want = Caption::Rejected;
  else if (s == CalibrationState::Uncalibrated)
    want = Caption::Press;
  else if (calibratedAt_ && now - calibratedAt_ < kCalibratedForNs)
    want = Caption::Calibrated;
  const bool changed = invalid_ || want != caption_ || (want == Caption::Rejected && r != shownReject_);
  caption_ = want;
  shownReject_ = r;
  invalid_ = false;
  return changed;
}

bool VisitorPrompt::update(CalibrationState s, CalibrationReject r, bool cameraLost, int64_t now,
                           const EnrollmentPlan* plan, int step, float leftS, EnrollmentEnd end) {
  if (end != EnrollmentEnd::Running) enrollEnd_ = end, enrollEndedAt_ = now;
  if (!cameraLost && plan && step >= 0 && step < static_cast<int>(plan->steps.size())) {
    char next[sizeof enrollText_];
    std::snprintf(next, sizeof next, "%s  %d", plan->steps[static_cast<size_t>(step)].prompt.c_str(),
                  static_cast<int>(std::ceil(leftS)));
    const bool changed = invalid_ || caption_ != Caption::Enrolling || std::strcmp(next, enrollText_) != 0;
    std::memcpy(enrollText_, next, sizeof next);
    caption_ = Caption::Enrolling;
    invalid_ = false;
    lastState_ = s;
    return changed;
  }
  if (!cameraLost && enrollEndedAt_ && now - enrollEndedAt_ < kRejectedForNs && s != CalibrationState::Collecting) {
    const Caption want = enrollEnd_ == EnrollmentEnd::Done ? Caption::Enrolled : Caption::EnrollFailed;
    const bool changed = invalid_ || caption_ != want;
    caption_ = want;
    invalid_ = false;
    lastState_ = s;
    return changed;
  }
  return update(s, r, cameraLost, now);
}

const char* VisitorPrompt::text() const {
  switch (caption_) {
    case Caption::Enrolling:
      return enrollText_;
    case Caption::Enrolled:
      return "thank you: the avatar now follows your face";
    case Caption::EnrollFailed:
      switch (enrollEnd_) {
        case EnrollmentEnd::NoFace:
          return "enrollment stopped: no face in view";
        case EnrollmentEnd::NotFollowing:
          return "enrollment stopped: copy the avatar's expressions";
        case EnrollmentEnd::NoNeutral:
          return "enrollment stopped: look at the camera and keep still first";
        default:
          return "enrollment stopped";
      }
    case Caption::None:
      return "";
    case Caption::Calibrated:
      return "calibrated";
    case Caption::NoCamera:
      return "camera unavailable";
    case Caption::KeepStill:
      return calibrationPrompt(CalibrationState::Collecting, CalibrationReject::None);
    case Caption::Press:
      return calibrationPrompt(CalibrationState::Uncalibrated, CalibrationReject::None);
    case Caption::Rejected:
      return calibrationPrompt(lastState_, shownReject_);
  }
  return "";
}

}  // namespace eriface
