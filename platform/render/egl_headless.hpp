// Headless EGL (Mesa's surfaceless platform): a GLES2 context rendering into an offscreen
// framebuffer that is read back with glReadPixels.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace eriface {

// EGL or GL is not available or failed; what() says what and what to check.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class HeadlessEgl {
 public:
  // width x height output; the framebuffer is `supersample` times larger in each direction
  // and box-filtered down on read-back (GLES2 has no multisampled offscreen buffers).
  HeadlessEgl(int width, int height, int supersample = 2);
  ~HeadlessEgl();
  HeadlessEgl(const HeadlessEgl&) = delete;
  HeadlessEgl& operator=(const HeadlessEgl&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  int fbWidth() const { return width_ * ss_; }
  int fbHeight() const { return height_ * ss_; }
  // Binds the offscreen framebuffer and sets the viewport.
  void bind();
  // Un-binds the context from the calling thread, so that another thread can bind it.
  void release();
  // Reads the framebuffer into `rgba` (width*height*4 bytes, top row first), downsampled.
  // Uses only buffers allocated at construction.
  void readRgba(std::span<uint8_t> rgba);

 private:
  int width_, height_, ss_;
  void* display_ = nullptr;
  void* context_ = nullptr;
  unsigned fbo_ = 0, colorRb_ = 0, depthRb_ = 0;
  std::vector<uint8_t> big_;  // the full-size framebuffer read back, allocated once
};

}  // namespace eriface
