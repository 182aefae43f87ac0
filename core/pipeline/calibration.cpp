#include "pipeline/calibration.hpp"

#include <algorithm>
#include <cmath>

namespace eriface {

const char* calibrationStateName(CalibrationState s) {
  switch (s) {
    case CalibrationState::Uncalibrated:
      return "uncalibrated";
    case CalibrationState::Collecting:
      return "collecting";
    case CalibrationState::Calibrated:
      return "calibrated";
  }
  return "?";
}

const char* calibrationRejectName(CalibrationReject r) {
  switch (r) {
    case CalibrationReject::None:
      return "none";
    case CalibrationReject::NoFace:
      return "no face";
    case CalibrationReject::Moving:
      return "moving";
    case CalibrationReject::TooDark:
      return "too dark";
  }
  return "?";
}

const char* calibrationPrompt(CalibrationState s, CalibrationReject r) {
  if (s == CalibrationState::Collecting) return "look at the camera and keep still";
  if (r == CalibrationReject::NoFace) return "no face seen: stand in front of the camera and press the button";
  if (r == CalibrationReject::Moving) return "keep still while calibrating: press the button again";
  if (r == CalibrationReject::TooDark) return "too dark to calibrate: more light, then press the button";
  if (s == CalibrationState::Calibrated) return "calibrated";
  return "press the button with a neutral face to calibrate";
}

Calibrator::Calibrator(const CanonicalGeometry& g, std::span<const uint16_t> mask, const CalibrationParams& p,
                       int patchPixels)
    : p_(p), mask_(mask), acc_(g, patchPixels) {
  const size_t n = static_cast<size_t>(g.width * g.height);
  record_.geometry = g;
  record_.meanQ8.assign(n, 0);
  record_.flowReference.assign(static_cast<size_t>(std::max(patchPixels, 0)), 0);
  record_.recipQ20.assign(n, 0);
}

Calibrator::Event Calibrator::start() {
  acc_.reset();
  seen_ = noFace_ = moving_ = dark_ = 0;
  haveLast_ = false;
  reject_ = CalibrationReject::None;
  state_ = CalibrationState::Collecting;
  return Event::Started;
}

void Calibrator::adopt(const NeutralRecord& r) {
  if (r.flowReference.size() != record_.flowReference.size())
    throw CalibrationError(r.flowReference.empty()
                               ? "the calibration has no neutral flow patches, which this model's flow needs"
                               : "the calibration's flow patches are not the size this model uses");
  std::copy(r.flowReference.begin(), r.flowReference.end(), record_.flowReference.begin());
  record_.geometry = r.geometry;
  record_.frames = r.frames;
  std::copy(r.meanQ8.begin(), r.meanQ8.end(), record_.meanQ8.begin());
  finalizeNeutral(record_, mask_);
  haveRecord_ = true;
  state_ = CalibrationState::Calibrated;
}

Calibrator::Event Calibrator::feed(const FaceObservation& face, const EyePair& eyes, std::span<const uint8_t> canonical,
                                   std::span<const uint8_t> patch) {
  if (state_ != CalibrationState::Collecting) return Event::None;
  ++seen_;
  bool ok = true;
  if (!face.fresh) {
    ++noFace_;
    ok = false;
    if (face.problem == FaceProblem::TooDark) ++dark_;
  } else if (face.faceLevel < p_.minLevel) {
    ++dark_;
    ok = false;
  } else {
    const float mx = 0.5f * (eyes.leftX + eyes.rightX), my = 0.5f * (eyes.leftY + eyes.rightY);
    const float ed = std::max(1.f, std::hypot(eyes.leftX - eyes.rightX, eyes.leftY - eyes.rightY));
    if (haveLast_ && std::hypot(mx - lastX_, my - lastY_) / ed > p_.maxMotion) {
      ++moving_;
      acc_.reset();  // the frames so far are not of one still face
      ok = false;
    }
    lastX_ = mx;
    lastY_ = my;
    haveLast_ = true;
  }
  if (ok) acc_.add(canonical, patch);
  if (acc_.count() >= p_.frames) {
    acc_.finishInto(p_.frames, mask_, record_);
    haveRecord_ = true;
    state_ = CalibrationState::Calibrated;
    reject_ = CalibrationReject::None;
    return Event::Accepted;
  }
  if (seen_ >= p_.timeoutFrames) {
    // The reason that cost the most frames.
    reject_ = dark_ >= noFace_ - dark_ && dark_ >= moving_ && dark_ > 0 ? CalibrationReject::TooDark
              : noFace_ >= moving_                                      ? CalibrationReject::NoFace
                                                                        : CalibrationReject::Moving;
    state_ = haveRecord_ ? CalibrationState::Calibrated : CalibrationState::Uncalibrated;
    return Event::Rejected;
  }
  return Event::None;
}

}  // namespace eriface
