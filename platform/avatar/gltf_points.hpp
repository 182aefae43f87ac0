// MPEG-4 feature points marked on a glTF avatar, in a JSON file beside it
// (`head.glb` → `head.fdp.json`):
//
//   {"eriface_feature_points": 1,
//    "points": {"2.1": [0.0, -0.105, 0.049], "3.5": [0.032, 0.0, 0.088], ...}}
//
// Each point is a position in the glTF scene's coordinates (metres, +y up, the face toward
// +z, its left eye at +x, node transforms applied), on the mesh. `eriface avatar export`
// writes one for the built-in head; the README lists the points the rig uses.
#pragma once

#include <string>
#include <vector>

#include "face/point_rig.hpp"

namespace eriface {

// `avatar` with its extension replaced by ".fdp.json".
std::string featurePointsPathFor(const std::string& avatar);

// Throws AvatarFileError naming the file and what is wrong with it.
std::vector<FeaturePoint> readFeaturePoints(const std::string& path);
std::vector<FeaturePoint> parseFeaturePoints(const std::string& text, const std::string& name);

std::string featurePointsJson(const std::vector<FeaturePoint>& points);

}  // namespace eriface
