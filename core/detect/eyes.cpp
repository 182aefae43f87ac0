#include "detect/eyes.hpp"

#include <algorithm>
#include <cmath>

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

}  // namespace

EyeLocator::EyeLocator(const EyeLayout& layout) : layout_(layout) {}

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
  int best = 0;
  float bestScore = -1;
  for (int cj = 1; cj < H - 1; ++cj)
    for (int ci = 1; ci < W - 1; ++ci) {
      float acc = 0;
      for (int s = 0; s < ns; ++s) {
        const int k = strong_[static_cast<size_t>(s)];
        const float dx = static_cast<float>(k % W - ci) * sx, dy = static_cast<float>(k / W - cj) * sy;
        const float d2 = dx * dx + dy * dy;
        if (d2 == 0.f) continue;
        const float dot = (dx * gx_[static_cast<size_t>(k)] + dy * gy_[static_cast<size_t>(k)]) / std::sqrt(d2);
        if (dot > 0) acc += dot * dot;
      }
      const size_t c = static_cast<size_t>(cj * W + ci);
      // A broad Gaussian prior around the expected position keeps a closed eye from
      // handing the optimum to the brow above it.
      const float px = (static_cast<float>(ci) - 0.5f * (W - 1)) / (0.5f * W);
      const float py = (static_cast<float>(cj) - 0.5f * (H - 1)) / (0.5f * H);
      const float prior = std::exp(-(px * px + py * py));
      score_[c] = ns > 0 ? prior * weight_[c] / 255.f * acc / static_cast<float>(ns) : 0.f;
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
