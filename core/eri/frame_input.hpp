// One camera frame to the engine's input: the canonical warp and the ERI against the
// neutral face (light-normalised when the model says so), then, for each flow patch the model measures (the mouth, the
// upper face), the patch's warp, its flow from the neutral patch, and the pooled flow features. Every buffer is sized
// at construction; warp() and compute() allocate nothing.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "eri/canonical.hpp"
#include "eri/eri.hpp"
#include "eri/flow.hpp"
#include "eri/model.hpp"

namespace eriface {

class FrameInput {
 public:
  FrameInput(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<const FlowPatch> flows,
             EriLight light = EriLight::None);
  explicit FrameInput(const EriModel& m) : FrameInput(m.geometry, m.mask, m.flows, m.light) {}
  // Entries of the input vector: mask pixels, then the flow features, patch after patch.
  size_t inputSize() const { return mask_.size() + flowDims_; }
  bool hasFlow() const { return flowDims_ > 0; }
  // The patches' pixels, one after another (what the neutral record keeps).
  int patchPixels() const { return static_cast<int>(patchImg_.size()); }

  // Warps a frame into canonical() and, with flow, patch().
  void warp(const GreyView& frame, const Affine& where);
  std::span<const uint8_t> canonical() const { return canon_; }
  // Every patch's pixels, one after another; patch(k) is the k-th.
  std::span<const uint8_t> patch() const { return patchImg_; }
  std::span<const uint8_t> patch(size_t k) const {
    return std::span<const uint8_t>(patchImg_).subspan(patchAt_[k], patchSize(k));
  }

  // The neutral face later frames are measured against (kept by reference). Throws
  // CalibrationError when the flow needs a neutral mouth patch the record does not have.
  void setNeutral(const NeutralRecord& n);
  // ERI and flow features of the images warp() left, into `out` (inputSize() entries).
  void computeWarped(std::span<int16_t> out);
  // warp() then computeWarped().
  void compute(const GreyView& frame, const Affine& where, std::span<int16_t> out) {
    warp(frame, where);
    computeWarped(out);
  }
  // The flow field of patch k in the last computeWarped() (2 * its pixels: x then y), for tests.
  std::span<const float> flowField(size_t k = 0) const {
    return std::span<const float>(flowXY_).subspan(2 * patchAt_[k], 2 * patchSize(k));
  }

 private:
  size_t patchSize(size_t k) const {
    return static_cast<size_t>(patches_[k].width) * static_cast<size_t>(patches_[k].height);
  }
  CanonicalGeometry g_;
  std::span<const uint16_t> mask_;
  FlowPatches patches_;
  std::vector<size_t> patchAt_, featureAt_;  // each patch's first pixel, first feature
  size_t flowDims_ = 0;
  std::vector<uint8_t> canon_, patchImg_;
  std::vector<int16_t> canonDepth_, patchDepth_;  // the grids' depth (Q4), for a map's depth column
  std::vector<uint16_t> smooth_;
  std::vector<float> flowXY_;
  std::vector<DenseFlow> flows_;
  std::optional<EriLightNormaliser> light_;
  const NeutralRecord* neutral_ = nullptr;
};

}  // namespace eriface
