// What the render thread and `eriface render` draw: an avatar on a target, FAP frame in,
// a picture out. Two kinds: the built-in head (AvatarView) and a glTF file (GltfView).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "fap/fap_frame.hpp"
#include "render/render_target.hpp"
#include "util/geometry.hpp"

namespace eriface {

class AvatarScreen {
 public:
  virtual ~AvatarScreen() = default;
  // Poses the avatar by `frame`, renders, draws `overlay` (width*height RGBA, top row first,
  // blended by its alpha) over it if given, and finishes the frame: headless reads it back
  // into rgba(), a screen shows it. Returns when it appeared on a screen (CLOCK_MONOTONIC
  // ns), else 0. `overlayChanged` false: the layer of the last call (not uploaded again).
  // No allocation.
  virtual int64_t render(const FapFrame& frame, Vec3 translation = {}, const uint8_t* overlay = nullptr,
                         bool overlayChanged = true) = 0;
  // Hands the GL context over: call in the thread that used the view last.
  virtual void release() = 0;
  virtual std::span<const uint8_t> rgba() const = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual const RenderTarget& target() const = 0;
  // For the start-up line: "the built-in head", or the file and how its morphs are driven.
  virtual std::string describe() const = 0;
};

}  // namespace eriface
