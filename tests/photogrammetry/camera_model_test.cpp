#include "photogrammetry/camera_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "scene.h"

namespace lvt::photogrammetry {
namespace {

using testing::LookAtCamera;
using testing::RandomInBox;

TEST(CameraModel, ProjectionMatchesColinearityEquations) {
  std::mt19937_64 rng(24);
  for (int t = 0; t < 5000; ++t) {
    const CameraPose pose = LookAtCamera(rng, Eigen::Vector3d::Zero(), 3.0, t % 2 == 1);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.5);
    const Eigen::Vector2d n = ProjectNormalized(pose, x_o);
    // Eqs 2.8, 2.9 written out element by element.
    const Eigen::Vector3d d = x_o - pose.x_oc;
    const Eigen::Matrix3d& m = pose.M;
    const double den = m(2, 0) * d.x() + m(2, 1) * d.y() + m(2, 2) * d.z();
    ASSERT_NEAR(n.x(), (m(0, 0) * d.x() + m(0, 1) * d.y() + m(0, 2) * d.z()) / den, 1e-14);
    ASSERT_NEAR(n.y(), (m(1, 0) * d.x() + m(1, 1) * d.y() + m(1, 2) * d.z()) / den, 1e-14);
  }
}

TEST(CameraModel, RayThroughProjectionContainsThePointProperAndMirrored) {
  std::mt19937_64 rng(25);
  for (int t = 0; t < 5000; ++t) {
    const bool mirror = t % 2 == 1;
    const CameraPose pose = LookAtCamera(rng, Eigen::Vector3d::Zero(), 2.0 + t % 5, mirror);
    ASSERT_NEAR(pose.M.determinant(), mirror ? -1.0 : 1.0, 1e-12);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.5);
    const Ray ray = RayThroughNormalized(pose, ProjectNormalized(pose, x_o));
    ASSERT_NEAR(ray.direction.norm(), 1.0, 1e-14);
    const Eigen::Vector3d e = x_o - ray.origin;
    ASSERT_GT(e.dot(ray.direction), 0.0);  // points towards the object
    ASSERT_LT((e - ray.direction * ray.direction.dot(e)).norm(), 1e-12);
  }
}

TEST(CameraModel, UnitChainRoundTrips) {
  std::mt19937_64 rng(26);
  std::uniform_real_distribution<double> su(0.0, 4095.0);
  std::uniform_real_distribution<double> corr(-20.0, 20.0);
  CameraIntrinsics in;
  in.principal_distance_su = testing::kSelspotPrincipalDistanceSu;
  in.principal_point_su = Eigen::Vector2d(2048.0, 2048.0);
  for (int t = 0; t < 5000; ++t) {
    const Eigen::Vector2d raw(su(rng), su(rng));
    const Eigen::Vector2d du(corr(rng), corr(rng));
    const Eigen::Vector2d ubar = CorrectedFromRaw(in, raw, du);
    ASSERT_TRUE(ubar.isApprox(raw - in.principal_point_su + du, 1e-14));  // section 2.1.3
    const Eigen::Vector2d n = NormalizedFromCorrected(in, ubar);
    ASSERT_TRUE((n * in.principal_distance_su).isApprox(ubar, 1e-14));
    ASSERT_LT((RawFromCorrected(in, CorrectedFromNormalized(in, n), du) - raw).norm(), 1e-9);
    ASSERT_TRUE(NormalizedFromRaw(in, raw, du).isApprox(n, 1e-14));
  }
}

TEST(CameraModel, ProjectCorrectedUsesPrincipalDistance) {
  Camera cam;
  cam.intrinsics.principal_distance_su = 7643.0;
  const Eigen::Vector3d x_o(0.1, -0.2, 4.0);
  EXPECT_TRUE(ProjectCorrected(cam, x_o).isApprox(Eigen::Vector2d(0.1, -0.2) * 7643.0 / 4.0));
}

TEST(CameraModel, ValidRawRangeAndBehindCamera) {
  EXPECT_TRUE(IsValidRawSu({0.0, 4095.0}));
  EXPECT_FALSE(IsValidRawSu({-0.5, 10.0}));
  EXPECT_FALSE(IsValidRawSu({10.0, 4095.5}));
  EXPECT_FALSE(IsValidRawSu({std::nan(""), 10.0}));
  EXPECT_FALSE(IsValidRawSu({10.0, INFINITY}));
  CameraPose pose;  // at the origin looking along +z
  EXPECT_TRUE(ProjectNormalizedChecked(pose, {0, 0, 1}).has_value());
  EXPECT_FALSE(ProjectNormalizedChecked(pose, {0, 0, -1}).has_value());
  EXPECT_FALSE(ProjectNormalizedChecked(pose, {0, 0, 0}).has_value());
  EXPECT_FALSE(ProjectNormalizedChecked(pose, {std::nan(""), 0, 1}).has_value());
}

}  // namespace
}  // namespace lvt::photogrammetry
