#include "geometry/rigid_transform.h"

#include <gtest/gtest.h>

#include <random>

#include "geometry/rotation.h"

namespace lvt::geometry {
namespace {

RigidTransform RandomTransform(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return RigidTransform{RotationFromVector(Eigen::Vector3d(n(rng), n(rng), n(rng))),
                        Eigen::Vector3d(n(rng), n(rng), n(rng)) * 3.0};
}

TEST(RigidTransform, CompositionInverseAndApply) {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int t = 0; t < 5000; ++t) {
    const RigidTransform global_from_body = RandomTransform(rng);
    const RigidTransform body_from_marker = RandomTransform(rng);
    const Eigen::Vector3d x(n(rng), n(rng), n(rng));
    const RigidTransform global_from_marker = global_from_body * body_from_marker;
    ASSERT_TRUE(global_from_marker.Apply(x).isApprox(
        global_from_body.Apply(body_from_marker.Apply(x)), 1e-12));
    const RigidTransform id = global_from_body * global_from_body.Inverse();
    ASSERT_LT((id.rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
    ASSERT_LT(id.translation.norm(), 1e-13);
    ASSERT_TRUE(global_from_body.Inverse().Apply(global_from_body.Apply(x)).isApprox(x, 1e-12));
  }
}

TEST(RigidTransform, CameraFromGlobalMatchesEq24EvenThroughAMirror) {
  std::mt19937_64 rng(18);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int t = 0; t < 1000; ++t) {
    Eigen::Matrix3d m = RandomTransform(rng).rotation;
    if (t % 2) m.row(2) = -m.row(2);  // det -1, a virtual camera
    const Eigen::Vector3d x_oc(n(rng), n(rng), n(rng));
    const Eigen::Vector3d x_o(n(rng), n(rng), n(rng));
    const RigidTransform camera_from_global = CameraFromGlobal(m, x_oc);
    ASSERT_TRUE(camera_from_global.Apply(x_o).isApprox(m * (x_o - x_oc), 1e-12));
    ASSERT_TRUE(camera_from_global.Inverse().Apply(m * (x_o - x_oc)).isApprox(x_o, 1e-12));
  }
}

}  // namespace
}  // namespace lvt::geometry
