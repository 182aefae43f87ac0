// An avatar with its deformer and a GLES2 renderer on a target: FAP frame in, a picture
// out (read back to RGBA when headless, on the screen with KMS).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "face/avatar.hpp"
#include "render/avatar_renderer.hpp"
#include "render/avatar_screen.hpp"
#include "render/egl_headless.hpp"
#include "render/overlay_layer.hpp"

namespace eriface {

class AvatarView final : public AvatarScreen {
 public:
  // Headless, width x height.
  AvatarView(const AvatarParams& params, int width, int height, int supersample = 2);
  // On `target` (its context current in this thread).
  AvatarView(const AvatarParams& params, std::unique_ptr<RenderTarget> target);
  ~AvatarView() override;  // makes its context current so the renderer frees its own GL objects
  AvatarView(const AvatarView&) = delete;
  AvatarView& operator=(const AvatarView&) = delete;

  // Deforms the avatar by `frame` (the built-in FaceDefTables), renders and finishes the
  // frame (AvatarScreen::render). `translation` moves the head in model units.
  int64_t render(const FapFrame& frame, Vec3 translation = {}, const uint8_t* overlay = nullptr,
                 bool overlayChanged = true) override;
  void release() override { target_->release(); }
  std::span<const uint8_t> rgba() const override { return rgba_; }
  int width() const override { return target_->width(); }
  int height() const override { return target_->height(); }
  const RenderTarget& target() const override { return *target_; }
  std::string describe() const override { return "the built-in head"; }

  // Projects a model-space point of the current (deformed, rotated) head to pixels.
  bool project(Vec3 modelPoint, float& px, float& py) const;

  Avatar& avatar() { return avatar_; }
  const Avatar& avatar() const { return avatar_; }
  Camera camera;
  Lighting lighting;
  Rgb background{0.16f, 0.20f, 0.26f};

 private:
  std::unique_ptr<RenderTarget> target_;
  Avatar avatar_;
  Deformer deformer_;
  AvatarRenderer renderer_;
  std::unique_ptr<OverlayLayer> overlay_;
  Mat4 model_;
  std::vector<uint8_t> rgba_;
};

}  // namespace eriface
