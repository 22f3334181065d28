#include "geometry/rotation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace lvt::geometry {
namespace {

constexpr int kTrials = 10000;

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// Angles over the whole range, including ones close to 0 and to pi where formulas break.
double RandomAngle(std::mt19937_64& rng, int trial) {
  std::uniform_real_distribution<double> u(0.0, std::numbers::pi);
  switch (trial % 4) {
    case 0:
      return 1e-9 * u(rng);
    case 1:
      return std::numbers::pi - 1e-7 * u(rng);
    default:
      return u(rng);
  }
}

TEST(Rotation, AxisRotationsAreRightHanded) {
  const double a = 0.3;
  EXPECT_TRUE(RotationX(a).isApprox(RotationFromVector(a * Eigen::Vector3d::UnitX()), 1e-15));
  EXPECT_TRUE(RotationY(a).isApprox(RotationFromVector(a * Eigen::Vector3d::UnitY()), 1e-15));
  EXPECT_TRUE(RotationZ(a).isApprox(RotationFromVector(a * Eigen::Vector3d::UnitZ()), 1e-15));
  // x rotated +90 degrees about z is y.
  EXPECT_TRUE((RotationZ(std::numbers::pi / 2) * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY(), 1e-15));
}

TEST(Rotation, VectorMatrixRoundTrip) {
  std::mt19937_64 rng(42);
  for (int t = 0; t < kTrials; ++t) {
    const Eigen::Vector3d axis = RandomUnit(rng);
    const double angle = RandomAngle(rng, t);
    const Eigen::Vector3d v = angle * axis;
    const Eigen::Matrix3d r = RotationFromVector(v);
    ASSERT_TRUE(IsRotation(r, 1e-12)) << t;
    const Eigen::Vector3d back = VectorFromRotation(r);
    // Same rotation (at pi the vector may flip sign), and the same vector away from pi.
    ASSERT_LT((RotationFromVector(back) - r).cwiseAbs().maxCoeff(), 1e-12) << t;
    if (angle < 3.0) {
      ASSERT_LT((back - v).norm(), 1e-12 * (1.0 + angle)) << t;
    }
  }
}

TEST(Rotation, QuaternionRoundTrip) {
  std::mt19937_64 rng(7);
  for (int t = 0; t < kTrials; ++t) {
    const Eigen::Matrix3d r = RotationFromVector(RandomAngle(rng, t) * RandomUnit(rng));
    const Eigen::Quaterniond q = QuaternionFromRotation(r);
    ASSERT_NEAR(q.norm(), 1.0, 1e-14);
    ASSERT_GE(q.w(), 0.0);
    ASSERT_LT((RotationFromQuaternion(q) - r).cwiseAbs().maxCoeff(), 1e-13) << t;
    // Eigen's own conversion agrees up to the sign of q.
    const Eigen::Quaterniond e(r);
    ASSERT_NEAR(std::abs(e.dot(q)), 1.0, 1e-12) << t;
  }
}

TEST(Rotation, QuaternionOfComposition) {
  std::mt19937_64 rng(8);
  for (int t = 0; t < 1000; ++t) {
    const Eigen::Matrix3d a = RotationFromVector(RandomAngle(rng, t) * RandomUnit(rng));
    const Eigen::Matrix3d b = RotationFromVector(RandomAngle(rng, t + 1) * RandomUnit(rng));
    const Eigen::Quaterniond qab = QuaternionFromRotation(a) * QuaternionFromRotation(b);
    ASSERT_LT((RotationFromQuaternion(qab) - a * b).cwiseAbs().maxCoeff(), 1e-13);
  }
}

TEST(Rotation, SmallAngleMatrixMatchesEq415AndIsFirstOrder) {
  const Eigen::Vector3d w(0.01, -0.02, 0.03);
  const Eigen::Matrix3d b = SmallAngleMatrix(w);
  // Eq. 4.15 element by element.
  EXPECT_DOUBLE_EQ(b(0, 1), w.z());
  EXPECT_DOUBLE_EQ(b(0, 2), -w.y());
  EXPECT_DOUBLE_EQ(b(1, 0), -w.z());
  EXPECT_DOUBLE_EQ(b(1, 2), w.x());
  EXPECT_DOUBLE_EQ(b(2, 0), w.y());
  EXPECT_DOUBLE_EQ(b(2, 1), -w.x());
  EXPECT_EQ(b.diagonal(), Eigen::Vector3d::Ones());
  // It approximates RotationFromVector(-w) to second order in |w|.
  std::mt19937_64 rng(3);
  for (int t = 0; t < 1000; ++t) {
    const double s = std::pow(10.0, -1.0 - 4.0 * (t % 100) / 100.0);
    const Eigen::Vector3d v = s * RandomUnit(rng);
    const double err = (SmallAngleMatrix(v) - RotationFromVector(-v)).cwiseAbs().maxCoeff();
    ASSERT_LT(err, 0.6 * s * s + 1e-16);
  }
}

TEST(Rotation, AngleBetweenAndOrthogonalityChecks) {
  std::mt19937_64 rng(11);
  for (int t = 0; t < 1000; ++t) {
    const Eigen::Matrix3d a = RotationFromVector(RandomAngle(rng, t) * RandomUnit(rng));
    const double angle = 0.999 * RandomAngle(rng, 2);
    const Eigen::Matrix3d b = a * RotationFromVector(angle * RandomUnit(rng));
    ASSERT_NEAR(RotationAngleBetween(a, b), angle, 1e-9);
  }
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(2, 2) = -1.0;
  EXPECT_TRUE(IsOrthogonal(mirror));
  EXPECT_FALSE(IsRotation(mirror));
  EXPECT_FALSE(IsOrthogonal(2.0 * Eigen::Matrix3d::Identity()));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 1) = std::nan("");
  EXPECT_FALSE(IsOrthogonal(nan));
}

}  // namespace
}  // namespace lvt::geometry
