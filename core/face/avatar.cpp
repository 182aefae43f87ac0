// Procedural avatar: a head surface on a (latitude, longitude) grid with slits for the eyes
// and the mouth, eyeballs, teeth, a mouth cavity, tongue, ears and neck; feature points
// placed on it and FaceDefTables generated from the feature geometry and region masks.
// The steps are in avatar_build.hpp, one file each.
#include "face/avatar.hpp"

#include <stdexcept>

#include "face/avatar_build.hpp"

namespace eriface {

Vec3 Avatar::fdpPosition(FdpId id) const {
  const int k = fdpDenseIndex(id);
  if (k < 0) return {};
  const int v = fdpVertex[static_cast<size_t>(k)];
  return v >= 0 ? mesh.positions()[static_cast<size_t>(v)] : fdpNeutral[static_cast<size_t>(k)];
}

Avatar buildAvatar(const AvatarParams& p) {
  using namespace avatar_build;
  Avatar av;
  av.params = p;
  av.mesh = Mesh(60000, 360000);
  FaceShape shape(av.params);
  av.eyeCentre[0] = shape.eyeCentre[0];
  av.eyeCentre[1] = shape.eyeCentre[1];
  av.eyeballRadius = shape.eyeR;
  HeadGrid head;
  head.build(shape, av);
  const InnerParts parts = buildParts(shape, av);
  head.colour(shape, av);
  placeFdps(shape, head, parts, av);
  for (int k = 0; k < kNumFdps; ++k)
    if (av.fdpVertex[static_cast<size_t>(k)] < 0 && !(allFdps()[static_cast<size_t>(k)] == FdpId{7, 1}) &&
        !(allFdps()[static_cast<size_t>(k)] == FdpId{11, 4}))
      throw std::logic_error("avatar: feature point without a vertex");
  FapuPoints fp{fdpAt(av, 3, 1),  fdpAt(av, 3, 3), fdpAt(av, 3, 5), fdpAt(av, 3, 6),
                fdpAt(av, 9, 15), fdpAt(av, 2, 2), fdpAt(av, 8, 3), fdpAt(av, 8, 4)};
  av.fapu = computeFapu(fp);
  buildTables(shape, head, parts, av);
  av.mesh.finish();
  return av;
}

}  // namespace eriface
