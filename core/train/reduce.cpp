#include "train/reduce.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace eriface {

namespace {

using Mat = Eigen::MatrixXd;

// Rows of the samples' features of the group's slice.
Mat featureRows(const std::vector<std::vector<float>>& z, const SvrGroup& g) {
  Mat Z(static_cast<Eigen::Index>(z.size()), g.featureCount);
  for (size_t i = 0; i < z.size(); ++i)
    for (int j = 0; j < g.featureCount; ++j)
      Z(static_cast<Eigen::Index>(i), j) = z[i][static_cast<size_t>(g.featureBegin + j)];
  return Z;
}

// The group's support vectors (rows), as the engine reads them (Q10).
Mat supportRows(const SvrGroup& g) {
  Mat S(g.count, g.featureCount);
  for (int s = 0; s < g.count; ++s)
    for (int j = 0; j < g.featureCount; ++j)
      S(s, j) = g.svQ10[static_cast<size_t>(s) * static_cast<size_t>(g.featureCount) + static_cast<size_t>(j)] / 1024.0;
  return S;
}

// exp(-gamma |z_i - s_k|^2) for every sample row i and centre row k.
Mat kernel(const Mat& Z, const Mat& S, double gamma) {
  const Eigen::VectorXd zz = Z.rowwise().squaredNorm(), ss = S.rowwise().squaredNorm();
  Mat K = -2.0 * Z * S.transpose();
  K.colwise() += zz;
  K.rowwise() += ss.transpose();
  return (-gamma * K.array().max(0.0)).exp().matrix();
}

// Coefficients (count x FAPs) and biases of the group.
Mat coefficients(const SvrGroup& g) {
  Mat A(g.count, static_cast<Eigen::Index>(g.faps.size()));
  for (size_t f = 0; f < g.faps.size(); ++f)
    for (int s = 0; s < g.count; ++s)
      A(s, static_cast<Eigen::Index>(f)) =
          g.faps[f].coefQ[static_cast<size_t>(s)] * static_cast<double>(g.faps[f].coefScale);
  return A;
}

// The kept support vectors, then the budget filled by importance or spread.
std::vector<int> chooseCentres(const SvrGroup& g, const Mat& A, int budget, const std::string& how,
                               const std::vector<int>& keep) {
  std::vector<char> taken(static_cast<size_t>(g.count), 0);
  std::vector<int> out;
  for (int k : keep)
    if (k >= 0 && k < g.count && !taken[static_cast<size_t>(k)]) taken[static_cast<size_t>(k)] = 1, out.push_back(k);
  std::vector<int> order(static_cast<size_t>(g.count));
  std::iota(order.begin(), order.end(), 0);
  if (how == "spread") {  // evenly over the support vectors not already kept
    std::vector<int> free;
    for (int k = 0; k < g.count; ++k)
      if (!taken[static_cast<size_t>(k)]) free.push_back(k);
    const long rest = budget - static_cast<long>(out.size());
    order.clear();
    for (long k = 0; k < rest && !free.empty(); ++k)
      order.push_back(free[static_cast<size_t>(k * static_cast<long>(free.size()) / rest)]);
  } else {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(g.count);
    for (Eigen::Index f = 0; f < A.cols(); ++f) {
      const double mx = std::max(A.col(f).cwiseAbs().maxCoeff(), 1e-300);
      w += A.col(f).cwiseAbs() / mx;
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return w[a] > w[b]; });
  }
  for (int k : order) {
    if (static_cast<int>(out.size()) >= budget) break;
    if (!taken[static_cast<size_t>(k)]) taken[static_cast<size_t>(k)] = 1, out.push_back(k);
  }
  std::sort(out.begin(), out.end());  // keep the stored order
  return out;
}

// The group with only `keep` as support vectors and coefficients beta (keep x FAPs).
void rewriteGroup(SvrGroup& g, const std::vector<int>& keep, const Mat& beta) {
  const size_t F = static_cast<size_t>(g.featureCount);
  std::vector<int16_t> sv(keep.size() * F);
  for (size_t k = 0; k < keep.size(); ++k)
    std::copy_n(g.svQ10.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(keep[k]) * F), F,
                sv.begin() + static_cast<std::ptrdiff_t>(k * F));
  g.svQ10 = std::move(sv);
  g.count = static_cast<int>(keep.size());
  for (size_t f = 0; f < g.faps.size(); ++f) {
    SvrFap& sf = g.faps[f];
    const double mx = std::max(beta.col(static_cast<Eigen::Index>(f)).cwiseAbs().maxCoeff(), 1e-12);
    sf.coefScale = static_cast<float>(mx / (1 << 23));
    sf.coefQ.assign(keep.size(), 0);
    sf.supportVectors = 0;
    for (size_t k = 0; k < keep.size(); ++k) {
      sf.coefQ[k] = static_cast<int32_t>(
          std::lround(beta(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(f)) / sf.coefScale));
      if (sf.coefQ[k] != 0) ++sf.supportVectors;
    }
  }
}

double rms(const Eigen::VectorXd& v) {
  return v.size() ? std::sqrt(v.squaredNorm() / static_cast<double>(v.size())) : 0;
}

// (G + lambda I) beta = rhs, lambda = ridge x the mean of G's diagonal: the weighted least
// squares of every fit here (G = K^T W K, rhs = K^T W y).
Mat ridgeSolve(Mat G, const Mat& rhs, double ridge) {
  G.diagonal().array() += ridge * G.diagonal().mean();
  return G.llt().solve(rhs);
}

// Greedy selection (a batched kernel matching pursuit): from the kept support vectors, each
// round refits the chosen centres by weighted least squares and adds the candidates whose
// kernel column best explains what is left (summed over the group's FAPs, each scaled by its
// spread), a sixteenth of the budget at a time. Kall: every sample against every support
// vector; Y: the full model's outputs. Returns the chosen (stored order) and their weights.
struct Greedy {
  std::vector<int> keep;
  Mat beta;
};

Greedy greedyCentres(const Mat& Kall, const Mat& Y, const Eigen::VectorXd& w, int budget, double ridge,
                     const std::vector<int>& must) {
  const Eigen::Index n = Kall.rows(), m = Kall.cols(), nf = Y.cols();
  Eigen::VectorXd sd(nf);
  for (Eigen::Index f = 0; f < nf; ++f) sd[f] = std::max(rms((Y.col(f).array() - Y.col(f).mean()).matrix()), 1e-9);
  const Mat Ys = Y * sd.cwiseInverse().asDiagonal();
  const Eigen::VectorXd colNorm = (Kall.array().square().colwise() * w.array()).colwise().sum().transpose();
  std::vector<char> taken(static_cast<size_t>(m), 0);
  std::vector<int> chosen;
  for (int k : must)
    if (k >= 0 && k < m && !taken[static_cast<size_t>(k)]) taken[static_cast<size_t>(k)] = 1, chosen.push_back(k);
  Mat Kc(n, budget), G = Mat::Zero(budget, budget), B = Mat::Zero(budget, nf);
  const Mat WYs = w.asDiagonal() * Ys;
  int filled = 0;
  const auto add = [&](const std::vector<int>& cols) {
    const auto c0 = static_cast<Eigen::Index>(filled), nb = static_cast<Eigen::Index>(cols.size());
    for (Eigen::Index j = 0; j < nb; ++j) Kc.col(c0 + j) = Kall.col(cols[static_cast<size_t>(j)]);
    const Mat WKn = w.asDiagonal() * Kc.middleCols(c0, nb);
    G.block(0, c0, c0 + nb, nb) = Kc.leftCols(c0 + nb).transpose() * WKn;
    G.block(c0, 0, nb, c0) = G.block(0, c0, c0, nb).transpose();
    B.middleRows(c0, nb) = Kc.middleCols(c0, nb).transpose() * WYs;
    filled += static_cast<int>(nb);
  };
  const auto solve = [&]() {
    const auto c = static_cast<Eigen::Index>(filled);
    return ridgeSolve(G.topLeftCorner(c, c), B.topRows(c), ridge);
  };
  if (!chosen.empty()) add(chosen);
  const int step = std::max(1, budget / 16);
  while (filled < budget) {
    const Mat R = filled ? Mat(Ys - Kc.leftCols(filled) * solve()) : Ys;
    const Mat C = Kall.transpose() * (w.asDiagonal() * R);  // m x nf
    const Eigen::VectorXd score = C.rowwise().squaredNorm().cwiseQuotient(colNorm.cwiseMax(1e-300));
    std::vector<int> order;
    for (int k = 0; k < m; ++k)
      if (!taken[static_cast<size_t>(k)]) order.push_back(k);
    const auto nb = static_cast<size_t>(std::min<long>(step, budget - filled));
    if (order.empty()) break;
    const auto mid = order.begin() + static_cast<std::ptrdiff_t>(std::min(nb, order.size()));
    std::partial_sort(order.begin(), mid, order.end(), [&](int a, int b) { return score[a] > score[b]; });
    order.erase(mid, order.end());
    for (int k : order) taken[static_cast<size_t>(k)] = 1;
    add(order);
    chosen.insert(chosen.end(), order.begin(), order.end());
  }
  // Back to the outputs' own units, the centres in the stored order.
  const Mat beta = solve() * sd.asDiagonal();
  std::vector<size_t> idx(chosen.size());
  std::iota(idx.begin(), idx.end(), size_t{0});
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return chosen[a] < chosen[b]; });
  Greedy out;
  out.beta.resize(static_cast<Eigen::Index>(chosen.size()), nf);
  for (size_t r = 0; r < idx.size(); ++r) {
    out.keep.push_back(chosen[idx[r]]);
    out.beta.row(static_cast<Eigen::Index>(r)) = beta.row(static_cast<Eigen::Index>(idx[r]));
  }
  return out;
}

}  // namespace

std::vector<ReduceGroupReport> reduceSupportSets(EriModel& m, const std::vector<std::vector<float>>& fit,
                                                 const std::vector<std::vector<float>>& heldOut,
                                                 const ReduceConfig& cfg, const std::vector<float>& fitWeight) {
  if (!fitWeight.empty() && fitWeight.size() != fit.size())
    throw std::invalid_argument("reduce: " + std::to_string(fitWeight.size()) + " weights for " +
                                std::to_string(fit.size()) + " samples");
  if (!cfg.keep.empty() && cfg.keep.size() != m.groups.size())
    throw std::invalid_argument("reduce: kept support vectors for " + std::to_string(cfg.keep.size()) +
                                " groups, the model has " + std::to_string(m.groups.size()));
  if (cfg.budgets.size() != 1 && cfg.budgets.size() != m.groups.size())
    throw std::invalid_argument("reduce: the budget takes one value or one per SVR group (" +
                                std::to_string(m.groups.size()) + "), not " + std::to_string(cfg.budgets.size()));
  if (cfg.select != "importance" && cfg.select != "spread" && cfg.select != "greedy")
    throw std::invalid_argument("reduce: centres are chosen by importance, spread or greedy, not '" + cfg.select + "'");
  for (const auto* set : {&fit, &heldOut})
    for (const auto& z : *set)
      if (static_cast<int>(z.size()) != m.basis.count)
        throw std::invalid_argument("reduce: a sample has " + std::to_string(z.size()) + " features, the model " +
                                    std::to_string(m.basis.count));
  std::vector<ReduceGroupReport> out;
  for (size_t gi = 0; gi < m.groups.size(); ++gi) {
    SvrGroup& g = m.groups[gi];
    const int budget = cfg.budgets.size() == 1 ? cfg.budgets[0] : cfg.budgets[gi];
    ReduceGroupReport rep;
    rep.before = g.count;
    if (budget <= 0 || budget >= g.count) {
      rep.after = g.count;
      out.push_back(rep);
      continue;
    }
    if (static_cast<int>(fit.size()) < 2 * budget)
      throw std::invalid_argument("reduce: " + std::to_string(fit.size()) + " samples cannot fit " +
                                  std::to_string(budget) + " centres (need at least twice as many)");
    const Mat S = supportRows(g), A = coefficients(g);
    const Mat Zf = featureRows(fit, g), Zh = featureRows(heldOut, g);
    const std::vector<int> none;
    const std::vector<int>& must = cfg.keep.empty() ? none : cfg.keep[gi];
    if (static_cast<int>(must.size()) > budget)
      throw std::invalid_argument("reduce: group " + std::to_string(gi) + " must keep " + std::to_string(must.size()) +
                                  " support vectors, more than its budget of " + std::to_string(budget));
    Eigen::VectorXd w = Eigen::VectorXd::Ones(Zf.rows());
    for (size_t i = 0; i < fitWeight.size(); ++i) w[static_cast<Eigen::Index>(i)] = fitWeight[i];
    const Mat Yh = kernel(Zh, S, g.gamma) * A;  // the full model, less its bias
    Mat Kall = kernel(Zf, S, g.gamma);
    const Mat Yf = Kall * A;
    const bool greedy = cfg.select == "greedy";
    std::vector<int> keep;
    Mat beta;
    if (greedy) {
      Greedy gr = greedyCentres(Kall, Yf, w, budget, cfg.ridge, must);
      keep = std::move(gr.keep);
      beta = std::move(gr.beta);
    } else {
      keep = chooseCentres(g, A, budget, cfg.select, must);
    }
    Kall.resize(0, 0);  // the largest matrix here, gone before the centres' kernels
    Mat C(static_cast<Eigen::Index>(keep.size()), g.featureCount);
    for (size_t k = 0; k < keep.size(); ++k) C.row(static_cast<Eigen::Index>(k)) = S.row(keep[k]);
    const Mat Kf = kernel(Zf, C, g.gamma), Kh = kernel(Zh, C, g.gamma);
    if (!greedy) {  // weighted least squares: K^T W K beta = K^T W y
      const Mat WK = w.asDiagonal() * Kf;
      beta = ridgeSolve(Kf.transpose() * WK, WK.transpose() * Yf, cfg.ridge);
    }
    const Mat Rf = Kf * beta - Yf, Rh = Kh * beta - Yh;
    for (size_t f = 0; f < g.faps.size(); ++f) {
      const auto c = static_cast<Eigen::Index>(f);
      ReduceFapReport fr;
      fr.fap = g.faps[f].fap;
      fr.fitRmse = rms(Rf.col(c));
      fr.heldOutRmse = rms(Rh.col(c));
      const Eigen::VectorXd y = Yh.col(c).array() - Yh.col(c).mean();
      fr.outputSd = rms(y);
      rep.faps.push_back(fr);
    }
    rewriteGroup(g, keep, beta);
    rep.after = g.count;
    out.push_back(rep);
  }
  return out;
}

}  // namespace eriface
