// A rigid transform y = rotation * x + translation, named after the frames it maps:
// `global_from_body` takes body-frame coordinates to global ones. Composition reads right to
// left like the matrices: global_from_marker = global_from_body * body_from_marker.
//
// `rotation` is normally proper; a transform through a mirror (det -1) is allowed, since
// the algebra below holds for any orthogonal matrix.
#pragma once

#include <Eigen/Dense>

namespace lvt::geometry {

struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static RigidTransform Identity() { return {}; }

  Eigen::Vector3d Apply(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  // Precondition: rotation orthogonal (the transpose is used as inverse).
  RigidTransform Inverse() const;
};

// c_from_a = c_from_b * b_from_a
RigidTransform operator*(const RigidTransform& c_from_b, const RigidTransform& b_from_a);

// Camera pose of eq. 2.4 (x_c = M (x_o - x_oc)) as a transform camera_from_global.
RigidTransform CameraFromGlobal(const Eigen::Matrix3d& m, const Eigen::Vector3d& x_oc);

}  // namespace lvt::geometry
