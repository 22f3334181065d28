#include "photogrammetry/triangulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "geometry/rotation.h"
#include "scene.h"

namespace lvt::photogrammetry {
namespace {

using testing::kSelspotPrincipalDistanceSu;
using testing::LookAtCamera;
using testing::RandomInBox;

RayObservation Observe(const CameraPose& pose, const Eigen::Vector3d& x_o, int id = -1) {
  return RayObservation{pose, ProjectNormalized(pose, x_o), 1.0, id};
}

// Cameras roughly on a ring around the volume so rays are never nearly parallel.
std::vector<CameraPose> RingOfCameras(std::mt19937_64& rng, int n, bool mirror_some) {
  std::vector<CameraPose> cams;
  while (static_cast<int>(cams.size()) < n) {
    const CameraPose c =
        LookAtCamera(rng, Eigen::Vector3d::Zero(), 3.5, mirror_some && cams.size() % 2 == 1);
    bool ok = true;
    for (const CameraPose& o : cams) {
      const double cosang = c.M.row(2).dot(o.M.row(2));
      if (std::abs(cosang) > std::cos(0.35)) ok = false;  // at least 20 degrees apart
    }
    if (ok) cams.push_back(c);
  }
  return cams;
}

TEST(Triangulation, ProjectThenTriangulateReturnsThePoint) {
  std::mt19937_64 rng(2020);
  for (int t = 0; t < 4000; ++t) {
    const int n = 2 + t % 4;
    const std::vector<CameraPose> cams = RingOfCameras(rng, n, t % 3 == 0);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.6);
    std::vector<RayObservation> rays;
    for (int i = 0; i < n; ++i) rays.push_back(Observe(cams[i], x_o, i));
    const TriangulatedPoint p = Triangulate(rays);
    ASSERT_EQ(p.status, PointStatus::kOk) << t;
    ASSERT_LT((p.x_o - x_o).norm(), 1e-9) << t;
    ASSERT_EQ(p.n_rays(), n);
    ASSERT_LT(p.skew_normalized, 1e-9);
    for (RowMetric m : {RowMetric::kOrthonormal, RowMetric::kThesis}) {
      const LinearResult l = TriangulateLinear(rays, m);
      ASSERT_TRUE(l.determined);
      ASSERT_LT((l.x_o - x_o).norm(), 1e-9);
    }
  }
}

TEST(Triangulation, TwoRayFormEqualsNCameraFormOnSkewRays) {
  // Section 2.2.2: the two-camera form is "algebraically identical" to 2.20-2.24. With the
  // rows whitened it is identical to rounding; with the rows as printed they differ by a
  // fraction of the skew of order u'^2 / sin(angle / 2) (ThesisRowsBound below), here for
  // cameras on a ring with their axes at least 20 degrees apart.
  std::mt19937_64 rng(227);
  std::normal_distribution<double> noise(0.0, 3.0 / kSelspotPrincipalDistanceSu);  // 3 SU
  double worst_thesis_ratio = 0.0;
  for (int t = 0; t < 5000; ++t) {
    const std::vector<CameraPose> cams = RingOfCameras(rng, 2, t % 2 == 0);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.6);
    RayObservation a = Observe(cams[0], x_o);
    RayObservation b = Observe(cams[1], x_o);
    a.normalized += Eigen::Vector2d(noise(rng), noise(rng));
    b.normalized += Eigen::Vector2d(noise(rng), noise(rng));
    const TwoRayResult two = TriangulateTwoRay(a, b);
    ASSERT_TRUE(two.determined);
    const LinearResult lin = TriangulateLinear({a, b}, RowMetric::kOrthonormal);
    ASSERT_LT((two.midpoint - lin.x_o).norm(), 1e-12 + 1e-9 * two.skew_m) << t;
    // x_o1 and x_o2 are the feet of the common perpendicular.
    const Eigen::Vector3d w = two.x_o1 - two.x_o2;
    ASSERT_LT(std::abs(w.dot(RayThroughNormalized(a.pose, a.normalized).direction)), 1e-12);
    ASSERT_LT(std::abs(w.dot(RayThroughNormalized(b.pose, b.normalized).direction)), 1e-12);
    const LinearResult thesis = TriangulateLinear({a, b}, RowMetric::kThesis);
    if (two.skew_m > 1e-9) {
      worst_thesis_ratio =
          std::max(worst_thesis_ratio, (thesis.x_o - two.midpoint).norm() / two.skew_m);
    }
  }
  // Measured 0.169 (seed 227; the margin is for another standard library's distributions).
  // The whole range of ray angles is checked against the derived bound in the next test.
  EXPECT_LT(worst_thesis_ratio, 0.19);
  EXPECT_GT(worst_thesis_ratio, 0.1);  // they really differ: the whitening is not a no-op
}

// The bound of docs/photogrammetry.md ("Are the two forms algebraically identical?") on how far
// the rows as printed (2.21) put the point from the midpoint of the common perpendicular, for
// two rays at field radii t_i^2 = u_i'^2 + v_i'^2 meeting at the acute angle phi:
//   |x_2.21 - m| <= skew * sqrt(dz^2 + xi^2), dz = t^2 / (2 (2 + t^2)),
//   xi = mu g / ((1 + g) sin(phi / 2)), g = 1 + t^2, mu = t^2 / (2 sqrt(g)), t^2 = max t_i^2.
double ThesisRowsBound(double t2, double phi) {
  const double g = 1.0 + t2;
  const double mu = t2 / (2.0 * std::sqrt(g));
  const double dz = t2 / (2.0 * (2.0 + t2));
  const double xi = mu * g / ((1.0 + g) * std::sin(phi / 2.0));
  return std::hypot(dz, xi);
}

// A camera at `centre` that sees `x` at normalised image position `image`, with random roll.
CameraPose CameraSeeing(std::mt19937_64& rng,
                        const Eigen::Vector3d& centre,
                        const Eigen::Vector3d& x,
                        const Eigen::Vector2d& image,
                        bool mirror) {
  const Eigen::Vector3d in_camera = Eigen::Vector3d(image.x(), image.y(), 1.0).normalized();
  const Eigen::Vector3d in_global = (x - centre).normalized();
  const double roll = std::uniform_real_distribution<double>(-3.14159, 3.14159)(rng);
  const Eigen::Matrix3d global_from_camera =
      geometry::RotationFromVector(roll * in_global) *
      Eigen::Quaterniond::FromTwoVectors(in_camera, in_global).toRotationMatrix();
  CameraPose pose;
  pose.x_oc = centre;
  pose.M = global_from_camera.transpose();
  if (mirror) pose.M.row(1) = -pose.M.row(1);
  return pose;
}

TEST(Triangulation, PrintedRowsMissTheMidpointWithinTheDerivedBound) {
  // Arbitrary ray pairs inside SELSPOT's 30 degree field (|u'|, |v'| <= tan 15 deg), cameras
  // 1-8 m away, the rays 1 mrad to 90 degrees apart (log-uniform), 3 SU noise. The difference
  // is a fraction of the skew only for a given angle between the rays: it grows as
  // 1 / sin(phi / 2) (the point slides along nearly parallel rays), so "up to 0.5 x skew", as
  // these docs once said, is false.
  std::mt19937_64 rng(221);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 3.0 / kSelspotPrincipalDistanceSu);
  const double half_field = std::tan(15.0 * std::numbers::pi / 180.0);
  std::uniform_real_distribution<double> in_field(-half_field, half_field);
  std::uniform_real_distribution<double> range(1.0, 8.0);
  std::uniform_real_distribution<double> log_angle(std::log(1e-3), std::log(std::numbers::pi / 2));
  double worst = 0.0, worst_wide = 0.0, tightest = 0.0;
  int pairs = 0;
  for (int t = 0; t < 50000; ++t) {
    const Eigen::Vector3d x = 0.5 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    const Eigen::Vector3d dir1 = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    const Eigen::Vector3d axis =
        dir1.cross(Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))).normalized();
    const Eigen::Vector3d dir2 =
        geometry::RotationFromVector(std::exp(log_angle(rng)) * axis) * dir1;
    std::vector<RayObservation> rays;
    for (const Eigen::Vector3d& dir : {dir1, dir2}) {
      const Eigen::Vector2d image(in_field(rng), in_field(rng));
      const CameraPose cam =
          CameraSeeing(rng, x + range(rng) * dir, x, image, (t + rays.size()) % 2 == 1);
      rays.push_back(Observe(cam, x));
      rays.back().normalized += Eigen::Vector2d(noise(rng), noise(rng));
    }
    if (std::max(rays[0].normalized.cwiseAbs().maxCoeff(),
                 rays[1].normalized.cwiseAbs().maxCoeff()) > half_field)
      continue;
    const TwoRayResult two = TriangulateTwoRay(rays[0], rays[1]);
    ASSERT_TRUE(two.determined);
    const double cos_phi = std::abs(
        RayThroughNormalized(rays[0].pose, rays[0].normalized)
            .direction.dot(RayThroughNormalized(rays[1].pose, rays[1].normalized).direction));
    const double phi = std::acos(std::min(1.0, cos_phi));
    if (phi < 1e-3 || two.skew_m < 1e-12) continue;  // Triangulate refuses below 1 mrad
    const LinearResult thesis = TriangulateLinear(rays, RowMetric::kThesis);
    ASSERT_TRUE(thesis.determined);
    const double ratio = (thesis.x_o - two.midpoint).norm() / two.skew_m;
    const double t2 = std::max(rays[0].normalized.squaredNorm(), rays[1].normalized.squaredNorm());
    const double bound = ThesisRowsBound(t2, phi);
    ASSERT_LE(ratio, bound * (1.0 + 1e-6)) << t << " phi " << phi;
    worst = std::max(worst, ratio);
    if (phi >= 20.0 * std::numbers::pi / 180.0) worst_wide = std::max(worst_wide, ratio);
    tightest = std::max(tightest, ratio / bound);
    ++pairs;
  }
  std::printf("%d pairs: worst %.3f x skew, %.3f x with phi >= 20 deg; bound reached to %.3f\n",
              pairs,
              worst,
              worst_wide,
              tightest);
  EXPECT_GT(pairs, 45000);
  // Measured: worst 41 x skew (phi near 1 mrad), 0.114 x with phi >= 20 deg (the bound allows
  // 0.209 there), bound reached to 0.972.
  EXPECT_GT(worst, 10.0);
  EXPECT_LT(worst_wide, 0.13);
  EXPECT_GT(tightest, 0.9);  // the bound is not loose
}

TEST(Triangulation, NoisyPointsAreWithinNoiseAndSkewFlagsIt) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> noise(0.0, 1.0 / kSelspotPrincipalDistanceSu);  // 1 SU
  double sum_sq = 0.0;
  int n = 0;
  for (int t = 0; t < 3000; ++t) {
    const std::vector<CameraPose> cams = RingOfCameras(rng, 2, false);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.6);
    std::vector<RayObservation> rays = {Observe(cams[0], x_o), Observe(cams[1], x_o)};
    for (auto& r : rays) r.normalized += Eigen::Vector2d(noise(rng), noise(rng));
    const TriangulatedPoint p = Triangulate(rays);
    ASSERT_TRUE(p.usable()) << t;
    sum_sq += (p.x_o - x_o).squaredNorm();
    ++n;
  }
  // 1 SU at ~3.5 m with d = 7643 SU is ~0.46 mm per ray and axis; the 3D RMS stays ~1 mm.
  EXPECT_LT(std::sqrt(sum_sq / n), 2e-3);
  EXPECT_GT(std::sqrt(sum_sq / n), 1e-4);
}

// The reported first-order covariance describes the scatter: for two and three rays of unequal
// weight the squared Mahalanobis error averages 3 (its dof), and the covariance's largest axis
// (along a pair's bisector) is far longer than its smallest.
TEST(Triangulation, ReportedCovarianceMatchesTheScatter) {
  std::mt19937_64 rng(32);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double sigma = 1.0 / kSelspotPrincipalDistanceSu;  // 1 SU for weight 1
  for (int n_rays : {2, 3}) {
    const std::vector<CameraPose> cams = RingOfCameras(rng, n_rays, false);
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.6);
    double sum_chi2 = 0.0;
    double elongation = 0.0;
    const int trials = 20000;
    for (int t = 0; t < trials; ++t) {
      std::vector<RayObservation> rays;
      for (int k = 0; k < n_rays; ++k) {
        RayObservation r = Observe(cams[static_cast<std::size_t>(k)], x_o);
        r.weight = 1.0 / (1.0 + k);  // image sigma^2 / weight
        r.normalized += sigma / std::sqrt(r.weight) * Eigen::Vector2d(unit(rng), unit(rng));
        rays.push_back(r);
      }
      const TriangulatedPoint p = Triangulate(rays);
      ASSERT_TRUE(p.usable());
      const Eigen::Matrix3d c = sigma * sigma * p.covariance_per_image_variance;
      const Eigen::Vector3d e = p.x_o - x_o;
      sum_chi2 += e.dot(c.inverse() * e);
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c);
      elongation = std::sqrt(eig.eigenvalues()(2) / eig.eigenvalues()(0));
    }
    EXPECT_NEAR(sum_chi2 / trials, 3.0, 0.1) << n_rays << " rays";
    if (n_rays == 2) {
      EXPECT_GT(elongation, 1.5);
    }
  }
}

// A horizontal stereo pair 3.5 m apart converging on the origin, as in appendix B.
std::vector<CameraPose> StereoPair(int n_cameras) {
  std::vector<CameraPose> cams;
  for (int i = 0; i < n_cameras; ++i) {
    const double az = -0.785 + 1.57 * i / std::max(1, n_cameras - 1);
    CameraPose c;
    const Eigen::Vector3d dir(std::sin(az), 0.0, std::cos(az));  // from origin to camera
    c.x_oc = 2.475 * dir;
    const Eigen::Vector3d z = -dir;
    const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
    const Eigen::Vector3d x = y.cross(z);
    c.M.row(0) = x;
    c.M.row(1) = y;
    c.M.row(2) = z;
    cams.push_back(c);
  }
  return cams;
}

TEST(Triangulation, ReflectionIsCaughtWithTwoAndRemovedWithThree) {
  std::mt19937_64 rng(32);
  std::normal_distribution<double> noise(0.0, 0.7 / kSelspotPrincipalDistanceSu);
  std::uniform_real_distribution<double> shift(20.0, 60.0);  // "tens of SU"
  int caught = 0, removed = 0;
  const int trials = 1000;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Vector3d x_o = RandomInBox(rng, 0.4);
    // Shifted vertically (v): across the horizontal epipolar lines, where skew sees it. A
    // shift along an epipolar line is undetectable with two cameras (see the docs).
    const Eigen::Vector2d reflection(0.0, shift(rng) / kSelspotPrincipalDistanceSu);
    {
      const std::vector<CameraPose> cams = StereoPair(2);
      std::vector<RayObservation> rays = {Observe(cams[0], x_o, 0), Observe(cams[1], x_o, 1)};
      for (auto& r : rays) r.normalized += Eigen::Vector2d(noise(rng), noise(rng));
      const TriangulatedPoint clean = Triangulate(rays);
      ASSERT_TRUE(clean.usable());
      rays[t % 2].normalized += reflection;
      const TriangulatedPoint p = Triangulate(rays);
      if (p.status == PointStatus::kSkewTooLarge && !p.usable()) ++caught;
    }
    {
      const std::vector<CameraPose> cams = StereoPair(3);
      std::vector<RayObservation> rays;
      for (int i = 0; i < 3; ++i) rays.push_back(Observe(cams[i], x_o, i));
      for (auto& r : rays) r.normalized += Eigen::Vector2d(noise(rng), noise(rng));
      const int bad = t % 3;
      rays[bad].normalized += reflection;
      TriangulationOptions to_two;  // the tracker's setting: leave-one-out may end on two rays
      to_two.min_rays_after_rejection = 2;
      const TriangulatedPoint p = Triangulate(rays, to_two);
      if (p.status == PointStatus::kOkRayRejected && p.rays_rejected == std::vector<int>{bad} &&
          (p.x_o - x_o).norm() < 5e-3) {
        ++removed;
      }
      TriangulationOptions no_loo;
      no_loo.leave_one_out = false;
      ASSERT_FALSE(Triangulate(rays, no_loo).usable());
    }
  }
  EXPECT_EQ(caught, trials);
  EXPECT_EQ(removed, trials);
}

// Cameras at `ranges` from the origin looking at it, their axes spread over a right angle in
// the horizontal plane (two cameras: crossing at 90 degrees).
std::vector<CameraPose> CamerasAtRanges(const std::vector<double>& ranges) {
  std::vector<CameraPose> cams;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double az = 1.5708 * static_cast<double>(i) / static_cast<double>(ranges.size() - 1);
    const Eigen::Vector3d z(std::sin(az), 0.0, std::cos(az));  // viewing direction
    CameraPose c;
    c.x_oc = -ranges[i] * z;
    const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
    c.M.row(0) = y.cross(z);
    c.M.row(1) = y;
    c.M.row(2) = z;
    cams.push_back(c);
  }
  return cams;
}

// Section "Weights" of docs/photogrammetry.md: image noise sigma_i (normalised, ~radians) moves
// ray i by sigma_i r_i at the point, so the least squares on distances weights it by
// w_i / r_i^2 (w_i = sigma^2 / sigma_i^2). Then the point's covariance is sigma^2 H^-1 with
// H = sum_i (w_i / r_i^2) (I - d_i d_i^T), the Gauss-Markov optimum for these rays.
double PredictedRmsError(const std::vector<CameraPose>& cams,
                         const std::vector<double>& weights,
                         double sigma) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const Eigen::Vector3d d = cams[i].M.row(2).transpose();
    const double r = cams[i].x_oc.norm();
    h += weights[i] / (r * r) * (Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  return sigma * std::sqrt(h.inverse().trace());
}

TEST(Triangulation, RaysAreWeightedByTheirImageError) {
  // Issue 10, item 4: minimising distances in metres counted the ray at 7 m (7/1)^2 = 49 times
  // too much against the one at 1 m for the same image error.
  const double sigma = 0.7 / kSelspotPrincipalDistanceSu;
  std::mt19937_64 rng(104);
  std::normal_distribution<double> gauss(0.0, 1.0);
  TriangulationOptions no_gate;  // this test is about the weights alone
  no_gate.max_skew_normalized = 1.0;
  for (const std::vector<double>& weights :
       {std::vector<double>{1.0, 1.0}, std::vector<double>{1.0, 0.25}}) {
    const std::vector<CameraPose> cams = CamerasAtRanges({1.0, 7.0});
    double worst_off_formula = 0.0, sum_sq = 0.0;
    const int trials = 20000;
    for (int t = 0; t < trials; ++t) {
      const Eigen::Vector3d x = RandomInBox(rng, 0.05);
      std::vector<RayObservation> rays;
      for (int i = 0; i < 2; ++i) {
        rays.push_back(Observe(cams[i], x, i));
        rays.back().weight = weights[i];
        rays.back().normalized +=
            sigma / std::sqrt(weights[i]) * Eigen::Vector2d(gauss(rng), gauss(rng));
      }
      const TriangulatedPoint p = Triangulate(rays, no_gate);
      ASSERT_TRUE(p.usable()) << t;
      // Two rays: the weighted least squares lies on the common perpendicular where
      // W_1 d_1 = W_2 d_2, W_i = w_i / r_i^2.
      const TwoRayResult two = TriangulateTwoRay(rays[0], rays[1]);
      const double w1 = weights[0] / (two.x_o1 - cams[0].x_oc).squaredNorm();
      const double w2 = weights[1] / (two.x_o2 - cams[1].x_oc).squaredNorm();
      const Eigen::Vector3d expected = two.x_o1 + w2 / (w1 + w2) * (two.x_o2 - two.x_o1);
      worst_off_formula = std::max(worst_off_formula, (p.x_o - expected).norm() / two.skew_m);
      sum_sq += (p.x_o - x).squaredNorm();
    }
    const double rms = std::sqrt(sum_sq / trials);
    const double predicted = PredictedRmsError(cams, weights, sigma);
    std::printf(
        "two rays at 1 m and 7 m, weights %.2f/%.2f: rms %.4f mm, optimum %.4f mm, "
        "worst distance from the weighted formula %.2e x skew\n",
        weights[0],
        weights[1],
        1e3 * rms,
        1e3 * predicted,
        worst_off_formula);
    EXPECT_LT(worst_off_formula, 1e-9);
    EXPECT_NEAR(rms / predicted, 1.0, 0.02);
  }
  // Three rays at 1, 3 and 7 m: one pass with the ranges of the unweighted solution.
  const std::vector<CameraPose> cams = CamerasAtRanges({1.0, 3.0, 7.0});
  const std::vector<double> weights = {1.0, 1.0, 1.0};
  double worst_off_formula = 0.0, sum_sq = 0.0;
  const int trials = 20000;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Vector3d x = RandomInBox(rng, 0.05);
    std::vector<RayObservation> rays;
    for (int i = 0; i < 3; ++i) {
      rays.push_back(Observe(cams[i], x, i));
      rays.back().normalized += sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
    }
    const TriangulatedPoint p = Triangulate(rays, no_gate);
    ASSERT_EQ(p.status, PointStatus::kOk) << t;
    const LinearResult first = TriangulateLinear(rays);
    std::vector<RayObservation> weighted = rays;
    for (RayObservation& r : weighted) r.weight /= (first.x_o - r.pose.x_oc).squaredNorm();
    const LinearResult second = TriangulateLinear(weighted);
    worst_off_formula = std::max(worst_off_formula, (p.x_o - second.x_o).norm());
    sum_sq += (p.x_o - x).squaredNorm();
  }
  const double rms = std::sqrt(sum_sq / trials);
  const double predicted = PredictedRmsError(cams, weights, sigma);
  std::printf(
      "three rays at 1, 3, 7 m: rms %.4f mm, optimum %.4f mm, worst %.2e m from the "
      "formula\n",
      1e3 * rms,
      1e3 * predicted,
      worst_off_formula);
  EXPECT_LT(worst_off_formula, 1e-12);
  EXPECT_NEAR(rms / predicted, 1.0, 0.02);
}

// TRACK's normalised skew (2.2.2) of the worst pair of rays a point used: the common
// perpendicular's length over the mean distance of its feet from their cameras.
double WorstPairSkewOverMeanRange(const std::vector<RayObservation>& rays,
                                  const TriangulatedPoint& p) {
  double worst = 0.0;
  for (size_t a = 0; a < p.rays_used.size(); ++a) {
    for (size_t b = a + 1; b < p.rays_used.size(); ++b) {
      const Ray r1 =
          RayThroughNormalized(rays[p.rays_used[a]].pose, rays[p.rays_used[a]].normalized);
      const Ray r2 =
          RayThroughNormalized(rays[p.rays_used[b]].pose, rays[p.rays_used[b]].normalized);
      // Feet of the common perpendicular: origin + s * direction with s from the 2x2 system.
      const Eigen::Vector3d w = r1.origin - r2.origin;
      const double c = r1.direction.dot(r2.direction);
      const double s1 = (c * r2.direction.dot(w) - r1.direction.dot(w)) / (1.0 - c * c);
      const double s2 = (r2.direction.dot(w) - c * r1.direction.dot(w)) / (1.0 - c * c);
      const Eigen::Vector3d f1 = r1.origin + s1 * r1.direction;
      const Eigen::Vector3d f2 = r2.origin + s2 * r2.direction;
      worst = std::max(worst, (f1 - f2).norm() / (0.5 * (std::abs(s1) + std::abs(s2))));
    }
  }
  return worst;
}

TEST(Triangulation, SkewGateAndReportedSkewAreOneQuantity) {
  // Issue 10, item 4: the gate tested 2 max_i d_i / r_i at the point and the result reported
  // 2 max_i d_i / mean range, so a refused point could report a value under the gate. Both are
  // now TRACK's skew over the mean range, of the worst pair. Two to four cameras 0.5-8 m away,
  // 0.7-10 SU noise, some rays shifted by a reflection, random weights.
  std::mt19937_64 rng(105);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> range(0.5, 8.0);
  std::uniform_real_distribution<double> noise_su(0.7, 10.0);
  const TriangulationOptions options;  // gate 1.5e-3
  int refused = 0, accepted = 0, refused_under_gate = 0, accepted_over_gate = 0, other = 0;
  double worst_mismatch = 0.0;
  for (int t = 0; t < 20000; ++t) {
    const int n = 2 + t % 3;
    std::vector<CameraPose> cams;
    while (static_cast<int>(cams.size()) < n) {
      const CameraPose c = LookAtCamera(rng, Eigen::Vector3d::Zero(), range(rng), t % 2 == 0);
      bool apart = true;
      for (const CameraPose& o : cams) apart = apart && std::abs(c.M.row(2).dot(o.M.row(2))) < 0.94;
      if (apart) cams.push_back(c);
    }
    const Eigen::Vector3d x = RandomInBox(rng, 0.1);
    const double sigma = noise_su(rng) / kSelspotPrincipalDistanceSu;
    std::vector<RayObservation> rays;
    for (int i = 0; i < n; ++i) {
      rays.push_back(Observe(cams[i], x, i));
      rays.back().normalized += sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
      rays.back().weight = WeightFromIntensity(1 + (t + 7 * i) % 15);
    }
    if (t % 5 == 0) rays[t % n].normalized.y() += 30.0 / kSelspotPrincipalDistanceSu;
    const TriangulatedPoint p = Triangulate(rays, options);
    if (p.status == PointStatus::kSkewTooLarge) {
      ++refused;
      if (p.skew_normalized <= options.max_skew_normalized) ++refused_under_gate;
    } else if (p.usable()) {
      ++accepted;
      if (p.skew_normalized > options.max_skew_normalized) ++accepted_over_gate;
    } else {
      ++other;
      continue;
    }
    const double q = WorstPairSkewOverMeanRange(rays, p);
    worst_mismatch = std::max(worst_mismatch, std::abs(p.skew_normalized - q) / q);
  }
  std::printf(
      "accepted %d, refused %d (%d other); refused reporting a skew under the gate %d, "
      "accepted over it %d; reported vs the worst pair's: %.2e relative\n",
      accepted,
      refused,
      other,
      refused_under_gate,
      accepted_over_gate,
      worst_mismatch);
  EXPECT_GT(refused, 2000);
  EXPECT_GT(accepted, 10000);
  EXPECT_EQ(refused_under_gate, 0);
  EXPECT_EQ(accepted_over_gate, 0);
  EXPECT_LT(worst_mismatch, 1e-6);
}

TEST(Triangulation, WeightsFollowIntensity) {
  EXPECT_DOUBLE_EQ(WeightFromIntensity(15), 1.0);
  EXPECT_DOUBLE_EQ(WeightFromIntensity(0), 0.0);
  EXPECT_DOUBLE_EQ(WeightFromIntensity(-3), 0.0);
  EXPECT_DOUBLE_EQ(WeightFromIntensity(20), 1.0);
  for (int i = 1; i < 15; ++i) EXPECT_LT(WeightFromIntensity(i), WeightFromIntensity(i + 1));
  // A ray with lower weight moves the point less: with weights 1 and ~0 the point sits on
  // the heavy ray.
  const std::vector<CameraPose> cams = StereoPair(2);
  const Eigen::Vector3d x_o(0.05, 0.02, 0.1);
  RayObservation a = Observe(cams[0], x_o), b = Observe(cams[1], x_o);
  b.normalized.y() += 5.0 / kSelspotPrincipalDistanceSu;
  b.weight = WeightFromIntensity(1);
  const LinearResult l = TriangulateLinear({a, b});
  const TwoRayResult two = TriangulateTwoRay(a, b);
  EXPECT_LT((l.x_o - two.x_o1).norm(), 0.05 * two.skew_m);
}

TEST(Triangulation, BadInputIsFlaggedNeverSilent) {
  const std::vector<CameraPose> cams = StereoPair(3);
  const Eigen::Vector3d x_o(0.0, 0.1, 0.0);
  std::vector<RayObservation> good;
  for (int i = 0; i < 3; ++i) good.push_back(Observe(cams[i], x_o, i));

  EXPECT_EQ(Triangulate({}).status, PointStatus::kTooFewRays);
  EXPECT_EQ(Triangulate({good[0]}).status, PointStatus::kTooFewRays);
  EXPECT_FALSE(Triangulate({good[0]}).usable());
  EXPECT_TRUE(std::isnan(Triangulate({good[0]}).x_o.x()));

  auto with = [&](int i, auto change) {
    std::vector<RayObservation> r = good;
    change(r[i]);
    return r;
  };
  // A NaN ray among three is dropped and reported; among two it leaves too few.
  auto nan_ray = [](RayObservation& r) { r.normalized.x() = std::nan(""); };
  const TriangulatedPoint p3 = Triangulate(with(1, nan_ray));
  EXPECT_EQ(p3.status, PointStatus::kOkRayRejected);
  EXPECT_EQ(p3.rays_rejected, std::vector<int>{1});
  EXPECT_EQ(Triangulate({good[0], with(1, nan_ray)[1]}).status, PointStatus::kInvalidInput);
  EXPECT_EQ(Triangulate({good[0], with(1, [](RayObservation& r) { r.weight = 0.0; })[1]}).status,
            PointStatus::kInvalidInput);
  EXPECT_EQ(Triangulate({good[0], with(1, [](RayObservation& r) { r.pose.M *= 2.0; })[1]}).status,
            PointStatus::kInvalidInput);
  EXPECT_EQ(
      Triangulate({good[0], with(1, [](RayObservation& r) { r.pose.x_oc.z() = INFINITY; })[1]})
          .status,
      PointStatus::kInvalidInput);
  // Parallel rays: two cameras side by side looking at a point at infinity.
  RayObservation p = good[0], q = good[0];
  q.pose.x_oc += Eigen::Vector3d(0.0, 0.1, 0.0);
  EXPECT_EQ(Triangulate({p, q}).status, PointStatus::kDegenerate);
  EXPECT_FALSE(TriangulateTwoRay(p, q).determined);
  // Same camera twice: no baseline, also degenerate (identical rays).
  EXPECT_EQ(Triangulate({good[0], good[0]}).status, PointStatus::kDegenerate);
  // Rays that meet behind the cameras.
  RayObservation back_a = good[0], back_b = good[1];
  back_a.pose.M = -back_a.pose.M;  // det flips sign, still orthogonal: looks the other way
  back_b.pose.M = -back_b.pose.M;
  back_a.normalized = ProjectNormalized(back_a.pose, x_o);
  back_b.normalized = ProjectNormalized(back_b.pose, x_o);
  EXPECT_EQ(Triangulate({back_a, back_b}).status, PointStatus::kBehindCamera);
}

}  // namespace
}  // namespace lvt::photogrammetry
