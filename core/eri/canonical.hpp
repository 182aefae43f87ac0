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

// A generic face's depth at canonical point (u, v), in canonical pixels toward the camera
// (0 at the ellipsoid's front, between the eyes, under the nose's bridge): an ellipsoid of the built-in head's
// proportions (AvatarParams: 7.5 x 11.4 x 9.4 cm half-axes, pupils 6.3 cm apart), the eye
// sockets 0.6 cm deep and a nose that stands 0.8 cm out at the bridge and 2.2 cm at the
// tip, all 1.5 times as deep (what moves as the synthetic people's heads do). It is what
// the map's depth column multiplies: a person's own depth differs by millimetres, which a
// few degrees of turn make a tenth of a pixel.
float canonicalDepth(const CanonicalGeometry& g, float u, float v);
// The depth of every sample point of a grid whose pixel (i, j) samples the canonical point
// (u0 + step (i + 0.5), v0 + step (j + 0.5)), in Q4 (1/16 canonical pixel). The canonical
// face's own grid is (0, 0, 1, width, height). Start-up only (allocates).
std::vector<int16_t> depthGridQ4(const CanonicalGeometry& g, float u0, float v0, float step, int width, int height);
inline std::vector<int16_t> depthGridQ4(const CanonicalGeometry& g) {
  return depthGridQ4(g, 0, 0, 1, g.width, g.height);
}

// Fixed-point bilinear warp: coordinates in Q16, weights in Q8; outside the frame the
// edge pixels repeat. `out` holds width*height bytes.
// `rows` (default all): only the first rows of the canonical face (what a caller that reads
// no further needs).
// `depthQ4`: the grid's depth (depthGridQ4), which a map with a depth column needs (a
// std::invalid_argument without it: a warp that dropped the column would be silently off).
void warpToCanonical(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<uint8_t> out,
                     int rows = -1, std::span<const int16_t> depthQ4 = {});
// The float twin (the reference the fixed-point kernel is tested against).
void warpToCanonicalFloat(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<float> out,
                          std::span<const int16_t> depthQ4 = {});

}  // namespace eriface
