// The feature-point rig on the built-in head: its mesh and its own FDPs given as marked
// points, compared with the head's hand-built FaceDefTables.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include "face/avatar.hpp"
#include "face/point_rig.hpp"
#include "fap/fap_table.hpp"

using namespace eriface;

namespace {

struct Head {
  Avatar av = buildAvatar();
  std::vector<Vec3> pos, nrm;
  std::vector<uint32_t> tri;
  std::vector<FeaturePoint> points;
  Head() {
    pos.assign(av.mesh.neutralPositions().begin(), av.mesh.neutralPositions().end());
    nrm.assign(av.mesh.neutralNormals().begin(), av.mesh.neutralNormals().end());
    for (Index i : av.mesh.indices()) tri.push_back(i);
    for (FdpId id : allFdps()) {
      const int v = av.fdpVertexOf(id);
      if (v >= 0) points.push_back({id, pos[static_cast<size_t>(v)]});
    }
  }
};

const Head& head() {
  static const Head h;
  return h;
}

float len(Vec3 v) { return std::sqrt(dot(v, v)); }

// Where each FDP vertex goes under `f`, by the rig (false) or the built-in tables (true).
std::vector<Vec3> moved(PointRig& rig, const FapFrame& f) {
  std::vector<Vec3> p = head().pos, n = head().nrm;
  rig.apply(f, p, n);
  return p;
}

std::vector<Vec3> movedBuiltIn(const FapFrame& f) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  d.apply(f, a.fapu);
  return {a.mesh.positions().begin(), a.mesh.positions().end()};
}

Vec3 at(const std::vector<Vec3>& p, const PointRig& rig, int g, int i) {
  return p[static_cast<size_t>(rig.vertexOf({uint8_t(g), uint8_t(i)}))];
}

Vec3 rest(const PointRig& rig, int g, int i) { return at(head().pos, rig, g, i); }

}  // namespace

TEST(FapuFromPoints, MatchesTheBuiltInHeadsFapu) {
  const Fapu f = fapuFromPoints(head().points), b = head().av.fapu;
  EXPECT_NEAR(f.es, b.es, 0.02f * b.es);
  EXPECT_NEAR(f.irisd, b.irisd, 0.05f * b.irisd);
  EXPECT_NEAR(f.ens, b.ens, 0.05f * b.ens);
  EXPECT_NEAR(f.mns, b.mns, 0.05f * b.mns);
  EXPECT_NEAR(f.mw, b.mw, 0.05f * b.mw);
}

TEST(FapuFromPoints, NamesWhatIsMissingOrInverted) {
  std::vector<FeaturePoint> p;
  for (const FeaturePoint& q : head().points)
    if (!(q.id == FdpId{9, 15}) && !(q.id == FdpId{3, 6})) p.push_back(q);
  try {
    (void)fapuFromPoints(p);
    FAIL() << "no error";
  } catch (const PointRigError& e) {
    EXPECT_NE(std::string(e.what()).find("3.6, 9.15"), std::string::npos) << e.what();
  }
  std::vector<FeaturePoint> mirrored = head().points;
  for (FeaturePoint& q : mirrored) q.position.x = -q.position.x;
  EXPECT_THROW((void)fapuFromPoints(mirrored), PointRigError);
}

TEST(PointRig, EachFapMovesItsOwnPointByValueTimesFapu) {
  const Head& h = head();
  PointRig rig(h.pos, h.nrm, h.tri, h.points, fapuFromPoints(h.points));
  EXPECT_EQ(rig.eyeballs(), 2u);
  int checked = 0;
  for (int n : rig.faps()) {
    const FapInfo& info = fapInfo(n);
    if (n == 3 || (n >= 23 && n <= 28)) continue;  // the jaw is checked below, the eyeballs turn
    FapFrame f;
    f.set(n, 200);
    const std::vector<Vec3> p = moved(rig, f);
    const Vec3 d = at(p, rig, info.fdp.group, info.fdp.index) - rest(rig, info.fdp.group, info.fdp.index);
    const Vec3 want = dirVector(info.plusDir) * (200 * rig.fapu().of(info.unit));
    if (n >= 19 && n <= 22)  // along the FAP's axis: the lid also slides out over the eyeball
      EXPECT_NEAR(dot(d, dirVector(info.plusDir)), len(want), 0.02f * len(want)) << "FAP " << n << " " << info.name;
    else
      EXPECT_LT(len(d - want), 0.02f * len(want)) << "FAP " << n << " " << info.name;
    ++checked;
  }
  EXPECT_GE(checked, 35);
}

TEST(PointRig, KeepsTheLipsAndTheLidsApart) {
  const Head& h = head();
  PointRig rig(h.pos, h.nrm, h.tri, h.points, fapuFromPoints(h.points));
  auto motion = [&](int fap, float v, int g, int i) {
    FapFrame f;
    f.set(fap, v);
    return len(at(moved(rig, f), rig, g, i) - rest(rig, g, i));
  };
  // Upper lip down, lower lip up: the other lip stays.
  EXPECT_LT(motion(4, 300, 2, 3), 0.05f * motion(4, 300, 2, 2));
  EXPECT_LT(motion(5, 300, 2, 2), 0.05f * motion(5, 300, 2, 3));
  // The jaw: the chin and the lower lip go, the upper lip stays.
  const float chin = motion(3, 512, 2, 1);
  EXPECT_NEAR(chin, 512 * rig.fapu().mns, 0.02f * chin);
  EXPECT_GT(motion(3, 512, 2, 3), 0.8f * chin);
  EXPECT_LT(motion(3, 512, 2, 2), 0.05f * chin);
  // A lid closes, the other lid and the other eye stay.
  const float lid = motion(19, 1024, 3, 1);
  EXPECT_LT(motion(19, 1024, 3, 3), 0.05f * lid);
  EXPECT_LT(motion(19, 1024, 3, 2), 0.05f * lid);
  // A brow goes up; the lid below it much less.
  EXPECT_LT(motion(31, 300, 3, 1), 0.5f * motion(31, 300, 4, 1));
}

TEST(PointRig, TurnsTheEyeballsAndKeepsTheLidsOnThem) {
  const Head& h = head();
  PointRig rig(h.pos, h.nrm, h.tri, h.points, fapuFromPoints(h.points));
  FapFrame f;
  f.set(23, 20000);  // 0.2 rad toward the face's left
  f.set(19, 1024);   // the left upper lid closed
  std::vector<Vec3> p = h.pos, n = h.nrm;
  for (size_t e = 0; e < 2; ++e) {
    std::printf("eyeball %zu: centre found %.3f %.3f %.3f r %.3f, built-in %.3f %.3f %.3f r %.3f\n", e,
                rig.eyeballCentre(e).x, rig.eyeballCentre(e).y, rig.eyeballCentre(e).z, rig.eyeballRadius(e),
                h.av.eyeCentre[e].x, h.av.eyeCentre[e].y, h.av.eyeCentre[e].z, h.av.eyeballRadius);
    EXPECT_LT(len(rig.eyeballCentre(e) - h.av.eyeCentre[e]), 0.1f * h.av.eyeballRadius);
    EXPECT_NEAR(rig.eyeballRadius(e), h.av.eyeballRadius, 0.1f * h.av.eyeballRadius);
  }
  rig.apply(f, p, n);
  EXPECT_GT(at(p, rig, 3, 5).x - rest(rig, 3, 5).x, 0.1f * h.av.eyeballRadius);
  EXPECT_NEAR(at(p, rig, 3, 6).x, rest(rig, 3, 6).x, 1e-6f);
  // No vertex of the closed lid inside the eyeball.
  const Vec3 c = h.av.eyeCentre[0];
  const int lidV = rig.vertexOf({3, 1});
  EXPECT_GE(len(p[static_cast<size_t>(lidV)] - c), 0.98f * len(h.pos[static_cast<size_t>(lidV)] - c));
  for (const Vec3& q : n) ASSERT_NEAR(len(q), 1.0f, 1e-3f);
}

// Against the built-in head's own tables: where its feature points (lips, eyes, brows) go
// for the FAPs the engine drives, the mean difference as a share of the FAP's own point's
// travel (measured: 0.10 for the jaw, 0.000-0.015 for the others).
TEST(PointRig, MovesTheFeaturePointsAsTheBuiltInTablesDo) {
  const Head& h = head();
  PointRig rig(h.pos, h.nrm, h.tri, h.points, fapuFromPoints(h.points));
  for (int n : {3, 4, 5, 6, 7, 12, 13, 19, 20, 31, 32, 33, 34, 35, 36}) {
    FapFrame f;
    f.set(n, n == 19 || n == 20 ? 512.0f : 200.0f);
    const std::vector<Vec3> ours = moved(rig, f), theirs = movedBuiltIn(f);
    const FdpId own = fapInfo(n).fdp;
    const float travel = len(at(theirs, rig, own.group, own.index) - rest(rig, own.group, own.index));
    double err = 0;
    int k = 0;
    for (const FeaturePoint& q : h.points) {
      if (q.id.group != 2 && q.id.group != 3 && q.id.group != 4 && q.id.group != 8) continue;
      if (q.id.group == 3 && (q.id.index == 5 || q.id.index == 6)) continue;  // pupils
      const Vec3 a = at(ours, rig, q.id.group, q.id.index) - q.position;
      const Vec3 b = at(theirs, rig, q.id.group, q.id.index) - q.position;
      err += len(a - b);
      ++k;
    }
    const double meanShare = err / k / travel;
    std::printf("FAP %2d %-22s mean difference %.3f of the travel\n", n, std::string(fapInfo(n).name).c_str(),
                meanShare);
    // The built-in jaw turns about a hinge (the chin also goes back); the rig's translates.
    EXPECT_LT(meanShare, n == 3 ? 0.15 : 0.05) << "FAP " << n;
  }
}

TEST(PointRig, ApplyAllocatesNothing) {
  const Head& h = head();
  PointRig rig(h.pos, h.nrm, h.tri, h.points, fapuFromPoints(h.points));
  std::vector<Vec3> p = h.pos, n = h.nrm;
  FapFrame f;
  for (int fap : {3, 4, 5, 12, 13, 19, 20, 23, 31, 32}) f.set(fap, 150);
  test::AllocationScope scope;
  for (int i = 0; i < 5; ++i) rig.apply(f, p, n);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(PointRig, RefusesAPointOffTheMesh) {
  const Head& h = head();
  std::vector<FeaturePoint> p = h.points;
  for (FeaturePoint& q : p)
    if (q.id == FdpId{2, 1}) q.position.z += 5;  // 5 cm in front of the chin
  try {
    PointRig rig(h.pos, h.nrm, h.tri, p, fapuFromPoints(p));
    FAIL() << "no error";
  } catch (const PointRigError& e) {
    EXPECT_NE(std::string(e.what()).find("feature point 2.1"), std::string::npos) << e.what();
  }
}
