// PCA (Eigen) and SVR (libsvm) training, and quantisation of the result.
#include "train/trainer.hpp"

#include <libsvm/svm.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <numeric>
#include <set>
#include <stdexcept>
#include <thread>

#include "eri/engine.hpp"

namespace eriface {
namespace {

void quietPrint(const char*) {}

// A libsvm problem over rows of a feature matrix.
struct SvmData {
  std::vector<std::vector<svm_node>> nodes;
  std::vector<double> y;
  std::vector<svm_node*> x;
  svm_problem prob() {
    x.resize(nodes.size());
    for (size_t i = 0; i < nodes.size(); ++i) x[i] = nodes[i].data();
    svm_problem p;
    p.l = static_cast<int>(nodes.size());
    p.y = y.data();
    p.x = x.data();
    return p;
  }
};

std::vector<svm_node> toNodes(const float* z, int J) {
  std::vector<svm_node> n(static_cast<size_t>(J) + 1);
  for (int j = 0; j < J; ++j) n[static_cast<size_t>(j)] = {j + 1, z[j]};
  n[static_cast<size_t>(J)] = {-1, 0};
  return n;
}

svm_parameter baseParam(const std::string& type, double C, double gamma, double eps, double nu) {
  svm_parameter p{};
  p.svm_type = type == "nu" ? NU_SVR : EPSILON_SVR;
  p.kernel_type = RBF;
  p.gamma = gamma;
  p.C = C;
  p.p = eps;
  p.nu = nu;
  p.cache_size = 200;
  p.eps = 1e-3;
  p.shrinking = 1;
  return p;
}

// A FAP a sample does not label (NaN: e.g. one the landmark teacher does not see on a real
// person) is left out of that FAP's SVR, its grid search and its spread.
bool labelled(float target) { return !std::isnan(target); }

// Indices spread evenly over [0, n): deterministic subsampling.
std::vector<int> spread(int n, int k) {
  std::vector<int> out;
  if (k >= n) {
    out.resize(static_cast<size_t>(n));
    std::iota(out.begin(), out.end(), 0);
    return out;
  }
  for (int i = 0; i < k; ++i) out.push_back(static_cast<int>((static_cast<long>(i) * n) / k));
  return out;
}

// One PCA basis per face region (eq. 4-7).
struct RegionBasis {
  std::vector<Eigen::VectorXd> u;  // full-length (P) unit vectors, zero outside the region
  std::vector<double> ev;          // kept eigenvalues
  std::vector<double> all;         // all eigenvalues
  double kept = 0;
};

// One FAP's SVR while it is trained.
struct Trained {
  svm_model* model = nullptr;
  SvmData data;
  std::vector<int> rows;  // the sample behind each row of `data` (libsvm's support vector indices point here)
  FapReport rep;
  int region = 0;
};

// A point of the cross-validated grid search over C, gamma and epsilon (or nu).
struct Candidate {
  FapReport rep;
  int gammaIndex = 0;
};

// trainModel's steps, in the order run() takes them: PCA per face region, the basis
// quantised, every sample projected as the device will project it, the grid search per
// FAP, one gamma per region, the final SVRs, and their quantisation into groups that share
// their kernel evaluations.
class ModelTrainer {
 public:
  ModelTrainer(const CanonicalGeometry& g, const std::vector<uint16_t>& mask, const std::vector<TrainSample>& samples,
               const TrainConfig& cfg, TrainReport& report, std::span<const FlowPatch> flows)
      : g_(g),
        mask_(mask),
        samples_(samples),
        cfg_(cfg),
        report_(report),
        flows_(flows.begin(), flows.end()),
        M(static_cast<int>(samples.size())),
        E(static_cast<int>(mask.size())),
        D(flowDims(flows)),
        P(E + D),
        eyes_(cfg.linear && cfg.linearEyes && D > 0 ? eyePixels(g, mask) : std::vector<int>{}),
        mouth_(cfg.linear && cfg.linearMouth && D > 0 ? mouthPixels(g, mask) : std::vector<int>{}),
        L(D + static_cast<int>(eyes_.size() + mouth_.size())) {}

  EriModel run() {
    checkInputs();
    std::set<int> seen;
    for (const auto& s : samples_) seen.insert(s.sequence);
    sequences_ = static_cast<int>(seen.size());
    pca();
    EriModel m = quantiseBasis();
    projectSamples(m);
    fitLinearTerms();
    pairTwins();
    gridSearch();
    chooseRegionGammas();
    trainFinalSvrs();
    quantiseSvrs(m);
    for (size_t f = 0; f < trained_.size(); ++f)
      if (sameAs_[f] < 0) svm_free_and_destroy_model(&trained_[f].model);
    m.svrType = cfg_.svr;
    return m;
  }

 private:
  void say(const std::string& s) const {
    if (cfg_.progress) cfg_.progress(s);
  }
  void sayLocked(const std::string& s) {  // from the FAPs' threads
    std::lock_guard<std::mutex> lock(sayMutex_);
    say(s);
  }

  void checkInputs() const {
    svm_set_print_string_function(quietPrint);
    if (M < 50) throw std::invalid_argument("train: " + std::to_string(M) + " samples is too few (need at least 50)");
    for (const auto& s : samples_)
      if (static_cast<int>(s.eri.size()) != P)
        throw std::invalid_argument("train: a sample has " + std::to_string(s.eri.size()) + " inputs, expected " +
                                    std::to_string(P) + " (mask pixels plus flow features)");
    for (const auto& r : cfg_.regions)
      if (r.isFlow() && static_cast<size_t>(r.flowPatch) >= flows_.size())
        throw std::invalid_argument("train: region " + r.name + " is flow patch " + std::to_string(r.flowPatch) +
                                    ", but " + std::to_string(flows_.size()) + " patches were measured");
  }

  // ---- PCA, eq. 4-7, per region -------------------------------------------------------
  // The paper computes one eigen-ERI space for the whole face. Here each face region (the
  // upper face: brows, lids; the lower face: cheeks, mouth, jaw) gets its own, in the
  // spirit of partial ERIs (Jiang et al. 2004, the paper's reference [11]): an SVR then sees
  // only the variation of the region its FAP moves, not that of the rest of the face.
  void pca() {
    const std::vector<int> pcaIdx = spread(M, cfg_.pcaSamples);
    const int Mp = static_cast<int>(pcaIdx.size());
    psi_ = Eigen::VectorXd::Zero(P);
    for (const auto& s : samples_)
      for (int i = 0; i < P; ++i) psi_[i] += s.eri[static_cast<size_t>(i)];
    psi_ /= M;
    rb_.resize(cfg_.regions.size());
    double keptSum = 0, totalSum = 0;
    for (size_t r = 0; r < cfg_.regions.size(); ++r) {
      const FaceRegion& reg = cfg_.regions[r];
      const std::vector<int> px = regionInputs(reg);
      const int Pr = static_cast<int>(px.size());
      Eigen::MatrixXd A(Pr, Mp);
      for (int k = 0; k < Mp; ++k)
        for (int i = 0; i < Pr; ++i)
          A(i, k) = samples_[static_cast<size_t>(pcaIdx[static_cast<size_t>(k)])]
                        .eri[static_cast<size_t>(px[static_cast<size_t>(i)])] -
                    psi_[px[static_cast<size_t>(i)]];
      // Eigenvectors of A^T A (M x M) map to those of A A^T through A.
      Eigen::MatrixXd L = A.transpose() * A / Mp;
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(L);
      const Eigen::VectorXd ev = es.eigenvalues().reverse();
      const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse();
      const double total = std::max(ev.sum(), 1e-12);
      int Jr = 0;
      double cum = 0;
      while (Jr < static_cast<int>(ev.size()) && Jr < cfg_.maxJ) {
        cum += std::max(0.0, ev[Jr]);
        ++Jr;
        if (cum / total > (cfg_.regions[r].theta > 0 ? cfg_.regions[r].theta : cfg_.theta)) break;
      }
      for (int j = 0; j < Jr; ++j) {
        Eigen::VectorXd u = A * V.col(j);
        u /= std::max(u.norm(), 1e-12);
        Eigen::VectorXd full = Eigen::VectorXd::Zero(P);
        for (int i = 0; i < Pr; ++i) full[px[static_cast<size_t>(i)]] = u[i];
        rb_[r].u.push_back(full);
        rb_[r].ev.push_back(ev[j]);
      }
      rb_[r].all.assign(ev.data(), ev.data() + ev.size());
      report_.regionEigenvalues.push_back(rb_[r].all);
      report_.regionJ.push_back(Jr);
      report_.regionNames.push_back(cfg_.regions[r].name);
      rb_[r].kept = cum / total;
      keptSum += cum;
      totalSum += total;
      J += Jr;
      say("PCA " + cfg_.regions[r].name + ": " + std::to_string(Mp) +
          (reg.isFlow() ? " flow fields of " : " ERIs of ") + std::to_string(Pr) +
          (reg.isFlow() ? " features" : " pixels") + " (M x M trick): J = " + std::to_string(Jr) + " keep " +
          std::to_string(100 * cum / total) + " % of the variance");
    }
    report_.J = J;
    report_.varianceKept = keptSum / std::max(totalSum, 1e-12);
    report_.eigenvalues = rb_.empty() ? std::vector<double>{} : rb_[0].all;
  }

  // The input entries a region covers: its mask pixels (rows and columns), or the flow's.
  std::vector<int> regionInputs(const FaceRegion& reg) const {
    std::vector<int> px;
    if (reg.isFlow()) {
      int begin = E;
      for (int k = 0; k < reg.flowPatch; ++k) begin += flows_[static_cast<size_t>(k)].dims();
      const int end = begin + flows_[static_cast<size_t>(reg.flowPatch)].dims();
      for (int i = begin; i < end; ++i) px.push_back(i);
      return px;
    }
    for (int i = 0; i < E; ++i) {
      const int y = mask_[static_cast<size_t>(i)] / g_.width, x = mask_[static_cast<size_t>(i)] % g_.width;
      if (y >= reg.rowBegin && y < reg.rowEnd && x >= reg.colBegin && (reg.colEnd <= 0 || x < reg.colEnd))
        px.push_back(i);
    }
    return px;
  }

  EriModel quantiseBasis() {
    EriModel m;
    m.geometry = g_;
    m.mask = mask_;
    m.flows = flows_;
    auto& b = m.basis;
    b.dims = P;
    b.count = J;
    b.theta = cfg_.theta;
    b.varianceKept = static_cast<float>(report_.varianceKept);
    b.eigenvalues.assign(report_.eigenvalues.begin(), report_.eigenvalues.end());
    b.psiQ12.resize(static_cast<size_t>(P));
    for (int i = 0; i < E; ++i)
      b.psiQ12[static_cast<size_t>(i)] = static_cast<int16_t>(std::lround(std::clamp(psi_[i], 0.0, 4.0) * 4096));
    for (int i = E; i < P; ++i)
      b.psiQ12[static_cast<size_t>(i)] =
          static_cast<int16_t>(std::lround(std::clamp<double>(psi_[i], -kFlowClamp, kFlowClamp) * kFlowOne));
    b.basisQ14.resize(static_cast<size_t>(P) * J);
    b.basisScale.resize(static_cast<size_t>(J));
    b.sigma.resize(static_cast<size_t>(J));
    b.toFeature.resize(static_cast<size_t>(J));
    int j = 0;
    for (size_t r = 0; r < rb_.size(); ++r) {
      const RegionBasis& reg = rb_[r];
      // The input's fixed-point unit: 4096 per ERI ratio, kFlowOne per patch pixel of flow.
      const double inputOne = cfg_.regions[r].isFlow() ? kFlowOne : 4096.0;
      regionBegin_.push_back(j);
      regionCount_.push_back(static_cast<int>(reg.u.size()));
      // The region's constant: mean_k ev_k / sigma_k^2 = 1 (w = 1: every sigma^2 is ev).
      double meanPow = 0;
      for (double ev : reg.ev) meanPow += std::pow(std::max(ev, 1e-12), 1.0 - cfg_.whiten);
      const double regionScale = reg.ev.empty() ? 1.0 : std::sqrt(meanPow / static_cast<double>(reg.ev.size()));
      for (size_t k = 0; k < reg.u.size(); ++k, ++j) {
        const Eigen::VectorXd& u = reg.u[k];
        const double mx = std::max(u.cwiseAbs().maxCoeff(), 1e-12);
        const double scale = mx / 16383.0;
        b.basisScale[static_cast<size_t>(j)] = static_cast<float>(scale);
        for (int i = 0; i < P; ++i)
          b.basisQ14[static_cast<size_t>(j) * P + i] = static_cast<int16_t>(std::lround(u[i] / scale));
        // Whitened (TrainConfig::whiten): with w = 1 each feature has unit variance over the
        // training ERIs.
        b.sigma[static_cast<size_t>(j)] =
            static_cast<float>(std::pow(std::sqrt(std::max(reg.ev[k], 1e-12)), cfg_.whiten) * regionScale);
        // acc = sum(d_q * B_q14) = one / scale * y (one: the input's unit); feature_q12 =
        //     4096 y / sigma = acc * scale * 4096 / (one * sigma); acc pre-shifted by 16.
        b.toFeature[static_cast<size_t>(j)] =
            Requant::of(65536.0 * scale * (4096.0 / inputOne) / b.sigma[static_cast<size_t>(j)]);
        if (report_.eigenEris.size() < 8 && k < 4 && !cfg_.regions[r].isFlow())
          report_.eigenEris.emplace_back(u.data(), u.data() + E);
      }
    }
    return m;
  }

  // The slice of the features a region's FAPs see: its own eigen-ERIs, or with allFeatures
  // those of every region up to and including its own (regions are laid out in order).
  std::pair<int, int> featureSlice(int region) const {
    const auto r = static_cast<size_t>(region);
    if (cfg_.regions[r].wholeFace) return {0, regionBegin_.back() + regionCount_.back()};
    if (cfg_.regions[r].allFeatures) return {0, regionBegin_[r] + regionCount_[r]};
    if (cfg_.regions[r].withPrevious && r > 0) return {regionBegin_[r - 1], regionCount_[r - 1] + regionCount_[r]};
    return {regionBegin_[r], regionCount_[r]};
  }

  // ---- features of every sample, as the fixed-point device will see them --------------
  // Features are computed from the quantised basis so that the SVR is trained on what the
  // device computes.
  void projectSamples(const EriModel& m) {
    Z_.resize(static_cast<size_t>(M) * J);
    for (int k = 0; k < M; ++k) {
      projectFloat(m, samples_[static_cast<size_t>(k)].eri,
                   std::span<float>(&Z_[static_cast<size_t>(k) * J], static_cast<size_t>(J)));
      for (int j = 0; j < J; ++j)
        Z_[static_cast<size_t>(k) * J + j] = std::clamp(Z_[static_cast<size_t>(k) * J + j], -7.99f, 7.99f);
    }
  }

  // ---- the linear term of each FAP (TrainConfig::linear) -------------------------------
  // The SVR's target: the label less the FAP's linear term (the label itself without one).
  float y(int k, size_t f) const { return resid_[static_cast<size_t>(k) * cfg_.faps.size() + f]; }

  // Per FAP, a weighted ridge regression of its labels on the pooled flow of the patches
  // its SVR's features come from (the input's flow features, patch pixels), with an
  // intercept; the ridge shrinks each weight by lambda times its feature's variance (ridge
  // on standardised features), and the real people's frames together weigh
  // linearRealShare of the fit. The normal equations are summed once per kind of sample
  // (synthetic or real, and which FAPs it labels) and shared by the FAPs. FAPs whose
  // features include no flow get none. Then every label becomes its residual.
  void fitLinearTerms() {
    const size_t F = cfg_.faps.size();
    resid_.resize(static_cast<size_t>(M) * F);
    for (int k = 0; k < M; ++k)
      for (size_t f = 0; f < F; ++f)
        resid_[static_cast<size_t>(k) * F + f] = samples_[static_cast<size_t>(k)].target[f];
    linear_.assign(F, {});
    linearBias_.assign(F, 0.0);
    if (!cfg_.linear || L == 0) return;
    // Kinds of sample: (real?, the FAPs it labels) -> the rows' [x 1]^T [x 1] and [x 1]^T y.
    struct Kind {
      Eigen::MatrixXd A;
      Eigen::MatrixXd B;
      double n = 0;
    };
    std::map<std::pair<bool, std::vector<bool>>, Kind> kinds;
    constexpr int kBlock = 2048;
    std::map<std::pair<bool, std::vector<bool>>, std::vector<int>> rowsOf;
    for (int k = 0; k < M; ++k) {
      const TrainSample& s = samples_[static_cast<size_t>(k)];
      std::vector<bool> lab(F);
      for (size_t f = 0; f < F; ++f) lab[f] = labelled(s.target[f]);
      rowsOf[{s.always, lab}].push_back(k);
    }
    for (const auto& [key, rows] : rowsOf) {
      Kind& kd = kinds[key];
      kd.A = Eigen::MatrixXd::Zero(L + 1, L + 1);
      kd.B = Eigen::MatrixXd::Zero(L + 1, static_cast<Eigen::Index>(F));
      kd.n = static_cast<double>(rows.size());
      for (size_t r0 = 0; r0 < rows.size(); r0 += kBlock) {
        const auto n = static_cast<Eigen::Index>(std::min<size_t>(kBlock, rows.size() - r0));
        Eigen::MatrixXd X(n, L + 1), T(n, static_cast<Eigen::Index>(F));
        for (Eigen::Index i = 0; i < n; ++i) {
          const TrainSample& s = samples_[static_cast<size_t>(rows[r0 + static_cast<size_t>(i)])];
          for (int d = 0; d < L; ++d) X(i, d) = linearInput(s, d);
          X(i, L) = 1.0;
          for (size_t f = 0; f < F; ++f) T(i, static_cast<Eigen::Index>(f)) = labelled(s.target[f]) ? s.target[f] : 0.0;
        }
        kd.A.selfadjointView<Eigen::Lower>().rankUpdate(X.transpose());
        kd.B += X.transpose() * T;
      }
      kd.A = kd.A.selfadjointView<Eigen::Lower>();
    }
    const std::vector<std::vector<int>> cols = linearColumns();
    parallelFapsAll([&](size_t f) { fitLinearTerm(f, kinds, cols[f]); });
  }

  // Column d of the linear fit for sample s: a flow feature (patch pixels), or an eye's or
  // the mouth's pixel's ratio less 1 (its change since the neutral face).
  double linearInput(const TrainSample& s, int d) const {
    if (d < D) return s.eri[static_cast<size_t>(E + d)];
    return s.eri[static_cast<size_t>(eriPixel(static_cast<size_t>(d - D)))] - 1.0;
  }

  // The mask index of the linear fit's k-th ERI column: the eyes' pixels, then the mouth's.
  int eriPixel(size_t k) const { return k < eyes_.size() ? eyes_[k] : mouth_[k - eyes_.size()]; }

  // The mask pixels whose centres lie within 0.75 eye distances of the midline and from 0.58
  // to 1.92 eye distances below the eyes (columns 14-50 and rows 44-76 of the 64 x 80 face:
  // the lips, the mouth's opening and the chin; the box is its own mirror image).
  static std::vector<int> mouthPixels(const CanonicalGeometry& g, const std::vector<uint16_t>& mask) {
    std::vector<int> out;
    const float d = static_cast<float>(g.eyeDistance()), cx = 0.5f * (g.eyeLeftX + g.eyeRightX);
    const float x0 = cx - 0.75f * d, x1 = cx + 0.75f * d, y0 = g.eyeY + 7.0f / 12 * d, y1 = g.eyeY + 23.0f / 12 * d;
    for (size_t i = 0; i < mask.size(); ++i) {
      const float x = static_cast<float>(mask[i] % g.width) + 0.5f, y = static_cast<float>(mask[i] / g.width) + 0.5f;
      if (x >= x0 && x < x1 && y >= y0 && y < y1) out.push_back(static_cast<int>(i));
    }
    return out;
  }

  // The mask pixels (indices into the mask) whose centres lie within 5.5 columns and 3.5
  // rows of an eye's centre: the lid, the iris and the white of the eye (12 x 8 each, the
  // two boxes each other's mirror image, as the training's mirrored frames need).
  static std::vector<int> eyePixels(const CanonicalGeometry& g, const std::vector<uint16_t>& mask) {
    std::vector<int> out;
    for (size_t i = 0; i < mask.size(); ++i) {
      const float x = static_cast<float>(mask[i] % g.width) + 0.5f, y = static_cast<float>(mask[i] / g.width) + 0.5f;
      for (float cx : {g.eyeLeftX, g.eyeRightX})
        if (std::fabs(x - cx) <= 5.5f && std::fabs(y - g.eyeY) <= 3.5f) out.push_back(static_cast<int>(i));
    }
    return out;
  }

  // Whether flow feature d of `patch` (its cells' x and y flow, row by row) lies on `side` of
  // the face's midline: +1 the face's left (the canonical image's right), -1 its right, 0
  // either. A cell on the midline is on both.
  bool onSide(const FlowPatch& patch, int d, int side) const {
    if (side == 0) return true;
    const int i = d % patch.cellsX();
    const float u = patch.u0 + patch.step * (static_cast<float>(patch.colBegin + i * patch.pool) +
                                             0.5f * static_cast<float>(patch.pool));
    const float mid = 0.5f * (g_.eyeLeftX + g_.eyeRightX);
    return side > 0 ? u >= mid : u <= mid;
  }
  // Which eye a pixel of eyes_ (a mask index) belongs to: +1 the face's left, -1 its right.
  int eyeOfPixel(int maskIndex) const {
    const float x = static_cast<float>(mask_[static_cast<size_t>(maskIndex)] % g_.width) + 0.5f;
    return std::fabs(x - g_.eyeLeftX) < std::fabs(x - g_.eyeRightX) ? 1 : -1;
  }

  // Per FAP, the linear fit's columns: the input's flow features (0-based within the flow)
  // of the patches whose regions its SVR sees; for the upper lids also the eye pixels, for
  // a FAP that reads the mouth's flow also the mouth's pixels.
  std::vector<std::vector<int>> linearColumns() const {
    std::vector<int> patchBegin;
    int at = 0;
    for (const FlowPatch& p : flows_) patchBegin.push_back(at), at += p.dims();
    std::vector<std::vector<int>> cols(cfg_.faps.size());
    for (size_t f = 0; f < cfg_.faps.size(); ++f) {
      const int region = regionOf(cfg_.faps[f]);
      if (region < 0) continue;  // reported by pairTwins
      const auto& only = cfg_.linearFaps;
      if (!only.empty() && std::find(only.begin(), only.end(), cfg_.faps[f]) == only.end()) continue;
      const auto [fb, fc] = featureSlice(region);
      // An upper lid's own side of the face (TrainConfig::linearLidsOwnSide): +1 the face's
      // left (FAP 19, the canonical image's right), -1 its right, 0 both.
      const int fap = cfg_.faps[f];
      const bool lid = fap == 19 || fap == 20;
      const int side = lid && cfg_.linearLidsOwnSide ? (fap == 19 ? 1 : -1) : 0;
      bool readsMouthFlow = false;  // a patch below the eyes: the mouth's
      for (size_t r = 0; r < cfg_.regions.size(); ++r) {
        const FaceRegion& reg = cfg_.regions[r];
        if (!reg.isFlow() || regionCount_[r] == 0 || regionBegin_[r] < fb || regionBegin_[r] >= fb + fc) continue;
        const FlowPatch& patch = flows_[static_cast<size_t>(reg.flowPatch)];
        const int b = patchBegin[static_cast<size_t>(reg.flowPatch)];
        for (int d = 0; d < patch.dims(); ++d)
          if (onSide(patch, d, side)) cols[f].push_back(b + d);
        readsMouthFlow = readsMouthFlow || patch.v0 + patch.step * static_cast<float>(patch.rowBegin) > g_.eyeY;
      }
      if (!cols[f].empty() && lid)
        for (int k = 0; k < static_cast<int>(eyes_.size()); ++k)
          if (side == 0 || (eyeOfPixel(eyes_[static_cast<size_t>(k)]) == side)) cols[f].push_back(D + k);
      if (readsMouthFlow)
        for (int d = D + static_cast<int>(eyes_.size()); d < L; ++d) cols[f].push_back(d);
    }
    return cols;
  }

  template <class Kinds>
  void fitLinearTerm(size_t f, const Kinds& kinds, const std::vector<int>& cols) {
    if (cols.empty()) return;
    const size_t F = cfg_.faps.size();
    double nReal = 0, nSynth = 0;
    for (const auto& [key, kd] : kinds)
      if (key.second[f]) (key.first ? nReal : nSynth) += kd.n;
    const auto d = static_cast<Eigen::Index>(cols.size());
    if (nReal + nSynth < 20) return;  // too few labels to fit it (the ridge copes with more features than frames)
    const double share = cfg_.linearRealShare;
    const double realWeight =
        share > 0 && share < 1 && nReal > 0 && nSynth > 0 ? share / (1 - share) * nSynth / nReal : 1.0;
    std::vector<int> idx(cols.begin(), cols.end());
    idx.push_back(L);  // the intercept
    const auto n = static_cast<Eigen::Index>(idx.size());
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
    for (const auto& [key, kd] : kinds) {
      if (!key.second[f]) continue;
      const double w = key.first ? realWeight : 1.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        b[i] += w * kd.B(idx[static_cast<size_t>(i)], static_cast<Eigen::Index>(f));
        for (Eigen::Index j = 0; j < n; ++j)
          A(i, j) += w * kd.A(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
      }
    }
    const double W = A(d, d);  // the summed weight
    for (Eigen::Index i = 0; i < d; ++i) {
      const double mean = A(i, d) / W, var = std::max(A(i, i) / W - mean * mean, 1e-6);
      A(i, i) += cfg_.linearRidge * W * var;
    }
    const Eigen::VectorXd v = A.ldlt().solve(b);
    linear_[f].assign(static_cast<size_t>(L), 0.0);
    for (Eigen::Index i = 0; i < d; ++i) linear_[f][static_cast<size_t>(cols[static_cast<size_t>(i)])] = v[i];
    linearBias_[f] = v[d];
    for (int k = 0; k < M; ++k) {
      const TrainSample& s = samples_[static_cast<size_t>(k)];
      if (!labelled(s.target[f])) continue;
      double p = v[d];
      for (Eigen::Index i = 0; i < d; ++i) p += v[i] * linearInput(s, cols[static_cast<size_t>(i)]);
      resid_[static_cast<size_t>(k) * F + f] = static_cast<float>(s.target[f] - p);
    }
    const int mouthFrom = D + static_cast<int>(eyes_.size());  // the first mouth pixel's column
    const auto eyeCols = std::count_if(cols.begin(), cols.end(), [&](int c) { return c >= D && c < mouthFrom; });
    const auto mouthCols = std::count_if(cols.begin(), cols.end(), [&](int c) { return c >= mouthFrom; });
    sayLocked("linear term FAP " + std::to_string(cfg_.faps[f]) + ": " + std::to_string(d - eyeCols - mouthCols) +
              " flow features" + (eyeCols ? ", " + std::to_string(eyeCols) + " eye pixels" : std::string()) +
              (mouthCols ? ", " + std::to_string(mouthCols) + " mouth pixels" : std::string()));
  }

  // The cross-validation fold of sample k: by sequence, so identities stay apart; with fewer
  // sequences than folds (one person's recording), by contiguous blocks of frames instead
  // (neighbouring frames stay together), so that there is something to validate on.
  int foldOf(int k) const {
    if (sequences_ >= cfg_.folds) return samples_[static_cast<size_t>(k)].sequence % cfg_.folds;
    return static_cast<int>(static_cast<long>(k) * cfg_.folds / M);
  }

  // The region whose features each FAP's SVR sees.
  int regionOf(int fap) const {
    for (size_t r = 0; r < cfg_.regions.size(); ++r)
      for (int f : cfg_.regions[r].faps)
        if (f == fap) return static_cast<int>(r);
    return -1;
  }

  // ---- one SVR per FAP, eq. 9-12 ------------------------------------------------------
  // The samples each region's SVRs train on (support vectors are indices into these), and
  // FAPs whose targets are the same in every sample (left and right of a symmetric motion,
  // as in synthetic data): they get one SVR, trained once.
  void pairTwins() {
    // The samples marked `always` (real people: few beside the synthetic ones) join every
    // subsample.
    std::vector<int> always;
    for (int k = 0; k < M; ++k)
      if (samples_[static_cast<size_t>(k)].always) always.push_back(k);
    auto withAlways = [&](std::vector<int> idx) {
      idx.insert(idx.end(), always.begin(), always.end());
      std::sort(idx.begin(), idx.end());
      idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
      return idx;
    };
    for (const FaceRegion& r : cfg_.regions)
      svrIdx_.push_back(withAlways(spread(M, r.svrSamples > 0 ? r.svrSamples : cfg_.svrSamples)));
    gridIdx_ = withAlways(spread(M, cfg_.gridSamples));
    const size_t F = cfg_.faps.size();
    trained_.resize(F);
    grid_.resize(F);
    fapSd_.resize(F);
    sameAs_.assign(F, -1);
    for (size_t f = 0; f < F; ++f) {
      const int region = regionOf(cfg_.faps[f]);
      if (region < 0)
        throw std::invalid_argument("train: FAP " + std::to_string(cfg_.faps[f]) + " is in no face region");
      trained_[f].region = region;
      for (size_t e = 0; e < f && sameAs_[f] < 0; ++e) {
        if (sameAs_[e] >= 0 || trained_[e].region != region) continue;
        bool same = true;
        for (int k = 0; k < M && same; ++k)
          same = samples_[static_cast<size_t>(k)].target[f] == samples_[static_cast<size_t>(k)].target[e];
        if (same) sameAs_[f] = static_cast<int>(e);
      }
    }
  }

  // The FAPs' SVRs are independent: they are trained on several threads (libsvm keeps no
  // shared state in svm_train / svm_predict), each FAP's result the same in any order.
  void parallelFaps(const std::function<void(size_t)>& work) {
    parallelFapsAll([&](size_t f) {
      if (sameAs_[f] < 0) work(f);
    });
  }
  void parallelFapsAll(const std::function<void(size_t)>& work) {
    std::atomic<size_t> next{0};
    std::exception_ptr error;
    std::mutex errorMutex;
    auto worker = [&] {
      for (size_t f = next++; f < cfg_.faps.size(); f = next++) {
        try {
          work(f);
        } catch (...) {
          std::lock_guard<std::mutex> lock(errorMutex);
          if (!error) error = std::current_exception();
        }
      }
    };
    const unsigned n = std::clamp(std::thread::hardware_concurrency(), 1u, 8u);
    std::vector<std::thread> pool;
    for (unsigned i = 1; i < n; ++i) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
  }

  // Grid search: every FAP's cross-validated RMSE at every grid point.
  void gridSearch() {
    parallelFaps([&](size_t f) { searchFap(f); });
    for (size_t f = 0; f < cfg_.faps.size(); ++f)
      if (sameAs_[f] >= 0) {
        grid_[f] = grid_[static_cast<size_t>(sameAs_[f])];
        fapSd_[f] = fapSd_[static_cast<size_t>(sameAs_[f])];
        for (auto& c : grid_[f]) c.rep.fap = cfg_.faps[f];
      }
  }

  void searchFap(size_t f) {
    const int fap = cfg_.faps[f];
    const int region = trained_[f].region;
    const auto [fb, fc] = featureSlice(region);
    const double meanD2 = 2.0 * fc;
    std::vector<double> gammas;
    for (double gs : kGammaSteps) gammas.push_back(gs / meanD2);
    double mean = 0, var = 0;
    long count = 0;
    for (int k = 0; k < M; ++k)
      if (labelled(y(k, f))) mean += y(k, f), ++count;
    if (count < 2) throw std::invalid_argument("train: FAP " + std::to_string(fap) + " is labelled in no frame");
    mean /= static_cast<double>(count);
    for (int k = 0; k < M; ++k)
      if (labelled(y(k, f))) var += (y(k, f) - mean) * (y(k, f) - mean);
    const double sd = std::max(std::sqrt(var / static_cast<double>(count)), 1.0);
    fapSd_[f] = sd;
    // Grid: C relative to the target's spread, gamma relative to the mean squared distance,
    // epsilon (or nu). The wider grid (C up to 32 sd, gamma up to 4 / mean d^2) gave the
    // same accuracy with fewer support vectors than C up to 16 sd.
    const std::vector<double> Cs = {sd * 2.0, sd * 8.0, sd * 32.0};
    const std::vector<double> eps =
        cfg_.svr == "nu" ? std::vector<double>{0.0} : std::vector<double>{0.05 * sd, 0.2 * sd};
    const std::vector<double> nus = cfg_.svr == "nu" ? std::vector<double>{0.3, 0.6} : std::vector<double>{0.5};
    for (double C : Cs)
      for (size_t gi = 0; gi < gammas.size(); ++gi)
        for (double e : eps)
          for (double nu : nus)
            grid_[f].push_back(crossValidate(f, fb, fc, C, gammas[gi], e, nu, static_cast<int>(gi)));
    sayLocked("SVR FAP " + std::to_string(fap) + ": grid searched (" + std::to_string(grid_[f].size()) + " points, " +
              std::to_string(cfg_.folds) + " folds)");
  }

  // k-fold over the grid subsample; folds by sequence so identities stay apart.
  Candidate crossValidate(size_t f, int fb, int fc, double C, double gm, double e, double nu, int gammaIndex) const {
    double se = 0;
    int n = 0;
    std::vector<float> tr, pr;
    for (int fold = 0; fold < cfg_.folds; ++fold) {
      SvmData train;
      std::vector<int> test;
      for (int k : gridIdx_) {
        if (!labelled(y(k, f))) continue;
        if (foldOf(k) == fold) {
          test.push_back(k);
          continue;
        }
        train.nodes.push_back(toNodes(&Z_[static_cast<size_t>(k) * J + fb], fc));
        train.y.push_back(y(k, f));
      }
      if (train.nodes.empty() || test.empty()) continue;
      svm_problem prob = train.prob();
      svm_parameter par = baseParam(cfg_.svr, C, gm, e, nu);
      svm_model* sm = svm_train(&prob, &par);
      for (int k : test) {
        auto nodes = toNodes(&Z_[static_cast<size_t>(k) * J + fb], fc);
        const double p = svm_predict(sm, nodes.data());
        const double d = p - y(k, f);
        se += d * d;
        ++n;
        // The plot shows the whole estimate: the linear term added back to label and SVR.
        const double lin = samples_[static_cast<size_t>(k)].target[f] - y(k, f);
        tr.push_back(samples_[static_cast<size_t>(k)].target[f]);
        pr.push_back(static_cast<float>(p + lin));
      }
      svm_free_and_destroy_model(&sm);
    }
    Candidate c;
    c.rep.fap = cfg_.faps[f];
    c.rep.C = C;
    c.rep.gamma = gm;
    c.rep.epsilon = e;
    c.rep.nu = nu;
    c.rep.cvRmse = n ? std::sqrt(se / n) : 1e300;
    c.rep.cvTrue = std::move(tr);
    c.rep.cvPred = std::move(pr);
    c.gammaIndex = gammaIndex;
    return c;
  }

  // One gamma per face region when sharing: the FAPs of a region then share one set of
  // kernel evaluations on the device (one group per region instead of one per gamma the
  // FAPs happen to pick); the gamma is the one with the least summed CV RMSE / sd over the
  // region's FAPs.
  void chooseRegionGammas() {
    regionGamma_.assign(cfg_.regions.size(), -1);
    if (!cfg_.shareGamma) return;
    for (size_t r = 0; r < cfg_.regions.size(); ++r) {
      double bestScore = 1e300;
      for (size_t gi = 0; gi < kGammaSteps.size(); ++gi) {
        double score = 0;
        bool any = false;
        for (size_t f = 0; f < cfg_.faps.size(); ++f) {
          if (trained_[f].region != static_cast<int>(r)) continue;
          double b = 1e300;
          for (const auto& c : grid_[f])
            if (c.gammaIndex == static_cast<int>(gi)) b = std::min(b, c.rep.cvRmse);
          score += b / fapSd_[f];
          any = true;
        }
        if (any && score < bestScore) bestScore = score, regionGamma_[r] = static_cast<int>(gi);
      }
    }
  }

  // The final model of each FAP on its region's (larger) subsample, at its best grid point.
  void trainFinalSvrs() {
    parallelFaps([&](size_t f) {
      Trained& t = trained_[f];
      const int want = regionGamma_[static_cast<size_t>(t.region)];
      const Candidate* best = nullptr;
      for (const auto& c : grid_[f])
        if ((want < 0 || c.gammaIndex == want) && (!best || c.rep.cvRmse < best->rep.cvRmse)) best = &c;
      const FapReport& rep = best->rep;
      const auto [fb, fc] = featureSlice(t.region);
      for (int k : svrIdx_[static_cast<size_t>(t.region)]) {
        if (!labelled(y(k, f))) continue;
        t.rows.push_back(k);
        t.data.nodes.push_back(toNodes(&Z_[static_cast<size_t>(k) * J + fb], fc));
        t.data.y.push_back(y(k, f));
      }
      svm_problem prob = t.data.prob();
      svm_parameter par = baseParam(cfg_.svr, rep.C, rep.gamma, rep.epsilon, rep.nu);
      t.model = svm_train(&prob, &par);
      t.rep = rep;
      sayLocked("SVR FAP " + std::to_string(t.rep.fap) + ": C " + std::to_string(rep.C) + ", gamma " +
                std::to_string(rep.gamma) + ", CV RMSE " + std::to_string(rep.cvRmse) + " FAPU, " +
                std::to_string(svm_get_nr_sv(t.model)) + " support vectors");
    });
    for (size_t f = 0; f < cfg_.faps.size(); ++f) {
      if (sameAs_[f] >= 0) {
        const Trained& twin = trained_[static_cast<size_t>(sameAs_[f])];
        trained_[f].model = twin.model;  // shared, freed once
        trained_[f].rows = twin.rows;
        trained_[f].rep = twin.rep;
        trained_[f].rep.fap = cfg_.faps[f];
        say("SVR FAP " + std::to_string(cfg_.faps[f]) + ": the same targets as FAP " + std::to_string(twin.rep.fap) +
            ", its SVR");
      }
      trained_[f].rep.linearFeatures =
          static_cast<int>(std::count_if(linear_[f].begin(), linear_[f].end(), [](double v) { return v != 0.0; }));
      report_.faps.push_back(trained_[f].rep);
    }
  }

  // ---- quantise: group FAPs by gamma, union of support vectors per group --------------
  void quantiseSvrs(EriModel& m) const {
    std::map<std::pair<int, double>, std::vector<size_t>> byGamma;
    for (size_t f = 0; f < trained_.size(); ++f) byGamma[{trained_[f].region, trained_[f].rep.gamma}].push_back(f);
    for (auto& [key, members] : byGamma) m.groups.push_back(quantiseGroup(key.first, key.second, members));
  }

  SvrGroup quantiseGroup(int region, double gamma, const std::vector<size_t>& members) const {
    const auto [fb, fc] = featureSlice(region);
    SvrGroup gr;
    gr.gamma = static_cast<float>(gamma);
    gr.featureBegin = fb;
    gr.featureCount = fc;
    gr.gammaQ = Requant::of(gamma);  // t_q20 = d2_q20 * gamma
    // Union of support vectors, identified by their sample.
    std::map<int, int> slot;
    for (size_t f : members) {
      const svm_model* sm = trained_[f].model;
      std::vector<int> idx(static_cast<size_t>(svm_get_nr_sv(sm)));
      svm_get_sv_indices(const_cast<svm_model*>(sm), idx.data());
      for (int i : idx) slot.emplace(trained_[f].rows[static_cast<size_t>(i - 1)], 0);
    }
    int n = 0;
    for (auto& [i, s] : slot) s = n++;
    gr.count = n;
    gr.svQ10.resize(static_cast<size_t>(n) * fc);
    for (auto& [k, s] : slot) {
      for (int jj = 0; jj < fc; ++jj)
        gr.svQ10[static_cast<size_t>(s) * fc + jj] =
            static_cast<int16_t>(std::lround(Z_[static_cast<size_t>(k) * J + fb + jj] * 1024));
    }
    for (size_t f : members) {
      gr.faps.push_back(quantiseFap(trained_[f], slot, n));
      quantiseLinear(f, gr.faps.back());
      for (const auto& [fap, share] : cfg_.residualShare)
        if (fap == gr.faps.back().fap && !linear_[f].empty()) gr.faps.back().coefScale *= static_cast<float>(share);
    }
    return gr;
  }

  static SvrFap quantiseFap(const Trained& t, std::map<int, int>& slot, int n) {
    const svm_model* sm = t.model;
    const int nsv = svm_get_nr_sv(sm);
    std::vector<int> idx(static_cast<size_t>(nsv));
    svm_get_sv_indices(const_cast<svm_model*>(sm), idx.data());
    SvrFap sf;
    sf.fap = t.rep.fap;
    sf.supportVectors = nsv;
    std::vector<double> coef(static_cast<size_t>(n), 0.0);
    double mx = 1e-12;
    for (int s = 0; s < nsv; ++s) {
      const double c = sm->sv_coef[0][s];
      coef[static_cast<size_t>(slot[t.rows[static_cast<size_t>(idx[static_cast<size_t>(s)] - 1)]])] = c;
      mx = std::max(mx, std::fabs(c));
    }
    sf.coefScale = static_cast<float>(mx / (1 << 23));
    sf.coefQ.resize(static_cast<size_t>(n));
    for (int s = 0; s < n; ++s)
      sf.coefQ[static_cast<size_t>(s)] = static_cast<int32_t>(std::lround(coef[static_cast<size_t>(s)] / sf.coefScale));
    sf.bias = static_cast<float>(-sm->rho[0]);
    sf.C = t.rep.C;
    sf.epsilon = t.rep.epsilon;
    sf.nu = t.rep.nu;
    sf.cvRmse = static_cast<float>(t.rep.cvRmse);
    return sf;
  }

  // The linear term's weights as the engine reads them (|q| <= 2^23), its intercept into the
  // bias.
  // The eye and mouth pixels' weights go to their mask positions (linearEriQ; none when all
  // are 0).
  void quantiseLinear(size_t f, SvrFap& sf) const {
    if (linear_[f].empty()) return;
    double mx = 1e-12;
    for (double v : linear_[f]) mx = std::max(mx, std::fabs(v));
    sf.linearScale = static_cast<float>(mx / (1 << 23));
    const auto q = [&](size_t j) { return static_cast<int32_t>(std::lround(linear_[f][j] / sf.linearScale)); };
    sf.linearQ.resize(static_cast<size_t>(D));
    for (size_t j = 0; j < static_cast<size_t>(D); ++j) sf.linearQ[j] = q(j);
    for (size_t k = 0; k < eyes_.size() + mouth_.size(); ++k) {
      if (q(static_cast<size_t>(D) + k) == 0) continue;
      sf.linearEriQ.resize(static_cast<size_t>(E), 0);
      sf.linearEriQ[static_cast<size_t>(eriPixel(k))] = q(static_cast<size_t>(D) + k);
    }
    sf.bias = static_cast<float>(sf.bias + linearBias_[f]);
  }

  // Gamma relative to the mean squared distance between two samples (2 x total variance;
  // whitened features have unit variance each).
  static constexpr std::array<double, 4> kGammaSteps = {0.5, 1.0, 2.0, 4.0};

  const CanonicalGeometry& g_;
  const std::vector<uint16_t>& mask_;
  const std::vector<TrainSample>& samples_;
  const TrainConfig& cfg_;
  TrainReport& report_;
  const FlowPatches flows_;
  const int M, E, D, P;  // samples; ERI pixels, flow features after them, both
  // The mask pixels the linear terms may read, over the eyes (the upper lids',
  // TrainConfig::linearEyes) and over the mouth (the mouth's FAPs', linearMouth); the linear
  // fit's columns: the flow features, then the eyes' pixels, then the mouth's.
  const std::vector<int> eyes_, mouth_;
  const int L;
  int J = 0;  // eigen-ERIs of all regions
  Eigen::VectorXd psi_;
  std::vector<RegionBasis> rb_;
  std::vector<int> regionBegin_, regionCount_;
  std::vector<float> Z_;                     // M x J features, as the device computes them
  int sequences_ = 0;                        // distinct sequences among the samples (foldOf)
  std::vector<float> resid_;                 // M x FAPs: the SVRs' targets (labels less the linear terms)
  std::vector<std::vector<double>> linear_;  // per FAP, its linear term over its slice (empty: none)
  std::vector<double> linearBias_;
  std::vector<std::vector<int>> svrIdx_;
  std::vector<int> gridIdx_;
  std::vector<Trained> trained_;
  std::vector<std::vector<Candidate>> grid_;
  std::vector<double> fapSd_;
  std::vector<int> sameAs_, regionGamma_;
  std::mutex sayMutex_;
};

}  // namespace

EriModel trainModel(const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                    const std::vector<TrainSample>& samples, const TrainConfig& cfg, TrainReport& report,
                    std::span<const FlowPatch> flows) {
  return ModelTrainer(g, mask, samples, cfg, report, flows).run();
}

}  // namespace eriface
