#include "geometry/polar_decomposition.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "geometry/rotation.h"

namespace lvt::geometry {
namespace {

Eigen::Matrix3d RandomOrthogonal(std::mt19937_64& rng, bool proper) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d v(n(rng), n(rng), n(rng));
  Eigen::Matrix3d q = RotationFromVector(v);
  if (!proper) q.col(0) = -q.col(0);
  return q;
}

Eigen::Matrix3d RandomSpd(std::mt19937_64& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  Eigen::Matrix3d l;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) l(i, j) = u(rng);
  const Eigen::Matrix3d sym = 0.5 * (l + l.transpose());
  return Eigen::Matrix3d::Identity() + sym;  // eq. A.3 shape: I + small symmetric
}

void ExpectFactorisation(const Eigen::Matrix3d& a, const PolarDecomposition& pd, double tol) {
  ASSERT_TRUE(pd.converged);
  EXPECT_TRUE(IsOrthogonal(pd.orthogonal, tol));
  EXPECT_EQ(pd.orthogonal.determinant() > 0, a.determinant() > 0);  // sign(det) kept
  EXPECT_LT((pd.symmetric - pd.symmetric.transpose()).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((pd.orthogonal * pd.symmetric - a).cwiseAbs().maxCoeff(), tol * a.norm());
  // S positive definite: Q is the orthogonal factor, not Q times a reflection.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(pd.symmetric);
  EXPECT_GT(eig.eigenvalues()(0), 0.0);
}

TEST(PolarDecomposition, NearlyOrthogonalProperAndImproper) {
  std::mt19937_64 rng(1990);
  int max_iterations = 0;
  for (int t = 0; t < 4000; ++t) {
    const bool proper = t % 2 == 0;
    const Eigen::Matrix3d q = RandomOrthogonal(rng, proper);
    const Eigen::Matrix3d s = RandomSpd(rng, 0.02);
    const Eigen::Matrix3d a = q * s;
    const PolarDecomposition it = PolarDecomposeIterative(a);
    const PolarDecomposition svd = PolarDecomposeSvd(a);
    ExpectFactorisation(a, it, 1e-12);
    ExpectFactorisation(a, svd, 1e-12);
    ASSERT_LT((it.orthogonal - q).cwiseAbs().maxCoeff(), 1e-12) << t;
    ASSERT_LT((it.orthogonal - svd.orthogonal).cwiseAbs().maxCoeff(), 1e-12) << t;
    ASSERT_LT((it.symmetric - s).cwiseAbs().maxCoeff(), 1e-12) << t;
    max_iterations = std::max(max_iterations, it.iterations);
  }
  // Appendix A.3: "n <= 4" for typical estimates (ours to 1e-13, stricter than 1e-6).
  EXPECT_LE(max_iterations, 5);
}

TEST(PolarDecomposition, ArbitraryMatricesConverge) {
  // Appendix A.3: arbitrary matrices also decompose, in ~10 iterations.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 3.0);
  for (int t = 0; t < 2000; ++t) {
    Eigen::Matrix3d a;
    for (int i = 0; i < 9; ++i) a(i) = n(rng);
    if (std::abs(a.determinant()) < 1e-3) continue;
    const PolarDecomposition it = PolarDecomposeIterative(a);
    const PolarDecomposition svd = PolarDecomposeSvd(a);
    ExpectFactorisation(a, it, 1e-9);
    ASSERT_LT((it.orthogonal - svd.orthogonal).cwiseAbs().maxCoeff(), 1e-8) << t;
    ASSERT_LE(it.iterations, 40);
  }
}

TEST(PolarDecomposition, SingularOrBadInputIsFlagged) {
  Eigen::Matrix3d singular = Eigen::Matrix3d::Identity();
  singular(2, 2) = 0.0;
  EXPECT_FALSE(PolarDecomposeIterative(singular).converged);
  EXPECT_FALSE(PolarDecomposeSvd(singular).converged);
  EXPECT_FALSE(PolarDecomposeIterative(Eigen::Matrix3d::Zero()).converged);
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(1, 1) = std::nan("");
  EXPECT_FALSE(PolarDecomposeIterative(nan).usable());
  EXPECT_FALSE(PolarDecomposeSvd(nan).usable());
}

TEST(PolarDecomposition, ScaleDoesNotChangeTheOrthogonalFactor) {
  std::mt19937_64 rng(9);
  for (int t = 0; t < 500; ++t) {
    const Eigen::Matrix3d a = RandomOrthogonal(rng, t % 2) * RandomSpd(rng, 0.1);
    const double scale = std::pow(10.0, (t % 13) - 6.0);
    const PolarDecomposition pd = PolarDecomposeIterative(scale * a);
    ASSERT_TRUE(pd.converged);
    ASSERT_LT((pd.orthogonal - PolarDecomposeSvd(a).orthogonal).cwiseAbs().maxCoeff(), 1e-11);
  }
}

}  // namespace
}  // namespace lvt::geometry
