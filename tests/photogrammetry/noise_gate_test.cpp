// The triangulation's weights, its chi-square gate and how far leave-one-out goes (issue 18):
// every expected value here is computed independently of the library's code path (closed-form
// least squares, published chi-square quantiles, binomial bounds on counts of random trials).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "photogrammetry/chi_square.h"
#include "photogrammetry/triangulation.h"
#include "scene.h"

namespace lvt::photogrammetry {
namespace {

using testing::LookAtCamera;
using testing::RandomInBox;

// Cameras 2.5-4.5 m from the origin, at least 20 degrees apart.
std::vector<CameraPose> Cameras(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> range(2.5, 4.5);
  std::vector<CameraPose> cams;
  while (static_cast<int>(cams.size()) < n) {
    const CameraPose c = LookAtCamera(rng, Eigen::Vector3d::Zero(), range(rng));
    bool apart = true;
    for (const CameraPose& o : cams) apart = apart && c.M.row(2).dot(o.M.row(2)) < std::cos(0.35);
    if (apart) cams.push_back(c);
  }
  return cams;
}

// Rays to x_o from every camera, each with Gaussian noise of its own sigma (normalised units)
// and the absolute weight 1 / sigma^2.
std::vector<RayObservation> NoisyRays(std::mt19937_64& rng,
                                      const std::vector<CameraPose>& cams,
                                      const std::vector<double>& sigmas,
                                      const Eigen::Vector3d& x_o) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<RayObservation> rays;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const Eigen::Vector2d noise(gauss(rng), gauss(rng));
    rays.push_back({cams[i],
                    ProjectNormalized(cams[i], x_o) + sigmas[i] * noise,
                    1.0 / (sigmas[i] * sigmas[i]),
                    static_cast<int>(i)});
  }
  return rays;
}

TEST(ChiSquare, QuantilesMatchPublishedTables) {
  // Upper-tail critical values, NIST/SEMATECH e-Handbook of Statistical Methods, 1.3.6.7.4.
  struct Case {
    double p;
    int dof;
    double value;
  };
  for (const Case& c : {Case{0.05, 1, 3.841},
                        Case{0.001, 1, 10.828},
                        Case{0.001, 3, 16.266},
                        Case{0.001, 5, 20.515},
                        Case{0.01, 10, 23.209},
                        Case{0.05, 100, 124.342},
                        Case{0.999, 4, 0.091}}) {
    EXPECT_NEAR(ChiSquareQuantile(c.p, c.dof), c.value, 6e-4) << "p " << c.p << " dof " << c.dof;
  }
  // Two degrees of freedom: P(X > x) = exp(-x / 2) exactly.
  for (double p : {0.5, 1e-3, 1e-9}) EXPECT_NEAR(ChiSquareQuantile(p, 2), -2.0 * std::log(p), 1e-9);
  for (int dof : {1, 3, 7, 30})
    EXPECT_NEAR(ChiSquareUpperTail(ChiSquareQuantile(1e-3, dof), dof), 1e-3, 1e-12);
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.0, 3)));
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.01, 0)));
}

// The closed form the header states, computed here from scratch: a solve with weights w_i on
// the squared distances to the rays, then one with w_i / r_i^2, r_i the ranges to the first
// point; each solve is x = (sum_i a_i P_i)^-1 sum_i a_i P_i c_i with P_i = I - d_i d_i^T.
Eigen::Vector3d WeightedRayLeastSquares(const std::vector<RayObservation>& rays) {
  const auto solve = [&](const std::vector<double>& a) {
    Eigen::Matrix3d lhs = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const Eigen::Vector3d d =
          (rays[i].pose.M.transpose() * rays[i].normalized.homogeneous()).normalized();
      const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
      lhs += a[i] * p;
      rhs += a[i] * p * rays[i].pose.x_oc;
    }
    return Eigen::Vector3d(lhs.inverse() * rhs);
  };
  std::vector<double> a;
  for (const RayObservation& r : rays) a.push_back(r.weight);
  const Eigen::Vector3d first = solve(a);
  for (std::size_t i = 0; i < rays.size(); ++i)
    a[i] = rays[i].weight / (first - rays[i].pose.x_oc).squaredNorm();
  return solve(a);
}

TEST(TriangulationWeights, PointIsTheClosedFormWeightedLeastSquares) {
  std::mt19937_64 rng(1818);
  std::uniform_real_distribution<double> weight(0.05, 20.0);
  TriangulationOptions no_gate;
  no_gate.max_skew_normalized = 1.0;
  double worst = 0.0, moved = 0.0;
  for (int t = 0; t < 500; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 3 + t % 3);
    std::vector<RayObservation> rays =
        NoisyRays(rng, cams, std::vector<double>(cams.size(), 2e-3), RandomInBox(rng, 0.5));
    const Eigen::Vector3d equal = Triangulate(rays, no_gate).x_o;
    for (RayObservation& r : rays) r.weight = weight(rng);
    const TriangulatedPoint p = Triangulate(rays, no_gate);
    ASSERT_TRUE(p.usable());
    worst = std::max(worst, (p.x_o - WeightedRayLeastSquares(rays)).norm());
    moved = std::max(moved, (p.x_o - equal).norm());
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(moved, 1e-3);  // the weights did change the points, by millimetres
}

TEST(TriangulationWeights, TwoRaysSplitTheSkewInInverseProportionToTheirWeights) {
  // Two rays: the point lies on the common perpendicular, its distances to the rays in the
  // ratio d_1 / d_2 = (w_2 / r_2^2) / (w_1 / r_1^2).
  std::mt19937_64 rng(27);
  TriangulationOptions no_gate;
  no_gate.max_skew_normalized = 1.0;
  for (int t = 0; t < 200; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2);
    std::vector<RayObservation> rays = NoisyRays(rng, cams, {3e-3, 3e-3}, RandomInBox(rng, 0.5));
    rays[0].weight = 1.0 + t % 7;
    rays[1].weight = 0.5;
    const TriangulatedPoint p = Triangulate(rays, no_gate);
    ASSERT_TRUE(p.usable());
    double distance[2], range_sq[2];
    for (int i = 0; i < 2; ++i) {
      const Eigen::Vector3d d =
          (rays[i].pose.M.transpose() * rays[i].normalized.homogeneous()).normalized();
      const Eigen::Vector3d to_point = p.x_o - rays[i].pose.x_oc;
      distance[i] = (to_point - to_point.dot(d) * d).norm();
      range_sq[i] = to_point.dot(d) * to_point.dot(d);
    }
    EXPECT_NEAR(distance[0] + distance[1], p.skew_m, 1e-12);
    const double expected = (rays[1].weight / range_sq[1]) / (rays[0].weight / range_sq[0]);
    EXPECT_NEAR(distance[0] / distance[1], expected, 1e-4 * expected);
  }
}

TEST(NoiseGate, PointMinimisesTheWeightedReprojectionResiduals) {
  std::mt19937_64 rng(5);
  TriangulationOptions gate;
  gate.gate = ConsistencyGate::kChiSquare;
  gate.false_alarm_probability = 1e-12;  // this test is about the point
  for (int t = 0; t < 200; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2 + t % 4);
    std::vector<double> sigmas;
    for (std::size_t i = 0; i < cams.size(); ++i) sigmas.push_back(1e-3 * (1 + i));
    const std::vector<RayObservation> rays = NoisyRays(rng, cams, sigmas, RandomInBox(rng, 0.5));
    const TriangulatedPoint p = Triangulate(rays, gate);
    ASSERT_TRUE(p.usable()) << ToString(p.status);
    const auto objective = [&](const Eigen::Vector3d& x) {
      double sum = 0.0;
      for (const RayObservation& r : rays) {
        const Eigen::Vector2d residual = r.normalized - ProjectNormalized(r.pose, x);
        sum += r.weight * residual.squaredNorm();
      }
      return sum;
    };
    EXPECT_NEAR(p.chi_square, objective(p.x_o), 1e-9 * (1.0 + p.chi_square));
    EXPECT_EQ(p.chi_square_dof, 2 * static_cast<int>(rays.size()) - 3);
    // A minimum: every step of 50 um along an axis raises the sum.
    for (int axis = 0; axis < 3; ++axis) {
      for (double step : {-5e-5, 5e-5}) {
        EXPECT_GT(objective(p.x_o + step * Eigen::Vector3d::Unit(axis)), p.chi_square);
      }
    }
  }
}

// How many of `trials` noise-only points the gate refuses, for n cameras of unequal noise.
int Refused(std::mt19937_64& rng, int n_cameras, double p, int trials) {
  TriangulationOptions gate;
  gate.gate = ConsistencyGate::kChiSquare;
  gate.false_alarm_probability = p;
  gate.leave_one_out = false;
  int refused = 0;
  for (int t = 0; t < trials; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, n_cameras);
    std::vector<double> sigmas;
    for (int i = 0; i < n_cameras; ++i) sigmas.push_back(2e-4 * (1 + i % 3));
    const TriangulatedPoint pt =
        Triangulate(NoisyRays(rng, cams, sigmas, RandomInBox(rng, 0.5)), gate);
    if (pt.status == PointStatus::kResidualTooLarge) ++refused;
  }
  return refused;
}

TEST(NoiseGate, RefusesGoodPointsAtTheStatedRate) {
  // 10,000 points of pure image noise per case. The count is binomial(10000, p); the bounds
  // are its mean +- 4 standard deviations (a false failure about once in 16,000 runs per case).
  std::mt19937_64 rng(10000);
  for (int n : {2, 3, 4}) {
    for (double p : {0.01, 0.001}) {
      const int trials = 10000;
      const double mean = trials * p;
      const double sd = std::sqrt(trials * p * (1.0 - p));
      const int refused = Refused(rng, n, p, trials);
      EXPECT_GE(refused, std::floor(mean - 4.0 * sd)) << n << " cameras, p " << p;
      EXPECT_LE(refused, std::ceil(mean + 4.0 * sd)) << n << " cameras, p " << p;
      std::printf("[measured] %d cameras, p %.3f: %d of %d refused (expected %.0f)\n",
                  n,
                  p,
                  refused,
                  trials,
                  mean);
    }
  }
}

TEST(NoiseGate, AnOutlierIsRefusedOrItsRayDropped) {
  std::mt19937_64 rng(77);
  TriangulationOptions gate;
  gate.gate = ConsistencyGate::kChiSquare;
  const double sigma = 3e-4;
  int caught_three = 0, dropped_four = 0;
  const int trials = 1000;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.5);
    for (int n : {3, 4}) {
      const std::vector<CameraPose> cams = Cameras(rng, n);
      std::vector<RayObservation> rays =
          NoisyRays(rng, cams, std::vector<double>(static_cast<std::size_t>(n), sigma), x_o);
      const int bad = t % n;
      rays[bad].normalized += Eigen::Vector2d(12.0 * sigma, -9.0 * sigma);  // 15 sigma off
      const TriangulatedPoint p = Triangulate(rays, gate);
      if (n == 3 && p.status == PointStatus::kResidualTooLarge && p.n_rays() == 3) ++caught_three;
      if (n == 4 && p.status == PointStatus::kOkRayRejected &&
          p.rays_rejected == std::vector<int>{bad} && p.n_rays() == 3)
        ++dropped_four;
    }
  }
  // By default leave-one-out keeps three rays: with three, the point is refused, not cut to
  // two; with four, the bad ray goes. A 15 sigma shift can fall nearly along the directions
  // the other rays cannot see, hence a few percent of slack.
  EXPECT_GE(caught_three, 0.97 * trials);
  EXPECT_GE(dropped_four, 0.97 * trials);
  std::printf("[measured] 15-sigma outlier: refused with 3 rays %d/%d, ray dropped with 4 %d/%d\n",
              caught_three,
              trials,
              dropped_four,
              trials);
}

TEST(NoiseGate, ALeaveOneOutCandidateBehindACameraNeverWins) {
  // A ray far off (several normalised units) can put a candidate subset's point behind a
  // camera; its chi-square is then undefined and must not beat the good subsets (it did while
  // the comparison was with NaN: the first such candidate stayed the best).
  std::mt19937_64 rng(1364);
  std::uniform_real_distribution<double> off(2.0, 8.0);
  TriangulationOptions gate;
  gate.gate = ConsistencyGate::kChiSquare;
  int right = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 4);
    std::vector<RayObservation> rays =
        NoisyRays(rng, cams, {1e-4, 1e-4, 1e-4, 1e-4}, RandomInBox(rng, 0.5));
    const int bad = t % 4;
    rays[bad].normalized += Eigen::Vector2d(off(rng), -off(rng));
    const TriangulatedPoint p = Triangulate(rays, gate);
    right += p.status == PointStatus::kOkRayRejected && p.rays_rejected == std::vector<int>{bad};
  }
  EXPECT_GE(right, trials * 99 / 100);
}

TEST(LeaveOneOut, StopsAtMinRaysAfterRejection) {
  std::mt19937_64 rng(3);
  const std::vector<CameraPose> cams = Cameras(rng, 3);
  std::vector<RayObservation> rays =
      NoisyRays(rng, cams, {1e-5, 1e-5, 1e-5}, Eigen::Vector3d(0.1, -0.2, 0.05));
  rays[1].normalized.y() += 0.02;
  TriangulationOptions skew;  // the default gate, and min_rays_after_rejection 3
  const TriangulatedPoint kept = Triangulate(rays, skew);
  EXPECT_EQ(kept.status, PointStatus::kSkewTooLarge);
  EXPECT_EQ(kept.n_rays(), 3);
  skew.min_rays_after_rejection = 2;
  const TriangulatedPoint cut = Triangulate(rays, skew);
  EXPECT_EQ(cut.status, PointStatus::kOkRayRejected);
  EXPECT_EQ(cut.rays_rejected, std::vector<int>{1});
}

}  // namespace
}  // namespace lvt::photogrammetry
