// The head's 3-D motion removed from the mesh's landmarks (teacher/head_pose): a turned
// head read by the image-plane similarity alone shows expressions it does not have; turned
// back in 3-D it shows none, and a real expression on a turned head reads as on a frontal one.
#include <gtest/gtest.h>

#include <cmath>

#include "neutral_face.hpp"
#include "teacher/head_pose.hpp"
#include "teacher/mesh_faps.hpp"

namespace eriface {
namespace {

// A frontal neutral face (test_faces::neutralFace) on a head-sized sphere's front (radius
// 90 px, centre 60 px behind the eyes): each point's depth.
MeshResult neutralHead() {
  MeshResult m;
  m.points = test_faces::neutralFace(11);
  for (size_t i = 0; i < m.points.size(); ++i) {
    const float dx = m.points[i].x - 160, dy = m.points[i].y - 130;
    m.depth[i] = 60.0f - std::sqrt(std::max(0.0f, 90.0f * 90.0f - dx * dx - dy * dy));
  }
  return m;
}

// The head turned by `yaw` about the vertical axis through its centre, then scaled by `s`
// and moved in the image: an orthographic camera's view of it.
MeshResult turned(const MeshResult& m, float yaw, float s, float tx, float ty) {
  MeshResult out = m;
  const float c = std::cos(yaw), sn = std::sin(yaw);
  for (size_t i = 0; i < m.points.size(); ++i) {
    const float x = m.points[i].x - 160, z = m.depth[i] - 60;
    out.points[i] = {s * (c * x + sn * z) + 160 + tx, s * (m.points[i].y - 130) + 130 + ty};
    out.depth[i] = s * (-sn * x + c * z) + 60;
  }
  return out;
}

TEST(HeadPose, ATurnedHeadIsTurnedBack) {
  const MeshResult n = neutralHead();
  const Frontalised f = frontalise(turned(n, 0.35f, 1.2f, 14, -6), n);
  float worst = 0;
  for (size_t i = 0; i < n.points.size(); ++i)
    worst = std::max(worst, std::hypot(f.points[i].x - n.points[i].x, f.points[i].y - n.points[i].y));
  EXPECT_LT(worst, 0.01f);
  EXPECT_NEAR(f.turnDegrees, 0.35f * 180.0f / static_cast<float>(M_PI), 0.05f);
  // And meshFaps' image-plane fit on the turned-back points finds nothing left to fit.
  EXPECT_LT(meshFaps(meshNeutral({n.points}), f.points).rigidResidual, 0.01f);
}

TEST(HeadPose, ATurnRemovedIn3DShowsNoExpressionWhereTheSimilarityShowsSome) {
  const MeshResult n = neutralHead();
  const MeshNeutral neutral = meshNeutral({n.points});
  const MeshResult t = turned(n, 0.35f, 1.0f, 0, 0);  // 20 degrees
  const MeshFaps flat = meshFaps(neutral, t.points), back = meshFaps(neutral, frontalise(t, n).points);
  float flatWorst = 0;
  for (int fap : meshLabelledFaps()) {
    EXPECT_NEAR(back.faps.get(fap), 0.0f, 0.5f) << "FAP " << fap;
    flatWorst = std::max(flatWorst, std::fabs(flat.faps.get(fap)));
  }
  // The similarity alone reads the turn as expression (the lip stretch, mainly): the case
  // the 3-D fit is for.
  EXPECT_GT(flatWorst, 50.0f);
  EXPECT_GT(flat.rigidResidual, 3.0f);
}

TEST(HeadPose, AnExpressionOnATurnedHeadReadsAsOnAFrontalOne) {
  const MeshResult n = neutralHead();
  const MeshNeutral neutral = meshNeutral({n.points});
  MeshResult smile = n;
  smile.points[mesh::kLeftOuterCorner].y -= 4;  // the face's left corner up by a third of MNS
  smile.points[mesh::kRightOuterCorner].y -= 4;
  const MeshFaps frontal = meshFaps(neutral, smile.points);
  const MeshFaps back = meshFaps(neutral, frontalise(turned(smile, -0.3f, 0.9f, -8, 5), n).points);
  for (int fap : {12, 13}) {
    EXPECT_GT(frontal.faps.get(fap), 100.0f) << "FAP " << fap;
    EXPECT_NEAR(back.faps.get(fap), frontal.faps.get(fap), 0.02f * frontal.faps.get(fap)) << "FAP " << fap;
  }
}

TEST(HeadPose, PointsAtOnePlaceAreAnError) {
  MeshResult flat;  // every point at the origin
  EXPECT_THROW(frontalise(flat, neutralHead()), std::invalid_argument);
}

}  // namespace
}  // namespace eriface
