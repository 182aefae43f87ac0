// Landmarks -> FAPs: head motion removed, each FAP's point, axis, sign and unit.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "neutral_face.hpp"
#include "teacher/mesh_faps.hpp"

namespace eriface {
namespace {

using test_faces::neutralFace;

// The face turned by `angle`, scaled by `s` and moved, as a head moving in the frame does.
MeshLandmarks moved(const MeshLandmarks& p, float angle, float s, float tx, float ty) {
  MeshLandmarks q{};
  const float c = std::cos(angle), si = std::sin(angle);
  for (size_t i = 0; i < p.size(); ++i)
    q[i] = {s * (c * (p[i].x - 160) - si * (p[i].y - 120)) + 160 + tx,
            s * (si * (p[i].x - 160) + c * (p[i].y - 120)) + 120 + ty};
  return q;
}

void shift(MeshLandmarks& p, int i, float dx, float dy) {
  p[static_cast<size_t>(i)].x += dx;
  p[static_cast<size_t>(i)].y += dy;
}

TEST(MeshFaps, TheNeutralsFapuFollowTheFeaturePoints) {
  const MeshNeutral n = meshNeutral({neutralFace()});
  EXPECT_NEAR(n.interOcular, 60.0f, 1e-3f);
  EXPECT_NEAR(n.fapu.es * 1024, 60.0f, 1e-2f);    // pupils
  EXPECT_NEAR(n.fapu.irisd * 1024, 8.0f, 1e-2f);  // upper to lower lid
  EXPECT_NEAR(n.fapu.ens * 1024, 40.0f, 1e-2f);   // pupils to the nose's bottom
  EXPECT_NEAR(n.fapu.mns * 1024, 12.0f, 1e-2f);   // the nose's bottom to the inner upper lip
  EXPECT_NEAR(n.fapu.mw * 1024, 50.0f, 1e-2f);    // outer corners
}

TEST(MeshFaps, HeadMotionAloneGivesNoFaps) {
  const MeshNeutral n = meshNeutral({neutralFace()});
  const MeshFaps f = meshFaps(n, moved(neutralFace(), 0.25f, 1.3f, 12, -7));
  for (int fap : meshLabelledFaps()) EXPECT_NEAR(f.faps.get(fap), 0.0f, 0.05f) << "FAP " << fap;
  EXPECT_NEAR(f.scale, 1.3f, 1e-3f);
  EXPECT_NEAR(f.rigidResidual, 0.0f, 1e-3f);
}

TEST(MeshFaps, EachFeaturePointMovesItsFapByItsDefinition) {
  const MeshNeutral n = meshNeutral({neutralFace()});
  // Moves in the face's own frame (pixels of the neutral), then the head turns and grows.
  struct Case {
    int point;
    float dx, dy;
    int fap;
    float expectRaw;  // FAPU counts
  };
  const float mns = 12.0f / 1024, mw = 50.0f / 1024, irisd = 8.0f / 1024, ens = 40.0f / 1024;
  const std::vector<Case> cases = {
      {mesh::kOuterLowerLip, 0, 3, 3, 3 / mns},       // jaw down
      {mesh::kOuterUpperLip, 0, 2, 4, 2 / mns},       // upper lip down
      {mesh::kLeftOuterCorner, 4, 0, 6, 4 / mw},      // face's left corner to image right: stretch
      {mesh::kRightOuterCorner, -4, 0, 7, 4 / mw},    // face's right corner to image left: stretch
      {mesh::kLeftOuterCorner, 0, -3, 12, 3 / mns},   // corner up
      {mesh::kRightOuterCorner, 0, -3, 13, 3 / mns},  //
      {mesh::kLeftUpperLid, 0, 4, 19, 4 / irisd},     // lid down: closing
      {mesh::kRightUpperLid, 0, 4, 20, 4 / irisd},    //
      {mesh::kLeftBrowInner[0], 0, -6, 31, 3 / ens},  // one of the two contour points: half
      {mesh::kRightBrowMid[1], 0, -6, 34, 3 / ens},   //
      {mesh::kLeftBrowOuter[0], 0, 6, 35, -3 / ens},  // brow down: negative
  };
  for (const Case& c : cases) {
    MeshLandmarks face = neutralFace();
    shift(face, c.point, c.dx, c.dy);
    const MeshFaps raw = meshFaps(n, moved(face, -0.2f, 0.8f, -5, 9), true);
    const MeshFaps scaled = meshFaps(n, moved(face, -0.2f, 0.8f, -5, 9));
    // One moved point of 478 shifts the rigid fit a little (it is not a rigid point), so the
    // bound is 2 % of the move.
    EXPECT_NEAR(raw.faps.get(c.fap), c.expectRaw, 0.02f * std::fabs(c.expectRaw)) << "FAP " << c.fap;
    EXPECT_NEAR(scaled.faps.get(c.fap), c.expectRaw / meshLabelGain(c.fap), 0.02f * std::fabs(c.expectRaw))
        << "FAP " << c.fap;
    for (int other : meshLabelledFaps()) {
      if (other == c.fap) continue;
      EXPECT_NEAR(raw.faps.get(other), 0.0f, 1.0f) << "FAP " << c.fap << " moved " << other;
    }
  }
}

TEST(MeshFaps, TheNeutralIsTheMeanOfItsFramesWithoutTheirHeadMotion) {
  MeshLandmarks open = neutralFace(), closed = neutralFace();
  shift(open, mesh::kOuterLowerLip, 0, 2);
  shift(closed, mesh::kOuterLowerLip, 0, -2);
  const MeshNeutral n = meshNeutral({moved(open, 0.1f, 1.1f, 3, 3), moved(closed, -0.1f, 0.9f, -3, 0)});
  const MeshFaps f = meshFaps(n, neutralFace());
  for (int fap : meshLabelledFaps()) EXPECT_NEAR(f.faps.get(fap), 0.0f, 1.0f) << "FAP " << fap;
  EXPECT_EQ(n.frames, 2);
}

TEST(MeshFaps, NoFramesOrNoFaceIsAnError) {
  EXPECT_THROW(meshNeutral({}), std::invalid_argument);
  MeshLandmarks flat{};  // every point at the origin
  EXPECT_THROW(meshNeutral({flat}), std::invalid_argument);
  MeshLandmarks upsideDown = neutralFace();
  for (auto& q : upsideDown) q.y = 240 - q.y;  // a mirror: lids and lips in the wrong order
  EXPECT_THROW(meshNeutral({upsideDown}), std::invalid_argument);
}

TEST(MeshFaps, OnlyTheLabelledFapsAreSet) {
  const MeshNeutral n = meshNeutral({neutralFace()});
  const MeshFaps f = meshFaps(n, neutralFace());
  int set = 0;
  for (int fap = 1; fap <= kNumFaps; ++fap) set += f.faps.has(fap) ? 1 : 0;
  EXPECT_EQ(set, static_cast<int>(meshLabelledFaps().size()));
  for (int fap : meshLabelledFaps()) EXPECT_TRUE(f.faps.has(fap));
}

}  // namespace
}  // namespace eriface
