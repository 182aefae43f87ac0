// A glTF avatar driven by FAPs, one of two ways: a morph scheme's rules bound to the
// avatar's morphs (fitted at start-up), per frame the weights and the blended positions and
// normals; or the MPEG-4 feature points marked beside the file, a PointRig's fields per FAP.
// Buffers are sized once (no allocation per frame).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "avatar/gltf_avatar.hpp"
#include "face/morph_schemes.hpp"
#include "fap/fap_frame.hpp"
#include "util/mat.hpp"

namespace eriface {

struct BoundRule {
  int morph;  // into GltfAvatar::morphs
  int fap, sign;
  float full, share;
  bool fitted;  // `full` from the morph's geometry (else the scheme's or the file's value)
};

// How FAPs move a glTF avatar.
struct GltfDrive {
  const MorphScheme* scheme = nullptr;  // these morphs; null: chosen (below)
  bool points = false;                  // the feature points beside the file
};
// "auto" (the morph scheme that names most of the avatar's morphs, else its feature points),
// "arkit", "valid" (those morphs) or "points"; throws std::invalid_argument for another name.
GltfDrive gltfDriveNamed(std::string_view name);

class GltfFace {
 public:
  // Binds the drive. Throws AvatarFileError when no rule of the scheme finds its morph, or
  // the feature points are missing or do not make a rig (the message says which).
  explicit GltfFace(GltfAvatar avatar, GltfDrive drive = {});

  // Weights from `f`, then the blended mesh. No allocation.
  void apply(const FapFrame& f);

  const GltfAvatar& avatar() const { return av_; }
  // The morph scheme; null when the feature points drive it.
  const MorphScheme* scheme() const { return scheme_; }
  const PointRig* rig() const { return rig_ ? &*rig_ : nullptr; }
  const std::vector<BoundRule>& rules() const { return rules_; }
  const std::vector<float>& weights() const { return weight_; }
  const std::vector<Vec3>& positions() const { return pos_; }
  const std::vector<Vec3>& normals() const { return nrm_; }
  const Fapu& fapu() const { return fapu_; }
  // The head's rotation (FAPs 48–50) about the neck, as a model matrix.
  Mat4 headModel(const FapFrame& f) const;
  // What was bound, for the start-up line: "valid scheme: 34 of 34 rules, 30 of 65 morphs".
  std::string describe() const;

 private:
  GltfAvatar av_;
  void bindMorphs();
  void bindPoints();

  const MorphScheme* scheme_;
  std::optional<PointRig> rig_;
  Fapu fapu_;
  Vec3 pivot_;
  std::vector<BoundRule> rules_;
  std::vector<float> weight_;
  std::vector<Vec3> pos_, nrm_;
};

// The avatar's FAPU: as the file states them, else estimated from its eye separation (the
// built-in avatar's proportions for the other distances; the eyes' joints give ES0, else
// 0.36 of the head's width).
Fapu gltfFapu(const GltfAvatar& av);

}  // namespace eriface
