// SolveSymmetric6 against Eigen's LDLT (the solver it replaced in the pose fits), on the
// systems the fits produce: J^T W J of a rigid motion, well and badly conditioned, and singular.
#include "geometry/small_solve.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

namespace lvt::geometry {
namespace {

TEST(SolveSymmetric6, AgreesWithLdltOnPositiveDefiniteSystems) {
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int t = 0; t < 500; ++t) {
    // J^T J of 4-12 random 2 x 6 row pairs (full rank), scaled by up to 1e6 in places (a body 8 m away: rotation
    // and translation columns differ by orders of magnitude).
    Eigen::Matrix<double, Eigen::Dynamic, 6> j(2 * (4 + t % 9), 6);
    for (int r = 0; r < j.rows(); ++r)
      for (int c = 0; c < 6; ++c) j(r, c) = n(rng) * (c < 3 ? 1.0 : std::pow(10.0, t % 4));
    const Matrix6d a = j.transpose() * j;
    Vector6d b;
    for (int i = 0; i < 6; ++i) b(i) = n(rng);
    const Vector6d expected = a.ldlt().solve(b);
    const Vector6d x = SolveSymmetric6(a, b);
    ASSERT_LE((x - expected).norm(), 1e-9 * (1.0 + expected.norm())) << t;
    ASSERT_LE((a * x - b).norm(), 1e-9 * (1.0 + b.norm())) << t;
  }
}

TEST(SolveSymmetric6, SingularSystemGoesToLdlt) {
  // Markers on one line: no rotation about it, a zero pivot. The answer is LDLT's, not NaN
  // from a square root of a negative number.
  Matrix6d a = Matrix6d::Zero();
  a.diagonal() << 0.0, 2.0, 2.0, 1.0, 1.0, 1.0;
  Vector6d b;
  b << 0.0, 1.0, 1.0, 1.0, 1.0, 1.0;
  const Vector6d x = SolveSymmetric6(a, b);
  const Vector6d expected = a.ldlt().solve(b);
  EXPECT_EQ(x.allFinite(), expected.allFinite());
  if (expected.allFinite()) {
    EXPECT_LE((x - expected).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace lvt::geometry
