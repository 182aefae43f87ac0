// The installer's debug overlay, painted on the CPU into a picture-sized RGBA layer: the
// camera image with the face box and eye centres, the ERI as a heat map, a bar per
// estimated FAP, fps and latency, face and calibration state.
//
// Painted by hand rather than with OpenCV's drawing functions: cv::putText and cv::circle
// allocate on every call, and the overlay is drawn on the per-frame path. The glyphs are
// OpenCV's Hershey font, rendered once at start-up into a table.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "detect/lbp_detector.hpp"
#include "eri/canonical.hpp"
#include "fap/fap_frame.hpp"

namespace eriface {

struct OverlayFrame {
  const uint8_t* camera = nullptr;  // grey, cameraW x cameraH (null: no picture)
  int cameraW = 0, cameraH = 0;
  bool cameraLost = false;
  bool face = false;  // box and eyes are valid
  Box box;
  EyePair eyes;
  const int16_t* eri = nullptr;  // Q3.12 per mask pixel (null: no ERI this frame)
  const FapFrame* faps = nullptr;
  std::span<const int> fapList;  // the FAPs to show, in order
  bool estimated = false;        // the FAPs are this frame's estimate (else idle/held)
  double fps = 0, latencyP50Ms = 0, latencyP99Ms = 0;
  const char* faceState = "";
  const char* calibration = "";
};

class DebugOverlay {
 public:
  DebugOverlay(int width, int height, const CanonicalGeometry& g, std::span<const uint16_t> mask);
  // Paints `f` over a transparent layer. No allocation.
  void paint(const OverlayFrame& f);
  // Only the visitor's prompt (large, centred in a strip at the bottom); empty: nothing.
  // No allocation.
  void paintCaption(const char* text);
  const uint8_t* rgba() const { return rgba_.data(); }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  struct Rgba {
    uint8_t r, g, b, a;
  };
  void fill(int x, int y, int w, int h, Rgba c);
  void frame(int x, int y, int w, int h, int t, Rgba c);
  void put(int x, int y, Rgba c);
  struct Font {
    int cellW = 0, cellH = 0;
    std::vector<uint8_t> glyphs;   // 95 glyphs (' '..'~') x cellW x cellH coverage
    std::vector<uint8_t> advance;  // per glyph: the pen's step to the next one (proportional)
    int width(const char* s) const;
  };
  static Font makeFont(int scale);
  int text(int x, int y, const char* s, Rgba c, const Font& font);  // returns the x after the text
  int text(int x, int y, const char* s, Rgba c) { return text(x, y, s, c, small_); }

  int w_, h_;
  CanonicalGeometry g_;
  std::vector<uint16_t> mask_;
  std::vector<uint8_t> rgba_;
  Font small_;  // the overlay's text
  Font large_;  // the visitor's prompt: about 1/20 of the screen's height
};

}  // namespace eriface
