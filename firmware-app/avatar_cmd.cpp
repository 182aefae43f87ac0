// `eriface avatar info` and `eriface avatar export`.
#include <cstdio>

#include "avatar/gltf_export.hpp"
#include "avatar/gltf_face.hpp"
#include "avatar/gltf_points.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_table.hpp"
#include "storage/storage.hpp"

namespace eriface {

int runAvatarInfo(const std::string& path, const std::string& morphs) {
  GltfFace face(loadGltfAvatar(path), gltfDriveNamed(morphs));
  const GltfAvatar& av = face.avatar();
  std::printf("avatar %s: %zu vertices, %zu triangles, %zu draws, %zu textures, %zu morph targets%s\n", path.c_str(),
              av.position.size(), av.index.size() / 3, av.draws.size(), av.textures.size(), av.morphs.size(),
              av.headOnly ? " (cut at the neck joint)" : "");
  std::printf("bounds (%.3f, %.3f, %.3f) .. (%.3f, %.3f, %.3f) m; eyes at (%.3f, %.3f, %.3f), %s\n", av.boundsMin.x,
              av.boundsMin.y, av.boundsMin.z, av.boundsMax.x, av.boundsMax.y, av.boundsMax.z, av.eyeMid.x, av.eyeMid.y,
              av.eyeMid.z, av.eyeSeparation > 0 ? "from the eye joints" : "estimated (no eye joints)");
  const Fapu& f = face.fapu();
  std::printf("FAPU0 (mm): ES0 %.1f, IRISD0 %.1f, ENS0 %.1f, MNS0 %.1f, MW0 %.1f (%s)\n", f.es * 1024e3,
              f.irisd * 1024e3, f.ens * 1024e3, f.mns * 1024e3, f.mw * 1024e3,
              face.rig()      ? "from the feature points"
              : av.fapuEs > 0 ? "stated in the file"
                              : "from the eye separation");
  std::printf("%s\n", face.describe().c_str());
  if (!av.pointsPath.empty()) std::printf("feature points: %s (%zu)\n", av.pointsPath.c_str(), av.points.size());
  if (const PointRig* rig = face.rig()) {
    std::printf("  FAPs driven:");
    for (int n : rig->faps()) std::printf(" %d", n);
    std::printf("\n");
    return 0;
  }
  std::printf("  %-22s %-4s %-24s %-5s %-9s %s\n", "morph", "FAP", "", "side", "full", "share");
  for (const BoundRule& r : face.rules())
    std::printf("  %-22s %-4d %-24s %-5s %-9.0f %.2f%s\n", av.morphs[static_cast<size_t>(r.morph)].name.c_str(), r.fap,
                std::string(fapInfo(r.fap).name).c_str(), r.sign > 0 ? "+" : "-", r.full, r.share,
                r.fitted ? " (fitted)" : "");
  return 0;
}

int runAvatarExport(const std::string& out) {
  const std::string glb = exportBuiltinGlb();
  writeFileAtomically(out, glb);
  const std::string points = featurePointsPathFor(out);
  writeFileAtomically(points, featurePointsJson(exportedFeaturePoints()));
  std::printf("wrote the built-in avatar to %s (%zu bytes) and its feature points to %s\n", out.c_str(), glb.size(),
              points.c_str());
  return 0;
}

}  // namespace eriface
