#include "photogrammetry/direct_pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>

#include "appendix_b.h"
#include "geometry/rotation.h"
#include "photogrammetry/rigid_body.h"
#include "photogrammetry/triangulation.h"
#include "scene.h"

namespace lvt::photogrammetry {
namespace {

using geometry::RigidTransform;
using testing::kSelspotPrincipalDistanceSu;
using Vector6 = Eigen::Matrix<double, 6, 1>;

constexpr double kDeg = std::numbers::pi / 180.0;

// --- Appendix B -------------------------------------------------------------------------

struct CaseStats {
  int frames = 0;
  int schut_ok = 0;
  int d6_ok = 0;
  int no_shared = 0;
  int no_shared_not_determined = 0;
  int shared_d6_ok = 0;
  int shared_frames = 0;
  int fewer_than_3_shared = 0;
  int schut_ok_with_fewer_than_3 = 0;
  double d6_rot_sq = 0.0;
  double schut_rot_sq = 0.0;
  int both = 0;
  double d6_max_rot = 0.0;
};

// `through_mirrors`: each camera replaced by a virtual camera seeing the same rays through a
// mirror (one image axis flipped, det M = -1, eq. 5.21).
CaseStats RunCase(const std::set<int>& removed_markers,
                  std::uint64_t seed,
                  bool through_mirrors = false) {
  std::vector<CameraPose> cams = testing::AppendixBCameras();
  if (through_mirrors)
    for (CameraPose& c : cams) c.M.row(1) = -c.M.row(1);
  std::vector<Eigen::Vector3d> body(testing::TableB1().begin(), testing::TableB1().end());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.7 / kSelspotPrincipalDistanceSu);  // B.2 data
  CaseStats s;
  std::optional<RigidTransform> previous;
  const int frames = 400;  // 2 s at 200 Hz
  for (int f = 0; f < frames; ++f) {
    const double t = f / 200.0;
    const double angle = 45.0 * kDeg * std::sin(2.0 * std::numbers::pi * t / 1.2);
    RigidTransform truth{geometry::RotationY(angle) * geometry::RotationX(0.03 * std::sin(3 * t)),
                         Eigen::Vector3d(0.02 * std::sin(t), 0.01 * t, 0.0)};
    std::vector<PoseObservation> obs;
    std::vector<std::vector<RayObservation>> rays(body.size());
    for (int m = 0; m < static_cast<int>(body.size()); ++m) {
      if (removed_markers.count(m + 1)) continue;
      const Eigen::Vector3d p = truth.Apply(body[m]);
      for (int c = 0; c < 2; ++c) {
        if (!testing::Visible(cams[c], truth.rotation, p, m)) continue;
        const Eigen::Vector2d n =
            ProjectNormalized(cams[c], p) + Eigen::Vector2d(noise(rng), noise(rng));
        obs.push_back({c, m, n, 1.0});
        rays[m].push_back({cams[c], n, 1.0, c});
      }
    }
    // Schut: triangulate the markers both cameras see, then the rigid body.
    std::vector<Eigen::Vector3d> a, p;
    for (int m = 0; m < static_cast<int>(body.size()); ++m) {
      if (rays[m].size() < 2) continue;
      const TriangulatedPoint tp = Triangulate(rays[m]);
      if (!tp.usable()) continue;
      a.push_back(body[m]);
      p.push_back(tp.x_o);
    }
    const RigidBodyResult schut = SolveSchut(a, p);
    const DirectPoseResult d6 = SolveDirectPose(cams, body, obs, previous);
    ++s.frames;
    const int shared = static_cast<int>(a.size());
    if (shared < 3) {
      ++s.fewer_than_3_shared;
      if (schut.usable()) ++s.schut_ok_with_fewer_than_3;
    }
    if (schut.usable()) ++s.schut_ok;
    if (d6.usable()) {
      ++s.d6_ok;
      previous = d6.global_from_body;
    }
    if (d6.n_shared_markers == 0) {
      ++s.no_shared;
      if (d6.status == DirectPoseStatus::kNotDetermined) ++s.no_shared_not_determined;
    } else {
      ++s.shared_frames;
      if (d6.usable()) ++s.shared_d6_ok;
    }
    if (d6.usable() && schut.usable()) {
      const double e6 =
          geometry::RotationAngleBetween(d6.global_from_body.rotation, truth.rotation);
      const double es =
          geometry::RotationAngleBetween(schut.global_from_body.rotation, truth.rotation);
      s.d6_rot_sq += e6 * e6;
      s.schut_rot_sq += es * es;
      ++s.both;
    }
    if (d6.usable()) {
      s.d6_max_rot =
          std::max(s.d6_max_rot,
                   geometry::RotationAngleBetween(d6.global_from_body.rotation, truth.rotation));
    }
  }
  std::printf(
      "frames %d  schut ok %d  d6dof ok %d  frames with <3 shared %d  no shared %d (not "
      "determined %d)  shared %d (d6 ok %d)  rms rot d6 %.3f deg schut %.3f deg (%d frames)  max "
      "d6 %.3f deg\n",
      s.frames,
      s.schut_ok,
      s.d6_ok,
      s.fewer_than_3_shared,
      s.no_shared,
      s.no_shared_not_determined,
      s.shared_frames,
      s.shared_d6_ok,
      std::sqrt(s.d6_rot_sq / std::max(1, s.both)) / kDeg,
      std::sqrt(s.schut_rot_sq / std::max(1, s.both)) / kDeg,
      s.both,
      s.d6_max_rot / kDeg);
  return s;
}

TEST(AppendixB, Case1AllTwelveMarkers) {
  const CaseStats s = RunCase({}, 1);
  EXPECT_EQ(s.fewer_than_3_shared, 0);  // "always at least four markers" seen by both
  EXPECT_EQ(s.schut_ok, s.frames);
  EXPECT_EQ(s.d6_ok, s.frames);
  // D6DOF uses every image coordinate, so it is at least as good as Schut (thesis B.3).
  EXPECT_LE(s.d6_rot_sq, s.schut_rot_sq);
  EXPECT_LT(s.d6_max_rot, 1.0 * kDeg);
}

TEST(AppendixB, Case1ThroughMirrors) {
  const CaseStats s = RunCase({}, 1, true);
  EXPECT_EQ(s.schut_ok, s.frames);
  EXPECT_EQ(s.d6_ok, s.frames);
  EXPECT_LE(s.d6_rot_sq, s.schut_rot_sq);
  EXPECT_LT(s.d6_max_rot, 1.0 * kDeg);
}

TEST(AppendixB, Case2CentreFacetRemoved) {
  const CaseStats s = RunCase({5, 6, 7, 8}, 2);
  EXPECT_GT(s.no_shared, 20);                  // periods near zero rotation
  EXPECT_EQ(s.schut_ok_with_fewer_than_3, 0);  // Schut fails there
  EXPECT_LT(s.schut_ok, s.frames);
  EXPECT_EQ(s.no_shared_not_determined, s.no_shared);  // "not determined", never a number
  EXPECT_EQ(s.shared_d6_ok, s.shared_frames);          // fine while one marker is shared
  EXPECT_LT(s.d6_max_rot, 1.0 * kDeg);
}

TEST(AppendixB, Case3MarkersSixToEightRemoved) {
  const CaseStats s = RunCase({6, 7, 8}, 3);
  EXPECT_EQ(s.no_shared, 0);  // marker 5 or an outer facet is always shared
  EXPECT_GT(s.fewer_than_3_shared, 0);
  EXPECT_EQ(s.schut_ok_with_fewer_than_3, 0);
  EXPECT_EQ(s.d6_ok, s.frames);  // solves even where Schut cannot
  EXPECT_LT(s.d6_max_rot, 1.0 * kDeg);
}

// --- Property tests ---------------------------------------------------------------------

// Noise-free data: the determination test is run for a tiny stated noise, so only a truly
// singular geometry is "not determined".
DirectPoseOptions NoiseFree() {
  DirectPoseOptions o;
  o.image_noise_normalized = 1e-7;
  return o;
}

RigidTransform RandomPose(std::mt19937_64& rng, double max_angle_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const double angle = std::uniform_real_distribution<double>(0.0, max_angle_rad)(rng);
  return {geometry::RotationFromVector(angle * axis), testing::RandomInBox(rng, 0.3)};
}

std::vector<Eigen::Vector3d> RandomBody(std::mt19937_64& rng, int n, bool planar) {
  std::vector<Eigen::Vector3d> body;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d a = testing::RandomInBox(rng, 0.15);
    if (planar) a.z() = 0.0;
    body.push_back(a);
  }
  return body;
}

// `mirrored` cameras are virtual cameras seen through a mirror (det M = -1, eq. 5.21), as every
// camera of an LVT unit is.
std::vector<CameraPose> Cameras(std::mt19937_64& rng, int n, bool mirrored = false) {
  std::vector<CameraPose> cams;
  for (int i = 0; i < n; ++i)
    cams.push_back(testing::LookAtCamera(rng, Eigen::Vector3d::Zero(), 3.0, mirrored));
  return cams;
}

std::vector<PoseObservation> ObserveAll(const std::vector<CameraPose>& cams,
                                        const std::vector<Eigen::Vector3d>& body,
                                        const RigidTransform& pose,
                                        double noise_sigma,
                                        std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, noise_sigma);
  std::vector<PoseObservation> obs;
  for (int c = 0; c < static_cast<int>(cams.size()); ++c) {
    for (int m = 0; m < static_cast<int>(body.size()); ++m) {
      const Eigen::Vector2d n = ProjectNormalized(cams[c], pose.Apply(body[m]));
      obs.push_back({c, m, n + Eigen::Vector2d(noise(rng), noise(rng)), 1.0});
    }
  }
  return obs;
}

TEST(DirectPose, RecoversRandomPosesExactlyFromTheLinearStart) {
  std::mt19937_64 rng(1990);
  for (int t = 0; t < 1000; ++t) {
    // Every other case through mirrors (det M = -1), as an LVT unit's virtual cameras are.
    const std::vector<CameraPose> cams = Cameras(rng, 2 + t % 3, t % 2 == 1);
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 4 + t % 6, false);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    const DirectPoseResult r = SolveDirectPose(
        cams, body, ObserveAll(cams, body, truth, 0.0, rng), std::nullopt, NoiseFree());
    ASSERT_EQ(r.status, DirectPoseStatus::kOk) << t;
    ASSERT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 1e-8)
        << t;
    ASSERT_LT((r.global_from_body.translation - truth.translation).norm(), 1e-8) << t;
  }
}

TEST(DirectPose, OneCameraColdStartFindsTheGlobalMinimum) {
  // One camera, six markers, no previous frame: the 12-unknown linear step is exactly
  // determined and noise-sensitive, so the cube-group search must rescue it.
  std::mt19937_64 rng(1996);
  const double sigma = 0.7 / kSelspotPrincipalDistanceSu;
  int ok = 0;
  const int trials = 150;
  std::map<int, int> by_status;
  for (int t = 0; t < trials; ++t) {
    const std::vector<CameraPose> cams = {
        testing::LookAtCamera(rng, Eigen::Vector3d::Zero(), 1.5, t % 2 == 1)};
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 6, false);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    DirectPoseOptions options;
    options.image_noise_normalized = sigma;
    options.max_rotation_std_rad = 0.05;
    options.max_translation_std_m = 0.05;
    const DirectPoseResult r = SolveDirectPose(
        cams, body, ObserveAll(cams, body, truth, sigma, rng), std::nullopt, options);
    ++by_status[static_cast<int>(r.status)];
    if (!r.usable()) continue;  // flagged is acceptable; a wrong usable pose is not
    ++ok;
    ASSERT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 0.1)
        << t;
  }
  for (const auto& [status, count] : by_status) {
    std::printf(
        "%s: %d\n", std::string(ToString(static_cast<DirectPoseStatus>(status))).c_str(), count);
  }
  EXPECT_GE(ok, trials * 95 / 100);
}

TEST(DirectPose, CorruptedObservationGivesResidualTooLarge) {
  std::mt19937_64 rng(1997);
  const double sigma = 0.7 / kSelspotPrincipalDistanceSu;
  // Each case runs the full search (every start, then the cube group): keep the count modest
  // so sanitizer builds stay inside the time limit.
  for (int t = 0; t < 60; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2);
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 5, false);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    std::vector<PoseObservation> obs = ObserveAll(cams, body, truth, sigma, rng);
    obs[t % obs.size()].normalized.y() += 80.0 / kSelspotPrincipalDistanceSu;  // a reflection
    DirectPoseOptions options;
    options.image_noise_normalized = sigma;
    options.max_rotation_std_rad = 0.05;
    options.max_translation_std_m = 0.05;
    const DirectPoseResult r = SolveDirectPose(cams, body, obs, truth, options);
    ASSERT_EQ(r.status, DirectPoseStatus::kResidualTooLarge) << t;
    ASSERT_FALSE(r.usable());
  }
}

TEST(DirectPose, ThreeStepAloneIsExactWithoutNoise) {
  std::mt19937_64 rng(1991);
  for (int t = 0; t < 500; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2, t % 2 == 1);
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 6, false);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    const auto three = DirectPoseThreeStep(cams, body, ObserveAll(cams, body, truth, 0.0, rng));
    ASSERT_TRUE(three.has_value());
    ASSERT_LT(geometry::RotationAngleBetween(three->rotation, truth.rotation), 1e-8);
    ASSERT_LT((three->translation - truth.translation).norm(), 1e-8);
  }
}

TEST(DirectPose, CoplanarMarkersSolveFromAWarmStart) {
  // The linear step fails for coplanar markers (appendix B.1); the image-residual solve from
  // the previous frame's pose does not.
  std::mt19937_64 rng(1992);
  for (int t = 0; t < 500; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2);
    // A 20 cm square of markers, jittered in its plane (a random planar set may be nearly
    // colinear and then honestly not determined).
    std::vector<Eigen::Vector3d> body = {
        {0.1, 0.1, 0}, {-0.1, 0.1, 0}, {-0.1, -0.1, 0}, {0.1, -0.1, 0}};
    for (auto& a : body)
      a += Eigen::Vector3d(testing::RandomInBox(rng, 0.02).head<2>().x(),
                           testing::RandomInBox(rng, 0.02).head<2>().y(),
                           0.0);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    const std::vector<PoseObservation> obs = ObserveAll(cams, body, truth, 0.0, rng);
    ASSERT_FALSE(DirectPoseThreeStep(cams, body, obs).has_value());
    const RigidTransform previous{
        geometry::RotationFromVector(testing::RandomInBox(rng, 0.05)) * truth.rotation,
        truth.translation + testing::RandomInBox(rng, 0.02)};
    const DirectPoseResult r = SolveDirectPose(cams, body, obs, previous, NoiseFree());
    ASSERT_EQ(r.status, DirectPoseStatus::kOk) << t;
    ASSERT_FALSE(r.linear_start_used);
    ASSERT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 1e-8);
  }
}

TEST(DirectPose, ErrorsAreChiSquareOnThePredictedCovariance) {
  // The pose error (w, t), R = Exp([w]x) R_true, r = r_true + t, against the reported
  // covariance: to first order e^T C^-1 e is chi-square with 6 degrees of freedom, and each
  // of the six components over its predicted standard deviation is a unit normal. Half the
  // cases through mirrors (det M = -1).
  std::mt19937_64 rng(1993);
  const double sigma = 1.0 / kSelspotPrincipalDistanceSu;
  double chi2_sum = 0.0, residual_sq = 0.0, worst_rot_ratio = 0.0;
  Vector6 z_sq = Vector6::Zero();
  int chi2_over_p999 = 0;
  const int trials = 1000;
  for (int t = 0; t < trials; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2, t % 2 == 1);
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 8, false);
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    DirectPoseOptions options;
    options.image_noise_normalized = sigma;
    const DirectPoseResult r = SolveDirectPose(
        cams, body, ObserveAll(cams, body, truth, sigma, rng), std::nullopt, options);
    ASSERT_TRUE(r.usable()) << t;
    ASSERT_TRUE(r.covariance.allFinite()) << t;
    Vector6 e;
    e.head<3>() =
        geometry::VectorFromRotation(r.global_from_body.rotation * truth.rotation.transpose());
    e.tail<3>() = r.global_from_body.translation - truth.translation;
    const double chi2 = e.dot(r.covariance.ldlt().solve(e));
    chi2_sum += chi2;
    if (chi2 > 22.46) ++chi2_over_p999;  // chi-square(6) quantile 0.999
    z_sq += e.cwiseAbs2().cwiseQuotient(r.covariance.diagonal());
    residual_sq += r.rms_residual_normalized * r.rms_residual_normalized;
    // The reported worst-axis std is the square root of the largest eigenvalue of the block.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> rot(r.covariance.topLeftCorner<3, 3>());
    worst_rot_ratio = std::max(
        worst_rot_ratio, std::abs(std::sqrt(rot.eigenvalues()(2)) / r.rotation_std_rad - 1.0));
  }
  const double mean_chi2 = chi2_sum / trials;
  const Vector6 z_var = z_sq / trials;
  std::printf(
      "mean chi-square %.3f (6), above the 0.999 quantile %d of %d; per-component "
      "variance of e / std: %.2f %.2f %.2f %.2f %.2f %.2f; rms residual / sigma %.3f\n",
      mean_chi2,
      chi2_over_p999,
      trials,
      z_var(0),
      z_var(1),
      z_var(2),
      z_var(3),
      z_var(4),
      z_var(5),
      std::sqrt(residual_sq / trials) / sigma);
  // The mean of 1000 chi-square(6) draws has a standard deviation of sqrt(12 / 1000) = 0.11.
  EXPECT_NEAR(mean_chi2, 6.0, 0.45);
  EXPECT_LE(chi2_over_p999, 6);  // 1 expected; P(> 6) ~ 6e-4 for a true covariance
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(z_var(k), 1.0, 0.2) << k;  // sd of each: 0.045
  EXPECT_LT(worst_rot_ratio, 1e-9);
  // 2 cameras x 8 markers x 2 coordinates = 32 residuals, 6 parameters: rms^2 = sigma^2 26/32.
  EXPECT_NEAR(std::sqrt(residual_sq / trials) / sigma, std::sqrt(26.0 / 32.0), 0.02);
}

TEST(DirectPose, NearlyColinearMarkersAreRefusedWithTheReason) {
  // Issue 10, item 8: the rotation about the markers' line does not change any image, so no
  // camera can fix it. Refused before any solve, named, for any stated noise.
  std::mt19937_64 rng(1998);
  for (int t = 0; t < 40; ++t) {
    const std::vector<CameraPose> cams = Cameras(rng, 2, t % 2 == 1);
    const double width = t % 4 == 0 ? 1e-6 : 1e-3 * (t % 4);  // 1e-6 .. 3e-3 of 0.3 m
    const std::vector<Eigen::Vector3d> body = {
        {0.0, 0.0, 0.0}, {0.1, 0.0, 0.0}, {0.2, 0.3 * width, 0.0}, {0.3, 0.0, 0.3 * width}};
    const RigidTransform truth = RandomPose(rng, std::numbers::pi);
    const DirectPoseResult r =
        SolveDirectPose(cams, body, ObserveAll(cams, body, truth, 0.0, rng), truth, NoiseFree());
    ASSERT_EQ(r.status, DirectPoseStatus::kIllConditioned) << t;
    ASSERT_EQ(ToString(r.status), "markers nearly colinear");
    ASSERT_LT(r.marker_conditioning, DirectPoseOptions{}.min_marker_conditioning);
  }
  // Two markers are colinear whatever the cameras see.
  const std::vector<CameraPose> cams = Cameras(rng, 3);
  const std::vector<Eigen::Vector3d> pair = {{0.0, 0.0, 0.0}, {0.1, 0.05, 0.0}};
  const RigidTransform pose = RandomPose(rng, 1.0);
  EXPECT_EQ(
      SolveDirectPose(cams, pair, ObserveAll(cams, pair, pose, 0.0, rng), pose, NoiseFree()).status,
      DirectPoseStatus::kIllConditioned);
  // The same body 10 % wide is solved exactly.
  const std::vector<Eigen::Vector3d> wide = {
      {0.0, 0.0, 0.0}, {0.1, 0.0, 0.0}, {0.2, 0.03, 0.0}, {0.3, 0.0, 0.03}};
  const DirectPoseResult ok = SolveDirectPose(
      cams, wide, ObserveAll(cams, wide, pose, 0.0, rng), std::nullopt, NoiseFree());
  EXPECT_EQ(ok.status, DirectPoseStatus::kOk);
  EXPECT_LT(geometry::RotationAngleBetween(ok.global_from_body.rotation, pose.rotation), 1e-8);
}

TEST(DirectPose, OneCameraSixPairsAndNotDetermined) {
  std::mt19937_64 rng(1994);
  // One camera close to a large body with six non-coplanar markers: a resection, determined.
  const CameraPose cam = testing::LookAtCamera(rng, Eigen::Vector3d::Zero(), 1.0);
  const std::vector<Eigen::Vector3d> body = {{0.2, 0, 0},
                                             {0, 0.2, 0},
                                             {0, 0, 0.2},
                                             {-0.2, 0.1, 0.05},
                                             {0.1, -0.2, 0.1},
                                             {0.05, 0.1, -0.2}};
  const RigidTransform truth = RandomPose(rng, 0.5);
  const DirectPoseResult r = SolveDirectPose(
      {cam}, body, ObserveAll({cam}, body, truth, 0.0, rng), std::nullopt, NoiseFree());
  EXPECT_EQ(r.status, DirectPoseStatus::kOk);
  EXPECT_EQ(r.n_shared_markers, 0);
  // Three markers on one camera: six equations, a finite set of poses; with a warm start it
  // converges but it is poorly conditioned - the result must say so, or be right.
  const std::vector<Eigen::Vector3d> small = {{0.01, 0, 0}, {0, 0.01, 0}, {0, 0, 0.01}};
  const CameraPose far = testing::LookAtCamera(rng, Eigen::Vector3d::Zero(), 5.0);
  DirectPoseOptions options;
  options.min_observations = 3;
  const DirectPoseResult s =
      SolveDirectPose({far}, small, ObserveAll({far}, small, truth, 1e-4, rng), truth, options);
  EXPECT_EQ(s.status, DirectPoseStatus::kNotDetermined);
}

TEST(DirectPose, BadInputIsFlagged) {
  std::mt19937_64 rng(1995);
  const std::vector<CameraPose> cams = Cameras(rng, 2);
  const std::vector<Eigen::Vector3d> body = RandomBody(rng, 5, false);
  const RigidTransform truth = RandomPose(rng, 1.0);
  const std::vector<PoseObservation> obs = ObserveAll(cams, body, truth, 0.0, rng);

  EXPECT_EQ(SolveDirectPose(cams, body, {}).status, DirectPoseStatus::kInvalidInput);
  EXPECT_EQ(SolveDirectPose(cams, body, {obs[0], obs[1]}).status,
            DirectPoseStatus::kTooFewObservations);
  std::vector<PoseObservation> bad = obs;
  bad[0].normalized.x() = std::nan("");
  bad[1].camera = 7;
  bad[2].marker = -1;
  bad[3].weight = 0.0;
  const DirectPoseResult r = SolveDirectPose(cams, body, bad, std::nullopt, NoiseFree());
  EXPECT_EQ(r.n_rejected, 4);
  EXPECT_TRUE(r.usable());  // the remaining six are enough, and the rejection is reported
  EXPECT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 1e-8);
  std::vector<CameraPose> broken = cams;
  broken[1].M(0, 0) = std::nan("");
  EXPECT_EQ(SolveDirectPose(broken, body, obs).status, DirectPoseStatus::kInvalidInput);
  std::vector<Eigen::Vector3d> nan_body = body;
  nan_body[0].x() = INFINITY;
  EXPECT_EQ(SolveDirectPose(cams, nan_body, obs).status, DirectPoseStatus::kInvalidInput);
  RigidTransform nan_start = truth;
  nan_start.translation.x() = std::nan("");
  EXPECT_EQ(SolveDirectPose(cams, body, obs, nan_start).status, DirectPoseStatus::kInvalidInput);
}

}  // namespace
}  // namespace lvt::photogrammetry
