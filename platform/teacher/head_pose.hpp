// The head's motion in 3-D removed from the teacher's landmarks, before the FAPs are read
// off them (core/teacher/mesh_faps). The mesh gives every point a depth; a head turned
// since the neutral frame moves its points in a way no image-plane similarity undoes (a
// yaw narrows one side of the face and widens the other), and mesh_faps' similarity then
// reads that as expression. Here the rigid points (mesh::kRigid) of the frame are fitted to
// the reference frame's in 3-D by a similarity (rotation, scale, translation: Umeyama's
// least squares, Eigen::umeyama), every point is mapped by it and then seen as the
// reference frame's camera sees it (x, y).
#pragma once

#include "teacher/face_mesh.hpp"

namespace eriface {

struct Frontalised {
  MeshLandmarks points{};  // the frame's points where the reference's head pose would put them
  float turnDegrees = 0;   // the rotation's angle between the frame's head and the reference's
};

// Throws std::invalid_argument when the rigid points do not give a fit (all at one place).
Frontalised frontalise(const MeshResult& frame, const MeshResult& reference);

}  // namespace eriface
