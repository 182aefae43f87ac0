// Headless EGL (Mesa's surfaceless platform): a GLES2 context rendering into an offscreen
// framebuffer that is read back with glReadPixels.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "render/render_target.hpp"

namespace eriface {

class HeadlessEgl final : public RenderTarget {
 public:
  // width x height output; the framebuffer is `supersample` times larger in each direction
  // and box-filtered down on read-back (GLES2 has no multisampled offscreen buffers).
  HeadlessEgl(int width, int height, int supersample = 2);
  ~HeadlessEgl() override;
  HeadlessEgl(const HeadlessEgl&) = delete;
  HeadlessEgl& operator=(const HeadlessEgl&) = delete;

  int width() const override { return width_; }
  int height() const override { return height_; }
  int fbWidth() const override { return width_ * ss_; }
  int fbHeight() const override { return height_ * ss_; }
  // Binds the offscreen framebuffer and sets the viewport.
  void bind() override;
  void release() override;
  int64_t finish(std::span<uint8_t> rgba) override {
    readRgba(rgba);
    return 0;
  }
  bool readsBack() const override { return true; }
  std::string describe() const override { return "headless"; }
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
