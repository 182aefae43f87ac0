// An avatar from a glTF 2.0 file (.glb or .gltf): its meshes in their bind pose, in metres,
// with their texture coordinates, base-colour textures and facial morph targets. Read at
// start-up (allocates); the per-frame blending of the morphs is `GltfFace` (gltf_face.hpp).
//
// tinygltf parses the file. Two things it does not do are done here: the buffers that
// EXT_meshopt_compression packs are decoded with meshoptimizer before tinygltf sees the
// file (tinygltf 2.7 refuses the extension's fallback buffer), and the images are decoded
// by libwebp (EXT_texture_webp) or OpenCV (PNG, JPEG) after parsing, only those a material
// uses. Skinned meshes are skinned once in the bind pose (p = Σ w·J·IBM·p), morph deltas
// blended before it, so quantised positions (KHR_mesh_quantization) come out in metres.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "face/point_rig.hpp"
#include "util/geometry.hpp"

namespace eriface {

// A file that is not a usable avatar: the message names the file and what is wrong.
class AvatarFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GltfTexture {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // top row first
};

// One draw: a range of the index list with one material.
struct GltfDraw {
  uint32_t firstIndex = 0, indexCount = 0;
  int texture = -1;  // into GltfAvatar::textures, -1: the colour alone
  float colour[4] = {1, 1, 1, 1};
  bool doubleSided = false;  // the material's: false culls the back faces (glTF §3.9.4)
};

// One morph target, merged over the meshes that carry a target of the same name (the VALID
// avatars' jaw and viseme shapes are on the body and on the lower teeth). Sparse: only the
// vertices it moves.
struct GltfMorph {
  std::string name;  // as in the file, prefixes such as "h_expressions." removed
  std::vector<uint32_t> vertex;
  std::vector<Vec3> dPosition, dNormal;
  float statedFull = 0;  // the FAP value at weight 1 the file states (mesh.extras.eriface_fap_full); 0: none
};

struct GltfAvatar {
  std::string path;
  std::vector<Vec3> position, normal;  // bind pose, metres, glTF axes (+Y up, facing +Z)
  std::vector<float> uv;               // 2 per vertex
  std::vector<uint8_t> colour;         // RGB per vertex (COLOR_0, linear), 255 where the file has none
  std::vector<uint32_t> index;         // triangles
  std::vector<GltfDraw> draws;
  std::vector<GltfTexture> textures;
  std::vector<GltfMorph> morphs;
  Vec3 boundsMin, boundsMax;  // of what is kept
  Vec3 eyeMid;                // between the eye joints, else the upper face's estimate
  float eyeSeparation = 0;    // between the eye joints (ES0, metres); 0: no eye joints
  Vec3 headPivot;             // the "Head" joint (FAPs 48-50 turn the head about it), else the bottom centre
  bool headOnly = false;      // cut at the neck joint
  // The FAPU the file states (asset.extras.eriface_fapu, metres per unit, as eriface's own
  // export writes it); all zero: none, estimated from the eyes (gltfFapu).
  float fapuIrisd = 0, fapuEs = 0, fapuEns = 0, fapuMns = 0, fapuMw = 0;
  // MPEG-4 feature points marked on the mesh, from the file beside it (gltf_points.hpp);
  // empty when there is none.
  std::vector<FeaturePoint> points;
  std::string pointsPath;

  int morphIndex(const std::string& name) const;  // -1 if none
};

struct GltfLoadOptions {
  // Keep only what lies above the "Neck" joint (a full-body avatar seen as a head); a file
  // without that joint is kept whole.
  bool cutAtNeck = true;
  size_t maxFileBytes = 64u << 20;
};

// Throws AvatarFileError (a missing, non-regular or too large file among them). Reads the
// feature points beside the file (`head.fdp.json` for `head.glb`) when there are some.
GltfAvatar loadGltfAvatar(const std::string& path, const GltfLoadOptions& opt = {});
// The same from bytes already read (`name` is used in the messages; `.gltf` text or `.glb`).
GltfAvatar loadGltfAvatarFromMemory(const std::string& bytes, const std::string& name, const GltfLoadOptions& opt = {});

}  // namespace eriface
