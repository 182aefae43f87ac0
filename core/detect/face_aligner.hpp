// The camera-side alignment the ERI engine needs, from pixels alone: the face tracker's
// box and eye centres give a first similarity into the canonical frame; once a neutral
// face is calibrated, registration to it refines that similarity to a fraction of a pixel.
// It replaces the meta.json oracle of the synthetic data (which stays for training).
#pragma once

#include "detect/face_tracker.hpp"
#include "detect/registration.hpp"

namespace eriface {

struct AlignResult {
  const FaceObservation* face = nullptr;
  bool ok = false;          // a fresh, usable alignment for this frame
  bool registered = false;  // refined against the neutral reference
  Affine transform;         // canonical -> frame
  EyePair eyes;             // eye centres: measured, or implied by the registration
  float roll = 0;           // image-plane head rotation, radians
  float residual = 0;       // registration residual (grey levels), 0 if not registered
};

class FaceAligner {
 public:
  FaceAligner(const LbpCascade& cascade, const CanonicalGeometry& g, int frameWidth, int frameHeight,
              const TrackerParams& p = {});
  AlignResult align(const GreyView& frame);
  void setReference(const NeutralRecord& neutral) {
    reg_.setReference(neutral);
    havePrev_ = false;
  }
  bool hasReference() const { return reg_.hasReference(); }
  FaceTracker& tracker() { return tracker_; }

 private:
  CanonicalGeometry g_;
  FaceTracker tracker_;
  NeutralRegistration reg_;
  Affine prev_{};
  bool havePrev_ = false;
};

}  // namespace eriface
