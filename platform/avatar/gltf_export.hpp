// The built-in avatar as a glTF 2.0 binary: its neutral mesh (metres, vertex colours), its
// expressions as morph targets named after ARKit's blendshapes (each the FaceDefTables'
// deformation at one FAP value, stated in the file), its FAPU, and nodes for the eyes and
// the head's pivot, so that it opens in Blender or a browser and loads back into eriface
// with the same feature points for the same FAPs.
#pragma once

#include <string>
#include <vector>

#include "face/avatar.hpp"
#include "face/point_rig.hpp"

namespace eriface {

// The .glb bytes (tinygltf writes them).
std::string exportBuiltinGlb(const AvatarParams& params = {});

// The built-in head's MPEG-4 feature points in the exported file's coordinates (metres):
// what `avatar export` writes beside the .glb.
std::vector<FeaturePoint> exportedFeaturePoints(const AvatarParams& params = {});

// The FAP value (FAPU counts) an exported morph whose first rule drives `fap` on `sign`'s
// side shows at weight 1 (every FAP of that morph at this value).
float exportedFull(int fap, int sign);

}  // namespace eriface
