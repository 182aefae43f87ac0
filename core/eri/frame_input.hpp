// One camera frame to the engine's input: the canonical warp and the ERI against the
// neutral face, then, when the model measures it, the mouth patch's warp, its flow from the
// neutral patch, and the pooled flow features. Every buffer is sized at construction;
// warp() and compute() allocate nothing.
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
  FrameInput(const CanonicalGeometry& g, std::span<const uint16_t> mask, const FlowPatch* flow);
  explicit FrameInput(const EriModel& m) : FrameInput(m.geometry, m.mask, m.hasFlow() ? &m.flow : nullptr) {}
  // Entries of the input vector: mask pixels, then the flow features.
  size_t inputSize() const { return mask_.size() + flowDims_; }
  bool hasFlow() const { return flowDims_ > 0; }
  int patchPixels() const { return hasFlow() ? patch_.width * patch_.height : 0; }

  // Warps a frame into canonical() and, with flow, patch().
  void warp(const GreyView& frame, const Affine& where);
  std::span<const uint8_t> canonical() const { return canon_; }
  std::span<const uint8_t> patch() const { return patchImg_; }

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
  // The flow field of the last computeWarped() (2 * patch pixels: x then y), for tests.
  std::span<const float> flowField() const { return flowXY_; }

 private:
  CanonicalGeometry g_;
  std::span<const uint16_t> mask_;
  FlowPatch patch_;
  size_t flowDims_ = 0;
  std::vector<uint8_t> canon_, patchImg_;
  std::vector<uint16_t> smooth_;
  std::vector<float> flowXY_;
  std::optional<DenseFlow> flow_;
  const NeutralRecord* neutral_ = nullptr;
};

}  // namespace eriface
