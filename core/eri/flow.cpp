// Dense flow by polynomial expansion (see flow.hpp), allocation-free after construction.
#include "eri/flow.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace eriface {

namespace {

// Inverts a symmetric positive definite 6x6 matrix by Gauss-Jordan with partial pivoting.
void invert6(double a[6][6], double out[6][6]) {
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) out[i][j] = i == j ? 1.0 : 0.0;
  for (int c = 0; c < 6; ++c) {
    int piv = c;
    for (int r = c + 1; r < 6; ++r)
      if (std::abs(a[r][c]) > std::abs(a[piv][c])) piv = r;
    for (int j = 0; j < 6; ++j) {
      std::swap(a[c][j], a[piv][j]);
      std::swap(out[c][j], out[piv][j]);
    }
    const double d = a[c][c];
    for (int j = 0; j < 6; ++j) {
      a[c][j] /= d;
      out[c][j] /= d;
    }
    for (int r = 0; r < 6; ++r) {
      if (r == c) continue;
      const double f = a[r][c];
      for (int j = 0; j < 6; ++j) {
        a[r][j] -= f * a[c][j];
        out[r][j] -= f * out[c][j];
      }
    }
  }
}

inline int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// Where a bilinear sample at (x, y) reads, the edge repeated outside; one tap serves every
// plane of the same size.
// Four floats in one register (GCC's and Clang's vector extension: SSE2 or NEON).
using F4 = float __attribute__((vector_size(16)));
inline F4 load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }

// The frame's expansion is stored with its five coefficients per pixel padded to eight.
constexpr size_t kStride = 8;

struct Tap {
  size_t i00 = 0, i01 = 0, i10 = 0, i11 = 0;
  float fx = 0, fy = 0;
  Tap(int w, int h, float x, float y) {
    x = std::clamp(x, 0.0f, static_cast<float>(w - 1));
    y = std::clamp(y, 0.0f, static_cast<float>(h - 1));
    const int x0 = std::min(static_cast<int>(x), w - 2 < 0 ? 0 : w - 2);
    const int y0 = std::min(static_cast<int>(y), h - 2 < 0 ? 0 : h - 2);
    const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
    fx = x - static_cast<float>(x0);
    fy = y - static_cast<float>(y0);
    i00 = static_cast<size_t>(y0) * w + x0;
    i01 = static_cast<size_t>(y0) * w + x1;
    i10 = static_cast<size_t>(y1) * w + x0;
    i11 = static_cast<size_t>(y1) * w + x1;
  }
  float operator()(const float* p) const {
    const float top = p[i00] + fx * (p[i01] - p[i00]);
    const float bot = p[i10] + fx * (p[i11] - p[i10]);
    return top + fy * (bot - top);
  }
  // The same for the five planes stored interleaved (kStride floats per pixel, the last
  // three unused), in vectors of four: the same arithmetic per coefficient.
  void five(const float* p, float out[8]) const {
    const F4 wx = {fx, fx, fx, fx}, wy = {fy, fy, fy, fy};
    for (int k = 0; k < 8; k += 4) {
      const F4 a = load4(p + kStride * i00 + k), b = load4(p + kStride * i01 + k);
      const F4 c = load4(p + kStride * i10 + k), d = load4(p + kStride * i11 + k);
      const F4 top = a + wx * (b - a), bot = c + wx * (d - c);
      store4(out + k, top + wy * (bot - top));
    }
  }
};

inline float sample(const float* p, int w, int h, float x, float y) { return Tap(w, h, x, y)(p); }

}  // namespace

Affine FlowPatch::toCamera(const Affine& c) const {
  Affine a(c.xu * step, c.xv * step, c.xu * u0 + c.xv * v0 + c.tx, c.yu * step, c.yv * step,
           c.yu * u0 + c.yv * v0 + c.ty);
  a.xz = c.xz;  // depth is in canonical pixels whatever the grid (the patch's depth grid)
  a.yz = c.yz;
  return a;
}

std::string FlowPatch::check() const {
  if (width < 8 || height < 8 || width > 512 || height > 512) return "patch size outside 8-512";
  if (!(step > 0) || step > 4) return "patch step outside (0, 4]";
  // The window's bounds first (then its sides cannot overflow), then whole cells in it.
  if (pool < 1 || rowBegin < 0 || colBegin < 0 || rowEnd > height || colEnd > width || rowEnd <= rowBegin ||
      colEnd <= colBegin || cellsX() < 1 || cellsY() < 1)
    return "feature window outside the patch";
  if (params.levels < 1 || params.levels > 8 || params.window < 1 || params.window > 63 || params.iterations < 1 ||
      params.iterations > 20 || params.polyRadius < 1 || params.polyRadius > 5 || !(params.polySigma > 0) ||
      !(params.regulariser >= 0))
    return "flow parameters out of range";
  if ((width >> (params.levels - 1)) < 2 * params.polyRadius + 1 ||
      (height >> (params.levels - 1)) < 2 * params.polyRadius + 1)
    return "patch too small for its pyramid";
  return {};
}

namespace {
template <typename Out, typename Conv>
void pool(const FlowPatch& p, std::span<const float> f, std::span<Out> out, Conv conv) {
  const size_t n = static_cast<size_t>(p.width) * p.height;
  const int cx = p.cellsX(), cy = p.cellsY();
  const float norm = 1.0f / static_cast<float>(p.pool * p.pool);
  for (int c = 0; c < 2; ++c)
    for (int j = 0; j < cy; ++j)
      for (int i = 0; i < cx; ++i) {
        float s = 0;
        for (int y = 0; y < p.pool; ++y) {
          const float* row =
              f.data() + c * n + static_cast<size_t>(p.rowBegin + j * p.pool + y) * p.width + p.colBegin + i * p.pool;
          for (int x = 0; x < p.pool; ++x) s += row[x];
        }
        out[static_cast<size_t>((c * cy + j) * cx + i)] = conv(std::clamp(s * norm, -kFlowClamp, kFlowClamp));
      }
}
}  // namespace

FlowPatch mouthFlowPatch() { return FlowPatch{}; }

FlowPatch upperFaceFlowPatch() {
  FlowPatch p;
  p.u0 = 6;
  p.v0 = 10;
  p.step = 1.0f;
  p.width = 52;
  p.height = 28;
  p.rowBegin = 4;
  p.rowEnd = 24;
  p.colBegin = 4;
  p.colEnd = 48;
  p.pool = 2;
  return p;
}

int flowDims(std::span<const FlowPatch> patches) {
  int n = 0;
  for (const FlowPatch& p : patches) n += p.dims();
  return n;
}

int flowPixels(std::span<const FlowPatch> patches) {
  int n = 0;
  for (const FlowPatch& p : patches) n += p.width * p.height;
  return n;
}

void flowFeatures(const FlowPatch& p, std::span<const float> flowXY, std::span<int16_t> out) {
  pool(p, flowXY, out, [](float v) { return static_cast<int16_t>(std::lround(v * kFlowOne)); });
}

void flowFeaturesFloat(const FlowPatch& p, std::span<const float> flowXY, std::span<float> out) {
  pool(p, flowXY, out, [](float v) { return v; });
}

DenseFlow::DenseFlow(int width, int height, const FlowParams& p) : p_(p) {
  if (p.levels < 1 || p.levels > 8 || p.window < 1 || p.iterations < 1 || p.polyRadius < 1 || p.polyRadius > 5 ||
      p.polySigma <= 0)
    throw std::invalid_argument("flow: bad parameters (levels 1-8, window, iterations >= 1, radius 1-5, sigma > 0)");
  const int minSide = 2 * p.polyRadius + 1;
  if ((width >> (p.levels - 1)) < minSide || (height >> (p.levels - 1)) < minSide)
    throw std::invalid_argument("flow: " + std::to_string(width) + "x" + std::to_string(height) + " is too small for " +
                                std::to_string(p.levels) + " levels");
  levels_.resize(static_cast<size_t>(p.levels));
  for (int l = 0; l < p.levels; ++l) {
    w_[l] = l == 0 ? width : w_[l - 1] / 2;
    h_[l] = l == 0 ? height : h_[l - 1] / 2;
    Level& lv = levels_[static_cast<size_t>(l)];
    lv.w = w_[l];
    lv.h = h_[l];
    const size_t n = static_cast<size_t>(lv.w) * lv.h;
    lv.img.assign(n, 0.0f);
    lv.ref.assign(5 * n, 0.0f);
    lv.cur.assign(kStride * n, 0.0f);
    lv.flow.assign(2 * n, 0.0f);
  }
  const size_t n0 = static_cast<size_t>(width) * height;
  rows_.assign(3 * n0, 0.0f);
  mats_.assign(5 * n0, 0.0f);
  tmp_.assign(n0, 0.0f);

  const int r = p.polyRadius;
  k0_.resize(static_cast<size_t>(2 * r + 1));
  k1_.resize(k0_.size());
  k2_.resize(k0_.size());
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += std::exp(-i * i / (2.0 * p.polySigma * p.polySigma));
  for (int i = -r; i <= r; ++i) {
    const double g = std::exp(-i * i / (2.0 * p.polySigma * p.polySigma)) / sum;
    k0_[static_cast<size_t>(i + r)] = static_cast<float>(g);
    k1_[static_cast<size_t>(i + r)] = static_cast<float>(g * i);
    k2_[static_cast<size_t>(i + r)] = static_cast<float>(g * i * i);
  }
  double gram[6][6] = {};
  for (int j = -r; j <= r; ++j)
    for (int i = -r; i <= r; ++i) {
      const double w = k0_[static_cast<size_t>(i + r)] * static_cast<double>(k0_[static_cast<size_t>(j + r)]);
      const double b[6] = {1.0, double(i), double(j), double(i * i), double(j * j), double(i * j)};
      for (int a = 0; a < 6; ++a)
        for (int c = 0; c < 6; ++c) gram[a][c] += w * b[a] * b[c];
    }
  invert6(gram, gi_);
  // The structure expand() relies on: no coupling outside {1, x^2, y^2} and the diagonal.
  for (int a = 0; a < 6; ++a)
    for (int c = 0; c < 6; ++c) {
      const bool block = (a == 0 || a == 3 || a == 4) && (c == 0 || c == 3 || c == 4);
      if (a != c && !block && std::abs(gi_[a][c]) > 1e-9 * std::abs(gi_[a][a]))
        throw std::logic_error("flow: the polynomial basis's Gram matrix is not block-diagonal");
    }
  colSum_.assign(static_cast<size_t>(width), 0.0);
}

void DenseFlow::pyramid(std::span<const uint8_t> img) {
  if (img.size() != static_cast<size_t>(w_[0]) * h_[0])
    throw std::invalid_argument("flow: image of " + std::to_string(img.size()) + " bytes, expected " +
                                std::to_string(w_[0] * h_[0]));
  Level& l0 = levels_[0];
  for (size_t i = 0; i < l0.img.size(); ++i) l0.img[i] = img[i];
  for (size_t l = 1; l < levels_.size(); ++l) {
    const Level& a = levels_[l - 1];
    Level& b = levels_[l];
    for (int y = 0; y < b.h; ++y)
      for (int x = 0; x < b.w; ++x) {
        const float* r0 = a.img.data() + static_cast<size_t>(2 * y) * a.w + 2 * x;
        const float* r1 = r0 + a.w;
        b.img[static_cast<size_t>(y) * b.w + x] = 0.25f * (r0[0] + r0[1] + r1[0] + r1[1]);
      }
  }
}

// The quadratic fit at every pixel, as separable correlations with g, x g and x^2 g
// (horizontal, then vertical), then the inverse Gram matrix: out = b1, b2, a11, a22, a12.
void DenseFlow::expand(const Level& lv, std::vector<float>& out, bool interleaved) {
  const int w = lv.w, h = lv.h, r = p_.polyRadius;
  const size_t n = static_cast<size_t>(w) * h;
  float* h0 = rows_.data();
  float* h1 = h0 + n;
  float* h2 = h1 + n;
  for (int y = 0; y < h; ++y) {
    const float* src = lv.img.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      float s0 = 0, s1 = 0, s2 = 0;
      for (int i = -r; i <= r; ++i) {
        const float v = src[clampi(x + i, 0, w - 1)];
        s0 += k0_[static_cast<size_t>(i + r)] * v;
        s1 += k1_[static_cast<size_t>(i + r)] * v;
        s2 += k2_[static_cast<size_t>(i + r)] * v;
      }
      const size_t o = static_cast<size_t>(y) * w + x;
      h0[o] = s0;
      h1[o] = s1;
      h2[o] = s2;
    }
  }
  // Odd moments of a symmetric applicability vanish, so the inverse Gram matrix only couples
  // (1, x^2, y^2); x, y and xy stand alone (checked at construction).
  const auto g11 = static_cast<float>(gi_[1][1]), g22 = static_cast<float>(gi_[2][2]),
             g55 = static_cast<float>(gi_[5][5]);
  const auto g30 = static_cast<float>(gi_[3][0]), g33 = static_cast<float>(gi_[3][3]),
             g34 = static_cast<float>(gi_[3][4]);
  const auto g40 = static_cast<float>(gi_[4][0]), g43 = static_cast<float>(gi_[4][3]),
             g44 = static_cast<float>(gi_[4][4]);
  float* ob1 = out.data();
  float* ob2 = ob1 + n;
  float* oa11 = ob2 + n;
  float* oa22 = oa11 + n;
  float* oa12 = oa22 + n;
  for (int y = 0; y < h; ++y) {
    const float* v0[11];
    const float* v1[11];
    const float* v2[11];
    for (int j = -r; j <= r; ++j) {
      const size_t o = static_cast<size_t>(clampi(y + j, 0, h - 1)) * w;
      v0[j + r] = h0 + o;
      v1[j + r] = h1 + o;
      v2[j + r] = h2 + o;
    }
    for (int x = 0; x < w; ++x) {
      float m0 = 0, m1 = 0, m2 = 0, m3 = 0, m4 = 0, m5 = 0;
      for (int j = 0; j <= 2 * r; ++j) {
        const float c0 = k0_[static_cast<size_t>(j)], c1 = k1_[static_cast<size_t>(j)],
                    c2 = k2_[static_cast<size_t>(j)];
        const float a = v0[j][x], b = v1[j][x], c = v2[j][x];
        m0 += c0 * a;  // 1
        m1 += c0 * b;  // x
        m2 += c1 * a;  // y
        m3 += c0 * c;  // x^2
        m4 += c2 * a;  // y^2
        m5 += c1 * b;  // xy
      }
      const size_t o = static_cast<size_t>(y) * w + x;
      const float v[5] = {g11 * m1, g22 * m2, g30 * m0 + g33 * m3 + g34 * m4, g40 * m0 + g43 * m3 + g44 * m4, g55 * m5};
      if (interleaved) {
        std::copy_n(v, 5, out.data() + kStride * o);
      } else {
        ob1[o] = v[0];
        ob2[o] = v[1];
        oa11[o] = v[2];
        oa22[o] = v[3];
        oa12[o] = v[4];
      }
    }
  }
}

void DenseFlow::setReference(std::span<const uint8_t> img) {
  pyramid(img);
  for (Level& lv : levels_) expand(lv, lv.ref, false);
}

// One update: the displacement equations at the current flow, box-averaged, solved.
void DenseFlow::update(Level& lv) {
  const int w = lv.w, h = lv.h;
  const size_t n = static_cast<size_t>(w) * h;
  const float* R = lv.ref.data();
  const float* C = lv.cur.data();
  float* dx = lv.flow.data();
  float* dy = dx + n;
  float* M = mats_.data();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t o = static_cast<size_t>(y) * w + x;
      const float u = dx[o], v = dy[o];
      const float sx = static_cast<float>(x) + u, sy = static_cast<float>(y) + v;
      // The frame's expansion at the displaced point: its five coefficients are stored
      // together per pixel, so the four taps read four short runs.
      const Tap tap(w, h, sx, sy);
      float c[8];
      tap.five(C, c);
      const float cb1 = c[0], cb2 = c[1], c11 = c[2], c22 = c[3], c12 = c[4];
      const float a11 = 0.5f * (R[2 * n + o] + c11), a22 = 0.5f * (R[3 * n + o] + c22);
      const float a12 = 0.25f * (R[4 * n + o] + c12);  // half the xy coefficient: A is symmetric
      const float db1 = -0.5f * (cb1 - R[o]) + a11 * u + a12 * v;
      const float db2 = -0.5f * (cb2 - R[n + o]) + a12 * u + a22 * v;
      M[o] = a11 * a11 + a12 * a12;
      M[n + o] = a12 * (a11 + a22);
      M[2 * n + o] = a12 * a12 + a22 * a22;
      M[3 * n + o] = a11 * db1 + a12 * db2;
      M[4 * n + o] = a12 * db1 + a22 * db2;
    }
  // Box average of the five planes over the window, the edge repeated: separable running
  // sums (in double, so adding and dropping a pixel at each step does not drift).
  const int r = p_.window / 2;
  const double norm = 1.0 / static_cast<double>((2 * r + 1) * (2 * r + 1));
  double* col = colSum_.data();
  for (int k = 0; k < 5; ++k) {
    float* P = M + static_cast<size_t>(k) * n;
    // Horizontal running sums, four rows at a time: each row's sum is the same chain of
    // double additions as alone, but four independent chains keep the adder busy.
    for (int y0 = 0; y0 < h; y0 += 4) {
      const int nr = std::min(4, h - y0);
      const float* row[4];
      float* t[4];
      double s[4] = {0, 0, 0, 0};
      for (int k = 0; k < 4; ++k) {
        const int y = y0 + std::min(k, nr - 1);  // a short last block repeats its last row
        row[k] = P + static_cast<size_t>(y) * w;
        t[k] = tmp_.data() + static_cast<size_t>(y) * w;
      }
      for (int k = 0; k < 4; ++k) {
        for (int i = -r; i <= r; ++i) s[k] += row[k][clampi(i, 0, w - 1)];
        t[k][0] = static_cast<float>(s[k]);
      }
      // In three stretches, so that only the ends clamp their index: x - 1 - r below 0
      // (the left edge repeated), both inside, x + r past the right edge.
      const int a = std::min(r + 1, w), b = std::max(a, w - r);
      for (int x = 1; x < a; ++x)
        for (int k = 0; k < 4; ++k) {
          s[k] += static_cast<double>(row[k][std::min(x + r, w - 1)]) - row[k][0];
          t[k][x] = static_cast<float>(s[k]);
        }
      for (int x = a; x < b; ++x)
        for (int k = 0; k < 4; ++k) {
          s[k] += static_cast<double>(row[k][x + r]) - row[k][x - 1 - r];
          t[k][x] = static_cast<float>(s[k]);
        }
      for (int x = std::max(b, 1); x < w; ++x)
        for (int k = 0; k < 4; ++k) {
          s[k] += static_cast<double>(row[k][w - 1]) - row[k][std::max(x - 1 - r, 0)];
          t[k][x] = static_cast<float>(s[k]);
        }
    }
    for (int x = 0; x < w; ++x) col[x] = 0;
    for (int j = -r; j <= r; ++j) {
      const float* t = tmp_.data() + static_cast<size_t>(clampi(j, 0, h - 1)) * w;
      for (int x = 0; x < w; ++x) col[x] += t[x];
    }
    for (int y = 0; y < h; ++y) {
      if (y > 0) {
        const float* add = tmp_.data() + static_cast<size_t>(clampi(y + r, 0, h - 1)) * w;
        const float* drop = tmp_.data() + static_cast<size_t>(clampi(y - 1 - r, 0, h - 1)) * w;
        for (int x = 0; x < w; ++x) col[x] += static_cast<double>(add[x]) - drop[x];
      }
      float* out = P + static_cast<size_t>(y) * w;
      for (int x = 0; x < w; ++x) out[x] = static_cast<float>(col[x] * norm);
    }
  }
  const float lam = p_.regulariser;
  for (size_t o = 0; o < n; ++o) {
    const float g11 = M[o] + lam, g12 = M[n + o], g22 = M[2 * n + o] + lam;
    const float h1 = M[3 * n + o], h2 = M[4 * n + o];
    const float det = g11 * g22 - g12 * g12;
    if (!(det > 1e-9f * (g11 * g22 + 1e-12f))) continue;  // no structure here: keep the flow
    dx[o] = (g22 * h1 - g12 * h2) / det;
    dy[o] = (g11 * h2 - g12 * h1) / det;
  }
}

void DenseFlow::compute(std::span<const uint8_t> img, std::span<float> flowXY) {
  if (flowXY.size() != 2 * static_cast<size_t>(w_[0]) * h_[0])
    throw std::invalid_argument("flow: output of " + std::to_string(flowXY.size()) + " floats, expected " +
                                std::to_string(2 * w_[0] * h_[0]));
  pyramid(img);
  for (int l = static_cast<int>(levels_.size()) - 1; l >= 0; --l) {
    Level& lv = levels_[static_cast<size_t>(l)];
    const size_t n = static_cast<size_t>(lv.w) * lv.h;
    if (l == static_cast<int>(levels_.size()) - 1) {
      std::fill(lv.flow.begin(), lv.flow.end(), 0.0f);
    } else {  // start from the coarser level's flow, resampled and doubled
      const Level& c = levels_[static_cast<size_t>(l + 1)];
      const size_t nc = static_cast<size_t>(c.w) * c.h;
      for (int y = 0; y < lv.h; ++y)
        for (int x = 0; x < lv.w; ++x) {
          const float cx = (static_cast<float>(x) + 0.5f) * 0.5f - 0.5f;
          const float cy = (static_cast<float>(y) + 0.5f) * 0.5f - 0.5f;
          const size_t o = static_cast<size_t>(y) * lv.w + x;
          lv.flow[o] = 2.0f * sample(c.flow.data(), c.w, c.h, cx, cy);
          lv.flow[n + o] = 2.0f * sample(c.flow.data() + nc, c.w, c.h, cx, cy);
        }
    }
    expand(lv, lv.cur, true);
    for (int it = 0; it < p_.iterations; ++it) update(lv);
  }
  const Level& l0 = levels_[0];
  std::copy(l0.flow.begin(), l0.flow.end(), flowXY.begin());
}

}  // namespace eriface
