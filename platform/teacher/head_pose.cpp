#include "teacher/head_pose.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eriface {
namespace {

Eigen::Matrix3Xd rigidPoints(const MeshResult& m) {
  Eigen::Matrix3Xd p(3, static_cast<Eigen::Index>(mesh::kRigid.size()));
  for (size_t k = 0; k < mesh::kRigid.size(); ++k) {
    const size_t i = static_cast<size_t>(mesh::kRigid[k]);
    p.col(static_cast<Eigen::Index>(k)) << m.points[i].x, m.points[i].y, m.depth[i];
  }
  return p;
}

}  // namespace

Frontalised frontalise(const MeshResult& frame, const MeshResult& reference) {
  const Eigen::Matrix3Xd from = rigidPoints(frame), to = rigidPoints(reference);
  const Eigen::Vector3d spread = (from.colwise() - from.rowwise().mean()).rowwise().norm();
  if (!(spread.head<2>().minCoeff() > 1e-3))
    throw std::invalid_argument("the rigid points of the face lie at one place");
  const Eigen::Matrix4d t = Eigen::umeyama(from, to, true);
  Frontalised out;
  for (size_t i = 0; i < frame.points.size(); ++i) {
    const Eigen::Vector4d p(frame.points[i].x, frame.points[i].y, frame.depth[i], 1.0);
    const Eigen::Vector4d q = t * p;
    out.points[i] = {static_cast<float>(q.x()), static_cast<float>(q.y())};
  }
  // The rotation alone (the scale divided out): its angle.
  const Eigen::Matrix3d a = t.topLeftCorner<3, 3>();
  const double s = std::cbrt(a.determinant());
  const double c = std::clamp(((a / s).trace() - 1.0) / 2.0, -1.0, 1.0);
  out.turnDegrees = static_cast<float>(std::acos(c) * 180.0 / M_PI);
  return out;
}

}  // namespace eriface
