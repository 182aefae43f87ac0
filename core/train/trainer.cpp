// PCA (Eigen) and SVR (libsvm) training, and quantisation of the result.
#include "train/trainer.hpp"

#include "eri/engine.hpp"

#include <libsvm/svm.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <atomic>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <numeric>
#include <set>
#include <stdexcept>
#include <thread>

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

}  // namespace

EriModel trainModel(const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                    const std::vector<TrainSample>& samples, const TrainConfig& cfg, TrainReport& report,
                    const FlowPatch* flow) {
  svm_set_print_string_function(quietPrint);
  const int M = static_cast<int>(samples.size());
  const int E = static_cast<int>(mask.size());       // ERI pixels
  const int D = flow ? flow->dims() : 0;             // flow features after them
  const int P = E + D;
  if (M < 50) throw std::invalid_argument("train: " + std::to_string(M) + " samples is too few (need at least 50)");
  for (const auto& s : samples)
    if (static_cast<int>(s.eri.size()) != P)
      throw std::invalid_argument("train: a sample has " + std::to_string(s.eri.size()) + " inputs, expected " +
                                  std::to_string(P) + " (mask pixels plus flow features)");
  for (const auto& r : cfg.regions)
    if (r.flow && D == 0) throw std::invalid_argument("train: region " + r.name + " is the flow, but no flow was measured");
  auto say = [&](const std::string& s) {
    if (cfg.progress) cfg.progress(s);
  };

  // ---- PCA, eq. 4-7, per region ---------------------------------------------------------
  // The paper computes one eigen-ERI space for the whole face. Here each face region (the
  // upper face: brows, lids; the lower face: cheeks, mouth, jaw) gets its own, in the
  // spirit of partial ERIs (Jiang et al. 2004, the paper's reference [11]): an SVR then sees
  // only the variation of the region its FAP moves, not that of the rest of the face.
  const std::vector<int> pcaIdx = spread(M, cfg.pcaSamples);
  const int Mp = static_cast<int>(pcaIdx.size());
  Eigen::VectorXd psi = Eigen::VectorXd::Zero(P);
  for (const auto& s : samples)
    for (int i = 0; i < P; ++i) psi[i] += s.eri[static_cast<size_t>(i)];
  psi /= M;
  struct RegionBasis {
    std::vector<Eigen::VectorXd> u;  // full-length (P) unit vectors, zero outside the region
    std::vector<double> ev;          // kept eigenvalues
    std::vector<double> all;         // all eigenvalues
    double kept = 0;
  };
  std::vector<RegionBasis> rb(cfg.regions.size());
  int J = 0;
  double keptSum = 0, totalSum = 0;
  for (size_t r = 0; r < cfg.regions.size(); ++r) {
    std::vector<int> px;
    const FaceRegion& reg = cfg.regions[r];
    if (reg.flow) {
      for (int i = E; i < P; ++i) px.push_back(i);
    } else {
      for (int i = 0; i < E; ++i) {
        const int y = mask[static_cast<size_t>(i)] / g.width, x = mask[static_cast<size_t>(i)] % g.width;
        if (y >= reg.rowBegin && y < reg.rowEnd && x >= reg.colBegin && (reg.colEnd <= 0 || x < reg.colEnd))
          px.push_back(i);
      }
    }
    const int Pr = static_cast<int>(px.size());
    Eigen::MatrixXd A(Pr, Mp);
    for (int k = 0; k < Mp; ++k)
      for (int i = 0; i < Pr; ++i)
        A(i, k) = samples[static_cast<size_t>(pcaIdx[static_cast<size_t>(k)])].eri[static_cast<size_t>(px[static_cast<size_t>(i)])] -
                  psi[px[static_cast<size_t>(i)]];
    // Eigenvectors of A^T A (M x M) map to those of A A^T through A.
    Eigen::MatrixXd L = A.transpose() * A / Mp;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(L);
    const Eigen::VectorXd ev = es.eigenvalues().reverse();
    const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse();
    const double total = std::max(ev.sum(), 1e-12);
    int Jr = 0;
    double cum = 0;
    while (Jr < static_cast<int>(ev.size()) && Jr < cfg.maxJ) {
      cum += std::max(0.0, ev[Jr]);
      ++Jr;
      if (cum / total > (cfg.regions[r].theta > 0 ? cfg.regions[r].theta : cfg.theta)) break;
    }
    for (int j = 0; j < Jr; ++j) {
      Eigen::VectorXd u = A * V.col(j);
      u /= std::max(u.norm(), 1e-12);
      Eigen::VectorXd full = Eigen::VectorXd::Zero(P);
      for (int i = 0; i < Pr; ++i) full[px[static_cast<size_t>(i)]] = u[i];
      rb[r].u.push_back(full);
      rb[r].ev.push_back(ev[j]);
    }
    rb[r].all.assign(ev.data(), ev.data() + ev.size());
    report.regionEigenvalues.push_back(rb[r].all);
    report.regionJ.push_back(Jr);
    report.regionNames.push_back(cfg.regions[r].name);
    rb[r].kept = cum / total;
    keptSum += cum;
    totalSum += total;
    J += Jr;
    say("PCA " + cfg.regions[r].name + ": " + std::to_string(Mp) + (reg.flow ? " flow fields of " : " ERIs of ") +
        std::to_string(Pr) + (reg.flow ? " features" : " pixels") + " (M x M trick): J = " + std::to_string(Jr) + " keep " + std::to_string(100 * cum / total) +
        " % of the variance");
  }
  report.J = J;
  report.varianceKept = keptSum / std::max(totalSum, 1e-12);
  report.eigenvalues = rb.empty() ? std::vector<double>{} : rb[0].all;

  EriModel m;
  m.geometry = g;
  m.mask = mask;
  m.flowDims = D;
  if (flow) m.flow = *flow;
  auto& b = m.basis;
  b.dims = P;
  b.count = J;
  b.theta = cfg.theta;
  b.varianceKept = static_cast<float>(report.varianceKept);
  b.eigenvalues.assign(report.eigenvalues.begin(), report.eigenvalues.end());
  b.psiQ12.resize(static_cast<size_t>(P));
  for (int i = 0; i < E; ++i) b.psiQ12[static_cast<size_t>(i)] = static_cast<int16_t>(std::lround(std::clamp(psi[i], 0.0, 4.0) * 4096));
  for (int i = E; i < P; ++i)
    b.psiQ12[static_cast<size_t>(i)] = static_cast<int16_t>(std::lround(std::clamp<double>(psi[i], -kFlowClamp, kFlowClamp) * kFlowOne));
  b.basisQ14.resize(static_cast<size_t>(P) * J);
  b.basisScale.resize(static_cast<size_t>(J));
  b.sigma.resize(static_cast<size_t>(J));
  b.toFeature.resize(static_cast<size_t>(J));
  std::vector<int> regionBegin, regionCount;
  int j = 0;
  for (size_t r = 0; r < rb.size(); ++r) {
    const RegionBasis& reg = rb[r];
    // The input's fixed-point unit: 4096 per ERI ratio, kFlowOne per patch pixel of flow.
    const double inputOne = cfg.regions[r].flow ? kFlowOne : 4096.0;
    regionBegin.push_back(j);
    regionCount.push_back(static_cast<int>(reg.u.size()));
    for (size_t k = 0; k < reg.u.size(); ++k, ++j) {
      const Eigen::VectorXd& u = reg.u[k];
      const double mx = std::max(u.cwiseAbs().maxCoeff(), 1e-12);
      const double scale = mx / 16383.0;
      b.basisScale[static_cast<size_t>(j)] = static_cast<float>(scale);
      for (int i = 0; i < P; ++i) b.basisQ14[static_cast<size_t>(j) * P + i] = static_cast<int16_t>(std::lround(u[i] / scale));
      // Whitened: each feature has unit variance over the training ERIs (measured better on
      // held-out identities than a common scale, mean r 0.79 against 0.78).
      b.sigma[static_cast<size_t>(j)] = static_cast<float>(std::sqrt(std::max(reg.ev[k], 1e-12)));
      // acc = sum(d_q * B_q14) = one / scale * y (one: the input's unit); feature_q12 =
      //     4096 y / sigma = acc * scale * 4096 / (one * sigma); acc pre-shifted by 16.
      b.toFeature[static_cast<size_t>(j)] = Requant::of(65536.0 * scale * (4096.0 / inputOne) / b.sigma[static_cast<size_t>(j)]);
      if (report.eigenEris.size() < 8 && k < 4 && !cfg.regions[r].flow)
        report.eigenEris.emplace_back(u.data(), u.data() + E);
    }
  }
  // The slice of the features a region's FAPs see: its own eigen-ERIs, or with allFeatures
  // those of every region up to and including its own (regions are laid out in order).
  auto featureSlice = [&](int region) {
    const auto r = static_cast<size_t>(region);
    if (cfg.regions[r].allFeatures) return std::pair<int, int>{0, regionBegin[r] + regionCount[r]};
    if (cfg.regions[r].withPrevious && r > 0)
      return std::pair<int, int>{regionBegin[r - 1], regionCount[r - 1] + regionCount[r]};
    return std::pair<int, int>{regionBegin[r], regionCount[r]};
  };

  // ---- features of every sample, as the fixed-point device will see them -----------------
  // Features are computed from the quantised basis so that the SVR is trained on what the
  // device computes.
  std::vector<float> Z(static_cast<size_t>(M) * J);
  std::vector<float> eriTmp(static_cast<size_t>(P));
  for (int k = 0; k < M; ++k) {
    projectFloat(m, samples[static_cast<size_t>(k)].eri, std::span<float>(&Z[static_cast<size_t>(k) * J], static_cast<size_t>(J)));
    for (int j = 0; j < J; ++j) Z[static_cast<size_t>(k) * J + j] = std::clamp(Z[static_cast<size_t>(k) * J + j], -7.99f, 7.99f);
  }

  // ---- one SVR per FAP, eq. 9-12 -----------------------------------------------------------
  // The samples each region's SVRs train on (support vectors are indices into these).
  std::vector<std::vector<int>> svrIdx;
  for (const FaceRegion& r : cfg.regions) svrIdx.push_back(spread(M, r.svrSamples > 0 ? r.svrSamples : cfg.svrSamples));
  const std::vector<int> gridIdx = spread(M, cfg.gridSamples);
  // The region whose features each FAP's SVR sees.
  auto regionOf = [&](int fap) {
    for (size_t r = 0; r < cfg.regions.size(); ++r)
      for (int f : cfg.regions[r].faps)
        if (f == fap) return static_cast<int>(r);
    return -1;
  };
  struct Trained {
    svm_model* model = nullptr;
    SvmData data;
    FapReport rep;
    int region = 0;
  };
  std::vector<Trained> trained(cfg.faps.size());
  // Grid search: every FAP's cross-validated RMSE at every grid point.
  struct Candidate {
    FapReport rep;
    int gammaIndex = 0;
  };
  std::vector<std::vector<Candidate>> grid(cfg.faps.size());
  std::vector<double> fapSd(cfg.faps.size());
  // Gamma relative to the mean squared distance between two samples (2 x total variance;
  // whitened features have unit variance each).
  const std::vector<double> gammaSteps = {0.5, 1.0, 2.0, 4.0};
  const size_t nGammas = gammaSteps.size();
  // FAPs whose targets are the same in every sample (left and right of a symmetric motion,
  // as in synthetic data) get one SVR, trained once.
  std::vector<int> sameAs(cfg.faps.size(), -1);
  for (size_t f = 0; f < cfg.faps.size(); ++f) {
    const int region = regionOf(cfg.faps[f]);
    if (region < 0) throw std::invalid_argument("train: FAP " + std::to_string(cfg.faps[f]) + " is in no face region");
    trained[f].region = region;
    for (size_t e = 0; e < f && sameAs[f] < 0; ++e) {
      if (sameAs[e] >= 0 || trained[e].region != region) continue;
      bool same = true;
      for (int k = 0; k < M && same; ++k) same = samples[static_cast<size_t>(k)].target[f] == samples[static_cast<size_t>(k)].target[e];
      if (same) sameAs[f] = static_cast<int>(e);
    }
  }
  // The FAPs' SVRs are independent: they are trained on several threads (libsvm keeps no
  // shared state in svm_train / svm_predict), each FAP's result the same in any order.
  std::mutex sayMutex;
  auto sayLocked = [&](const std::string& m) {
    std::lock_guard<std::mutex> lock(sayMutex);
    say(m);
  };
  auto parallelFaps = [&](const std::function<void(size_t)>& work) {
    std::atomic<size_t> next{0};
    std::exception_ptr error;
    std::mutex errorMutex;
    auto worker = [&] {
      for (size_t f = next++; f < cfg.faps.size(); f = next++) {
        if (sameAs[f] >= 0) continue;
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
  };
  parallelFaps([&](size_t f) {
    const int fap = cfg.faps[f];
    const int region = trained[f].region;
    const auto [fb, fc] = featureSlice(region);
    const double meanD2 = 2.0 * fc;
    std::vector<double> gammas;
    for (double g : gammaSteps) gammas.push_back(g / meanD2);
    double mean = 0, var = 0;
    for (const auto& s : samples) mean += s.target[f];
    mean /= M;
    for (const auto& s : samples) var += (s.target[f] - mean) * (s.target[f] - mean);
    const double sd = std::max(std::sqrt(var / M), 1.0);
    fapSd[f] = sd;
    // Grid: C relative to the target's spread, gamma relative to the mean squared distance,
    // epsilon (or nu). The wider grid (C up to 32 sd, gamma up to 4 / mean d^2) kept the mean r
    // at 0.843 with 40 % fewer support vectors than C up to 16 sd.
    const std::vector<double> Cs = {sd * 2.0, sd * 8.0, sd * 32.0};
    const std::vector<double> eps = cfg.svr == "nu" ? std::vector<double>{0.0} : std::vector<double>{0.05 * sd, 0.2 * sd};
    const std::vector<double> nus = cfg.svr == "nu" ? std::vector<double>{0.3, 0.6} : std::vector<double>{0.5};
    for (double C : Cs)
      for (size_t gi = 0; gi < gammas.size(); ++gi)
        for (double e : eps)
          for (double nu : nus) {
            const double gm = gammas[gi];
            // k-fold over the grid subsample; folds by sequence so identities stay apart.
            double se = 0;
            int n = 0;
            std::vector<float> tr, pr;
            for (int fold = 0; fold < cfg.folds; ++fold) {
              SvmData train;
              std::vector<int> test;
              for (int k : gridIdx) {
                if (samples[static_cast<size_t>(k)].sequence % cfg.folds == fold) {
                  test.push_back(k);
                  continue;
                }
                train.nodes.push_back(toNodes(&Z[static_cast<size_t>(k) * J + fb], fc));
                train.y.push_back(samples[static_cast<size_t>(k)].target[f]);
              }
              if (train.nodes.empty() || test.empty()) continue;
              svm_problem prob = train.prob();
              svm_parameter par = baseParam(cfg.svr, C, gm, e, nu);
              svm_model* sm = svm_train(&prob, &par);
              for (int k : test) {
                auto nodes = toNodes(&Z[static_cast<size_t>(k) * J + fb], fc);
                const double p = svm_predict(sm, nodes.data());
                const double d = p - samples[static_cast<size_t>(k)].target[f];
                se += d * d;
                ++n;
                tr.push_back(samples[static_cast<size_t>(k)].target[f]);
                pr.push_back(static_cast<float>(p));
              }
              svm_free_and_destroy_model(&sm);
            }
            Candidate c;
            c.rep.fap = fap;
            c.rep.C = C;
            c.rep.gamma = gm;
            c.rep.epsilon = e;
            c.rep.nu = nu;
            c.rep.cvRmse = n ? std::sqrt(se / n) : 1e300;
            c.rep.cvTrue = std::move(tr);
            c.rep.cvPred = std::move(pr);
            c.gammaIndex = static_cast<int>(gi);
            grid[f].push_back(std::move(c));
          }
    sayLocked("SVR FAP " + std::to_string(fap) + ": grid searched (" + std::to_string(grid[f].size()) + " points, " +
              std::to_string(cfg.folds) + " folds)");
  });
  for (size_t f = 0; f < cfg.faps.size(); ++f)
    if (sameAs[f] >= 0) {
      grid[f] = grid[static_cast<size_t>(sameAs[f])];
      fapSd[f] = fapSd[static_cast<size_t>(sameAs[f])];
      for (auto& c : grid[f]) c.rep.fap = cfg.faps[f];
    }
  // One gamma per face region when sharing: the FAPs of a region then share one set of
  // kernel evaluations on the device (one group per region instead of one per gamma the
  // FAPs happen to pick: 2 groups instead of 4 when the default model had two regions); the
  // gamma is the one with the least summed CV RMSE / sd over the region's FAPs.
  std::vector<int> regionGamma(cfg.regions.size(), -1);
  if (cfg.shareGamma)
    for (size_t r = 0; r < cfg.regions.size(); ++r) {
      double bestScore = 1e300;
      for (size_t gi = 0; gi < nGammas; ++gi) {
        double score = 0;
        bool any = false;
        for (size_t f = 0; f < cfg.faps.size(); ++f) {
          if (trained[f].region != static_cast<int>(r)) continue;
          double b = 1e300;
          for (const auto& c : grid[f])
            if (c.gammaIndex == static_cast<int>(gi)) b = std::min(b, c.rep.cvRmse);
          score += b / fapSd[f];
          any = true;
        }
        if (any && score < bestScore) bestScore = score, regionGamma[r] = static_cast<int>(gi);
      }
    }
  parallelFaps([&](size_t f) {
    Trained& t = trained[f];
    const int want = regionGamma[static_cast<size_t>(t.region)];
    const Candidate* best = nullptr;
    for (const auto& c : grid[f])
      if ((want < 0 || c.gammaIndex == want) && (!best || c.rep.cvRmse < best->rep.cvRmse)) best = &c;
    const FapReport& rep = best->rep;
    const auto [fb, fc] = featureSlice(t.region);
    // Final model on the larger subsample.
    for (int k : svrIdx[static_cast<size_t>(t.region)]) {
      t.data.nodes.push_back(toNodes(&Z[static_cast<size_t>(k) * J + fb], fc));
      t.data.y.push_back(samples[static_cast<size_t>(k)].target[f]);
    }
    svm_problem prob = t.data.prob();
    svm_parameter par = baseParam(cfg.svr, rep.C, rep.gamma, rep.epsilon, rep.nu);
    t.model = svm_train(&prob, &par);
    t.rep = rep;
    sayLocked("SVR FAP " + std::to_string(t.rep.fap) + ": C " + std::to_string(rep.C) + ", gamma " +
              std::to_string(rep.gamma) + ", CV RMSE " + std::to_string(rep.cvRmse) + " FAPU, " +
              std::to_string(svm_get_nr_sv(t.model)) + " support vectors");
  });
  for (size_t f = 0; f < cfg.faps.size(); ++f) {
    if (sameAs[f] >= 0) {
      const Trained& twin = trained[static_cast<size_t>(sameAs[f])];
      trained[f].model = twin.model;  // shared, freed once
      trained[f].rep = twin.rep;
      trained[f].rep.fap = cfg.faps[f];
      say("SVR FAP " + std::to_string(cfg.faps[f]) + ": the same targets as FAP " +
          std::to_string(twin.rep.fap) + ", its SVR");
    }
    report.faps.push_back(trained[f].rep);
  }

  // ---- quantise: group FAPs by gamma, union of support vectors per group ------------------
  std::map<std::pair<int, double>, std::vector<size_t>> byGamma;
  for (size_t f = 0; f < trained.size(); ++f) byGamma[{trained[f].region, trained[f].rep.gamma}].push_back(f);
  for (auto& [key, members] : byGamma) {
    const auto [region, gamma] = key;
    const auto [fb, fc] = featureSlice(region);
    SvrGroup gr;
    gr.gamma = static_cast<float>(gamma);
    gr.featureBegin = fb;
    gr.featureCount = fc;
    // t_q20 = d2_q20 * gamma.
    gr.gammaQ = Requant::of(gamma);
    // Union of support vectors, identified by their training index.
    std::map<int, int> slot;
    for (size_t f : members) {
      const svm_model* sm = trained[f].model;
      std::vector<int> idx(static_cast<size_t>(svm_get_nr_sv(sm)));
      svm_get_sv_indices(const_cast<svm_model*>(sm), idx.data());
      for (int i : idx) slot.emplace(i - 1, 0);
    }
    int n = 0;
    for (auto& [i, s] : slot) s = n++;
    gr.count = n;
    gr.svQ10.resize(static_cast<size_t>(n) * fc);
    for (auto& [i, s] : slot) {
      const int k = svrIdx[static_cast<size_t>(region)][static_cast<size_t>(i)];
      for (int jj = 0; jj < fc; ++jj)
        gr.svQ10[static_cast<size_t>(s) * fc + jj] = static_cast<int16_t>(std::lround(Z[static_cast<size_t>(k) * J + fb + jj] * 1024));
    }
    for (size_t f : members) {
      const svm_model* sm = trained[f].model;
      const int nsv = svm_get_nr_sv(sm);
      std::vector<int> idx(static_cast<size_t>(nsv));
      svm_get_sv_indices(const_cast<svm_model*>(sm), idx.data());
      SvrFap sf;
      sf.fap = trained[f].rep.fap;
      sf.supportVectors = nsv;
      std::vector<double> coef(static_cast<size_t>(n), 0.0);
      double mx = 1e-12;
      for (int s = 0; s < nsv; ++s) {
        const double c = sm->sv_coef[0][s];
        coef[static_cast<size_t>(slot[idx[static_cast<size_t>(s)] - 1])] = c;
        mx = std::max(mx, std::fabs(c));
      }
      sf.coefScale = static_cast<float>(mx / (1 << 23));
      sf.coefQ.resize(static_cast<size_t>(n));
      for (int s = 0; s < n; ++s) sf.coefQ[static_cast<size_t>(s)] = static_cast<int32_t>(std::lround(coef[static_cast<size_t>(s)] / sf.coefScale));
      sf.bias = static_cast<float>(-sm->rho[0]);
      sf.C = trained[f].rep.C;
      sf.epsilon = trained[f].rep.epsilon;
      sf.nu = trained[f].rep.nu;
      sf.cvRmse = static_cast<float>(trained[f].rep.cvRmse);
      gr.faps.push_back(std::move(sf));
    }
    m.groups.push_back(std::move(gr));
  }
  for (size_t f = 0; f < trained.size(); ++f)
    if (sameAs[f] < 0) svm_free_and_destroy_model(&trained[f].model);
  m.svrType = cfg.svr;
  return m;
}

}  // namespace eriface
