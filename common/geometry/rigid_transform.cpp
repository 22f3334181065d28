#include "geometry/rigid_transform.h"

namespace lvt::geometry {

RigidTransform RigidTransform::Inverse() const {
  RigidTransform inv;
  inv.rotation = rotation.transpose();
  inv.translation = -(inv.rotation * translation);
  return inv;
}

RigidTransform operator*(const RigidTransform& c_from_b, const RigidTransform& b_from_a) {
  RigidTransform c_from_a;
  c_from_a.rotation = c_from_b.rotation * b_from_a.rotation;
  c_from_a.translation = c_from_b.rotation * b_from_a.translation + c_from_b.translation;
  return c_from_a;
}

RigidTransform CameraFromGlobal(const Eigen::Matrix3d& m, const Eigen::Vector3d& x_oc) {
  return RigidTransform{m, -(m * x_oc)};
}

}  // namespace lvt::geometry
