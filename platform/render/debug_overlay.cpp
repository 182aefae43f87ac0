// Hand-painted overlay (see the header for why not OpenCV's drawing).
#include "render/debug_overlay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "fap/fap_table.hpp"

namespace eriface {
namespace {

constexpr int kCellW = 8, kCellH = 13;  // FONT_HERSHEY_PLAIN at 0.8: ~7 x 10 px glyphs
constexpr int kFirst = 32, kGlyphs = 95;
// A FAP bar is full at this many units: 1000 for expressions, 20000 (about 11 degrees) for
// the head rotations 48-50, whose unit is 1e-5 rad.
int fullScale(int fap) { return fap >= 48 && fap <= 50 ? 20000 : 1000; }

// ERI heat map: darker than neutral (ratio < 1) blue, brighter red, neutral dark.
void heat(int q12, uint8_t& r, uint8_t& g, uint8_t& b) {
  const float ratio = std::max(1.0f / 16, static_cast<float>(q12) / 4096.0f);
  const float t = std::clamp(std::log2(ratio), -1.0f, 1.0f);  // one stop either way is full colour
  const float m = std::fabs(t);
  const auto lerp = [](float a, float z, float k) { return static_cast<uint8_t>(a + (z - a) * k); };
  if (t < 0) {
    r = lerp(24, 40, m), g = lerp(24, 120, m), b = lerp(24, 255, m);
  } else {
    r = lerp(24, 255, m), g = lerp(24, 80 + 120 * m, m), b = lerp(24, 30, m);
  }
}

}  // namespace

DebugOverlay::DebugOverlay(int width, int height, const CanonicalGeometry& g, std::span<const uint16_t> mask)
    : w_(width),
      h_(height),
      g_(g),
      mask_(mask.begin(), mask.end()),
      rgba_(static_cast<size_t>(width) * height * 4, 0),
      small_(makeFont(1)),
      large_(makeFont(std::max(1, height / 240))) {}

DebugOverlay::Font DebugOverlay::makeFont(int scale) {
  // Rendered at the size it is shown, not magnified: large text stays smooth.
  Font f;
  f.cellW = kCellW * scale;
  f.cellH = kCellH * scale;
  f.glyphs.assign(static_cast<size_t>(kGlyphs) * static_cast<size_t>(f.cellW * f.cellH), 0);
  f.advance.assign(kGlyphs, 0);
  cv::Mat cell(f.cellH, f.cellW, CV_8UC1);
  const int thickness = std::max(1, (scale + 1) / 2);
  for (int c = 0; c < kGlyphs; ++c) {
    cell.setTo(0);
    const char s[2] = {static_cast<char>(kFirst + c), 0};
    cv::putText(cell, s, {0, f.cellH - 3 * scale}, cv::FONT_HERSHEY_PLAIN, 0.8 * scale, cv::Scalar(255), thickness,
                cv::LINE_AA);
    int base = 0;
    const int w = cv::getTextSize(s, cv::FONT_HERSHEY_PLAIN, 0.8 * scale, thickness, &base).width;
    f.advance[static_cast<size_t>(c)] = static_cast<uint8_t>(std::clamp(w + scale, 2 * scale, f.cellW));
    std::memcpy(&f.glyphs[static_cast<size_t>(c) * static_cast<size_t>(f.cellW * f.cellH)], cell.data,
                static_cast<size_t>(f.cellW * f.cellH));
  }
  return f;
}

void DebugOverlay::put(int x, int y, Rgba c) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
  uint8_t* p = &rgba_[(static_cast<size_t>(y) * w_ + x) * 4];
  p[0] = c.r, p[1] = c.g, p[2] = c.b, p[3] = c.a;
}

void DebugOverlay::fill(int x, int y, int w, int h, Rgba c) {
  for (int j = std::max(0, y); j < std::min(h_, y + h); ++j)
    for (int i = std::max(0, x); i < std::min(w_, x + w); ++i) put(i, j, c);
}

void DebugOverlay::frame(int x, int y, int w, int h, int t, Rgba c) {
  fill(x, y, w, t, c);
  fill(x, y + h - t, w, t, c);
  fill(x, y, t, h, c);
  fill(x + w - t, y, t, h, c);
}

int DebugOverlay::Font::width(const char* s) const {
  int w = 0;
  for (; *s; ++s) {
    const int k = static_cast<unsigned char>(*s) - kFirst;
    w += k >= 0 && k < kGlyphs ? advance[static_cast<size_t>(k)] : advance[0];
  }
  return w;
}

int DebugOverlay::text(int x, int y, const char* s, Rgba c, const Font& font) {
  for (; *s; ++s) {
    const int k = static_cast<unsigned char>(*s) - kFirst;
    if (k < 0 || k >= kGlyphs) {
      x += font.advance[0];
      continue;
    }
    const int px0 = x;
    x += font.advance[static_cast<size_t>(k)];
    if (k == 0) continue;  // space
    const uint8_t* gl = &font.glyphs[static_cast<size_t>(k) * static_cast<size_t>(font.cellW * font.cellH)];
    for (int j = 0; j < font.cellH; ++j)
      for (int i = 0; i < font.cellW; ++i) {
        const int cov = gl[j * font.cellW + i];
        const int px = px0 + i, py = y + j;
        if (!cov || px < 0 || py < 0 || px >= w_ || py >= h_) continue;
        uint8_t* p = &rgba_[(static_cast<size_t>(py) * w_ + px) * 4];
        // Over the panel's dark backing: blend the colour in by the glyph's coverage.
        p[0] = static_cast<uint8_t>((c.r * cov + p[0] * (255 - cov)) / 255);
        p[1] = static_cast<uint8_t>((c.g * cov + p[1] * (255 - cov)) / 255);
        p[2] = static_cast<uint8_t>((c.b * cov + p[2] * (255 - cov)) / 255);
        p[3] = static_cast<uint8_t>(std::max<int>(p[3], cov));
      }
  }
  return x;
}

void DebugOverlay::paintCaption(const char* s) {
  std::fill(rgba_.begin(), rgba_.end(), uint8_t{0});
  if (!s || !*s) return;
  // Large, if the line fits the width; else the small font.
  const Font& f = large_.width(s) <= w_ - 8 ? large_ : small_;
  const int scale = f.cellW / kCellW;
  const int tw = f.width(s), th = f.cellH;
  const int y = h_ - th - 10 * scale;
  fill(0, y - 4 * scale, w_, th + 8 * scale, {0, 0, 0, 115});
  text(std::max(2, (w_ - tw) / 2), y, s, {255, 255, 255, 255}, f);
}

void DebugOverlay::paint(const OverlayFrame& f) {
  std::fill(rgba_.begin(), rgba_.end(), uint8_t{0});
  const Rgba panel{0, 0, 0, 170}, white{235, 235, 235, 255}, green{60, 220, 90, 255}, red{240, 60, 50, 255},
      amber{250, 190, 40, 255}, grey{150, 150, 150, 255};
  char buf[160];
  const int m = 6;

  // Camera picture, up to half the width and 55 % of the height.
  int camX = m, camY = m, camW = 0, camH = 0;
  if (f.camera && f.cameraW > 0 && f.cameraH > 0) {
    const double s = std::min(0.5 * w_ / f.cameraW, 0.55 * h_ / f.cameraH);
    camW = static_cast<int>(f.cameraW * s);
    camH = static_cast<int>(f.cameraH * s);
    for (int y = 0; y < camH; ++y) {
      const uint8_t* row = f.camera + static_cast<size_t>(y * f.cameraH / camH) * f.cameraW;
      for (int x = 0; x < camW; ++x) {
        const uint8_t v = row[x * f.cameraW / camW];
        put(camX + x, camY + y, {v, v, v, 235});
      }
    }
    frame(camX - 1, camY - 1, camW + 2, camH + 2, 1, grey);
    if (f.face && !f.cameraLost) {
      const auto sx = [&](float v) { return camX + static_cast<int>(std::lround(v * camW / f.cameraW)); };
      const auto sy = [&](float v) { return camY + static_cast<int>(std::lround(v * camH / f.cameraH)); };
      frame(sx(static_cast<float>(f.box.x)), sy(static_cast<float>(f.box.y)),
            sx(static_cast<float>(f.box.x + f.box.width)) - sx(static_cast<float>(f.box.x)),
            sy(static_cast<float>(f.box.y + f.box.height)) - sy(static_cast<float>(f.box.y)), 2, green);
      for (auto [ex, ey] : {std::pair{f.eyes.leftX, f.eyes.leftY}, std::pair{f.eyes.rightX, f.eyes.rightY}}) {
        const int cx = sx(ex), cy = sy(ey);
        fill(cx - 5, cy, 11, 1, red);
        fill(cx, cy - 5, 1, 11, red);
      }
    }
    if (f.cameraLost) {
      fill(camX, camY + camH / 2 - 10, camW, 20, {120, 0, 0, 220});
      text(camX + camW / 2 - 4 * 9, camY + camH / 2 - 6, "NO CAMERA", white);
    }
  }

  // ERI heat map under the picture, the canonical face at twice its size.
  const int eriX = m, eriY = camY + camH + m + kCellH, k = 2;
  fill(eriX - 1, eriY - kCellH - 1, 2 + g_.width * k, kCellH, panel);
  text(eriX, eriY - kCellH, f.eri ? "ERI" : "ERI (not calibrated)", white);
  if (f.eri) {
    fill(eriX - 1, eriY - 1, g_.width * k + 2, g_.height * k + 2, {24, 24, 24, 200});
    for (size_t i = 0; i < mask_.size(); ++i) {
      const int px = mask_[i] % g_.width, py = mask_[i] / g_.width;
      uint8_t r, gg, b;
      heat(f.eri[i], r, gg, b);
      fill(eriX + px * k, eriY + py * k, k, k, {r, gg, b, 235});
    }
  }

  // FAP bars on the right: number, name, a bar from the centre, the value.
  const int barsW = std::min(300, w_ / 2 - 2 * m), barsX = w_ - barsW - m;
  const int rowH = kCellH + 1;
  const int rows = static_cast<int>(f.fapList.size());
  fill(barsX - m, m, barsW + 2 * m, (rows + 1) * rowH + m, panel);
  text(barsX, m + 2, f.estimated ? "FAPs (estimated)" : "FAPs (idle / held)", f.estimated ? white : grey);
  const int labelW = 17 * (kCellW - 1), valueW = 6 * (kCellW - 1);
  const int barX = barsX + labelW, barW = barsW - labelW - valueW, mid = barX + barW / 2;
  for (int r = 0; r < rows && f.faps; ++r) {
    const int fap = f.fapList[static_cast<size_t>(r)], y = m + 2 + (r + 1) * rowH;
    std::snprintf(buf, sizeof buf, "%2d %.13s", fap, fapInfo(fap).name.data());
    text(barsX, y, buf, white);
    const float v = f.faps->get(fap);
    const int len =
        static_cast<int>(std::lround(std::clamp(v / static_cast<float>(fullScale(fap)), -1.0f, 1.0f) * (barW / 2)));
    fill(barX, y + kCellH / 2, barW, 1, grey);
    fill(mid, y + 2, 1, kCellH - 3, grey);
    if (len > 0) fill(mid, y + 3, len, kCellH - 5, green);
    if (len < 0) fill(mid + len, y + 3, -len, kCellH - 5, amber);
    std::snprintf(buf, sizeof buf, "%6.0f", static_cast<double>(v));
    text(barX + barW, y, buf, white);
  }

  // Status line at the bottom.
  const int sy = h_ - kCellH - m;
  fill(0, sy - 3, w_, kCellH + 6, panel);
  std::snprintf(buf, sizeof buf, "%.1f fps  latency p50 %.0f ms p99 %.0f ms  face %s  %s", f.fps, f.latencyP50Ms,
                f.latencyP99Ms, f.cameraLost ? "-" : f.faceState, f.calibration);
  text(m, sy, buf, f.cameraLost ? red : white);
}

}  // namespace eriface
