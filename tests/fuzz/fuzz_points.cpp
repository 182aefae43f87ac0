// The feature-point file beside an avatar and the rig built from what it says, on a small
// sphere of a head: the JSON checks, the FAPU from the points, the snapping, the fields, one
// frame applied. Anything but a clean AvatarFileError or PointRigError is a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "avatar/gltf_avatar.hpp"
#include "avatar/gltf_points.hpp"
#include "face/point_rig.hpp"

namespace {

// A sphere of 10 cm radius, 24 x 24 (the seed corpus's points lie on it).
struct Sphere {
  std::vector<eriface::Vec3> pos, nrm;
  std::vector<uint32_t> tri;
  Sphere() {
    const int rows = 24, cols = 24;
    for (int r = 0; r <= rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const float th = 3.14159265f * static_cast<float>(r) / rows, ph = 6.2831853f * static_cast<float>(c) / cols;
        const eriface::Vec3 n{std::sin(th) * std::sin(ph), std::cos(th), std::sin(th) * std::cos(ph)};
        nrm.push_back(n);
        pos.push_back(n * 0.1f);
      }
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const auto a = static_cast<uint32_t>(r * cols + c), b = static_cast<uint32_t>(r * cols + (c + 1) % cols);
        const uint32_t d = a + cols, e = b + cols;
        tri.insert(tri.end(), {a, d, b, b, d, e});
      }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Sphere s;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const std::vector<eriface::FeaturePoint> points = eriface::parseFeaturePoints(text, "fuzz.fdp.json");
    eriface::PointRig rig(s.pos, s.nrm, s.tri, points, eriface::fapuFromPoints(points));
    std::vector<eriface::Vec3> p = s.pos, n = s.nrm;
    eriface::FapFrame f;
    for (int k = 3; k <= 68; ++k) f.set(k, static_cast<float>((k * 37) % 600 - 300));
    rig.apply(f, p, n);
  } catch (const eriface::AvatarFileError&) {
  } catch (const eriface::PointRigError&) {
  }
  return 0;
}
