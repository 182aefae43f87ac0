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

// Once a neutral face is calibrated, most frames do not need the cascade: the registration
// from the last frame's alignment finds the face by itself, and its residual says whether
// it did; the eyes are then searched in the box it implies. The cascade (the tracker's
// search near the face) runs every `detectEvery` frames, and on any frame whose
// registration from the last alignment does not fit as well as the recent ones did.
struct AlignerParams {
  int detectEvery = 4;          // 1: the tracker on every frame
  float followResidual = 1.5f;  // a followed frame's residual may be this times the recent mean ...
  float followSlack = 1.0f;     // ... plus this (grey levels)
};

class FaceAligner {
 public:
  FaceAligner(const LbpCascade& cascade, const CanonicalGeometry& g, int frameWidth, int frameHeight,
              const TrackerParams& p = {}, const AlignerParams& a = {});
  AlignResult align(const GreyView& frame);
  void setReference(const NeutralRecord& neutral) {
    reg_.setReference(neutral);
    havePrev_ = false;
    meanResidual_ = -1;
  }
  bool hasReference() const { return reg_.hasReference(); }
  // Off while a calibration is being taken: the frames are aligned by the eyes alone, as for
  // the first calibration, not registered to the last visitor's neutral face (another face:
  // its fit, free to turn, wanders from frame to frame, and the calibration saw motion).
  void setRegistering(bool on) {
    if (on != registering_) havePrev_ = false;
    registering_ = on;
  }
  FaceTracker& tracker() { return tracker_; }
  // Frames aligned by the registration alone (no cascade, no eye search) so far.
  long followed() const { return followed_; }

 private:
  // The registration from the last alignment alone; false when it does not fit well enough.
  bool follow(const GreyView& frame, AlignResult& r);
  bool registering() const { return registering_ && reg_.hasReference(); }
  // The tracker's box in canonical units of the alignment `t` (its centre and side), so that
  // on a followed frame it moves with the face.
  void remember(const Box& box, const Affine& t);
  Box boxFor(const Affine& t) const;
  void accept(const RegistrationResult& fit, const FaceObservation& o, AlignResult& r);
  void finish(const FaceObservation& o, AlignResult& r);

  AlignerParams ap_;
  CanonicalGeometry g_;
  FaceTracker tracker_;
  NeutralRegistration reg_;
  Affine prev_{};
  bool havePrev_ = false;
  bool registering_ = true;
  float meanResidual_ = -1;  // running mean of the accepted registrations' residuals
  int sinceDetect_ = 0;
  long followed_ = 0;
  float boxU_ = 0, boxV_ = 0, boxSide_ = 0;  // the box's centre and side, canonical units
};

}  // namespace eriface
