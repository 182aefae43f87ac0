// Where the avatar is drawn: an offscreen framebuffer read back to memory (headless) or a
// screen (KMS). One GLES2 context per target; it is current in one thread at a time.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

namespace eriface {

// EGL, GL or the display is not available or failed; what() says what and what to check.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RenderTarget {
 public:
  virtual ~RenderTarget() = default;
  virtual int width() const = 0;  // the picture, in pixels
  virtual int height() const = 0;
  virtual int fbWidth() const = 0;  // what GL draws into (larger when supersampled)
  virtual int fbHeight() const = 0;
  // Makes the context current in this thread, binds the framebuffer, sets the viewport.
  virtual void bind() = 0;
  // Un-binds the context from the calling thread, so that another thread can bind it.
  virtual void release() = 0;
  // The frame is drawn. Headless: reads it back into `rgba` (width*height*4, top row
  // first) and returns 0. A screen: shows it and returns when it appeared (CLOCK_MONOTONIC ns).
  virtual int64_t finish(std::span<uint8_t> rgba) = 0;
  virtual bool readsBack() const = 0;
  virtual std::string describe() const = 0;
};

}  // namespace eriface
