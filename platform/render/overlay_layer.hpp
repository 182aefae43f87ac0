// A picture-sized RGBA layer drawn over the avatar (the installer's debug overlay): one
// texture, updated in place each frame, and a blended full-screen quad.
#pragma once

#include <cstdint>

namespace eriface {

class OverlayLayer {
 public:
  OverlayLayer(int width, int height);  // needs the target's context current
  ~OverlayLayer();
  OverlayLayer(const OverlayLayer&) = delete;
  OverlayLayer& operator=(const OverlayLayer&) = delete;
  // `rgba`: width*height*4, top row first, straight alpha. Drawn over the bound framebuffer
  // (fbW x fbH, an integer multiple of the layer); uploaded only when `changed` (the texture
  // keeps the last picture). No allocation.
  void draw(const uint8_t* rgba, int fbW, int fbH, bool changed = true);

 private:
  int w_, h_;
  unsigned tex_ = 0, program_ = 0, vbo_ = 0;
  int aPos_ = -1, uTex_ = -1;
  bool uploaded_ = false;
};

}  // namespace eriface
