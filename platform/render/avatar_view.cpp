// Deform + draw + read back of one avatar frame.
#include "render/avatar_view.hpp"

#include <cmath>

namespace eriface {

AvatarView::AvatarView(const AvatarParams& params, int width, int height, int supersample)
    : egl_(width, height, supersample),
      avatar_(buildAvatar(params)),
      deformer_(avatar_.tables, avatar_.mesh),
      renderer_(avatar_.mesh),
      rgba_(static_cast<size_t>(width) * height * 4) {}

AvatarView::~AvatarView() {
  try {
    egl_.bind();
  } catch (const std::exception&) {
    // The context is current in another thread: its GL objects go with the context.
  }
}

void AvatarView::render(const FapFrame& frame, Vec3 translation) {
  deformer_.apply(frame, avatar_.fapu);
  model_ = AvatarRenderer::headModel(avatar_, headRotation(frame, avatar_.fapu), translation);
  egl_.bind();
  renderer_.draw(avatar_.mesh, model_, camera, lighting, egl_.fbWidth(), egl_.fbHeight(), background);
  egl_.readRgba(rgba_);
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
