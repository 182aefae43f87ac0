// The vision stage: one camera frame in, the FAPs that drive the avatar out. It owns the
// face aligner, the frame input (canonical warp, ERI, mouth flow), the calibrator, the
// engine and the smoothing filters, and the policies between them: the eyelids' faster
// smoothing, head roll (FAP 50) from the alignment, holding the last FAPs for a moment
// without a face, the idle avatar before a calibration, and scoring against a known truth.
//
// `eriface run` calls process() once per frame on its vision thread; training and
// evaluation call warp() / features() through the same object, so the device and the
// offline tools compute their features with the same code. After construction nothing
// here allocates.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "detect/face_aligner.hpp"
#include "eri/engine.hpp"
#include "eri/frame_input.hpp"
#include "fap/fap_frame.hpp"
#include "pipeline/accuracy.hpp"
#include "pipeline/calibration.hpp"
#include "pipeline/enrollment.hpp"
#include "pipeline/one_euro.hpp"
#include "pipeline/personal_slots.hpp"

namespace eriface {

// What vision hands to render for one camera frame.
struct FapMessage {
  FapFrame faps;
  uint64_t sequence = 0;
  int64_t captureNs = 0;
  int truthIndex = -1;
  FaceState face = FaceState::Searching;
  FaceProblem problem = FaceProblem::NoFace;
  bool estimated = false;  // the FAPs are this frame's estimate (else idle or held)
  CalibrationState calibration = CalibrationState::Uncalibrated;
  CalibrationReject reject = CalibrationReject::None;
  // Enrollment: the plan's step the avatar is performing (-1: none) and the seconds left in
  // it; on the frame it ended, how (else Running).
  int enrollStep = -1;
  float enrollLeftS = 0;
  EnrollmentEnd enrollEnd = EnrollmentEnd::Running;
  // For the debug overlay (filled only while it is on; VisionStage::sizeMessage() sizes the
  // buffers at start-up).
  bool overlay = false, faceFound = false, hasEri = false;
  Box box;
  EyePair eyes;
  std::vector<uint8_t> camera;
  std::vector<int16_t> eri;
};

// One frame as the stage sees it.
struct VisionFrame {
  GreyView image;
  uint64_t sequence = 0;
  int64_t captureNs = 0;  // CLOCK_MONOTONIC: passed on for the latency, not used here
  int64_t timeNs = 0;     // the frame's own time: the filters and the hold run on it
  int truthIndex = -1;
  const FapFrame* truth = nullptr;  // the known FAPs (synthetic sources): scored when given
};

struct VisionParams {
  OneEuroParams filter;     // every FAP but the eyelids
  float eyelidBeta = 0.5f;  // eyelids (19-22): a higher beta lets a blink through in a frame or two
  CalibrationParams calibration;
  int64_t holdNs = 500000000;  // after the face is lost, the last FAPs stay this long
  double fps = 24;             // the first frame's time step
  EnrollmentPlan enrollment = makeEnrollmentPlan();
  EnrollmentParams enrollmentParams;
};

// The avatar when nobody is calibrated (or nobody is there): neutral, with a blink every
// few seconds and a slow, small head sway, so the kiosk looks alive. `t` in seconds.
void idleFaps(double t, FapFrame& f);

class VisionStage {
 public:
  enum class Event : uint8_t { None, CalibrationAccepted, CalibrationRejected, EnrollmentEnded };

  // The device's stage: the model's features, engine and FAPs; `cascade` finds the face.
  // The model and the cascade must outlive the stage.
  VisionStage(const EriModel& model, const LbpCascade& cascade, int frameWidth, int frameHeight,
              const VisionParams& p = {});
  // Features only (training, evaluation): no engine. `cascade` may be null when every frame
  // comes with its alignment (the synthetic data's oracle).
  VisionStage(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<const FlowPatch> flows,
              const LbpCascade* cascade, int frameWidth, int frameHeight, EriLight light = EriLight::None);

  // ---- the device: one call per frame (the model's stage only) ----------------------
  // Aligns, calibrates (while collecting), estimates and smooths one frame into `m`;
  // `overlay` also fills the message's debug-overlay part. Allocates nothing.
  Event process(const VisionFrame& f, bool overlay, FapMessage& m);
  // A trigger (button, signal): (re)starts the collection of neutral frames.
  void startCalibration() { calibrator_.start(); }
  // A record loaded at start-up. Throws CalibrationError when it does not fit the model.
  void adoptCalibration(const NeutralRecord& r);
  const Calibrator& calibrator() const { return calibrator_; }

  // ---- enrollment (the model's stage only) --------------------------------------------
  // A trigger: a neutral calibration, then the plan performed by the avatar and copied by
  // the visitor, on the generic model (a personal model in use is put aside). process()
  // returns EnrollmentEnded on the frame it ends; recorder() then holds the frames until
  // the next start.
  enum class EnrollPhase : uint8_t { Off, Calibrating, Performing };
  void startEnrollment();
  // Ends a running enrollment without an event (a new calibration was asked for).
  void cancelEnrollment();
  EnrollPhase enrollPhase() const { return enrollPhase_; }
  const EnrollmentRecorder& recorder() const { return *recorder_; }
  const EnrollmentPlan& enrollmentPlan() const { return p_.enrollment; }
  // The inputs a personal model for this stage's model reads.
  const PersonalModel& personalLayout() const { return layout_; }
  // The model the stage estimates with (the model's stage only).
  const EriModel& engineModel() const { return *model_; }
  // The personal model the estimates go through (publish and clear from any thread).
  PersonalSlots& personal() { return personal_; }
  // Sizes a message's overlay buffers for this stage (before the threads start).
  void sizeMessage(FapMessage& m) const;
  const std::vector<int>& faps() const { return faps_; }
  // Per FAP of faps(): the estimates scored against the frames' truth.
  std::span<const FapAccuracy> accuracy() const { return accuracy_; }
  // Mean Pearson r over the expression FAPs that could be scored (head pose 48-50 is not an
  // expression); `count` gets their number.
  double meanR(int& count) const;

  // ---- features: what the engine sees (train, eval, bench, and process() itself) -----
  // Places the canonical face in the frame (`given`: a known alignment, else the face
  // aligner's) and warps it into canonical() and patch(). False: no usable face.
  bool warp(const GreyView& frame, const Affine* given = nullptr);
  std::span<const uint8_t> canonical() const { return input_.canonical(); }
  std::span<const uint8_t> patch() const { return input_.patch(); }
  int patchPixels() const { return input_.patchPixels(); }
  // The engine's input of the frame warp() left (featureSize() entries: the masked ERI,
  // then the mouth's flow features).
  void features(std::span<int16_t> out) { input_.computeWarped(out); }
  size_t featureSize() const { return input_.inputSize(); }
  // The neutral face the features are measured against and the alignment registers to
  // (kept by reference: it must outlive its use); the filters start again.
  void applyNeutral(const NeutralRecord& r);
  // Forgets the tracked face: the next frame searches the whole picture.
  void restartTracking() {
    if (aligner_) aligner_->tracker().reset();
  }
  const AlignResult& lastAlignment() const { return align_; }

 private:
  void estimateInto(const VisionFrame& f, float dt, FapMessage& m);
  Event enrollFrame(const VisionFrame& f, Event calibration, FapMessage& m);

  const EriModel* model_ = nullptr;
  std::optional<FaceAligner> aligner_;  // none: every frame comes with its alignment
  FrameInput input_;
  Calibrator calibrator_;
  std::optional<EriEngine> engine_;
  std::vector<int> faps_;
  VisionParams p_;
  std::vector<OneEuroFilter> filters_;
  // Per model FAP, the least value the avatar is given: 0 for the unidirectional FAPs
  // (ISO/IEC 14496-2 Annex C: the jaw opens, FAP 3, and the cheeks lift, 41-42, from the
  // neutral face, never past it the other way), else -infinity.
  std::vector<float> least_;
  std::vector<FapAccuracy> accuracy_;
  std::vector<int16_t> eri_;
  std::vector<float> est_;
  AlignResult align_;
  FapFrame held_;
  int frameWidth_ = 0, frameHeight_ = 0;
  PersonalModel layout_;
  std::optional<PersonalApplier> inputOf_;  // z of a frame (the layout has no outputs)
  std::optional<EnrollmentRecorder> recorder_;
  PersonalSlots personal_;
  EnrollPhase enrollPhase_ = EnrollPhase::Off;
  int64_t enrollStartNs_ = 0;
  bool enrollFresh_ = false;  // this frame has a generic estimate of a tracked face
  int64_t lastNs_ = 0, lastFreshNs_ = 0;
  bool haveLast_ = false, haveFresh_ = false;
};

}  // namespace eriface
