#include "detect/face_aligner.hpp"

#include <cmath>

namespace eriface {

FaceAligner::FaceAligner(const LbpCascade& cascade, const CanonicalGeometry& g, int frameWidth, int frameHeight,
                         const TrackerParams& p)
    : g_(g), tracker_(cascade, frameWidth, frameHeight, p), reg_(g) {}

AlignResult FaceAligner::align(const GreyView& frame) {
  AlignResult r;
  const FaceObservation& o = tracker_.update(frame);
  r.face = &o;
  if (!o.fresh) {
    havePrev_ = false;
    return r;
  }
  const Similarity fromEyes = similarityFor(g_, o.eyes);
  r.transform = fromEyes;
  if (reg_.hasReference()) {
    // Two starts: the eyes' similarity and the last frame's registration (which carries
    // the alignment through blinks, when the eye locator has nothing to find); the fit
    // with the lower residual wins.
    RegistrationResult best = reg_.refine(frame, r.transform);
    if (havePrev_) {
      const RegistrationResult fromPrev = reg_.refine(frame, prev_);
      if (fromPrev.residual < best.residual) best = fromPrev;
    }
    // A fit that ran away (scale far from the eyes' estimate) is not trusted.
    const float s0 = std::hypot(fromEyes.a, fromEyes.b), s1 = scaleOf(best.transform);
    if (std::abs(s1 / s0 - 1.f) < 0.2f) {
      r.transform = best.transform;
      r.registered = true;
      r.residual = best.residual;
    }
  }
  prev_ = r.transform;
  havePrev_ = r.registered;
  // The eyes reported: the locator's where it measured them (registration to the neutral
  // face is a 2D fit of a 3D face: a turned head biases it by a pixel or two), else those
  // the registration implies (blinks, occlusion).
  r.eyes = o.eyesMeasured || !r.registered ? o.eyes : eyesOf(r.transform, g_);
  r.roll = rollOf(r.transform);
  r.ok = true;
  return r;
}

}  // namespace eriface
