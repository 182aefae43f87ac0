// A glTF avatar on a render target: FAP frame in, picture out (AvatarScreen), as
// AvatarView is for the built-in head.
#pragma once

#include <memory>
#include <vector>

#include "avatar/gltf_face.hpp"
#include "avatar/gltf_renderer.hpp"
#include "render/avatar_screen.hpp"
#include "render/overlay_layer.hpp"

namespace eriface {

class GltfView final : public AvatarScreen {
 public:
  // Headless, width x height.
  GltfView(GltfAvatar avatar, int width, int height, int supersample = 2, GltfDrive drive = {});
  // On `target` (its context current in this thread).
  GltfView(GltfAvatar avatar, std::unique_ptr<RenderTarget> target, GltfDrive drive = {});
  ~GltfView() override;
  GltfView(const GltfView&) = delete;
  GltfView& operator=(const GltfView&) = delete;

  // Morph weights from `frame`, the head turned by FAPs 48-50; `translation` in metres.
  int64_t render(const FapFrame& frame, Vec3 translation = {}, const uint8_t* overlay = nullptr,
                 bool overlayChanged = true) override;
  void release() override { target_->release(); }
  std::span<const uint8_t> rgba() const override { return rgba_; }
  int width() const override { return target_->width(); }
  int height() const override { return target_->height(); }
  const RenderTarget& target() const override { return *target_; }
  std::string describe() const override { return face_.avatar().path + " (" + face_.describe() + ")"; }

  const GltfFace& face() const { return face_; }
  Camera camera;
  Lighting lighting;
  Rgb background{0.16f, 0.20f, 0.26f};

 private:
  std::unique_ptr<RenderTarget> target_;
  GltfFace face_;
  GltfRenderer renderer_;
  std::unique_ptr<OverlayLayer> overlay_;
  std::vector<uint8_t> rgba_;
};

}  // namespace eriface
