#include "detect/eyes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace eriface {

namespace {

float sample(const GreyView& f, float x, float y) {
  x = std::clamp(x, 0.f, static_cast<float>(f.width - 1));
  y = std::clamp(y, 0.f, static_cast<float>(f.height - 1));
  const int x0 = std::min(static_cast<int>(x), f.width - 2 < 0 ? 0 : f.width - 2);
  const int y0 = std::min(static_cast<int>(y), f.height - 2 < 0 ? 0 : f.height - 2);
  const float ax = x - static_cast<float>(x0), ay = y - static_cast<float>(y0);
  const uint8_t* p = f.data + static_cast<ptrdiff_t>(y0) * f.stride + x0;
  const float top = p[0] + ax * (p[1] - p[0]);
  const float bot = p[f.stride] + ax * (p[f.stride + 1] - p[f.stride]);
  return top + ay * (bot - top);
}

// Four floats in one register (GCC's and Clang's vector extension).
using F4 = float __attribute__((vector_size(16)));
using I4 = int32_t __attribute__((vector_size(16)));
F4 load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
void store4(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }
F4 abs4(F4 v) {
  const I4 mask = {0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff};
  return reinterpret_cast<F4>(reinterpret_cast<I4>(v) & mask);
}

}  // namespace

EyeLocator::EyeLocator(const EyeLayout& layout) : layout_(layout) {
  constexpr int W = kGridW, H = kGridH;
  for (int cj = 0; cj < H; ++cj)
    for (int ci = 0; ci < W; ++ci) {
      const float px = (static_cast<float>(ci) - 0.5f * (W - 1)) / (0.5f * W);
      const float py = (static_cast<float>(cj) - 0.5f * (H - 1)) / (0.5f * H);
      prior_[static_cast<size_t>(cj * W + ci)] = std::exp(-(px * px + py * py));
    }
}

// The unit vector from a candidate to a gradient's pixel for every grid offset
// (ci - gi, cj - gj), with the grid steps sx, sy in frame pixels; 0 at offset 0. Rebuilt
// only when the window's aspect changes (never, for one layout: sx / sy is fixed by it).
void EyeLocator::unitTable(float sx, float sy) {
  constexpr int W = kGridW, H = kGridH, TW = 2 * W - 1;
  const float aspect = sx / sy;
  if (aspect == tableAspect_) return;
  tableAspect_ = aspect;
  for (int oj = -(H - 1); oj <= H - 1; ++oj)
    for (int oi = -(W - 1); oi <= W - 1; ++oi) {
      // From the candidate to the pixel: minus the offset. Scaled by 1/sy: only the
      // direction counts.
      const float dx = -static_cast<float>(oi) * aspect, dy = -static_cast<float>(oj);
      const float n = std::sqrt(dx * dx + dy * dy);
      const size_t t = static_cast<size_t>((oj + H - 1) * TW + oi + W - 1);
      unitX_[t] = n > 0 ? dx / n : 0.f;
      unitY_[t] = n > 0 ? dy / n : 0.f;
    }
}

std::array<float, 3> EyeLocator::one(const GreyView& f, float cx, float cy, float w, float h) {
  constexpr int W = kGridW, H = kGridH, N = W * H;
  const float sx = w / W, sy = h / H;
  const float ox = cx - w / 2 + sx / 2, oy = cy - h / 2 + sy / 2;
  // Resample with a box of the grid step (area-like when the window is large).
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const float x = ox + i * sx, y = oy + j * sy;
      float v = sample(f, x, y);
      if (sx > 1.5f || sy > 1.5f)
        v = 0.25f *
            (v + sample(f, x - sx / 3, y - sy / 3) + sample(f, x + sx / 3, y - sy / 3) + sample(f, x, y + sy / 3));
      grey_[static_cast<size_t>(j * W + i)] = v;
    }
  // Gradients (central differences), their magnitude threshold: mean + 0.3 standard deviations.
  double msum = 0, m2 = 0;
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const size_t k = static_cast<size_t>(j * W + i);
      const float l = grey_[static_cast<size_t>(j * W + std::max(i - 1, 0))];
      const float r = grey_[static_cast<size_t>(j * W + std::min(i + 1, W - 1))];
      const float u = grey_[static_cast<size_t>(std::max(j - 1, 0) * W + i)];
      const float d = grey_[static_cast<size_t>(std::min(j + 1, H - 1) * W + i)];
      gx_[k] = 0.5f * (r - l);
      gy_[k] = 0.5f * (d - u);
      const float m = std::sqrt(gx_[k] * gx_[k] + gy_[k] * gy_[k]);
      msum += m;
      m2 += static_cast<double>(m) * m;
    }
  const double mean = msum / N, sd = std::sqrt(std::max(0.0, m2 / N - mean * mean));
  const float thr = static_cast<float>(mean + 0.3 * sd);
  int ns = 0;
  for (int k = 0; k < N; ++k) {
    const float m = std::sqrt(gx_[static_cast<size_t>(k)] * gx_[static_cast<size_t>(k)] +
                              gy_[static_cast<size_t>(k)] * gy_[static_cast<size_t>(k)]);
    if (m > thr && m > 1e-3f) {
      gx_[static_cast<size_t>(k)] /= m;
      gy_[static_cast<size_t>(k)] /= m;
      strong_[static_cast<size_t>(ns++)] = k;
    }
  }
  // Darkness weight: 255 - a 3x3 mean of the grey level (the iris is dark).
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      float s = 0;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di)
          s += grey_[static_cast<size_t>(std::clamp(j + dj, 0, H - 1) * W + std::clamp(i + di, 0, W - 1))];
      weight_[static_cast<size_t>(j * W + i)] = 255.f - s / 9.f;
    }
  // Objective: weight(c) * mean over strong gradients of max(0, d.g)^2, d the unit vector
  // from c to the gradient's pixel (in frame-pixel units, so a resampled window stays round).
  // The unit vectors depend only on the grid offset between c and the pixel and on the
  // window's aspect: a table of them replaces a square root and a division per pair, and
  // the loop runs over the candidates of a row for each gradient (contiguous in the table,
  // so the compiler vectorises it). Each candidate still sums its gradients in order.
  unitTable(sx, sy);
  std::fill(acc_.begin(), acc_.end(), 0.f);
  constexpr int TW = 2 * W - 1;
  for (int s = 0; s < ns; ++s) {
    const int k = strong_[static_cast<size_t>(s)];
    const int gi = k % W, gj = k / W;
    const float gxk = gx_[static_cast<size_t>(k)], gyk = gy_[static_cast<size_t>(k)];
    for (int cj = 1; cj < H - 1; ++cj) {
      // Offset (ci - gi, cj - gj) sits at (ci - gi + W - 1, cj - gj + H - 1) in the table.
      const size_t t = static_cast<size_t>((cj - gj + H - 1) * TW + (W - 1) - gi);
      const float* ux = unitX_.data() + t;
      const float* uy = unitY_.data() + t;
      float* a = acc_.data() + static_cast<size_t>(cj * W);
      // The whole row (the border cells too, never candidates) in vectors of 4 (the
      // compiler's vector extension: SSE2 or NEON), max(dot, 0) as (dot + |dot|) / 2,
      // which is exact.
      const F4 gx4 = {gxk, gxk, gxk, gxk}, gy4 = {gyk, gyk, gyk, gyk}, half = {0.5f, 0.5f, 0.5f, 0.5f};
      for (int ci = 0; ci < W; ci += 4) {
        const F4 dot = load4(ux + ci) * gx4 + load4(uy + ci) * gy4;
        const F4 pos = half * (dot + abs4(dot));
        store4(a + ci, load4(a + ci) + pos * pos);
      }
    }
  }
  int best = 0;
  float bestScore = -1;
  for (int cj = 1; cj < H - 1; ++cj)
    for (int ci = 1; ci < W - 1; ++ci) {
      const size_t c = static_cast<size_t>(cj * W + ci);
      // A broad Gaussian prior around the expected position keeps a closed eye from
      // handing the optimum to the brow above it.
      score_[c] = ns > 0 ? prior_[c] * weight_[c] / 255.f * acc_[c] / static_cast<float>(ns) : 0.f;
      if (score_[c] > bestScore) bestScore = score_[c], best = static_cast<int>(c);
    }
  // Sub-cell refinement: a parabola through the optimum and its neighbours on each axis.
  const int bi = best % W, bj = best / W;
  auto vertex = [](float a, float b, float c) {
    const float den = a - 2 * b + c;
    return den < -1e-9f ? std::clamp(0.5f * (a - c) / den, -0.5f, 0.5f) : 0.f;
  };
  float fi = static_cast<float>(bi), fj = static_cast<float>(bj);
  if (bi > 1 && bi < W - 2)
    fi += vertex(score_[static_cast<size_t>(best - 1)], score_[static_cast<size_t>(best)],
                 score_[static_cast<size_t>(best + 1)]);
  if (bj > 1 && bj < H - 2)
    fj += vertex(score_[static_cast<size_t>(best - W)], score_[static_cast<size_t>(best)],
                 score_[static_cast<size_t>(best + W)]);
  return {ox + fi * sx, oy + fj * sy, std::max(bestScore, 0.f)};
}

EyeEstimate EyeLocator::locate(const GreyView& frame, const Box& face) {
  const float side = static_cast<float>(std::max(face.width, face.height));
  const float w = layout_.windowWidth * side, h = layout_.windowHeight * side;
  const float y = static_cast<float>(face.y) + layout_.y * static_cast<float>(face.height);
  const auto l = one(frame, static_cast<float>(face.x) + layout_.leftX * static_cast<float>(face.width), y, w, h);
  const auto r = one(frame, static_cast<float>(face.x) + layout_.rightX * static_cast<float>(face.width), y, w, h);
  EyeEstimate e;
  e.eyes = {l[0], l[1], r[0], r[1]};
  e.leftScore = l[2];
  e.rightScore = r[2];
  return e;
}

}  // namespace eriface
