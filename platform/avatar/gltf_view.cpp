// Pose + draw + read back of one glTF avatar frame.
#include "avatar/gltf_view.hpp"

#include "render/egl_headless.hpp"

namespace eriface {

GltfView::GltfView(GltfAvatar avatar, int width, int height, int supersample, GltfDrive drive)
    : GltfView(std::move(avatar), std::make_unique<HeadlessEgl>(width, height, supersample), drive) {}

GltfView::GltfView(GltfAvatar avatar, std::unique_ptr<RenderTarget> target, GltfDrive drive)
    : target_(std::move(target)),
      face_(std::move(avatar), drive),
      renderer_((target_->bind(), face_.avatar())),
      rgba_(target_->readsBack() ? static_cast<size_t>(target_->width()) * static_cast<size_t>(target_->height()) * 4
                                 : 0) {
  camera = gltfFaceCamera(face_.avatar());
  overlay_ = std::make_unique<OverlayLayer>(target_->width(), target_->height());
}

GltfView::~GltfView() {
  try {
    target_->bind();
  } catch (const std::exception&) {
    // The context is current in another thread: its GL objects go with the context.
  }
  overlay_.reset();
}

int64_t GltfView::render(const FapFrame& frame, Vec3 translation, const uint8_t* overlay, bool overlayChanged) {
  face_.apply(frame);
  Mat4 model = face_.headModel(frame);
  model(0, 3) += translation.x;
  model(1, 3) += translation.y;
  model(2, 3) += translation.z;
  target_->bind();
  renderer_.draw(face_, model, camera, lighting, target_->fbWidth(), target_->fbHeight(), background);
  if (overlay) overlay_->draw(overlay, target_->fbWidth(), target_->fbHeight(), overlayChanged);
  return target_->finish(rgba_);
}

}  // namespace eriface
