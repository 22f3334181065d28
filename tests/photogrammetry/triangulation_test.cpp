#include "photogrammetry/triangulation.h"

#include <gtest/gtest.h>

#include <cmath>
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
  // fraction of the skew of order u'^2 (shown here as a bound, SELSPOT's field |u'| < 0.27).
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
  EXPECT_LT(worst_thesis_ratio, 0.5);
  EXPECT_GT(worst_thesis_ratio, 0.0);  // they really differ: the whitening is not a no-op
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
      const TriangulatedPoint p = Triangulate(rays);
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
