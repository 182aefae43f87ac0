// Canonical face frame: mask, similarity from the eyes, fixed-point bilinear warp.
#include "eri/canonical.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace eriface {

std::vector<uint16_t> makeMask(const CanonicalGeometry& g) {
  std::vector<uint16_t> idx;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const float dx = (x + 0.5f - g.maskCx) / g.maskRx, dy = (y + 0.5f - g.maskCy) / g.maskRy;
      if (dx * dx + dy * dy <= 1.0f) idx.push_back(static_cast<uint16_t>(y * g.width + x));
    }
  return idx;
}

Similarity similarityFor(const CanonicalGeometry& g, const EyePair& e) {
  // Canonical vector right eye -> left eye is (d, 0); camera vector is (ex, ey).
  const float d = g.eyeLeftX - g.eyeRightX;
  const float ex = e.leftX - e.rightX, ey = e.leftY - e.rightY;
  Similarity s;
  s.a = ex / d;
  s.b = ey / d;
  // Map the canonical right eye onto the camera right eye.
  s.tx = e.rightX - (s.a * g.eyeRightX - s.b * g.eyeY);
  s.ty = e.rightY - (s.b * g.eyeRightX + s.a * g.eyeY);
  return s;
}

float canonicalDepth(const CanonicalGeometry& g, float u, float v) {
  const float k = static_cast<float>(g.eyeDistance()) / 6.3f;                         // canonical pixels per cm
  const float x = (u - 0.5f * (g.eyeLeftX + g.eyeRightX)) / k, y = (v - g.eyeY) / k;  // cm, y down
  constexpr float a = 7.5f, b = 11.4f, c = 9.4f;                                      // the built-in head's half-axes
  const float e = 1.f - (x / a) * (x / a) - (y / b) * (y / b);
  float z = c * std::sqrt(std::max(e, 0.f)) - c;
  const float eyeX = 3.15f;
  for (float ex : {-eyeX, eyeX}) z -= 0.6f * std::exp(-((x - ex) * (x - ex) + y * y) / 2.f);
  // The nose: its ridge rises from the bridge (y 0) to the tip (y 3.6) and falls to the
  // upper lip (y 4.5); above the bridge it fades into the brow ridge by y -1.5.
  constexpr float tipY = 3.6f, baseY = 4.5f;
  float h = 0;
  if (y >= -1.5f && y < 0)
    h = 0.8f * (1.f + y / 1.5f);
  else if (y >= 0 && y < tipY)
    h = 0.8f + 1.4f * y / tipY;
  else if (y >= tipY && y < baseY)
    h = 2.2f * (baseY - y) / (baseY - tipY);
  const float sigma = 0.5f + 0.5f * std::clamp(y / tipY, 0.f, 1.f);
  z += h * std::exp(-x * x / (2.f * sigma * sigma));
  // Scaled by 1.5: the depth that moves as the synthetic people's heads do. With the
  // proportions alone the registration's yaw read 1.42 times their true yaw (seeds 101-106,
  // eval's FAP 49 gain), with 1.5 times them 0.94; the real people's fit was the same
  // (flow-ridge-kfold.py's mean 0.572 and 0.571).
  constexpr float kDepthScale = 1.5f;
  return z * k * kDepthScale;
}

std::vector<int16_t> depthGridQ4(const CanonicalGeometry& g, float u0, float v0, float step, int width, int height) {
  std::vector<int16_t> d(static_cast<size_t>(width) * static_cast<size_t>(height));
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i)
      d[static_cast<size_t>(j) * static_cast<size_t>(width) + static_cast<size_t>(i)] =
          static_cast<int16_t>(std::lround(16.f * canonicalDepth(g, u0 + step * (static_cast<float>(i) + 0.5f),
                                                                 v0 + step * (static_cast<float>(j) + 0.5f))));
  return d;
}

namespace {

void needDepth(const Affine& s, std::span<const int16_t> depthQ4, size_t pixels) {
  if (s.hasDepth() && depthQ4.size() < pixels)
    throw std::invalid_argument("warpToCanonical: the map has a depth column but no depth grid of " +
                                std::to_string(pixels) + " pixels was given");
}

}  // namespace

void warpToCanonical(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<uint8_t> out, int rows,
                     std::span<const int16_t> depthQ4) {
  // Q16 coordinates of pixel centres; the sample point of canonical pixel (u, v) is at
  // (u + 0.5, v + 0.5) and lands at camera (x + 0.5, y + 0.5) convention-wise.
  const auto q16 = [](float v) { return static_cast<int32_t>(std::lround(v * 65536.0f)); };
  const int32_t dxdu = q16(s.xu), dydu = q16(s.yu), dxdv = q16(s.xv), dydv = q16(s.yv);
  const int32_t x00 = q16(s.xu * 0.5f + s.xv * 0.5f + s.tx - 0.5f);
  const int32_t y00 = q16(s.yu * 0.5f + s.yv * 0.5f + s.ty - 0.5f);
  const int32_t maxX = (src.width - 1), maxY = (src.height - 1);
  const int height = rows < 0 ? g.height : std::min(rows, g.height);
  needDepth(s, depthQ4, static_cast<size_t>(height) * static_cast<size_t>(g.width));
  // The depth column in Q12 (|xz| < 8 camera pixels per canonical pixel), times depth Q4:
  // Q16 offsets (depths of at most 2,047 pixels, so the product fits in 32 bits).
  const bool depth = s.hasDepth();
  const auto q12 = [](float v) { return static_cast<int32_t>(std::lround(std::clamp(v, -7.99f, 7.99f) * 4096.0f)); };
  const int32_t dxdz = q12(s.xz), dydz = q12(s.yz);
  for (int v = 0; v < height; ++v) {
    int32_t x = x00 + v * dxdv, y = y00 + v * dydv;
    uint8_t* o = out.data() + static_cast<size_t>(v) * g.width;
    const int16_t* zr = depth ? depthQ4.data() + static_cast<size_t>(v) * g.width : nullptr;
    for (int u = 0; u < g.width; ++u, x += dxdu, y += dydu) {
      int32_t px = x, py = y;
      if (depth) {
        px += dxdz * zr[u];
        py += dydz * zr[u];
      }
      // Arithmetic shift of a negative coordinate floors, which is what bilinear wants.
      int32_t ix = px >> 16, iy = py >> 16;
      int32_t fx = (px >> 8) & 0xFF, fy = (py >> 8) & 0xFF;
      int32_t ix1 = ix + 1, iy1 = iy + 1;
      ix = std::clamp(ix, 0, maxX);
      ix1 = std::clamp(ix1, 0, maxX);
      iy = std::clamp(iy, 0, maxY);
      iy1 = std::clamp(iy1, 0, maxY);
      const uint8_t* r0 = src.data + static_cast<size_t>(iy) * src.stride;
      const uint8_t* r1 = src.data + static_cast<size_t>(iy1) * src.stride;
      const int32_t top = r0[ix] * (256 - fx) + r0[ix1] * fx;
      const int32_t bot = r1[ix] * (256 - fx) + r1[ix1] * fx;
      o[u] = static_cast<uint8_t>((top * (256 - fy) + bot * fy + 32768) >> 16);
    }
  }
}

void warpToCanonicalFloat(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<float> out,
                          std::span<const int16_t> depthQ4) {
  needDepth(s, depthQ4, static_cast<size_t>(g.width) * static_cast<size_t>(g.height));
  for (int v = 0; v < g.height; ++v)
    for (int u = 0; u < g.width; ++u) {
      const size_t i = static_cast<size_t>(v) * g.width + u;
      const float z = s.hasDepth() ? static_cast<float>(depthQ4[i]) / 16.f : 0.f;
      const float cu = u + 0.5f, cv = v + 0.5f;
      const float x = s.xu * cu + s.xv * cv + s.xz * z + s.tx - 0.5f,
                  y = s.yu * cu + s.yv * cv + s.yz * z + s.ty - 0.5f;
      const float fx0 = std::floor(x), fy0 = std::floor(y);
      const float fx = x - fx0, fy = y - fy0;
      auto px = [&](int xx, int yy) {
        xx = std::clamp(xx, 0, src.width - 1);
        yy = std::clamp(yy, 0, src.height - 1);
        return static_cast<float>(src.data[static_cast<size_t>(yy) * src.stride + xx]);
      };
      const int ix = static_cast<int>(fx0), iy = static_cast<int>(fy0);
      out[i] = (px(ix, iy) * (1 - fx) + px(ix + 1, iy) * fx) * (1 - fy) +
               (px(ix, iy + 1) * (1 - fx) + px(ix + 1, iy + 1) * fx) * fy;
    }
}

}  // namespace eriface
