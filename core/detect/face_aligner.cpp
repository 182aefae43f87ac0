#include "detect/face_aligner.hpp"

#include <algorithm>
#include <cmath>

namespace eriface {

FaceAligner::FaceAligner(const LbpCascade& cascade, const CanonicalGeometry& g, int frameWidth, int frameHeight,
                         const TrackerParams& p, const AlignerParams& a)
    : ap_(a), g_(g), tracker_(cascade, frameWidth, frameHeight, p), reg_(g) {}

namespace {

// The sine of 40 degrees: a depth column past it is a fit that ran away (the tracker loses
// a face turned that far before).
constexpr float kMaxTurn = 0.64f;

// The canonical point that `t` maps to (x, y).
bool unmap(const Affine& t, float x, float y, float& u, float& v) {
  const float det = t.xu * t.yv - t.xv * t.yu;
  if (std::abs(det) < 1e-9f) return false;
  x -= t.tx;
  y -= t.ty;
  u = (t.yv * x - t.xv * y) / det;
  v = (-t.yu * x + t.xu * y) / det;
  return true;
}

}  // namespace

void FaceAligner::remember(const Box& box, const Affine& t) {
  if (!unmap(t, static_cast<float>(box.x) + 0.5f * static_cast<float>(box.width),
             static_cast<float>(box.y) + 0.5f * static_cast<float>(box.height), boxU_, boxV_))
    havePrev_ = false;  // a degenerate map: the next frame runs the tracker
  boxSide_ = static_cast<float>(box.width) / scaleOf(t);
}

Box FaceAligner::boxFor(const Affine& t) const {
  const float cx = t.xu * boxU_ + t.xv * boxV_ + t.tx, cy = t.yu * boxU_ + t.yv * boxV_ + t.ty;
  const float side = boxSide_ * scaleOf(t);
  const int w = static_cast<int>(std::lround(side));
  return {static_cast<int>(std::lround(cx - 0.5f * side)), static_cast<int>(std::lround(cy - 0.5f * side)), w, w};
}

bool FaceAligner::follow(const GreyView& frame, AlignResult& r) {
  if (!registering() || !havePrev_ || meanResidual_ < 0 || sinceDetect_ + 1 >= ap_.detectEvery) return false;
  const RegistrationResult fromPrev = reg_.refine(frame, prev_);
  const float s0 = scaleOf(prev_), s1 = scaleOf(fromPrev.transform);
  if (fromPrev.residual > ap_.followResidual * meanResidual_ + ap_.followSlack || std::abs(s1 / s0 - 1.f) > 0.1f ||
      std::abs(yawOf(fromPrev.transform)) > kMaxTurn)
    return false;
  // The face is where the registration found it: the eyes are searched in the box it
  // implies, and the registration from their similarity competes as on a tracker frame.
  const FaceObservation& o = tracker_.updateAt(frame, boxFor(fromPrev.transform));
  r.face = &o;
  if (!o.fresh) return false;  // at the edge, too dark: the tracker's own search says so
  RegistrationResult best = fromPrev;
  if (o.eyesMeasured) {
    const RegistrationResult fromEyes = reg_.refine(frame, similarityFor(g_, o.eyes));
    if (fromEyes.residual < best.residual && std::abs(scaleOf(fromEyes.transform) / s0 - 1.f) < 0.1f &&
        std::abs(yawOf(fromEyes.transform)) <= kMaxTurn)
      best = fromEyes;
  }
  ++sinceDetect_;
  ++followed_;
  accept(best, o, r);
  return true;
}

void FaceAligner::accept(const RegistrationResult& fit, const FaceObservation& o, AlignResult& r) {
  r.transform = fit.transform;
  r.registered = true;
  r.residual = fit.residual;
  meanResidual_ = meanResidual_ < 0 ? fit.residual : meanResidual_ + 0.1f * (fit.residual - meanResidual_);
  finish(o, r);
}

void FaceAligner::finish(const FaceObservation& o, AlignResult& r) {
  prev_ = r.transform;
  havePrev_ = r.registered;
  // The eyes reported: the locator's where it measured them (registration to the neutral
  // face is a 2D fit of a 3D face: a turned head biases it by a pixel or two), else those
  // the registration implies (blinks, occlusion).
  r.eyes = o.eyesMeasured || !r.registered ? o.eyes : eyesOf(r.transform, g_);
  if (r.registered) remember(o.box, r.transform);
  r.roll = rollOf(r.transform);
  r.ok = true;
}

AlignResult FaceAligner::align(const GreyView& frame) {
  AlignResult r;
  if (follow(frame, r)) return r;
  sinceDetect_ = 0;
  const FaceObservation& o = tracker_.update(frame);
  r.face = &o;
  if (!o.fresh) {
    havePrev_ = false;
    return r;
  }
  const Similarity fromEyes = similarityFor(g_, o.eyes);
  r.transform = fromEyes;
  if (registering()) {
    // Two starts: the eyes' similarity and the last frame's registration (which carries
    // the alignment through blinks, when the eye locator has nothing to find); the fit
    // with the lower residual wins.
    RegistrationResult best = reg_.refine(frame, r.transform);
    if (havePrev_) {
      const RegistrationResult fromPrev = reg_.refine(frame, prev_);
      if (fromPrev.residual < best.residual) best = fromPrev;
    }
    // A fit that ran away (scale far from the eyes' estimate, a turn past 40 degrees) is
    // not trusted.
    const float s0 = std::hypot(fromEyes.a, fromEyes.b), s1 = scaleOf(best.transform);
    if (std::abs(s1 / s0 - 1.f) < 0.2f && std::abs(yawOf(best.transform)) <= kMaxTurn) {
      accept(best, o, r);
      return r;
    }
  }
  finish(o, r);
  return r;
}

}  // namespace eriface
