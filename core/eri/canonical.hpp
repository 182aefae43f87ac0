// The canonical face frame: a fixed-size grey image with an elliptical mask, and the
// similarity warp from a camera frame by the eye centres (fixed point, no allocation).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "util/geometry.hpp"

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

// Indices (row-major) of the canonical pixels inside the elliptical mask.
std::vector<uint16_t> makeMask(const CanonicalGeometry& g);

// The similarity that puts the canonical eye centres on `eyes`.
Similarity similarityFor(const CanonicalGeometry& g, const EyePair& eyes);

// Fixed-point bilinear warp: coordinates in Q16, weights in Q8; outside the frame the
// edge pixels repeat. `out` holds width*height bytes.
// `rows` (default all): only the first rows of the canonical face (what a caller that reads
// no further needs).
void warpToCanonical(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<uint8_t> out,
                     int rows = -1);
// The float twin (the reference the fixed-point kernel is tested against).
void warpToCanonicalFloat(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<float> out);

}  // namespace eriface
