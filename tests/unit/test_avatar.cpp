// The generated avatar: size, feature points, FAPU, and that each FAP moves its feature
// point by value x FAPU in its + direction, leaves the rest alone, and adds.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "alloc_counter.hpp"
#include "face/avatar.hpp"
#include "fap/fap_table.hpp"

using namespace eriface;

namespace {

const Avatar& avatar() {
  static const Avatar a = buildAvatar();
  return a;
}

// FAPs whose tables translate the feature point (all but the rotations and pupil sizes).
bool translational(const FapInfo& f) {
  return f.number >= 3 && f.unit != FapUnit::AU && f.plusDir != FapDir::Growing && f.plusDir != FapDir::ConcaveUp;
}

}  // namespace

TEST(Avatar, SizeAndParts) {
  const Avatar& a = avatar();
  EXPECT_GE(a.mesh.vertexCount(), 3000u);
  EXPECT_LE(a.mesh.vertexCount(), 65536u);
  EXPECT_GT(a.eyes[0].vertexCount, 100u);
  EXPECT_GT(a.teeth.vertexCount, 100u);
  EXPECT_GT(a.mouth.vertexCount, 100u);
  EXPECT_GT(a.tongue.vertexCount, 50u);
  EXPECT_GT(a.ears.vertexCount, 100u);
  // Normals are unit length.
  for (Vec3 n : a.mesh.normals()) ASSERT_NEAR(std::sqrt(dot(n, n)), 1.0f, 1e-3f);
}

TEST(Avatar, FapuMatchesTheDesignedProportions) {
  const Avatar& a = avatar();
  const AvatarParams p;
  EXPECT_NEAR(a.fapu.es * 1024, p.eyeSeparation, 0.02f);
  EXPECT_NEAR(a.fapu.irisd * 1024, p.irisDiameter, 0.05f);
  EXPECT_NEAR(a.fapu.ens * 1024, p.eyeNose, 0.15f);
  EXPECT_NEAR(a.fapu.mns * 1024, p.mouthNose, 0.15f);
  EXPECT_NEAR(a.fapu.mw * 1024, p.mouthWidth, 0.35f);
  EXPECT_FLOAT_EQ(a.fapu.au, 1e-5f);
}

TEST(Avatar, LeftIsPlusX) {
  const Avatar& a = avatar();
  EXPECT_GT(a.fdpPosition({3, 5}).x, 0);  // left pupil
  EXPECT_LT(a.fdpPosition({3, 6}).x, 0);
  EXPECT_GT(a.fdpPosition({2, 4}).x, 0);                        // left lip corner
  EXPECT_GT(a.fdpPosition({4, 1}).y, a.fdpPosition({3, 1}).y);  // brow above the lid
  EXPECT_GT(a.fdpPosition({9, 3}).z, a.fdpPosition({3, 5}).z);  // nose tip in front of the eyes
}

TEST(Avatar, EachFapMovesItsFeaturePointByValueTimesFapu) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  for (const FapInfo& info : allFaps()) {
    if (!translational(info)) continue;
    const int v = a.fdpVertexOf(info.fdp);
    ASSERT_GE(v, 0) << info.name;
    const Vec3 dir = dirVector(info.plusDir);
    for (float value : {-300.0f, 200.0f, 700.0f}) {
      if (!info.bidirectional && value < 0) continue;
      FapFrame f;
      f.set(info.number, value);
      d.apply(f, a.fapu);
      const Vec3 moved = a.mesh.positions()[static_cast<size_t>(v)] - a.mesh.neutralPositions()[static_cast<size_t>(v)];
      const float expect = value * a.fapu.of(info.unit);
      // Along the + direction: within 1 %.
      EXPECT_NEAR(dot(moved, dir), expect, std::fabs(expect) * 0.01f) << info.name << " at " << value;
      // Across it: nothing, except the eyelids, which slide over the eyeball: their depth
      // follows the skin surface, bounded here by the slope of a sphere at 60 degrees.
      const Vec3 across = moved - dir * dot(moved, dir);
      const float limit =
          (info.number >= 19 && info.number <= 22) ? 0.7f * std::fabs(expect) + 0.02f : 0.01f * std::fabs(expect);
      EXPECT_LE(std::sqrt(dot(across, across)), limit) << info.name << " at " << value;
    }
  }
}

TEST(Avatar, VerticesOutsideAFapRegionStayAndDisplacementsAdd) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  const auto neutral = std::vector<Vec3>(a.mesh.neutralPositions().begin(), a.mesh.neutralPositions().end());
  for (int fap : {3, 12, 19, 31, 41, 51}) {
    std::set<Index> region;
    for (const auto& m : a.tables.byFap[static_cast<size_t>(fap)].meshes)
      region.insert(m.vertices.begin(), m.vertices.end());
    FapFrame f;
    f.set(fap, 400);
    d.apply(f, a.fapu);
    size_t moved = 0;
    for (size_t v = 0; v < neutral.size(); ++v) {
      Vec3 dv = a.mesh.positions()[v] - neutral[v];
      if (!region.count(static_cast<Index>(v)))
        ASSERT_EQ(dot(dv, dv), 0.0f) << "FAP " << fap << " vertex " << v;
      else
        moved += dot(dv, dv) > 0;
    }
    EXPECT_GT(moved, 20u) << fap;
  }
  // Two FAPs together = the sum of their offsets (both linear tables).
  auto offsetOf = [&](FapFrame f) {
    d.apply(f, a.fapu);
    std::vector<Vec3> out(neutral.size());
    for (size_t v = 0; v < neutral.size(); ++v) out[v] = a.mesh.positions()[v] - neutral[v];
    return out;
  };
  FapFrame jaw, corner, both;
  jaw.set(3, 500);
  corner.set(12, 300);
  both.set(3, 500);
  both.set(12, 300);
  auto o1 = offsetOf(jaw), o2 = offsetOf(corner), o12 = offsetOf(both);
  for (size_t v = 0; v < neutral.size(); ++v) {
    Vec3 e = o12[v] - o1[v] - o2[v];
    ASSERT_LT(std::sqrt(dot(e, e)), 1e-4f) << v;
  }
}

TEST(Avatar, EyeballsRotateAboutTheirCentres) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  FapFrame f;
  f.set(23, 20000);  // 0.2 rad to the face's left
  f.set(26, 10000);  // right eye 0.1 rad down
  d.apply(f, a.fapu);
  const Vec3 l = a.fdpPosition({3, 5}) - a.eyeCentre[0];
  EXPECT_NEAR(std::atan2(l.x, l.z), 0.2f, 1e-3f);
  const Vec3 r = a.fdpPosition({3, 6}) - a.eyeCentre[1];
  EXPECT_NEAR(std::atan2(-r.y, r.z), 0.1f, 1e-3f);
  EXPECT_NEAR(std::sqrt(dot(l, l)), a.eyeballRadius, 1e-3f);
}

TEST(Avatar, DeformingAllocatesNothing) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  FapFrame f;
  for (int n = 3; n <= 68; ++n) f.set(n, 100);
  f.mask.set(2);
  f.expression = {1, 40, 6, 20, 0, 0};
  d.apply(f, a.fapu);  // warm
  test::AllocationScope scope;
  for (int i = 0; i < 10; ++i) d.apply(f, a.fapu);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Avatar, IdentitiesBuild) {
  AvatarParams p;
  p.eyeSeparation = 5.8f;
  p.mouthWidth = 4.4f;
  p.noseWidth = 1.25f;
  Avatar a = buildAvatar(p);
  EXPECT_NEAR(a.fapu.es * 1024, 5.8f, 0.02f);
}

// The largest head grid the config allows (head_rows 200, head_cols 240) builds within the
// mesh's capacity and its 16-bit indices (250 x 300, then inside the range, failed with
// "Mesh: vertex capacity 60000 exceeded").
TEST(Avatar, TheLargestConfiguredGridFitsTheMesh) {
  AvatarParams p;
  p.headRows = 200;
  p.headCols = 240;
  const Avatar av = buildAvatar(p);
  EXPECT_GT(av.mesh.vertexCount(), 48000u);
  EXPECT_LE(av.mesh.vertexCount(), 65536u);
  p.headRows = 400;  // beyond the range: clamped to it, not a crash
  p.headCols = 480;
  EXPECT_EQ(buildAvatar(p).mesh.vertexCount(), av.mesh.vertexCount());
}
