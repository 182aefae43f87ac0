// The visitor's prompt: the line under the avatar that says what to do ("press the button
// with a neutral face to calibrate", "look at the camera and keep still", "calibrated", why
// a calibration was refused, "camera unavailable"). A small state machine fed once per shown
// frame; the render thread repaints the caption only when update() says it changed.
#pragma once

#include <cstdint>

#include "pipeline/calibration.hpp"
#include "pipeline/enrollment.hpp"

namespace eriface {

class VisitorPrompt {
 public:
  enum class Caption : uint8_t {
    None,
    Press,
    KeepStill,
    Calibrated,
    NoCamera,
    Rejected,
    Enrolling,
    Enrolled,
    EnrollFailed
  };
  static constexpr int64_t kCalibratedForNs = 3000000000;  // "calibrated" stays 3 s
  static constexpr int64_t kRejectedForNs = 4000000000;    // why it was refused stays 4 s

  // One shown frame: its calibration state, whether the camera is away, the time (ns).
  // True when the caption (or the refusal it explains) differs from the one last reported,
  // or after invalidate().
  bool update(CalibrationState s, CalibrationReject r, bool cameraLost, int64_t nowNs);
  // The same with the enrollment's part of the frame's message (FapMessage::enrollStep,
  // enrollLeftS, enrollEnd) and its plan: the step's prompt and a countdown while the
  // avatar performs, then how it ended (4 s).
  bool update(CalibrationState s, CalibrationReject r, bool cameraLost, int64_t nowNs, const EnrollmentPlan* plan,
              int enrollStep, float enrollLeftS, EnrollmentEnd enrollEnd);
  Caption caption() const { return caption_; }
  bool visible() const { return caption_ != Caption::None; }
  // The caption's words ("" for none).
  const char* text() const;
  // Something else was painted where the caption goes (the debug overlay): the next
  // update() reports a change, so the caption is painted again.
  void invalidate() { invalid_ = true; }

 private:
  Caption caption_ = Caption::None;
  bool invalid_ = true;
  CalibrationState lastState_ = CalibrationState::Uncalibrated;
  CalibrationReject lastReject_ = CalibrationReject::None, shownReject_ = CalibrationReject::None;
  int64_t calibratedAt_ = 0, rejectedAt_ = 0, enrollEndedAt_ = 0;
  EnrollmentEnd enrollEnd_ = EnrollmentEnd::Running;
  char enrollText_[96] = {};  // the step's prompt and countdown (no allocation per frame)
};

}  // namespace eriface
