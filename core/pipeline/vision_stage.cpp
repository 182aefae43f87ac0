#include "pipeline/vision_stage.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "fap/fap_table.hpp"

namespace eriface {

void idleFaps(double t, FapFrame& f) {
  f = FapFrame{};
  const double period = 3.7, phase = std::fmod(t, period);
  if (phase < 0.22) {
    const float k = static_cast<float>(std::sin(phase / 0.22 * 3.14159265));
    f.set(19, 1000 * k);
    f.set(20, 1000 * k);
  }
  f.set(48, static_cast<float>(2500 * std::sin(t * 0.41)));  // AU (1e-5 rad): ~1.4 degrees
  f.set(49, static_cast<float>(4000 * std::sin(t * 0.23 + 1.0)));
  f.set(50, static_cast<float>(1500 * std::sin(t * 0.31 + 2.0)));
}

VisionStage::VisionStage(const EriModel& model, const LbpCascade& cascade, int frameWidth, int frameHeight,
                         const VisionParams& p)
    : model_(&model),
      aligner_(std::in_place, cascade, model.geometry, frameWidth, frameHeight),
      input_(model),
      calibrator_(model.geometry, model.mask, p.calibration, input_.patchPixels()),
      engine_(std::in_place, model),
      faps_(model.faps()),
      p_(p),
      accuracy_(faps_.size()),
      eri_(input_.inputSize()),
      est_(faps_.size()),
      frameWidth_(frameWidth),
      frameHeight_(frameHeight) {
  layout_ = eriface::personalLayout(model);
  inputOf_.emplace(model, layout_);
  recorder_.emplace(p.enrollment, layout_.inputs(), layout_.featureCount, p.fps, p.enrollmentParams);
  filters_.reserve(faps_.size());
  least_.reserve(faps_.size());
  for (int f : faps_) {
    least_.push_back(fapInfo(f).bidirectional ? -std::numeric_limits<float>::infinity() : 0.0f);
    OneEuroParams fp = p.filter;
    if (f >= 19 && f <= 22) fp.beta = p.eyelidBeta;
    filters_.emplace_back(fp);
  }
}

VisionStage::VisionStage(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<const FlowPatch> flows,
                         const LbpCascade* cascade, int frameWidth, int frameHeight, EriLight light)
    : input_(g, mask, flows, light),
      calibrator_(g, mask, {}, input_.patchPixels()),
      frameWidth_(frameWidth),
      frameHeight_(frameHeight) {
  if (cascade) aligner_.emplace(*cascade, g, frameWidth, frameHeight);
}

void VisionStage::adoptCalibration(const NeutralRecord& r) {
  calibrator_.adopt(r);
  applyNeutral(calibrator_.record());
}

void VisionStage::applyNeutral(const NeutralRecord& r) {
  if (aligner_) aligner_->setReference(r);
  input_.setNeutral(r);
  for (auto& f : filters_) f.reset();
}

void VisionStage::sizeMessage(FapMessage& m) const {
  m.camera.assign(static_cast<size_t>(frameWidth_) * static_cast<size_t>(frameHeight_), 0);
  m.eri.assign(model_ ? model_->mask.size() : 0, 0);
}

bool VisionStage::warp(const GreyView& frame, const Affine* given) {
  if (given) {
    align_ = AlignResult{};
    align_.ok = true;
    align_.transform = *given;
  } else {
    if (!aligner_) throw std::logic_error("VisionStage::warp: a stage without a cascade needs the frame's alignment");
    align_ = aligner_->align(frame);
  }
  if (align_.ok) input_.warp(frame, align_.transform);
  return align_.ok;
}

VisionStage::Event VisionStage::process(const VisionFrame& f, bool overlay, FapMessage& m) {
  if (!engine_) throw std::logic_error("VisionStage::process needs the stage made from a model (it estimates FAPs)");
  aligner_->setRegistering(calibrator_.state() != CalibrationState::Collecting);
  warp(f.image);
  const FaceObservation& face = *align_.face;
  Event event = Event::None;
  if (calibrator_.state() == CalibrationState::Collecting) {
    const auto ev = calibrator_.feed(face, align_.eyes, input_.canonical(), input_.patch());
    if (ev == Calibrator::Event::Accepted) {
      applyNeutral(calibrator_.record());
      event = Event::CalibrationAccepted;
    } else if (ev == Calibrator::Event::Rejected) {
      event = Event::CalibrationRejected;
    }
  }
  m.sequence = f.sequence;
  m.captureNs = f.captureNs;
  m.truthIndex = f.truthIndex;
  m.face = face.state;
  m.problem = face.problem;
  m.calibration = calibrator_.state();
  m.reject = calibrator_.lastReject();
  m.estimated = false;
  m.overlay = overlay;
  m.faceFound = align_.ok;
  m.hasEri = false;
  if (overlay) {
    const GreyView& v = f.image;
    for (int y = 0; y < v.height; ++y)
      std::copy_n(v.data + static_cast<ptrdiff_t>(y) * v.stride, v.width,
                  m.camera.begin() + static_cast<ptrdiff_t>(y) * v.width);
    m.box = face.box;
    m.eyes = align_.eyes;
  }
  const float dt =
      haveLast_ ? static_cast<float>(static_cast<double>(f.timeNs - lastNs_) * 1e-9) : static_cast<float>(1.0 / p_.fps);
  lastNs_ = f.timeNs;
  haveLast_ = true;
  const bool calibrated = calibrator_.state() == CalibrationState::Calibrated && aligner_->hasReference();
  enrollFresh_ = false;
  if (calibrated && align_.ok) {
    estimateInto(f, dt, m);
  } else if (calibrated && haveFresh_ && f.timeNs - lastFreshNs_ < p_.holdNs) {
    m.faps = held_;  // a moment without a face: hold (not fresh: estimated stays false)
  } else {
    idleFaps(static_cast<double>(f.timeNs) * 1e-9, m.faps);
  }
  m.enrollStep = -1;
  m.enrollEnd = EnrollmentEnd::Running;
  if (enrollPhase_ != EnrollPhase::Off) event = enrollFrame(f, event, m);
  return event;
}

void VisionStage::cancelEnrollment() {
  if (enrollPhase_ == EnrollPhase::Off) return;
  recorder_->abort(EnrollmentEnd::Cancelled);
  enrollPhase_ = EnrollPhase::Off;
}

void VisionStage::startEnrollment() {
  personal_.clear();  // the generic model while the visitor is measured
  recorder_->reset();
  calibrator_.start();
  enrollPhase_ = EnrollPhase::Calibrating;
}

VisionStage::Event VisionStage::enrollFrame(const VisionFrame& f, Event calibration, FapMessage& m) {
  if (enrollPhase_ == EnrollPhase::Calibrating) {
    if (calibration == Event::CalibrationAccepted) {
      enrollPhase_ = EnrollPhase::Performing;
      enrollStartNs_ = f.timeNs;
    } else if (calibration == Event::CalibrationRejected || calibrator_.state() != CalibrationState::Collecting) {
      enrollPhase_ = EnrollPhase::Off;  // no neutral face: it ends before it began
      recorder_->abort(EnrollmentEnd::NoNeutral);
      m.enrollEnd = EnrollmentEnd::NoNeutral;
      return Event::EnrollmentEnded;
    }
    return calibration;
  }
  const double t = static_cast<double>(f.timeNs - enrollStartNs_) * 1e-9;
  const EnrollmentEnd end = recorder_->feed(
      t, enrollFresh_, enrollFresh_ ? inputOf_->input(engine_->features(), est_) : std::span<const int32_t>());
  if (end != EnrollmentEnd::Running) {
    enrollPhase_ = EnrollPhase::Off;
    m.enrollEnd = end;
    return calibration == Event::None ? Event::EnrollmentEnded : calibration;
  }
  // The avatar performs the plan; the visitor's own estimate is not shown meanwhile.
  const EnrollmentCue cue = enrollmentCue(p_.enrollment, t);
  m.faps = FapFrame{};
  enrollmentShown(p_.enrollment, cue, m.faps);
  m.enrollStep = cue.step;
  m.enrollLeftS = static_cast<float>(cue.leftS);
  return calibration;
}

void VisionStage::estimateInto(const VisionFrame& f, float dt, FapMessage& m) {
  input_.computeWarped(eri_);
  engine_->estimate(eri_, est_);
  enrollFresh_ = enrollPhase_ == EnrollPhase::Performing && align_.face->state == FaceState::Tracking;
  // While enrolling the recorder reads the generic estimate (enrollFrame); else the
  // personal model in use, if any, corrects it.
  if (!enrollFresh_) {
    if (PersonalApplier* personal = personal_.acquire()) personal->apply(engine_->features(), est_);
    personal_.release();
  }
  if (m.overlay) {
    std::copy_n(eri_.begin(), m.eri.size(), m.eri.begin());  // the ERI part
    m.hasEri = true;
  }
  held_ = FapFrame{};
  // The head's yaw (FAP 49) is the registration's (its depth column: yawOf), which takes
  // the turn out of the ERI that the model's own estimate of it reads; the model's is the
  // fallback when the frame was not registered (the eyes' similarity, or a given map).
  const float yaw = headYawFap(align_.transform);
  for (size_t k = 0; k < faps_.size(); ++k) {
    const float v = faps_[k] == 49 && align_.registered ? yaw : est_[k];
    // The filter follows the estimate itself; the avatar gets it within the FAP's range (a
    // real smile read as the jaw closing, FAP 3 < 0, would push the chin up into the lips).
    held_.set(faps_[k], std::max(least_[k], std::round(filters_[k].filter(v, dt))));
  }
  held_.set(50, std::round(-align_.roll * 1e5f));  // FAP 50 counter-clockwise positive; image y is down
  m.faps = held_;
  m.estimated = true;
  lastFreshNs_ = f.timeNs;
  haveFresh_ = true;
  if (f.truth)
    for (size_t k = 0; k < faps_.size(); ++k) accuracy_[k].add(f.truth->get(faps_[k]), held_.get(faps_[k]));
}

double VisionStage::meanR(int& count) const {
  double sum = 0;
  count = 0;
  for (size_t k = 0; k < accuracy_.size(); ++k)
    if (accuracy_[k].rDefined() && (faps_[k] < 48 || faps_[k] > 50)) sum += accuracy_[k].r(), ++count;
  return count ? sum / count : 0.0;
}

}  // namespace eriface
