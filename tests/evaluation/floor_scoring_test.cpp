// The thesis' floor-referenced scoring (evaluation/floor_scoring.h, 6.2.2) against cases built
// here from first principles: a measuring system with an arbitrary global frame, a structure
// placed with a misorientation common to every placement, and known measurement errors.
#include "evaluation/floor_scoring.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace {

using lvt::evaluation::FloorPlacement;
using lvt::evaluation::ScoreAgainstFloor;
using lvt::geometry::RigidTransform;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Matrix3d Rot(double angle_rad, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
}

// The structure square to the floor facing -y (as the virtual lab places it), on a grid of
// 7 x 3 positions over 7.2 m x 3 m, heights varying a few mm as figure 6.5's floor.
std::vector<RigidTransform> NominalPlacements() {
  std::vector<RigidTransform> out;
  Eigen::Matrix3d square;
  square.col(0) = Eigen::Vector3d(0, -1, 0).cross(Eigen::Vector3d::UnitZ());
  square.col(1) = Eigen::Vector3d::UnitZ();
  square.col(2) = -Eigen::Vector3d(0, -1, 0);
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 7; ++i) {
      const double x = -3.6 + 1.2 * i;
      const double y = 2.0 + 1.5 * j;
      out.push_back({square, {x, y, 1.2 + 0.003 * std::sin(x + 2 * y)}});
    }
  }
  return out;
}

// What a system with global frame `global_from_floor` measures when every placement is really
// turned by `misorientation` (floor axes, about the structure's origin), plus `error` per
// placement (floor axes).
std::vector<FloorPlacement> Measured(const std::vector<RigidTransform>& nominal,
                                     const RigidTransform& global_from_floor,
                                     const Eigen::Matrix3d& misorientation,
                                     const std::vector<Eigen::Vector3d>& position_error_m) {
  std::vector<FloorPlacement> out;
  for (std::size_t i = 0; i < nominal.size(); ++i) {
    RigidTransform actual = nominal[i];
    actual.rotation = misorientation * nominal[i].rotation;
    actual.translation += position_error_m[i];
    out.push_back({nominal[i], global_from_floor * actual});
  }
  return out;
}

const RigidTransform kGlobalFromFloor = {Rot(0.7, {0.2, -0.3, 1.0}), {4.0, -1.0, 0.5}};

TEST(FloorScoring, CommonMisorientationIsTheAdjustmentAndLeavesNoError) {
  const std::vector<RigidTransform> nominal = NominalPlacements();
  // The thesis' finding, 0.75 deg about Z and 1.25 deg about Y: the structure is turned, so
  // the lab frame it defines at the reference is turned; the scoring takes that out.
  const Eigen::Matrix3d q =
      Rot(0.75 * kDeg, Eigen::Vector3d::UnitZ()) * Rot(1.25 * kDeg, Eigen::Vector3d::UnitY());
  const auto placements = Measured(
      nominal, kGlobalFromFloor, q, std::vector<Eigen::Vector3d>(nominal.size(), {0, 0, 0}));
  const auto score = ScoreAgainstFloor(placements, 10);
  ASSERT_TRUE(score.usable);
  EXPECT_EQ(score.position_error_m.size(), nominal.size() - 1);
  // The measured relative positions are turned by q^T, so the adjustment is q itself.
  EXPECT_NEAR(score.adjustment_z_rad, 0.75 * kDeg, 1e-9);
  EXPECT_NEAR(score.adjustment_y_rad, 1.25 * kDeg, 1e-9);
  for (const Eigen::Vector3d& e : score.position_error_m) EXPECT_LT(e.norm(), 1e-9);
  for (double a : score.orientation_error_angle_rad) EXPECT_LT(a, 1e-9);
}

TEST(FloorScoring, MeasurementErrorsComeBackRelativeToTheReference) {
  const std::vector<RigidTransform> nominal = NominalPlacements();
  std::mt19937 rng(3);
  std::normal_distribution<double> mm(0.0, 0.010);
  std::vector<Eigen::Vector3d> error(nominal.size());
  for (Eigen::Vector3d& e : error) e = {mm(rng), mm(rng), mm(rng)};
  const int reference = 10;
  error[reference].setZero();  // the reference defines the frame: its own error is unknowable
  const auto placements = Measured(nominal, kGlobalFromFloor, Eigen::Matrix3d::Identity(), error);
  const auto score = ScoreAgainstFloor(placements, reference);
  ASSERT_TRUE(score.usable);
  // The adjustment absorbs the part of the errors that looks like a turn of the floor about
  // Z and Y; what is left is the rest, never more than the injected error plus that turn.
  double sum_in = 0.0, sum_out = 0.0;
  for (std::size_t i = 0, k = 0; i < nominal.size(); ++i) {
    if (static_cast<int>(i) == reference) continue;
    sum_in += error[i].norm();
    sum_out += score.position_error_m[k++].norm();
  }
  EXPECT_LT(std::abs(score.adjustment_z_rad), 0.5 * kDeg);
  EXPECT_LT(std::abs(score.adjustment_y_rad), 0.5 * kDeg);
  EXPECT_LT(sum_out, sum_in);
  EXPECT_GT(sum_out, 0.7 * sum_in);  // a 2-angle fit cannot explain 60 random 3D errors away
  // A pure turn about X is not an adjustment the thesis made: it stays as error.
  const auto tilted = Measured(nominal,
                               kGlobalFromFloor,
                               Rot(0.5 * kDeg, Eigen::Vector3d::UnitX()),
                               std::vector<Eigen::Vector3d>(nominal.size(), {0, 0, 0}));
  const auto tilted_score = ScoreAgainstFloor(tilted, reference);
  ASSERT_TRUE(tilted_score.usable);
  double worst = 0.0;
  for (const Eigen::Vector3d& e : tilted_score.position_error_m) worst = std::max(worst, e.norm());
  EXPECT_GT(worst, 0.01);  // 0.5 deg over ~4 m of floor is ~35 mm
}

TEST(FloorScoring, OrientationErrorsAreInFloorAxes) {
  const std::vector<RigidTransform> nominal = NominalPlacements();
  std::vector<FloorPlacement> placements;
  for (std::size_t i = 0; i < nominal.size(); ++i) {
    RigidTransform actual = nominal[i];
    // Placement 3 is measured turned 0.4 deg about the floor's X axis.
    if (i == 3) actual.rotation = Rot(0.4 * kDeg, Eigen::Vector3d::UnitX()) * actual.rotation;
    placements.push_back({nominal[i], kGlobalFromFloor * actual});
  }
  const auto score = ScoreAgainstFloor(placements, 10);
  ASSERT_TRUE(score.usable);
  EXPECT_NEAR(score.orientation_error_rad[3].x(), 0.4 * kDeg, 1e-9);
  EXPECT_NEAR(score.orientation_error_rad[3].y(), 0.0, 1e-9);
  EXPECT_NEAR(score.orientation_error_angle_rad[3], 0.4 * kDeg, 1e-9);
  EXPECT_NEAR(score.orientation_error_angle_rad[4], 0.0, 1e-9);
}

TEST(FloorScoring, TooFewPlacementsOrABadReferenceAreNotScored) {
  const std::vector<RigidTransform> nominal = NominalPlacements();
  const auto placements = Measured(nominal,
                                   kGlobalFromFloor,
                                   Eigen::Matrix3d::Identity(),
                                   std::vector<Eigen::Vector3d>(nominal.size(), {0, 0, 0}));
  EXPECT_FALSE(ScoreAgainstFloor({placements[0], placements[1]}, 0).usable);
  EXPECT_FALSE(ScoreAgainstFloor(placements, -1).usable);
  EXPECT_FALSE(ScoreAgainstFloor(placements, static_cast<int>(placements.size())).usable);
}

}  // namespace
