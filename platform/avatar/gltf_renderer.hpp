// GLES2 drawing of a glTF avatar: its base-colour textures, the blended positions and
// normals uploaded each frame, the same two lights as the built-in head.
#pragma once

#include <vector>

#include "avatar/gltf_face.hpp"
#include "render/avatar_renderer.hpp"

namespace eriface {

class GltfRenderer {
 public:
  // Needs a current GLES2 context: compiles the shaders, uploads the textures (mipmapped
  // when their sides are powers of two), the texture coordinates and the indices.
  explicit GltfRenderer(const GltfAvatar& av);
  ~GltfRenderer();
  GltfRenderer(const GltfRenderer&) = delete;
  GltfRenderer& operator=(const GltfRenderer&) = delete;

  // Clears to `background` and draws `face`'s current mesh. No allocation.
  void draw(const GltfFace& face, const Mat4& model, const Camera& cam, const Lighting& light, int viewportW,
            int viewportH, Rgb background);

 private:
  unsigned program_ = 0, vboDynamic_ = 0, vboUv_ = 0, vboCol_ = 0, ibo_ = 0;
  std::vector<unsigned> textures_;
  int aPos_ = -1, aNrm_ = -1, aUv_ = -1, aCol_ = -1;
  SceneUniforms u_;
  int uTex_ = -1, uColour_ = -1, uTextured_ = -1;
  bool wideIndices_ = false;
  std::vector<float> staging_;  // interleaved position + normal, sized once
};

// A camera that frames the avatar's face: on +z in front of the eyes, the head (4.2 eye
// separations, or what is kept when there are no eye joints) filling most of the picture.
Camera gltfFaceCamera(const GltfAvatar& av);

}  // namespace eriface
