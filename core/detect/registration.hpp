// Sub-pixel registration of the face to the person's neutral face: inverse-compositional
// Lucas-Kanade (Baker & Matthews 2004) over a similarity (scale, rotation, translation)
// and a yaw (Affine's depth column: a generic face's depth times a sideways shift),
// weighted to the rigid parts of the face (forehead, nose, the skin under the eyes) and
// made robust with Huber weights, so that an expression does not drag the alignment.
// The reference's gradients are computed once per calibration; each frame then costs a
// few warps of the 64x80 canonical face. Float arithmetic (alignment is not the fixed-point
// ERI/PCA/SVR path); no allocation after construction.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "eri/canonical.hpp"
#include "eri/eri.hpp"

namespace eriface {

struct RegistrationResult {
  Affine transform;
  float residual = 0;  // mean |frame - reference| over the rigid pixels, grey levels
  int iterations = 0;
  bool converged = false;
};

class NeutralRegistration {
 public:
  explicit NeutralRegistration(const CanonicalGeometry& g);
  // Takes the reference (the calibration's mean neutral face).
  void setReference(const NeutralRecord& neutral);
  bool hasReference() const { return haveRef_; }
  // Refines `start` (canonical -> frame) against the reference.
  RegistrationResult refine(const GreyView& frame, const Affine& start, int maxIterations = 10);
  // The rigid-region weights (0..1) per canonical pixel (for tests and the overlay).
  std::span<const float> rigidWeights() const { return rigid_; }

 private:
  CanonicalGeometry g_;
  bool haveRef_ = false;
  std::vector<float> ref_;        // reference grey, box-averaged
  std::vector<float> rigid_;      // prior weights
  std::vector<int> pix_;          // pixels with rigid weight > 0
  std::vector<float> sd_;         // steepest-descent images, 5 per pixel in pix_
  std::vector<int16_t> depthQ4_;  // the canonical face's depth (depthGridQ4)
  std::vector<uint8_t> warped_;
  std::vector<uint16_t> smooth_;
  int rows_ = 0;  // canonical rows each iteration warps
};

// Eye centres in the frame that a map puts the canonical eyes at.
EyePair eyesOf(const Affine& s, const CanonicalGeometry& g);
// Image-plane rotation of the map's closest similarity, radians (positive: clockwise on
// screen, as image y points down).
float rollOf(const Affine& s);
// Its scale (camera pixels per canonical pixel).
float scaleOf(const Affine& s);
// Its depth column along the face's own horizontal axis over its scale (positive: the
// canonical face's depth moves toward its left eye, +u): the sine of the head's turn since
// the neutral face (the registration fits no other column).
float yawOf(const Affine& s);
// The head's yaw as FAP 49 (1e-5 rad) from the map's depth column: the registration takes
// the turn out of the ERI, so this is where the avatar's turn comes from.
float headYawFap(const Affine& s);

}  // namespace eriface
