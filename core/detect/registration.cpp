#include "detect/registration.hpp"

#include <algorithm>
#include <cmath>

namespace eriface {

namespace {

// A similarity (scale, rotation, translation) and a yaw: the depth column along the face's
// own horizontal axis (a generic face's depth times a sideways shift, the first-order image
// motion of a turn under scaled orthographic projection). Not a full affine map: its extra
// freedom (shear, unequal scales) follows the brows and lids more than the head, and the
// eyes it implies landed further from the truth on synthetic people with head motion. Not
// a pitch either: the upper face's vertical motion against the nose is what brows and lids
// do, and a pitch column took it (the linear fit of scripts/flow-ridge-kfold.py on the real
// people's folds: upper lids 0.715 / 0.701 with the similarity, 0.646 / 0.619 with yaw and
// pitch, 0.704 / 0.665 with the yaw alone; the mean 0.528, 0.561, 0.572).
constexpr int kParams = 5;

// Solves the symmetric positive system A x = b (Gaussian elimination, partial pivoting).
bool solve(float A[kParams][kParams], float b[kParams], float x[kParams]) {
  for (int c = 0; c < kParams; ++c) {
    int p = c;
    for (int r = c + 1; r < kParams; ++r)
      if (std::abs(A[r][c]) > std::abs(A[p][c])) p = r;
    if (std::abs(A[p][c]) < 1e-9f) return false;
    if (p != c) {
      for (int k = 0; k < kParams; ++k) std::swap(A[c][k], A[p][k]);
      std::swap(b[c], b[p]);
    }
    for (int r = c + 1; r < kParams; ++r) {
      const float f = A[r][c] / A[c][c];
      for (int k = c; k < kParams; ++k) A[r][k] -= f * A[c][k];
      b[r] -= f * b[c];
    }
  }
  for (int c = kParams - 1; c >= 0; --c) {
    float s = b[c];
    for (int k = c + 1; k < kParams; ++k) s -= A[c][k] * x[k];
    x[c] = s / A[c][c];
  }
  return true;
}

}  // namespace

EyePair eyesOf(const Affine& s, const CanonicalGeometry& g) {
  auto map = [&](float u, float v, float& x, float& y) {
    const float z = s.hasDepth() ? canonicalDepth(g, u, v) : 0.f;
    x = s.xu * u + s.xv * v + s.xz * z + s.tx;
    y = s.yu * u + s.yv * v + s.yz * z + s.ty;
  };
  EyePair e;
  map(g.eyeLeftX, g.eyeY, e.leftX, e.leftY);
  map(g.eyeRightX, g.eyeY, e.rightX, e.rightY);
  return e;
}

float rollOf(const Affine& s) { return std::atan2(s.yu - s.xv, s.xu + s.yv); }

float scaleOf(const Affine& s) { return std::sqrt(std::abs(s.xu * s.yv - s.xv * s.yu)); }

float yawOf(const Affine& s) {
  const float det = s.xu * s.yv - s.xv * s.yu;
  return std::abs(det) > 1e-12f ? (s.yv * s.xz - s.xv * s.yz) / det : 0.f;
}

float headYawFap(const Affine& s) {
  // The sign and the depth's scale are the synthetic people's: against their truth's FAP 49
  // r 0.97-1.00, gain 1.1-1.3 (FaceAligner.EyesNeutralResidualAndRollOnSyntheticPeople).
  return std::asin(std::clamp(yawOf(s), -1.f, 1.f)) * 1e5f;
}

NeutralRegistration::NeutralRegistration(const CanonicalGeometry& g) : g_(g) {
  const int n = g.width * g.height;
  ref_.assign(static_cast<size_t>(n), 0.f);
  rigid_.assign(static_cast<size_t>(n), 0.f);
  warped_.assign(static_cast<size_t>(n), 0);
  smooth_.assign(static_cast<size_t>(n), 0);
  // Rigid parts, in units of the canonical eye distance (ed) from the eye line: the
  // forehead above the brows, the nose bridge, the band of the eyes and their corners,
  // (half) the skin just below the lower lids, and the nose down to its tip. The nose
  // stands out of the others' plane: a turned head moves it sideways against them, which
  // is what the depth column measures the turn by. Brows, mouth, cheeks and jaw move with
  // expressions: weight 0. Blinks and lid motion inside the eye band are what the Huber
  // weights are for.
  const float ed = static_cast<float>(g.eyeDistance());
  const float mx = 0.5f * (g.eyeLeftX + g.eyeRightX);
  for (int v = 0; v < g.height; ++v)
    for (int u = 0; u < g.width; ++u) {
      const float du = (static_cast<float>(u) - g.maskCx) / g.maskRx,
                  dv = (static_cast<float>(v) - g.maskCy) / g.maskRy;
      if (du * du + dv * dv > 1.f) continue;
      const float y = (static_cast<float>(v) - g.eyeY) / ed;  // + below the eyes
      const float x = (static_cast<float>(u) - mx) / ed;      // 0 between the eyes
      float w = 0;
      if (y < -0.55f)
        w = 1;  // forehead
      else if (y < -0.22f)
        w = std::abs(x) < 0.17f ? 1.f : 0.f;  // brows move; the bridge stays
      else if (y < 0.22f)
        w = 1;  // eyes, corners, bridge
      else if (y < 0.45f)
        w = std::abs(x) < 0.2f ? 1.f : 0.5f;  // the nose; below the lower lids
      else if (y < 0.62f)
        w = std::abs(x) < 0.2f ? 1.f : 0.f;  // the nose to its tip
      rigid_[static_cast<size_t>(v * g.width + u)] = w;
      if (w > 0) pix_.push_back(v * g.width + u);
    }
  sd_.assign(pix_.size() * kParams, 0.f);
  depthQ4_ = depthGridQ4(g);
  // Rows the fit reads: to the last rigid pixel's, plus the one below it the 3x3 box
  // average takes (the box average of fewer rows repeats its last row, which no rigid
  // pixel then sees).
  rows_ = pix_.empty() ? g.height : std::min(g.height, pix_.back() / g.width + 2);
}

void NeutralRegistration::setReference(const NeutralRecord& n) {
  const int W = g_.width, H = g_.height;
  for (size_t i = 0; i < ref_.size(); ++i) ref_[i] = static_cast<float>(n.meanQ8[i]) / 256.f;
  // Pixel (u, v) is the map's point (u + 0.5, v + 0.5); parameters act about the centre.
  const float cu = 0.5f * static_cast<float>(W), cv = 0.5f * static_cast<float>(H);
  for (size_t k = 0; k < pix_.size(); ++k) {
    const int i = pix_[k], u = i % W, v = i / W;
    const float tx = 0.5f * (ref_[static_cast<size_t>(v * W + std::min(u + 1, W - 1))] -
                             ref_[static_cast<size_t>(v * W + std::max(u - 1, 0))]);
    const float ty = 0.5f * (ref_[static_cast<size_t>(std::min(v + 1, H - 1) * W + u)] -
                             ref_[static_cast<size_t>(std::max(v - 1, 0) * W + u)]);
    const float pu = static_cast<float>(u) + 0.5f - cu, pv = static_cast<float>(v) + 0.5f - cv;
    float* sd = &sd_[k * kParams];
    sd[0] = tx * pu + ty * pv;  // W(p) = c + [1+d0 -d1; d1 1+d0](p - c) + (d2, d3)
    sd[1] = -tx * pv + ty * pu;
    sd[2] = tx;
    sd[3] = ty;
    const float z = static_cast<float>(depthQ4_[static_cast<size_t>(i)]) / 16.f;
    sd[4] = tx * z;  // + (d4, 0) z(p)
  }
  haveRef_ = true;
}

RegistrationResult NeutralRegistration::refine(const GreyView& frame, const Affine& start, int maxIterations) {
  RegistrationResult r;
  r.transform = start;
  if (!haveRef_) return r;
  const int W = g_.width, H = g_.height;
  const float cu = 0.5f * static_cast<float>(W), cv = 0.5f * static_cast<float>(H);
  Affine m = start;
  constexpr float kHuber = 10.f;  // grey levels
  for (int it = 0; it < maxIterations; ++it) {
    warpToCanonical(frame, m, g_, warped_, rows_, depthQ4_);
    boxAverageQ4(std::span<const uint8_t>(warped_).first(static_cast<size_t>(W * rows_)), W, rows_, smooth_);
    // Brightness offset between frame and reference (weighted mean), then Huber weights.
    double off = 0, wsum = 0;
    for (int i : pix_) {
      const double w = rigid_[static_cast<size_t>(i)];
      off += w * (smooth_[static_cast<size_t>(i)] / 16.0 - ref_[static_cast<size_t>(i)]);
      wsum += w;
    }
    off /= std::max(wsum, 1e-9);
    float A[kParams][kParams] = {}, b[kParams] = {};
    double absSum = 0;
    for (size_t k = 0; k < pix_.size(); ++k) {
      const int i = pix_[k];
      const float e = static_cast<float>(smooth_[static_cast<size_t>(i)] / 16.0 - ref_[static_cast<size_t>(i)] - off);
      const float ae = std::abs(e);
      absSum += rigid_[static_cast<size_t>(i)] * ae;
      const float w = rigid_[static_cast<size_t>(i)] * (ae <= kHuber ? 1.f : kHuber / ae);
      const float* sd = &sd_[k * kParams];
      for (int p = 0; p < kParams; ++p) {
        b[p] += w * sd[p] * e;
        for (int q = p; q < kParams; ++q) A[p][q] += w * sd[p] * sd[q];
      }
    }
    for (int p = 0; p < kParams; ++p)
      for (int q = 0; q < p; ++q) A[p][q] = A[q][p];
    r.residual = static_cast<float>(absSum / std::max(wsum, 1e-9));
    r.iterations = it + 1;
    float d[kParams];
    if (!solve(A, b, d)) break;
    // Inverse composition: m <- m o W(d)^-1 with W(p) = A p + w, A = I + D, w = c - A c + t.
    const float a11 = 1 + d[0], a12 = -d[1], a21 = d[1], a22 = 1 + d[0];
    const float det = a11 * a22 - a12 * a21;
    if (std::abs(det) < 1e-6f) break;
    const float i11 = a22 / det, i12 = -a12 / det, i21 = -a21 / det, i22 = a11 / det;
    const float wx = cu - (a11 * cu + a12 * cv) + d[2], wy = cv - (a21 * cu + a22 * cv) + d[3];
    Affine n;
    n.xu = m.xu * i11 + m.xv * i21;
    n.xv = m.xu * i12 + m.xv * i22;
    n.yu = m.yu * i11 + m.yv * i21;
    n.yv = m.yu * i12 + m.yv * i22;
    n.tx = m.tx - (n.xu * wx + n.xv * wy);
    n.ty = m.ty - (n.yu * wx + n.yv * wy);
    // The depth column: z(W^-1(p)) taken as z(p), which the next iteration corrects.
    n.xz = m.xz - n.xu * d[4];
    n.yz = m.yz - n.yu * d[4];
    m = n;
    float big = 0;
    for (int p = 0; p < 2; ++p) big = std::max(big, std::abs(d[p]) * 30.f);       // ~pixels at the face's edge
    big = std::max({big, std::abs(d[2]), std::abs(d[3]), std::abs(d[4]) * 8.f});  // ~the nose's depth
    if (big < 0.01f) {
      r.converged = true;
      break;
    }
  }
  r.transform = m;
  return r;
}

}  // namespace eriface
