// Robust rigid-body fit (photogrammetry/robust_rigid_body.h): gross outliers among noisy
// markers are found exactly, the pose is then as good as the good markers allow, and the
// consistency test is right about noise-only fits at its stated rate.
#include "photogrammetry/robust_rigid_body.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

namespace lvt::photogrammetry {
namespace {

struct Case {
  std::vector<Eigen::Vector3d> body, measured;
  std::vector<Eigen::Matrix3d> covariance;
  std::vector<bool> good;
  geometry::RigidTransform truth;
};

// A body of n markers within 0.15 m, at a random pose; each marker measured with an
// anisotropic Gaussian error (1-3 mm, elongated like a two-ray point), `outliers` of them moved
// by 20-100 mm (a reflection along the epipolar line).
Case MakeCase(std::mt19937& rng, int n, int outliers) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Case c;
  c.truth.rotation =
      Eigen::AngleAxisd(3.0 * sym(rng), Eigen::Vector3d::Random().normalized()).toRotationMatrix();
  c.truth.translation = Eigen::Vector3d(3 * sym(rng), 3 * sym(rng), 1 + 0.5 * sym(rng));
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  std::shuffle(order.begin(), order.end(), rng);
  c.good.assign(static_cast<std::size_t>(n), true);
  for (int k = 0; k < outliers; ++k)
    c.good[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])] = false;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d a = 0.15 * Eigen::Vector3d(sym(rng), sym(rng), sym(rng));
    const Eigen::Matrix3d axes =
        Eigen::AngleAxisd(3.0 * sym(rng), Eigen::Vector3d::Random().normalized())
            .toRotationMatrix();
    const Eigen::Vector3d sd(1e-3, 1.2e-3, (2.0 + sym(rng)) * 1e-3);
    const Eigen::Matrix3d cov = axes * sd.cwiseAbs2().asDiagonal() * axes.transpose();
    Eigen::Vector3d p = c.truth.Apply(a) +
                        axes * sd.cwiseProduct(Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
    if (!c.good[static_cast<std::size_t>(i)]) {
      p += (0.02 + 0.08 * std::abs(sym(rng))) * Eigen::Vector3d::Random().normalized();
    }
    c.body.push_back(a);
    c.measured.push_back(p);
    c.covariance.push_back(cov);
  }
  return c;
}

// The stated pose covariance is the scatter of the pose: over repeated noise draws of one body,
// the pose error in the stated covariance's metric is chi-square with 6 degrees of freedom
// (mean 6), and the translation's variances match the scatter's.
TEST(RobustRigidBody, PoseCovarianceIsTheScatterOfThePose) {
  std::mt19937 rng(17);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Case base = MakeCase(rng, 6, 0);
  constexpr int kDraws = 2000;
  double sum_chi2 = 0.0;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d stated = Eigen::Matrix3d::Zero();
  for (int k = 0; k < kDraws; ++k) {
    std::vector<Eigen::Vector3d> measured;
    for (std::size_t i = 0; i < base.body.size(); ++i) {
      const Eigen::LLT<Eigen::Matrix3d> llt(base.covariance[i]);
      measured.push_back(base.truth.Apply(base.body[i]) +
                         llt.matrixL() * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
    }
    const RobustRigidBodyResult r = SolveRigidBodyRobust(base.body, measured, base.covariance);
    ASSERT_TRUE(r.fit.usable());
    ASSERT_TRUE(r.covariance.allFinite());
    const Eigen::AngleAxisd dr(r.fit.global_from_body.rotation * base.truth.rotation.transpose());
    Eigen::Matrix<double, 6, 1> e;
    e << dr.angle() * dr.axis(), r.fit.global_from_body.translation - base.truth.translation;
    sum_chi2 += e.dot(r.covariance.ldlt().solve(e));
    scatter += e.tail<3>() * e.tail<3>().transpose();
    stated += r.covariance.bottomRightCorner<3, 3>();
  }
  // chi-square(6): mean 6, variance 12; over 2000 draws the mean's sigma is 0.077.
  EXPECT_NEAR(sum_chi2 / kDraws, 6.0, 0.4);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(scatter(a, a) / stated(a, a), 1.0, 0.15) << "axis " << a;
  // Without a pose there is no covariance.
  const RobustRigidBodyResult none =
      SolveRigidBodyRobust({base.body[0]}, {base.measured[0]}, {base.covariance[0]});
  EXPECT_FALSE(none.covariance.allFinite());
  EXPECT_TRUE(std::isnan(none.position_std_m()));
}

TEST(RobustRigidBody, ChiSquareQuantileMatchesTables) {
  // chi-square quantiles at tail 0.001 (NIST/SEMATECH e-Handbook, table 1.3.6.7.4).
  EXPECT_NEAR(ChiSquareQuantile(3, 3.0902), 16.266, 0.02 * 16.266);
  EXPECT_NEAR(ChiSquareQuantile(10, 3.0902), 29.588, 0.007 * 29.588);
  EXPECT_NEAR(ChiSquareQuantile(30, 3.0902), 59.703, 0.003 * 59.703);
  EXPECT_NEAR(ChiSquareQuantile(42, 3.0902), 76.084, 0.003 * 76.084);
}

TEST(RobustRigidBody, FindsGrossOutliersExactly) {
  std::mt19937 rng(21);
  int trials = 0, exact = 0, consistent = 0;
  for (int n : {4, 5, 8, 16}) {
    for (int outliers = 0; outliers <= (n - 3) / 2 + (n >= 8 ? 1 : 0) && outliers <= 4;
         ++outliers) {
      for (int t = 0; t < 100; ++t) {
        const Case c = MakeCase(rng, n, outliers);
        const RobustRigidBodyResult r = SolveRigidBodyRobust(c.body, c.measured, c.covariance);
        ++trials;
        ASSERT_TRUE(r.fit.usable());
        exact += r.kept == c.good;
        consistent += r.consistent;
        if (r.kept == c.good) {
          // The pose is the good markers' own: it places them within their noise (1-3 mm).
          for (std::size_t i = 0; i < c.body.size(); ++i) {
            if (!c.good[i]) continue;
            EXPECT_LT((r.fit.global_from_body.Apply(c.body[i]) - c.truth.Apply(c.body[i])).norm(),
                      0.008);
          }
          EXPECT_EQ(r.num_left_out, outliers);
        }
      }
    }
  }
  std::printf(
      "%d trials: outliers found exactly in %d, consistent %d\n", trials, exact, consistent);
  // A good marker is refused by the 0.001 gate about once in 1000; with up to 16 markers per
  // fit, ~1 % of the fits lose one.
  EXPECT_GT(exact, trials * 97 / 100);
  EXPECT_GT(consistent, trials * 97 / 100);
}

TEST(RobustRigidBody, NoiseOnlyFitsAreConsistentAtTheStatedRate) {
  std::mt19937 rng(22);
  int inconsistent = 0, left_out = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    const Case c = MakeCase(rng, 6, 0);
    const RobustRigidBodyResult r = SolveRigidBodyRobust(c.body, c.measured, c.covariance);
    inconsistent += !r.consistent;
    left_out += r.num_left_out;
  }
  // Tail 0.001 per marker and per fit (the pose's share of the noise makes both rarer).
  EXPECT_LT(inconsistent, trials / 100);
  EXPECT_LT(left_out, trials * 6 / 100);
}

TEST(RobustRigidBody, ThreeMarkersWithAnOutlierAreNotConsistent) {
  std::mt19937 rng(23);
  int flagged = 0;
  for (int t = 0; t < 100; ++t) {
    const Case c = MakeCase(rng, 3, 1);
    const RobustRigidBodyResult r = SolveRigidBodyRobust(c.body, c.measured, c.covariance);
    flagged += !r.consistent;
  }
  // Three markers cannot say which is bad; most shifts still leave no consistent pose (a
  // shift along the triangle's own rigid motion would).
  EXPECT_GT(flagged, 80);
}

TEST(RobustRigidBody, RefusesBadInput) {
  const std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}};
  std::vector<Eigen::Matrix3d> cov(3, Eigen::Matrix3d::Identity() * 1e-6);
  EXPECT_FALSE(SolveRigidBodyRobust(a, a, {cov[0]}).fit.usable());
  cov[1](0, 0) = -1.0;
  EXPECT_FALSE(SolveRigidBodyRobust(a, a, cov).fit.usable());
}

}  // namespace
}  // namespace lvt::photogrammetry
