// Canonical face frame: mask, similarity from the eyes, fixed-point bilinear warp.
#include "eri/canonical.hpp"

#include <algorithm>
#include <cmath>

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

void warpToCanonical(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<uint8_t> out,
                     int rows) {
  // Q16 coordinates of pixel centres; the sample point of canonical pixel (u, v) is at
  // (u + 0.5, v + 0.5) and lands at camera (x + 0.5, y + 0.5) convention-wise.
  const auto q16 = [](float v) { return static_cast<int32_t>(std::lround(v * 65536.0f)); };
  const int32_t dxdu = q16(s.xu), dydu = q16(s.yu), dxdv = q16(s.xv), dydv = q16(s.yv);
  const int32_t x00 = q16(s.xu * 0.5f + s.xv * 0.5f + s.tx - 0.5f);
  const int32_t y00 = q16(s.yu * 0.5f + s.yv * 0.5f + s.ty - 0.5f);
  const int32_t maxX = (src.width - 1), maxY = (src.height - 1);
  const int height = rows < 0 ? g.height : std::min(rows, g.height);
  for (int v = 0; v < height; ++v) {
    int32_t x = x00 + v * dxdv, y = y00 + v * dydv;
    uint8_t* o = out.data() + static_cast<size_t>(v) * g.width;
    for (int u = 0; u < g.width; ++u, x += dxdu, y += dydu) {
      // Arithmetic shift of a negative coordinate floors, which is what bilinear wants.
      int32_t ix = x >> 16, iy = y >> 16;
      int32_t fx = (x >> 8) & 0xFF, fy = (y >> 8) & 0xFF;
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

void warpToCanonicalFloat(const GreyView& src, const Affine& s, const CanonicalGeometry& g, std::span<float> out) {
  for (int v = 0; v < g.height; ++v)
    for (int u = 0; u < g.width; ++u) {
      const float cu = u + 0.5f, cv = v + 0.5f;
      const float x = s.xu * cu + s.xv * cv + s.tx - 0.5f, y = s.yu * cu + s.yv * cv + s.ty - 0.5f;
      const float fx0 = std::floor(x), fy0 = std::floor(y);
      const float fx = x - fx0, fy = y - fy0;
      auto px = [&](int xx, int yy) {
        xx = std::clamp(xx, 0, src.width - 1);
        yy = std::clamp(yy, 0, src.height - 1);
        return static_cast<float>(src.data[static_cast<size_t>(yy) * src.stride + xx]);
      };
      const int ix = static_cast<int>(fx0), iy = static_cast<int>(fy0);
      out[static_cast<size_t>(v) * g.width + u] = (px(ix, iy) * (1 - fx) + px(ix + 1, iy) * fx) * (1 - fy) +
                                                  (px(ix, iy + 1) * (1 - fx) + px(ix + 1, iy + 1) * fx) * fy;
    }
}

}  // namespace eriface
