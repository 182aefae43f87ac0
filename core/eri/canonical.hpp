// The canonical face frame: a fixed-size grey image with an elliptical mask, and the
// similarity warp from a camera frame by the eye centres (fixed point, no allocation).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace eriface {

// 64 x 80 pixels with the eyes 24 px apart. At 320x240 a face is 70-130 px wide, so the
// warp shrinks by 1.5-3x: enough resolution for brows, lids and lip corners (2-3 px per
// FAPU-scale feature), while the ERI stays ~3,300 masked pixels and the projection a few
// hundred thousand multiply-adds per frame.
struct CanonicalGeometry {
  int width = 64, height = 80;
  float eyeLeftX = 44, eyeRightX = 20, eyeY = 30;  // the face's left eye is on the image's right
  float maskCx = 32, maskCy = 43, maskRx = 26, maskRy = 37;
  int eyeDistance() const { return static_cast<int>(eyeLeftX - eyeRightX); }
};

// Eye centres in a camera frame, pixels.
struct EyePair {
  float leftX = 0, leftY = 0, rightX = 0, rightY = 0;
};

// A borrowed 8-bit grey image.
struct GreyView {
  const uint8_t* data = nullptr;
  int width = 0, height = 0, stride = 0;
};

// Indices (row-major) of the canonical pixels inside the elliptical mask.
std::vector<uint16_t> makeMask(const CanonicalGeometry& g);

// The affine map canonical (u, v) -> camera (x, y) of the similarity that puts the
// canonical eye centres on `eyes`: x = a*u - b*v + tx, y = b*u + a*v + ty.
struct Similarity {
  float a = 1, b = 0, tx = 0, ty = 0;
};
Similarity similarityFor(const CanonicalGeometry& g, const EyePair& eyes);

// The general map canonical (u, v) -> camera (x, y): x = xu*u + xv*v + tx,
// y = yu*u + yv*v + ty. Registration refines the eyes' similarity to an affine map, which
// also follows the foreshortening of a turned or tilted head.
struct Affine {
  float xu = 1, xv = 0, tx = 0, yu = 0, yv = 1, ty = 0;
  Affine() = default;
  Affine(float xu_, float xv_, float tx_, float yu_, float yv_, float ty_)
      : xu(xu_), xv(xv_), tx(tx_), yu(yu_), yv(yv_), ty(ty_) {}
  Affine(const Similarity& s) : xu(s.a), xv(-s.b), tx(s.tx), yu(s.b), yv(s.a), ty(s.ty) {}  // NOLINT: implicit on purpose
};

// Fixed-point bilinear warp: coordinates in Q16, weights in Q8; outside the frame the
// edge pixels repeat. `out` holds width*height bytes.
void warpToCanonical(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<uint8_t> out);
// The float twin (the reference the fixed-point kernel is tested against).
void warpToCanonicalFloat(const GreyView& src, const Affine& s, const CanonicalGeometry& g,
                          std::span<float> out);

}  // namespace eriface
