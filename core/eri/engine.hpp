// Fixed-point inference over an .erim model (eq. 5-7 and 12 of the paper): the eigen-ERI
// projection and one RBF SVR per FAP, with their float references.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "eri/model.hpp"

namespace eriface {

constexpr int kExpTableSize = 4097;  // exp(-t) for t in [0, 16], step 1/256

// The exponential table of the RBF kernel: T[k] = round(exp(-k/256) * 2^30). Linear
// interpolation between entries at t in Q20 (12 fraction bits between entries): absolute
// error <= 1.9e-6 (h^2/8) plus 1e-9 (the table's rounding) and 1.2e-7 (the Q22 result's),
// 2.1e-6 in all. It has to be this fine: the error is summed over thousands of support
// vectors weighted by coefficients up to C ~ 4,000, so a coarser table (1/64 steps, 6e-5)
// moves a lip corner's FAP by several FAPU.
const std::array<uint32_t, kExpTableSize>& expTable();
// One kernel value exp(-t), t in Q20, from the table: Q22 (what EriEngine::predict sums).
int32_t expQ22(int64_t tQ20);

// Fixed-point inference state: every buffer sized at construction from the model;
// estimate() allocates nothing.
class EriEngine {
 public:
  explicit EriEngine(const EriModel& m);
  // Eigen-ERI features (Q12) of an input vector (model.inputSize(): the ERI, Q12, then
  // the flow features, Q9), eq. 5-7.
  void project(std::span<const int16_t> inputQ, std::span<int16_t> featuresQ12);
  // One value per model FAP (FAPU), eq. 12.
  void predict(std::span<const int16_t> featuresQ12, std::span<float> faps);
  // Adds each FAP's linear term over the input's flow features (Q9) and, where it has them,
  // its ERI pixels (Q12) to `faps` (predict's output).
  void addLinear(std::span<const int16_t> inputQ, std::span<float> faps);
  const EriModel& model() const { return m_; }
  // The eigen-ERI features (Q12) of the last project() or estimate().
  std::span<const int16_t> features() const { return features_; }
  // project, predict and addLinear: the FAPs of an input vector.
  void estimate(std::span<const int16_t> inputQ, std::span<float> faps);

 private:
  std::vector<int> rowBegin_, rowEnd_;  // the non-zero span of each basis vector
  const EriModel& m_;
  std::vector<int16_t> features_;
  std::vector<int32_t> kernel_;  // per support vector of the largest group, Q22
  std::vector<int16_t> featuresQ10_;
  std::vector<std::vector<int64_t>> svNorm_;  // per group, |sv|^2 of each support vector (Q20)
  // Per group, its support vectors with each row padded with zeros to a multiple of 8
  // features (the dot product's SIMD block: no scalar tail per support vector), and the
  // padded width; the features of a group are copied into zq_ padded the same way.
  std::vector<std::vector<int16_t>> svPadded_;
  std::vector<size_t> padded_;
  std::vector<int16_t> zq_;
  // Per model FAP, the earlier FAP of its group with the same coefficients and bias (twins
  // trained once, e.g. left and right lower lids), whose value it takes; -1: its own.
  std::vector<int> sameAs_;
  std::vector<std::pair<size_t, size_t>> linearSpan_;      // per model FAP, its linear weights' non-zero span
  std::vector<std::vector<int16_t>> linearHi_, linearLo_;  // those weights as hi * 2^12 + lo (addLinear)
  // The same for its weights on the ERI's pixels (empty: none), and the span's ratios less 1.
  std::vector<std::pair<size_t, size_t>> linearEriSpan_;
  std::vector<std::vector<int16_t>> linearEriHi_, linearEriLo_;
  std::vector<int16_t> eriLessOne_;
  std::vector<int16_t> centred_;  // eri - psi
};

// Float references of the projection and the SVR, computed from the same model; the
// projection's input is the ERI (ratio) then the flow features (patch pixels).
void projectFloat(const EriModel& m, std::span<const float> eri, std::span<float> features);
void predictFloat(const EriModel& m, std::span<const float> features, std::span<float> faps);
// Adds the linear terms over the input's flow features (patch pixels) to predictFloat's output.
void addLinearFloat(const EriModel& m, std::span<const float> input, std::span<float> faps);

// The FAPs the engine estimates by default.
const std::vector<int>& defaultEngineFaps();
// Head pitch and yaw (FAPs 48, 49): regressed from the whole-face ERI like an expression
// (a turned head changes the ratio image on both halves of the face); roll comes from the
// alignment's rotation.
const std::vector<int>& enginePoseFaps();

}  // namespace eriface
