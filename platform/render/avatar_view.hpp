// An avatar with its deformer and a headless GLES2 renderer: FAP frame in, RGBA image out.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "face/avatar.hpp"
#include "render/avatar_renderer.hpp"
#include "render/egl_headless.hpp"

namespace eriface {

class AvatarView {
 public:
  AvatarView(const AvatarParams& params, int width, int height, int supersample = 2);
  ~AvatarView();  // makes its context current so the renderer frees its own GL objects
  AvatarView(const AvatarView&) = delete;
  AvatarView& operator=(const AvatarView&) = delete;

  // Deforms the avatar by `frame`, renders and reads back into rgba() (top row first;
  // alpha 0 where the background shows). `translation` moves the head in model units.
  // No allocation.
  void render(const FapFrame& frame, Vec3 translation = {});
  // Hands the GL context over: call in the thread that used the view last, before another
  // thread renders (or destroys) it.
  void release() { egl_.release(); }
  std::span<const uint8_t> rgba() const { return rgba_; }
  int width() const { return egl_.width(); }
  int height() const { return egl_.height(); }

  // Projects a model-space point of the current (deformed, rotated) head to pixels.
  bool project(Vec3 modelPoint, float& px, float& py) const;

  Avatar& avatar() { return avatar_; }
  const Avatar& avatar() const { return avatar_; }
  Camera camera;
  Lighting lighting;
  Rgb background{0.16f, 0.20f, 0.26f};

 private:
  HeadlessEgl egl_;
  Avatar avatar_;
  Deformer deformer_;
  AvatarRenderer renderer_;
  Mat4 model_;
  std::vector<uint8_t> rgba_;
};

}  // namespace eriface
