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

#include <array>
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
  // The neutral flow patches (FlowPatch; width*height bytes each, one after another, the
  // rounded mean), the flow's reference; empty when the model measures no flow.
  std::vector<uint8_t> flowReference;
};

// Accumulates aligned neutral frames, and the flow patches when `patchPixels` > 0 (no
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

// Light normalisation of the ERI (a model's choice). A change of light between the neutral
// face and the frame (a cloud, a lamp, the camera's exposure) multiplies the ratio image by
// the light's ratio and darkens or brightens the whole ERI, which the SVRs read as an
// expression. Dividing each half of the face (left and right of the midline: a light from
// the side changes them differently) by its median ratio takes that out, while an
// expression, which moves far fewer than half of a side's pixels, keeps its ratios.
enum class EriLight : uint8_t { None = 0, MedianHalves = 1 };
const char* eriLightName(EriLight l);

class EriLightNormaliser {
 public:
  // The median's floor: a half darker than a quarter of its neutral light is not scaled
  // further up (it holds no face to measure).
  static constexpr int kMinMedianQ12 = kEriOne / 4;
  static constexpr int kBinQ12 = 8;  // histogram bins of 1/512 of a ratio: 2049 per half
  EriLightNormaliser(const CanonicalGeometry& g, std::span<const uint16_t> mask);
  // Divides each half's ratios by the half's median (the centre of its histogram bin),
  // Q12 in and out, clamped to [0, 4]. No allocation.
  void apply(std::span<int16_t> eriQ12);
  // The float twin: the exact median of each half (allocates; a reference only). The fixed
  // path's median is within half a bin (1/1024) of it.
  static void applyFloat(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<float> eri);
  // The last apply()'s medians (left, right), Q12.
  std::array<int, 2> lastMedians() const { return last_; }

 private:
  std::vector<uint8_t> half_;  // per mask entry: 0 the image's left of the midline, 1 its right
  std::array<int, 2> size_{};
  std::array<std::vector<uint32_t>, 2> hist_;
  std::array<int, 2> last_{kEriOne, kEriOne};
};

}  // namespace eriface
