// FaceDefMesh interpolation semantics and the deformer on a small mesh.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "face/face_def_table.hpp"
#include "fap/fap_frame.hpp"

using namespace eriface;

TEST(FaceDefMesh, PiecewiseLinearOverIntervals) {
  FaceDefMesh m;
  m.borders = {-100, 0, 100, 300};
  m.vertices = {0};
  // Interval slopes: [-inf,0]: (0,2,0); [0,100]: (0,1,0); [100,inf]: (1,0,0).
  m.displacements = {{0, 2, 0}, {0, 1, 0}, {1, 0, 0}};
  EXPECT_FLOAT_EQ(m.offset(0, 50).y, 50);
  EXPECT_FLOAT_EQ(m.offset(0, 100).y, 100);
  Vec3 o = m.offset(0, 250);
  EXPECT_FLOAT_EQ(o.y, 100);
  EXPECT_FLOAT_EQ(o.x, 150);
  EXPECT_FLOAT_EQ(m.offset(0, 400).x, 300);  // last interval extends
  EXPECT_FLOAT_EQ(m.offset(0, -30).y, -60);
  EXPECT_FLOAT_EQ(m.offset(0, -300).y, -600);  // first interval extends
  EXPECT_FLOAT_EQ(m.offset(0, 0).y, 0);
}

TEST(HeadRotation, Directions) {
  Fapu fapu;
  FapFrame f;
  f.set(48, 10000);  // 0.1 rad pitch down
  Vec3 nose = headRotation(f, fapu) * Vec3{0, 0, 1};
  EXPECT_LT(nose.y, -0.09f);
  FapFrame y;
  y.set(49, 10000);  // yaw to the face's left (+x)
  EXPECT_GT((headRotation(y, fapu) * Vec3{0, 0, 1}).x, 0.09f);
  FapFrame r;
  r.set(50, 10000);  // roll to the right: the top goes to -x
  EXPECT_LT((headRotation(r, fapu) * Vec3{0, 1, 0}).x, -0.09f);
}

TEST(Deformer, AddsDisplacementsAndRestoresNeutral) {
  Mesh mesh(4, 6);
  mesh.addVertex({0, 0, 0}, {}, {});
  mesh.addVertex({1, 0, 0}, {}, {});
  mesh.addVertex({0, 1, 0}, {}, {});
  mesh.addVertex({1, 1, 0}, {}, {});
  mesh.addTriangle(0, 1, 2);
  mesh.addTriangle(1, 3, 2);
  mesh.finish();
  FaceDefTables t;
  auto lin = [](std::vector<Index> v, std::vector<Vec3> d) {
    FaceDefMesh m;
    m.borders = {-10, 0, 10};
    m.vertices = v;
    for (auto x : d) {
      m.displacements.push_back(x);
      m.displacements.push_back(x);
    }
    return m;
  };
  t.byFap[3].meshes.push_back(lin({0, 1}, {{0, -1, 0}, {0, -0.5f, 0}}));
  t.byFap[4].meshes.push_back(lin({1}, {{0, -1, 0}}));
  Deformer d(t, mesh);
  Fapu fapu;
  fapu.mns = 0.01f;
  FapFrame f;
  f.set(3, 100);
  f.set(4, 50);
  test::AllocationScope scope;
  d.apply(f, fapu);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_NEAR(mesh.positions()[0].y, -1.0f, 1e-6f);
  EXPECT_NEAR(mesh.positions()[1].y, -0.5f - 0.5f, 1e-6f);  // displacements add
  EXPECT_EQ(mesh.positions()[3].y, 1.0f);                   // outside both tables
  d.apply(FapFrame{}, fapu);
  EXPECT_EQ(mesh.positions()[1].y, 0.0f);
}
