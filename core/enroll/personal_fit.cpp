#include "enroll/personal_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace eriface {
namespace {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

// The recorder's frames as real inputs, standardised: column 0 is the intercept, column
// 1 + j input j of z over its sd (features / 4096, FAPs / 16 first).
struct Design {
  Mat x;                   // n x (1 + d)
  Vec mean, sd;            // per input (d)
  std::vector<int> step;   // per row
  std::vector<int> steps;  // the distinct steps, ascending
};

Design design(const PersonalModel& layout, const EnrollmentRecorder& rec) {
  const int n = rec.frames();
  const int d = static_cast<int>(layout.inputs());
  Design D;
  D.x.resize(n, 1 + d);
  for (int i = 0; i < n; ++i) {
    const auto z = rec.z(i);
    D.x(i, 0) = 1;
    for (int j = 0; j < d; ++j)
      D.x(i, 1 + j) = j < layout.featureCount ? z[static_cast<size_t>(j)] / 4096.0 : z[static_cast<size_t>(j)] / 16.0;
    D.step.push_back(rec.step(i));
    if (D.steps.empty() || D.steps.back() != rec.step(i)) D.steps.push_back(rec.step(i));
  }
  D.mean = D.x.rightCols(d).colwise().mean().transpose();
  D.sd.resize(d);
  for (int j = 0; j < d; ++j) {
    const double s = std::sqrt((D.x.col(1 + j).array() - D.mean(j)).square().mean());
    D.sd(j) = s > 1e-6 ? s : 1.0;
    D.x.col(1 + j) = (D.x.col(1 + j).array() - D.mean(j)) / D.sd(j);
  }
  return D;
}

// The ridge solution over the columns in `cols` (column 0 and `free` unpenalised).
Vec solve(const Mat& gram, const Vec& rhs, const std::vector<int>& cols, int free, double lambda) {
  const int m = static_cast<int>(cols.size());
  Mat a(m, m);
  Vec b(m);
  for (int r = 0; r < m; ++r) {
    b(r) = rhs(cols[static_cast<size_t>(r)]);
    for (int c = 0; c < m; ++c) a(r, c) = gram(cols[static_cast<size_t>(r)], cols[static_cast<size_t>(c)]);
    if (cols[static_cast<size_t>(r)] != 0 && cols[static_cast<size_t>(r)] != free) a(r, r) += lambda;
  }
  a.diagonal().array() += 1e-9 * (a.diagonal().array().abs().maxCoeff() + 1);
  return a.ldlt().solve(b);
}

// Sums of x'x and x'y over the recorder's frames, by the two validation schemes: per
// expression (leave one expression out: does a correction carry to an expression it has
// not seen?) and per half of every expression's frames (the first against the second:
// does a gain and offset learnt on these expressions hold on other frames of them?).
struct Grams {
  std::vector<Mat> gS, cS;  // per step
  Mat gH[2], cH[2];         // per half
  Mat gAll, cAll;
  std::vector<int> half;  // per row
};

Grams grams(const Design& D, const Mat& y) {
  const int n = static_cast<int>(D.x.rows()), k = static_cast<int>(D.x.cols()), nf = static_cast<int>(y.cols());
  Grams G;
  G.half.assign(static_cast<size_t>(n), 0);
  for (auto& m : G.gH) m = Mat::Zero(k, k);
  for (auto& m : G.cH) m = Mat::Zero(k, nf);
  for (const int step : D.steps) {
    std::vector<int> rows;
    for (int i = 0; i < n; ++i)
      if (D.step[static_cast<size_t>(i)] == step) rows.push_back(i);
    Mat gs = Mat::Zero(k, k), cs = Mat::Zero(k, nf);
    for (size_t r = 0; r < rows.size(); ++r) {
      const int h = 2 * r >= rows.size() ? 1 : 0;
      G.half[static_cast<size_t>(rows[r])] = h;
      const Vec xs = D.x.row(rows[r]).transpose();
      const Mat xx = xs * xs.transpose(), xy = xs * y.row(rows[r]);
      gs += xx;
      cs += xy;
      G.gH[h] += xx;
      G.cH[h] += xy;
    }
    G.gS.push_back(gs);
    G.cS.push_back(cs);
  }
  G.gAll = G.gH[0] + G.gH[1];
  G.cAll = G.cH[0] + G.cH[1];
  return G;
}

// Candidate k's weights from sums (g, c): 0 the rescale (intercept and the FAP's own
// generic estimate), k > 0 ridge k - 1 over every input.
Vec candidate(const Mat& g, const Vec& c, int k, int gcol, const PersonalFitParams& p) {
  const int cols = static_cast<int>(g.cols());
  if (k == 0) {
    const Vec w0 = solve(g, c, {0, gcol}, gcol, 0);
    Vec w = Vec::Zero(cols);
    w(0) = w0(0);
    w(gcol) = w0(1);
    return w;
  }
  std::vector<int> all(static_cast<size_t>(cols));
  for (int j = 0; j < cols; ++j) all[static_cast<size_t>(j)] = j;
  return solve(g, c, all, gcol, p.ridges[static_cast<size_t>(k - 1)] * g(0, 0));
}

// Squared errors of one FAP's candidates under both schemes, and of the generic estimate.
struct Errors {
  std::vector<double> byExpression;  // per candidate, leave one expression out
  std::vector<double> byHalf;        // per candidate, half against half
  double generic = 0;
};

Errors errors(const Design& D, const Grams& G, const Mat& y, int f, int gcol, const PersonalFitParams& p) {
  const int n = static_cast<int>(D.x.rows());
  const int nc = 1 + static_cast<int>(p.ridges.size());
  Errors E;
  E.byExpression.assign(static_cast<size_t>(nc), 0.0);
  E.byHalf.assign(static_cast<size_t>(nc), 0.0);
  const auto score = [&](const Mat& g, const Vec& c, const auto& heldOut, std::vector<double>& sse) {
    if (g(0, 0) < 2) return;
    for (int k = 0; k < nc; ++k) {
      const Vec w = candidate(g, c, k, gcol, p);
      for (int i = 0; i < n; ++i)
        if (heldOut(i)) sse[static_cast<size_t>(k)] += std::pow(D.x.row(i).dot(w) - y(i, f), 2);
    }
  };
  for (size_t s = 0; s < D.steps.size(); ++s)
    score(
        G.gAll - G.gS[s], G.cAll.col(f) - G.cS[s].col(f),
        [&](int i) { return D.step[static_cast<size_t>(i)] == D.steps[s]; }, E.byExpression);
  for (int h = 0; h < 2; ++h)
    score(
        G.gH[1 - h], G.cH[1 - h].col(f), [&](int i) { return G.half[static_cast<size_t>(i)] == h; }, E.byHalf);
  for (int i = 0; i < n; ++i) E.generic += std::pow(D.x(i, gcol) * D.sd(gcol - 1) + D.mean(gcol - 1) - y(i, f), 2);
  return E;
}

}  // namespace

PersonalModel fitPersonal(const PersonalModel& layout, const EnrollmentRecorder& rec, const PersonalFitParams& p,
                          PersonalFitReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  if (rec.frames() == 0 || rec.stepsTaken() < 2) throw std::runtime_error("enrollment: no expression to fit");
  if (rec.inputs() != layout.inputs())
    throw std::runtime_error("enrollment: the frames were recorded for another layout");
  const Design D = design(layout, rec);
  const int n = static_cast<int>(D.x.rows()), d = static_cast<int>(layout.inputs());
  const int nf = static_cast<int>(rec.faps().size());
  Mat y(n, nf);
  for (int i = 0; i < n; ++i)
    for (int f = 0; f < nf; ++f) y(i, f) = rec.label(i)[static_cast<size_t>(f)];
  const Grams G = grams(D, y);

  PersonalModel out = layout;
  out.outputs.clear();
  out.frames = n;
  out.expressions = rec.stepsTaken();
  PersonalFitReport rep;
  for (int f = 0; f < nf; ++f) {
    const int fap = rec.faps()[static_cast<size_t>(f)];
    const auto it = std::find(layout.inputFaps.begin(), layout.inputFaps.end(), fap);
    if (it == layout.inputFaps.end()) continue;  // the generic model does not estimate it
    const double labelSd = std::sqrt((y.col(f).array() - y.col(f).mean()).square().mean());
    if (labelSd < p.minLabelSd) continue;
    const int gcol = 1 + layout.featureCount + static_cast<int>(it - layout.inputFaps.begin());
    const Errors E = errors(D, G, y, f, gcol, p);
    int best =
        static_cast<int>(std::min_element(E.byExpression.begin(), E.byExpression.end()) - E.byExpression.begin());
    // A correction beyond the rescale must earn its place on expressions it has not seen: its
    // error a clear margin below the rescale's (squared errors).
    if (best != 0 && E.byExpression[static_cast<size_t>(best)] > p.margin * p.margin * E.byExpression[0]) best = 0;
    // A rescale must beat the generic estimate as it is on frames it was not fitted on.
    if (best == 0 && !(E.byHalf[0] < E.generic)) continue;
    const Vec w = candidate(G.gAll, G.cAll.col(f), best, gcol, p);
    // A rescale that turns the generic estimate round is no calibration: the generic model
    // does not see this FAP on this face, so it keeps its own estimate.
    if (!(w(gcol) > 0)) continue;
    // Back to one weight per unit of z: real input j = z_j / unit_j, standardised by mean, sd.
    PersonalOutput o;
    o.fap = fap;
    std::vector<double> wz(static_cast<size_t>(d));
    double bias = w(0), maxW = 0;
    for (int j = 0; j < d; ++j) {
      const double unit = j < layout.featureCount ? 4096.0 : 16.0;
      const double wr = w(1 + j) / D.sd(j);
      bias -= wr * D.mean(j);
      wz[static_cast<size_t>(j)] = wr / unit;
      maxW = std::max(maxW, std::fabs(wr / unit));
    }
    // The largest weight just under 2^23 in integer, at most 2^-40 per unit.
    o.shift = maxW > 0 ? std::clamp(static_cast<int>(std::floor(std::log2(8388607.0 / maxW))), 0, 40) : 40;
    o.weightQ.resize(static_cast<size_t>(d));
    for (int j = 0; j < d; ++j)
      o.weightQ[static_cast<size_t>(j)] =
          static_cast<int32_t>(std::lround(std::ldexp(wz[static_cast<size_t>(j)], o.shift)));
    o.bias = static_cast<float>(bias);
    // The errors reported are the half-against-half ones: the same frames for all three.
    o.cvRmse = static_cast<float>(std::sqrt(E.byHalf[static_cast<size_t>(best)] / n));
    o.rescaleCvRmse = static_cast<float>(std::sqrt(E.byHalf[0] / n));
    o.ridge = best == 0 ? 0.0f : static_cast<float>(p.ridges[static_cast<size_t>(best - 1)]);
    rep.cvRmse += o.cvRmse;
    rep.rescaleCvRmse += o.rescaleCvRmse;
    rep.genericCvRmse += std::sqrt(E.generic / n);
    out.outputs.push_back(std::move(o));
  }
  if (out.outputs.empty()) throw std::runtime_error("enrollment: the accepted frames moved no FAP the model estimates");
  const double k = static_cast<double>(out.outputs.size());
  rep.cvRmse /= k;
  rep.rescaleCvRmse /= k;
  rep.genericCvRmse /= k;
  rep.frames = n;
  rep.expressions = out.expressions;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return out;
}

}  // namespace eriface
