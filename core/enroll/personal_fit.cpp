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

  // Gram matrices per step (each fold leaves one step out), shared by every FAP.
  const size_t S = D.steps.size();
  std::vector<Mat> gS(S, Mat::Zero(1 + d, 1 + d));
  std::vector<Mat> cS(S, Mat::Zero(1 + d, nf));
  for (size_t s = 0; s < S; ++s) {
    std::vector<int> rows;
    for (int i = 0; i < n; ++i)
      if (D.step[static_cast<size_t>(i)] == D.steps[s]) rows.push_back(i);
    Mat xs(static_cast<int>(rows.size()), 1 + d), ys(static_cast<int>(rows.size()), nf);
    for (size_t r = 0; r < rows.size(); ++r) {
      xs.row(static_cast<int>(r)) = D.x.row(rows[r]);
      ys.row(static_cast<int>(r)) = y.row(rows[r]);
    }
    gS[s] = xs.transpose() * xs;
    cS[s] = xs.transpose() * ys;
  }
  Mat gAll = Mat::Zero(1 + d, 1 + d), cAll = Mat::Zero(1 + d, nf);
  for (size_t s = 0; s < S; ++s) {
    gAll += gS[s];
    cAll += cS[s];
  }
  std::vector<int> all(static_cast<size_t>(1 + d));
  for (int j = 0; j <= d; ++j) all[static_cast<size_t>(j)] = j;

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
    const std::vector<int> rescale = {0, gcol};
    // Candidates: the rescale alone (lambda = inf), then each ridge over every input.
    const int nc = 1 + static_cast<int>(p.ridges.size());
    std::vector<double> sse(static_cast<size_t>(nc), 0.0);
    double genericSse = 0;
    for (size_t s = 0; s < S; ++s) {
      const Mat g = gAll - gS[s];
      const Vec c = cAll.col(f) - cS[s].col(f);
      const double nTrain = g(0, 0);
      if (nTrain < 2) continue;
      std::vector<Vec> w(static_cast<size_t>(nc));
      w[0] = Vec::Zero(1 + d);
      const Vec w0 = solve(g, c, rescale, gcol, 0);
      w[0](0) = w0(0);
      w[0](gcol) = w0(1);
      for (size_t r = 0; r < p.ridges.size(); ++r) w[r + 1] = solve(g, c, all, gcol, p.ridges[r] * nTrain);
      for (int i = 0; i < n; ++i) {
        if (D.step[static_cast<size_t>(i)] != D.steps[s]) continue;
        for (int k = 0; k < nc; ++k) {
          const double e = D.x.row(i).dot(w[static_cast<size_t>(k)]) - y(i, f);
          sse[static_cast<size_t>(k)] += e * e;
        }
        const double g0 = D.x(i, gcol) * D.sd(gcol - 1) + D.mean(gcol - 1);
        genericSse += (g0 - y(i, f)) * (g0 - y(i, f));
      }
    }
    int best = static_cast<int>(std::min_element(sse.begin(), sse.end()) - sse.begin());
    // The correction must earn its place: its cross-validated error a clear margin below
    // the rescale's (squared errors).
    if (best != 0 && sse[static_cast<size_t>(best)] > p.margin * p.margin * sse[0]) best = 0;
    Vec w = Vec::Zero(1 + d);
    if (best == 0) {
      const Vec w0 = solve(gAll, cAll.col(f), rescale, gcol, 0);
      w(0) = w0(0);
      w(gcol) = w0(1);
    } else {
      w = solve(gAll, cAll.col(f), all, gcol, p.ridges[static_cast<size_t>(best - 1)] * n);
    }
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
    o.cvRmse = static_cast<float>(std::sqrt(sse[static_cast<size_t>(best)] / n));
    o.rescaleCvRmse = static_cast<float>(std::sqrt(sse[0] / n));
    o.ridge = best == 0 ? 0.0f : static_cast<float>(p.ridges[static_cast<size_t>(best - 1)]);
    rep.cvRmse += o.cvRmse;
    rep.rescaleCvRmse += o.rescaleCvRmse;
    rep.genericCvRmse += std::sqrt(genericSse / n);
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
