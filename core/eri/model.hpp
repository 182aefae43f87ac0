// The .erim model and its file format: canonical geometry and mask, the eigen-ERI basis
// (psi and J vectors, int16 with scales), and one RBF SVR per FAP in fixed point, grouped
// so that FAPs with the same gamma share their kernel evaluations. Versioned and
// CRC-checked. The fixed-point inference over it is eri/engine.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "eri/canonical.hpp"
#include "eri/eri.hpp"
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
  int dims = 0;                    // P: masked pixels, plus the flow features
  int count = 0;                   // J
  std::vector<int16_t> psiQ12;     // mean input (eq. 4): ERI Q3.12 in [0, 4], flow Q9
  std::vector<int16_t> basisQ14;   // J x P, |q| < 2^14, row j scaled by basisScale[j]
  std::vector<float> basisScale;   // real = q * scale
  std::vector<float> sigma;        // feature j is divided by sigma[j] (sqrt eigenvalue)
  std::vector<Requant> toFeature;  // (acc >> 16) -> feature Q12
  std::vector<float> eigenvalues;  // all kept for the report: first J used
  float theta = 0.96f, varianceKept = 0;
};

struct SvrFap {
  int fap = 0;
  int supportVectors = 0;      // non-zero coefficients
  std::vector<int32_t> coefQ;  // per group support vector; real = q * coefScale
  float coefScale = 0;
  float bias = 0;
  double C = 0, epsilon = 0, nu = 0;  // training hyper-parameters (report)
  float cvRmse = 0;                   // cross-validated RMSE (FAPU)
  // A linear term beside the SVR (format 7; empty: none): one weight per flow feature of
  // the input (model.flowDims(), the pooled flow in Q9 patch pixels), real = q *
  // linearScale per patch pixel, added to the SVR's value. The trainer fits it on the flow
  // alone and the SVR on what it leaves (docs/architecture.md).
  std::vector<int32_t> linearQ;
  float linearScale = 0;
  // Its weights on the ERI's pixels (format 8; empty: none, else one per mask pixel, most
  // zero): real = q * linearScale per unit of the pixel's ratio less 1 (its change since
  // the neutral face). The upper lids' read the pixels over the eyes: a closing lid covers
  // the dark iris, whatever the person (docs/architecture.md, "The lids' ERI").
  std::vector<int32_t> linearEriQ;
  bool hasLinear() const { return !linearQ.empty() || !linearEriQ.empty(); }
};
struct SvrGroup {
  float gamma = 0;
  Requant gammaQ;                          // d2 (Q20) -> gamma * d2 (Q20)
  int featureBegin = 0, featureCount = 0;  // the slice of the features the group uses
  int count = 0;                           // support vectors in the group (union over its FAPs)
  std::vector<int16_t> svQ10;              // count x featureCount, Q10 (features clamp at +-8)
  std::vector<SvrFap> faps;
};

struct EriModel {
  static constexpr uint32_t kVersion = 8;  // 7: no linear ERI weights, 6: no linear terms (both still read)
  CanonicalGeometry geometry;
  std::vector<uint16_t> mask;
  FlowPatches flows;                // where the flow is measured (the mouth, the upper face); empty: none
  EriLight light = EriLight::None;  // the ERI's light normalisation (eri/eri.hpp)
  EigenBasis basis;
  std::vector<SvrGroup> groups;
  std::string svrType = "epsilon";    // or "nu"
  std::string summary;                // JSON: training data summary
  uint32_t formatVersion = kVersion;  // the version of the file it was read from

  bool hasFlow() const { return !flows.empty(); }
  // Entries of the projection's input: mask pixels, then the flow features.
  size_t inputSize() const { return mask.size() + static_cast<size_t>(flowDims()); }
  int flowDims() const { return eriface::flowDims(flows); }
  std::vector<int> faps() const;
  size_t totalSupportVectors() const;
};

// The file's bytes (the project's codec, util/codec.hpp), CRC-32 last. `version` 6 writes
// the format before linear terms, 7 the one before their ERI weights (for tools that read
// them; std::invalid_argument when a FAP has what the version cannot hold).
std::string encodeModel(const EriModel& m, uint32_t version = EriModel::kVersion);
// Decoding validates magic, version, sizes, ranges and CRC; errors name `source`.
EriModel decodeModel(std::string_view bytes, const std::string& source);
EriModel readModel(std::istream& in, const std::string& source);
void writeModel(std::ostream& out, const EriModel& m);
// A model file (a regular file of at most kMaxModelBytes). Writing one durably is
// storage/storage.hpp's writeModelFile.
inline constexpr size_t kMaxModelBytes = size_t{256} << 20;
EriModel readModelFile(const std::string& path);

}  // namespace eriface
