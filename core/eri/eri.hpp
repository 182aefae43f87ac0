// Neutral calibration (eq. 1 and 3: Ave(F), locally averaged) and the expression ratio
// image R = F' / Ave(F) (eq. 3) in fixed point, as a masked vector.
//
// Format: R is Q3.12 in int16 (4096 = 1.0), clamped to [0, 4]: an expression can at most
// quadruple a pixel's brightness against the neutral face, and dark pixels saturate at 0.
// The divisor has a floor of 8 grey levels (Q8.8: 2048) so that black pixels (pupils, the
// mouth, deep shadow) give a bounded ratio instead of amplified noise. Both F' and the
// neutral are 3x3 box-averaged first: it halves the camera noise and gives eq. 3 its
// tolerance to a pixel of misalignment.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "eri/canonical.hpp"

namespace eriface {

constexpr int kEriOne = 4096;             // Q3.12
constexpr int kEriMax = 4 * kEriOne;      // clamp
constexpr int kNeutralFloorQ8 = 8 * 256;  // divisor floor, Q8.8

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The calibration record: the person's neutral face in the canonical frame.
struct NeutralRecord {
  CanonicalGeometry geometry;
  int frames = 0;
  std::vector<uint16_t> meanQ8;    // Ave(F), 3x3 box-averaged, Q8.8, width*height
  std::vector<uint32_t> recipQ20;  // 2^20 / max(Ave(F), floor): the ERI is one multiply
  float meanLevel = 0;             // mean grey level inside the mask (too dark => reject)
  // The neutral mouth patch (FlowPatch; width*height bytes, the rounded mean), the flow's
  // reference; empty when the model measures no flow.
  std::vector<uint8_t> flowReference;
};

// Accumulates aligned neutral frames, and the mouth patches when `patchPixels` > 0 (no
// allocation after construction).
class NeutralAccumulator {
 public:
  explicit NeutralAccumulator(const CanonicalGeometry& g, int patchPixels = 0);
  void reset();
  void add(std::span<const uint8_t> aligned, std::span<const uint8_t> patch = {});
  int count() const { return count_; }
  // Throws CalibrationError when fewer than `minFrames` frames were added.
  NeutralRecord finish(int minFrames, std::span<const uint16_t> mask) const;
  // The same into a record whose buffers are already sized (no allocation then).
  void finishInto(int minFrames, std::span<const uint16_t> mask, NeutralRecord& out) const;

 private:
  CanonicalGeometry g_;
  std::vector<uint32_t> sum_, patchSum_;
  int count_ = 0;
};

// Builds the record's derived fields (reciprocal, level) from meanQ8.
void finalizeNeutral(NeutralRecord& r, std::span<const uint16_t> mask);

// 3x3 box average with edge repeat, Q8.4 out (uint8 in). `out` has width*height entries.
void boxAverageQ4(std::span<const uint8_t> in, int width, int height, std::span<uint16_t> out);

// ERI of an aligned frame: `smoothQ4` is scratch (width*height), `eriQ12` has one entry
// per mask pixel. No allocation.
void computeEri(std::span<const uint8_t> aligned, const NeutralRecord& n, std::span<const uint16_t> mask,
                std::span<uint16_t> smoothQ4, std::span<int16_t> eriQ12);
// The float twin: same smoothing, floor and clamp, in float.
void computeEriFloat(std::span<const float> aligned, std::span<const float> neutralMean, const CanonicalGeometry& g,
                     std::span<const uint16_t> mask, std::span<float> eri);

}  // namespace eriface
