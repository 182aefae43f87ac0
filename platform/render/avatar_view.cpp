// Deform + draw + read back of one avatar frame.
#include "render/avatar_view.hpp"

#include <cmath>

namespace eriface {

AvatarView::AvatarView(const AvatarParams& params, int width, int height, int supersample)
    : AvatarView(params, std::make_unique<HeadlessEgl>(width, height, supersample)) {}

AvatarView::AvatarView(const AvatarParams& params, std::unique_ptr<RenderTarget> target)
    : target_(std::move(target)),
      avatar_(buildAvatar(params)),
      deformer_(avatar_.tables, avatar_.mesh),
      renderer_(avatar_.mesh),
      rgba_(target_->readsBack() ? static_cast<size_t>(target_->width()) * static_cast<size_t>(target_->height()) * 4
                                 : 0) {
  overlay_ = std::make_unique<OverlayLayer>(target_->width(), target_->height());
}

AvatarView::~AvatarView() {
  try {
    target_->bind();
  } catch (const std::exception&) {
    // The context is current in another thread: its GL objects go with the context.
  }
  overlay_.reset();
}

int64_t AvatarView::render(const FapFrame& frame, Vec3 translation, const uint8_t* overlay, bool overlayChanged) {
  deformer_.apply(frame, avatar_.fapu);
  model_ = AvatarRenderer::headModel(avatar_, headRotation(frame, avatar_.fapu), translation);
  target_->bind();
  renderer_.draw(avatar_.mesh, model_, camera, lighting, target_->fbWidth(), target_->fbHeight(), background);
  if (overlay) overlay_->draw(overlay, target_->fbWidth(), target_->fbHeight(), overlayChanged);
  return target_->finish(rgba_);
}

bool AvatarView::project(Vec3 p, float& px, float& py) const {
  const float aspect = static_cast<float>(width()) / static_cast<float>(height());
  const float dist = std::sqrt(dot(camera.eye - camera.target, camera.eye - camera.target));
  Mat4 vp = Mat4::perspective(camera.fovYDeg * 3.14159265f / 180.0f, aspect, dist * 0.3f, dist * 3.0f) *
            Mat4::lookAt(camera.eye, camera.target);
  float w = 0;
  Vec3 c = (vp * model_).transform(p, w);
  if (w <= 0) return false;
  px = (c.x / w * 0.5f + 0.5f) * static_cast<float>(width());
  py = (1.0f - (c.y / w * 0.5f + 0.5f)) * static_cast<float>(height());
  return true;
}

}  // namespace eriface
