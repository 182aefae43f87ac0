// Dense optical flow from the neutral face to a frame, by polynomial expansion
// (Farnebäck, "Two-frame motion estimation based on polynomial expansion", 2003): each
// pixel's neighbourhood is fitted with a quadratic under a Gaussian applicability; a
// displacement d turns the quadratic (A, b) of the reference into (A, b - 2 A d), so d
// comes from the change in b, averaged over a window, coarse to fine.
//
// Why by hand: OpenCV's calcOpticalFlowFarneback allocates its pyramids and scratch on
// every call, and the per-frame path must not allocate. Here every buffer is sized at
// construction, the reference's expansion is computed once (at calibration), and
// compute() allocates nothing. Float inside: the quadratic fits and the 2x2 solves need
// the dynamic range, and the output is a handful of pixels' displacements, quantised by
// whoever consumes it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "eri/canonical.hpp"

namespace eriface {

struct FlowParams {
  int levels = 2;          // pyramid levels, each half the size of the one before
  int window = 9;          // side of the box the displacement equations are averaged over
  int iterations = 3;      // updates per level
  int polyRadius = 2;      // the quadratic is fitted over (2r+1)^2 pixels
  float polySigma = 1.1f;  // Gaussian applicability of the fit
  float regulariser = 0;   // added to the 2x2 system's diagonal (grey^2 / pixel^2 units)
};

// Where the flow is measured: a patch (by default over the mouth at twice the canonical resolution
// (the lip corners move 1-3 canonical pixels; at 0.5 canonical px per patch pixel the
// flow resolves them, at the canonical scale it does not: docs/architecture.md has the
// figures), warped straight from the camera frame; a model may measure several.
// Patch pixel centre (p + 0.5, q + 0.5) is canonical point (u0 + step (p + 0.5), v0 + ...).
// The features are the flow inside [rowBegin, rowEnd) x [colBegin, colEnd), averaged over
// pool x pool cells, x components then y components, in Q9 patch pixels clamped at
// +-kFlowClamp (|centred| < 2^14: the precondition of the projection's dot product).
struct FlowPatch {
  float u0 = 14, v0 = 40, step = 0.5f;
  int width = 72, height = 52;
  int rowBegin = 8, rowEnd = 40, colBegin = 8, colEnd = 64, pool = 2;
  FlowParams params;
  int cellsX() const { return (colEnd - colBegin) / pool; }
  int cellsY() const { return (rowEnd - rowBegin) / pool; }
  int dims() const { return 2 * cellsX() * cellsY(); }
  // The map patch -> camera, given the canonical frame's map to the camera.
  Affine toCamera(const Affine& canonical) const;
  // Empty when the patch is consistent, else what is wrong.
  std::string check() const;
};
// The patches a model measures, in order; their features follow one another in the input.
using FlowPatches = std::vector<FlowPatch>;
// The default mouth patch (the struct's defaults) and the upper face's: brows and eyelids at
// the canonical resolution (rows 10-37, columns 6-57; a brow raise moves the brow 2-4
// canonical pixels, a closing lid 3-5, so the canonical scale resolves them at a quarter of
// the mouth patch's pixels), features from rows 14-33 (brows to the lower lids).
FlowPatch mouthFlowPatch();
FlowPatch upperFaceFlowPatch();
// Sum of the patches' dims().
int flowDims(std::span<const FlowPatch> patches);
// Total pixels of the patches (the neutral record keeps them one after another).
int flowPixels(std::span<const FlowPatch> patches);

constexpr int kFlowOne = 512;        // Q9: 512 = one patch pixel
constexpr float kFlowClamp = 12.0f;  // patch pixels

// The pooled features of a flow field (FlowPatch::dims() entries), Q9; and the float twin.
void flowFeatures(const FlowPatch& p, std::span<const float> flowXY, std::span<int16_t> out);
void flowFeaturesFloat(const FlowPatch& p, std::span<const float> flowXY, std::span<float> out);

class DenseFlow {
 public:
  DenseFlow(int width, int height, const FlowParams& p = {});
  explicit DenseFlow(const FlowPatch& patch) : DenseFlow(patch.width, patch.height, patch.params) {}
  int width() const { return w_[0]; }
  int height() const { return h_[0]; }
  // The image every later frame is compared against (width*height bytes).
  void setReference(std::span<const uint8_t> img);
  // flowXY (2*width*height floats, x then y per pixel): the reference pixel (x, y) is at
  // (x + dx, y + dy) in `img`. No allocation.
  void compute(std::span<const uint8_t> img, std::span<float> flowXY);

 private:
  struct Level {
    int w = 0, h = 0;
    std::vector<float> img;   // this level's image
    std::vector<float> ref;   // reference expansion: 5 planes b1, b2, a11, a22, a12
    std::vector<float> cur;   // frame expansion: the same five, interleaved per pixel (padded to 8)
    std::vector<float> flow;  // 2 planes dx, dy
  };
  void pyramid(std::span<const uint8_t> img);
  // interleaved: the five coefficients of a pixel next to each other (the frame's, which
  // update() samples at displaced points); else five planes (the reference's).
  void expand(const Level& lv, std::vector<float>& out, bool interleaved);
  void update(Level& lv);

  FlowParams p_;
  std::vector<Level> levels_;
  int w_[8] = {}, h_[8] = {};
  std::vector<float> k0_, k1_, k2_;  // applicability g, x*g, x^2*g
  double gi_[6][6] = {};             // inverse Gram matrix of [1, x, y, x^2, y^2, xy]
  // scratch, sized for level 0
  std::vector<float> rows_;     // 3 horizontally filtered planes
  std::vector<float> mats_;     // 5 planes: G11, G12, G22, h1, h2
  std::vector<float> tmp_;      // one plane (box filter)
  std::vector<double> colSum_;  // one row of column sums (box filter)
};

}  // namespace eriface
