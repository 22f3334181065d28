// FitFloorFromPlacements (calibration/floor_plane.h) on placements whose truth is known: post
// tops on a tilted plane, each structure's table axis near its normal.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calibration/floor_plane.h"
#include "geometry/rotation.h"

namespace lvt::calibration {
namespace {

// Placements at `xz` (m, in the plane's own coordinates) of a floor whose up is `up` in the
// global frame, the origin `height_m` above the plane; each structure leans by up to
// `lean_rad`, which moves its post top across the floor, not off the plane.
std::vector<geometry::RigidTransform> Placements(const std::vector<Eigen::Vector2d>& xz,
                                                 const Eigen::Vector3d& up,
                                                 double height_m,
                                                 double lean_rad,
                                                 unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // The rotation taking the global y axis onto `up`.
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitY().cross(up);
  const double angle = std::atan2(axis.norm(), Eigen::Vector3d::UnitY().dot(up));
  const Eigen::Matrix3d tilt = geometry::RotationFromVector(
      axis.norm() > 0.0 ? Eigen::Vector3d(angle * axis.normalized()) : Eigen::Vector3d::Zero());
  std::vector<geometry::RigidTransform> out;
  for (const Eigen::Vector2d& p : xz) {
    geometry::RigidTransform t;
    t.rotation =
        tilt * geometry::RotationFromVector(lean_rad * Eigen::Vector3d(u(rng), 0.0, u(rng)));
    t.translation = tilt * Eigen::Vector3d(p.x(), -height_m, p.y()) + height_m * up;
    out.push_back(t);
  }
  return out;
}

const std::vector<Eigen::Vector2d> kSpread = {
    {0.0, 0.0}, {-1.45, 0.7}, {-2.9, 0.0}, {-0.4, 1.6}, {-2.5, 1.6}};

TEST(FloorPlane, RecoversTheTiltOfTheFloorUnderThePlacements) {
  const Eigen::Vector3d up = Eigen::Vector3d(-0.004, 1.0, 0.0015).normalized();
  // The origin is a placement's post top: 0 above the plane of the post tops.
  const FloorPlaneFit fit =
      FitFloorFromPlacements(Placements(kSpread, up, 0.0, 0.0015, 1), {}, Eigen::Vector3d::UnitY());
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.placements, 5);
  EXPECT_LT(fit.up_in_global.cross(up).norm(), 1e-12);
  EXPECT_NEAR(fit.origin_above_plane_m, 0.0, 1e-9);
  EXPECT_LT(fit.rms_m, 1e-9);
}

TEST(FloorPlane, TheNormalPointsAlongTheTableAxisAndUnobservedPlacementsAreLeftOut) {
  std::vector<geometry::RigidTransform> placements =
      Placements(kSpread, Eigen::Vector3d::UnitY(), 0.0, 0.0, 2);
  placements[1].translation.y() += 0.5;  // not observed: its pose is no estimate
  const FloorPlaneFit fit =
      FitFloorFromPlacements(placements, {true, false, true, true, true}, Eigen::Vector3d::UnitY());
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.placements, 4);
  EXPECT_GT(fit.up_in_global.y(), 0.999999);
  const FloorPlaneFit upside_down = FitFloorFromPlacements(
      placements, {true, false, true, true, true}, -Eigen::Vector3d::UnitY());
  EXPECT_LT(upside_down.up_in_global.y(), -0.999999);
}

TEST(FloorPlane, TooFewOrColinearPlacementsAreRefusedWithTheReason) {
  const auto line =
      Placements({{0.0, 0.0}, {-1.0, 0.0}, {-2.9, 0.01}}, Eigen::Vector3d::UnitY(), 0.0, 0.0, 3);
  const FloorPlaneFit colinear = FitFloorFromPlacements(line, {}, Eigen::Vector3d::UnitY());
  EXPECT_FALSE(colinear.ok);
  EXPECT_NE(colinear.reason.find("one line"), std::string::npos) << colinear.reason;
  const FloorPlaneFit two =
      FitFloorFromPlacements({line[0], line[1]}, {}, Eigen::Vector3d::UnitY());
  EXPECT_FALSE(two.ok);
  EXPECT_NE(two.reason.find("3 placements"), std::string::npos) << two.reason;
}

}  // namespace
}  // namespace lvt::calibration
