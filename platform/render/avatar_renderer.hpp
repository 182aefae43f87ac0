// GLES2 renderer of the avatar mesh: per-pixel wrapped diffuse + Blinn-Phong specular with a
// key and a fill light. Works in any current GLES2 context (headless or KMS).
#pragma once

#include <vector>

#include "face/avatar.hpp"
#include "util/mat.hpp"

namespace eriface {

struct Lighting {
  Vec3 keyDir{0.45f, 0.55f, 0.75f};  // toward the light
  Rgb key{0.95f, 0.92f, 0.88f};
  Vec3 fillDir{-0.6f, 0.1f, 0.6f};
  Rgb fill{0.30f, 0.32f, 0.38f};
  Rgb ambient{0.22f, 0.22f, 0.24f};
};

struct Camera {
  Vec3 eye{0, -1.0f, 70.0f};
  Vec3 target{0, -1.0f, 0};
  float fovYDeg = 27.0f;
};

// The uniforms both avatar shaders (the built-in head's and a glTF avatar's) share: the
// model matrix, its normal matrix, the camera and the two lights.
struct SceneUniforms {
  int model = -1, normal = -1, viewProj = -1, eye = -1, keyDir = -1, key = -1, fillDir = -1, fill = -1, ambient = -1;
  void locate(unsigned program);
  // Sets them for `program` (in use). `model` is rigid. No allocation.
  void set(const Mat4& model, const Camera& cam, const Lighting& light, int viewportW, int viewportH) const;
};

// Interleaves `n` positions and normals into `out` (6 floats a vertex, sized by the caller),
// the layout both avatar renderers upload each frame. No allocation.
void interleavePositionsNormals(const Vec3* pos, const Vec3* nrm, size_t n, float* out);

class AvatarRenderer {
 public:
  // Needs a current GLES2 context. Compiles the shaders and uploads the static attributes.
  explicit AvatarRenderer(const Mesh& mesh);
  ~AvatarRenderer();
  AvatarRenderer(const AvatarRenderer&) = delete;
  AvatarRenderer& operator=(const AvatarRenderer&) = delete;

  // Clears to `background` (alpha 0 where nothing is drawn), uploads the current
  // positions and normals and draws. `model` places the head (rotation from FAPs 48-50 about
  // the pivot, and any translation). No allocation.
  void draw(const Mesh& mesh, const Mat4& model, const Camera& cam, const Lighting& light, int viewportW, int viewportH,
            Rgb background);

  static Mat4 headModel(const Avatar& av, const Mat3& rotation, Vec3 translation);

 private:
  unsigned program_ = 0, vboDynamic_ = 0, vboStatic_ = 0, ibo_ = 0;
  int aPos_ = -1, aNrm_ = -1, aCol_ = -1;
  SceneUniforms u_;
  size_t vertexCount_ = 0, indexCount_ = 0;
  std::vector<float> staging_;  // interleaved position + normal, allocated once
};

}  // namespace eriface
