// The face the teacher's tests start from (test_mesh_faps, test_head_pose).
#pragma once

#include <cstdint>

#include "teacher/mesh_points.hpp"
#include "util/rng.hpp"

namespace eriface::test_faces {

// A frontal neutral face in an upright image: eyes 60 px apart at y = 100, the nose's bottom
// at y = 140, the lips at 152 / 160, the mouth 50 px wide; every other point scattered over
// the face so the rigid fit has something to fit.
inline MeshLandmarks neutralFace(uint64_t seed = 7) {
  MeshLandmarks p{};
  Rng rng(seed);
  for (auto& q : p) q = {static_cast<float>(100 + 120 * rng.uniform()), static_cast<float>(60 + 140 * rng.uniform())};
  auto set = [&](int i, float x, float y) { p[static_cast<size_t>(i)] = {x, y}; };
  set(mesh::kRightIris, 130, 100), set(mesh::kLeftIris, 190, 100);
  set(mesh::kRightEyeOuter, 115, 100), set(mesh::kRightEyeInner, 145, 100);
  set(mesh::kLeftEyeInner, 175, 100), set(mesh::kLeftEyeOuter, 205, 100);
  set(mesh::kRightUpperLid, 130, 96), set(mesh::kRightLowerLid, 130, 104);
  set(mesh::kLeftUpperLid, 190, 96), set(mesh::kLeftLowerLid, 190, 104);
  set(mesh::kNoseBottom, 160, 140);
  set(mesh::kInnerUpperLip, 160, 152), set(mesh::kOuterUpperLip, 160, 148);
  set(mesh::kInnerLowerLip, 160, 154), set(mesh::kOuterLowerLip, 160, 160);
  set(mesh::kRightOuterCorner, 135, 154), set(mesh::kLeftOuterCorner, 185, 154);
  return p;
}

}  // namespace eriface::test_faces
