// The feature-point file beside a glTF avatar: read, checked, written (nlohmann's JSON).
#include "avatar/gltf_points.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "avatar/gltf_avatar.hpp"
#include "fap/fap_table.hpp"
#include "util/read_file.hpp"

namespace eriface {
namespace {

// "G.I" → the FDP; {0,0} when it is not one.
FdpId fdpNamed(const std::string& s) {
  unsigned g = 0, i = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%u.%u%c", &g, &i, &tail) != 2 || g > 255 || i > 255) return {};
  const FdpId id{static_cast<uint8_t>(g), static_cast<uint8_t>(i)};
  return fdpDenseIndex(id) >= 0 ? id : FdpId{};
}

}  // namespace

std::string featurePointsPathFor(const std::string& avatar) {
  return std::filesystem::path(avatar).replace_extension(".fdp.json").string();
}

std::vector<FeaturePoint> parseFeaturePoints(const std::string& text, const std::string& name) {
  auto fail = [&](const std::string& what) {
    return AvatarFileError(name + ": " + what + " (a feature-point file: {\"eriface_feature_points\": 1, \"points\": " +
                           "{\"2.1\": [x, y, z], ...}}, metres in the glTF scene's axes)");
  };
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw fail("not a JSON object");
  if (!j.contains("eriface_feature_points") || j["eriface_feature_points"] != 1)
    throw fail("\"eriface_feature_points\" must be 1 (the only version)");
  if (!j.contains("points") || !j["points"].is_object() || j["points"].empty())
    throw fail("\"points\" must be an object of feature points");
  std::vector<FeaturePoint> out;
  for (const auto& [key, value] : j["points"].items()) {
    const FdpId id = fdpNamed(key);
    if (!id.valid()) throw fail("\"" + key + "\" is not an MPEG-4 feature point (2.1 .. 11.6)");
    if (!value.is_array() || value.size() != 3 || !value[0].is_number() || !value[1].is_number() ||
        !value[2].is_number())
      throw fail("point " + key + " must be [x, y, z]");
    const Vec3 p{value[0].get<float>(), value[1].get<float>(), value[2].get<float>()};
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || std::fabs(p.x) > 1e3f ||
        std::fabs(p.y) > 1e3f || std::fabs(p.z) > 1e3f)
      throw fail("point " + key + " is not a finite position within 1 km");
    out.push_back({id, p});
  }
  return out;
}

std::vector<FeaturePoint> readFeaturePoints(const std::string& path) {
  std::string text;
  try {
    text = readFileCapped(path, 1u << 20, "feature points");
  } catch (const FileReadError& e) {
    throw AvatarFileError(e.what());
  }
  return parseFeaturePoints(text, path);
}

std::string featurePointsJson(const std::vector<FeaturePoint>& points) {
  // One point a line, to a micrometre.
  std::string out = "{\n \"eriface_feature_points\": 1,\n \"points\": {\n";
  for (size_t k = 0; k < points.size(); ++k) {
    const FeaturePoint& p = points[k];
    char line[120];
    std::snprintf(line, sizeof line, "  \"%d.%d\": [%.6f, %.6f, %.6f]%s\n", p.id.group, p.id.index, p.position.x,
                  p.position.y, p.position.z, k + 1 < points.size() ? "," : "");
    out += line;
  }
  return out + " }\n}\n";
}

}  // namespace eriface
