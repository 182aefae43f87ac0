#include "pipeline/prompt.hpp"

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

const char* VisitorPrompt::text() const {
  switch (caption_) {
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
