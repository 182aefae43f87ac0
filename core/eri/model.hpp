// The .erim model: canonical geometry and mask, the eigen-ERI basis (psi and J vectors,
// int16 with scales), and one RBF SVR per FAP in fixed point, grouped so that FAPs with
// the same gamma share their kernel evaluations. Versioned and CRC-checked.
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "eri/canonical.hpp"
#include "eri/flow.hpp"

namespace eriface {

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A real multiplier m as mult * 2^-shift, mult in [2^30, 2^31) (one rounding mode:
// round half away from zero, everywhere).
struct Requant {
  int32_t mult = 0;
  int32_t shift = 0;
  static Requant of(double m);
  int64_t apply(int64_t x) const {
    if (shift <= 0) return x * mult;
    const int64_t p = x * mult;
    const int64_t half = int64_t{1} << (shift - 1);
    return p >= 0 ? (p + half) >> shift : -((-p + half) >> shift);
  }
};

// The projection's input is the masked ERI (Q12), followed, when the model measures the
// mouth's flow, by the pooled flow features (Q9 patch pixels, FlowPatch). A basis vector
// belongs to one face region and is zero outside it.
struct EigenBasis {
  int dims = 0;                   // P: masked pixels, plus the flow features
  int count = 0;                  // J
  std::vector<int16_t> psiQ12;    // mean input (eq. 4): ERI Q3.12 in [0, 4], flow Q9
  std::vector<int16_t> basisQ14;  // J x P, |q| < 2^14, row j scaled by basisScale[j]
  std::vector<float> basisScale;  // real = q * scale
  std::vector<float> sigma;       // feature j is divided by sigma[j] (sqrt eigenvalue)
  std::vector<Requant> toFeature; // (acc >> 16) -> feature Q12
  std::vector<float> eigenvalues; // all kept for the report: first J used
  float theta = 0.96f, varianceKept = 0;
};

constexpr int kExpTableSize = 4097;  // exp(-t) for t in [0, 16], step 1/256
struct SvrFap {
  int fap = 0;
  int supportVectors = 0;          // non-zero coefficients
  std::vector<int32_t> coefQ;      // per group support vector; real = q * coefScale
  float coefScale = 0;
  float bias = 0;
  double C = 0, epsilon = 0, nu = 0;  // training hyper-parameters (report)
  float cvRmse = 0;                // cross-validated RMSE (FAPU)
};
struct SvrGroup {
  float gamma = 0;
  Requant gammaQ;                  // d2 (Q20) -> gamma * d2 (Q20)
  int featureBegin = 0, featureCount = 0;  // the slice of the features the group uses
  int count = 0;                   // support vectors in the group (union over its FAPs)
  std::vector<int16_t> svQ10;      // count x featureCount, Q10 (features clamp at +-8)
  std::vector<SvrFap> faps;
};

struct EriModel {
  static constexpr uint32_t kVersion = 5;
  CanonicalGeometry geometry;
  std::vector<uint16_t> mask;
  int flowDims = 0;                 // 0: no flow; else flow.dims()
  FlowPatch flow;                   // where the mouth's flow is measured (when flowDims > 0)
  EigenBasis basis;
  std::vector<SvrGroup> groups;
  std::string svrType = "epsilon";  // or "nu"
  std::string summary;              // JSON: training data summary

  bool hasFlow() const { return flowDims > 0; }
  // Entries of the projection's input: mask pixels, then the flow features.
  size_t inputSize() const { return mask.size() + static_cast<size_t>(flowDims); }
  std::vector<int> faps() const;
  size_t totalSupportVectors() const;
};

// Reading validates magic, version, sizes and CRC; errors name `source`.
EriModel readModel(std::istream& in, const std::string& source);
EriModel readModelFile(const std::string& path);
void writeModel(std::ostream& out, const EriModel& m);
void writeModelFile(const std::string& path, const EriModel& m);

// The exponential table of the RBF kernel: T[k] = round(exp(-k/256) * 2^30). Linear
// interpolation between entries at t in Q20 (12 fraction bits between entries): absolute
// error <= 1.9e-6 (h^2/8) plus 1e-9 (the table's rounding) and 1.2e-7 (the Q22 result's),
// 2.1e-6 in all. (A table of 1/64 steps in Q15 with t in Q16, 6e-5 in all, summed over
// the 9,400 support vectors of the lip corners' group with coefficients up to C ~ 4,000,
// moved FAP 12 by 7 FAPU, 4 % of its range.)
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
  const EriModel& model() const { return m_; }
  void estimate(std::span<const int16_t> inputQ, std::span<float> faps);

 private:
  std::vector<int> rowBegin_, rowEnd_;  // the non-zero span of each basis vector
  const EriModel& m_;
  std::vector<int16_t> features_;
  std::vector<int32_t> kernel_;  // per support vector of the largest group, Q22
  std::vector<int16_t> featuresQ10_;
  std::vector<std::vector<int64_t>> svNorm_;  // per group, |sv|^2 of each support vector (Q20)
  std::vector<int16_t> centred_;  // eri - psi
};

// Float references of the projection and the SVR, computed from the same model; the
// projection's input is the ERI (ratio) then the flow features (patch pixels).
void projectFloat(const EriModel& m, std::span<const float> eri, std::span<float> features);
void predictFloat(const EriModel& m, std::span<const float> features, std::span<float> faps);

}  // namespace eriface
