// The calibration state machine: a trigger (button, SIGUSR1, `eriface calibrate`) starts a
// collection of neutral frames while the face is tracked and still; it completes with the
// averaged neutral face or is rejected with a reason. Pure logic in fixed memory; the
// program persists the record and shows the state to the visitor.
#pragma once

#include <cstdint>
#include <span>

#include "detect/face_tracker.hpp"
#include "eri/eri.hpp"

namespace eriface {

enum class CalibrationState : uint8_t { Uncalibrated, Collecting, Calibrated };
enum class CalibrationReject : uint8_t { None, NoFace, Moving, TooDark };
const char* calibrationStateName(CalibrationState s);
const char* calibrationRejectName(CalibrationReject r);
// What the visitor is told.
const char* calibrationPrompt(CalibrationState s, CalibrationReject lastReject);

struct CalibrationParams {
  int frames = 24;          // neutral frames averaged (one second at 24 fps)
  int timeoutFrames = 120;  // give up after this many frames without completing
  float maxMotion = 0.04f;  // eye-midpoint motion per frame, in eye distances, still counts as still
  float minLevel = 40;      // face mean grey level below this is too dark
};

class Calibrator {
 public:
  enum class Event : uint8_t { None, Started, Accepted, Rejected };

  // `patchPixels` > 0: the model measures flow, and the record keeps the neutral flow
  // patches (FrameInput::patch(), one after another) as well.
  Calibrator(const CanonicalGeometry& g, std::span<const uint16_t> mask, const CalibrationParams& p = {},
             int patchPixels = 0);
  // A trigger: (re)starts a collection.
  Event start();
  // One frame while collecting: the tracker's view of it and the aligned canonical face.
  Event feed(const FaceObservation& face, const EyePair& eyes, std::span<const uint8_t> canonical,
             std::span<const uint8_t> patch = {});
  CalibrationState state() const { return state_; }
  CalibrationReject lastReject() const { return reject_; }
  int collected() const { return acc_.count(); }
  // The last accepted record (valid while state() == Calibrated). Buffers are sized at
  // construction: accepting a calibration allocates nothing.
  const NeutralRecord& record() const { return record_; }
  // A record loaded from the state directory at start-up. Throws CalibrationError when it
  // lacks the mouth patch this calibrator keeps.
  void adopt(const NeutralRecord& r);

 private:
  CalibrationParams p_;
  std::span<const uint16_t> mask_;
  NeutralAccumulator acc_;
  NeutralRecord record_;
  CalibrationState state_ = CalibrationState::Uncalibrated;
  bool haveRecord_ = false;
  CalibrationReject reject_ = CalibrationReject::None;
  int seen_ = 0, noFace_ = 0, moving_ = 0, dark_ = 0;
  bool haveLast_ = false;
  float lastX_ = 0, lastY_ = 0;
};

}  // namespace eriface
