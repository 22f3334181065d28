#include "photogrammetry/rigid_body.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <string>

#include "geometry/rotation.h"
#include "scene.h"

namespace lvt::photogrammetry {
namespace {

using geometry::RigidTransform;
using Solver = std::function<RigidBodyResult(const std::vector<Eigen::Vector3d>&,
                                             const std::vector<Eigen::Vector3d>&)>;

struct Named {
  const char* name;
  Solver solve;
};
const std::vector<Named>& Solvers() {
  static const std::vector<Named> s = {
      {"schut", [](const auto& a, const auto& p) { return SolveSchut(a, p); }},
      {"veldpaus", [](const auto& a, const auto& p) { return SolveVeldpaus(a, p); }},
      {"kabsch", [](const auto& a, const auto& p) { return SolveKabsch(a, p); }}};
  return s;
}

RigidTransform RandomPose(std::mt19937_64& rng, int trial) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  // Every fifth pose within a degree of 180, where fixing Schut's d is singular.
  const double angle =
      trial % 5 == 0 ? std::numbers::pi - 0.017 * std::uniform_real_distribution<double>()(rng)
                     : std::uniform_real_distribution<double>(0.0, std::numbers::pi)(rng);
  return {geometry::RotationFromVector(angle * axis), Eigen::Vector3d(n(rng), n(rng), n(rng))};
}

std::vector<Eigen::Vector3d> RandomBody(std::mt19937_64& rng, int n, bool planar) {
  std::vector<Eigen::Vector3d> body;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d a = testing::RandomInBox(rng, 0.1);
    if (planar) a.z() = 0.0;
    body.push_back(a);
  }
  return body;
}

TEST(RigidBody, RecoversRandomPosesExactlyWithoutNoise) {
  std::mt19937_64 rng(2039);
  for (int t = 0; t < 3000; ++t) {
    const int n = 3 + t % 10;
    const bool planar = t % 4 == 1;
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, n, planar);
    const RigidTransform truth = RandomPose(rng, t);
    std::vector<Eigen::Vector3d> global;
    for (const auto& a : body) global.push_back(truth.Apply(a));
    for (const Named& s : Solvers()) {
      const RigidBodyResult r = s.solve(body, global);
      ASSERT_TRUE(r.usable()) << s.name << " trial " << t;
      ASSERT_TRUE(geometry::IsRotation(r.global_from_body.rotation, 1e-12)) << s.name;
      ASSERT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 1e-8)
          << s.name << " trial " << t;
      ASSERT_LT((r.global_from_body.translation - truth.translation).norm(), 1e-8) << s.name;
      ASSERT_LT(r.rms_residual_m, 1e-9) << s.name;
      ASSERT_EQ(r.n_points, n);
    }
  }
}

TEST(RigidBody, SchutAvoidsItsSingularityNear180Degrees) {
  std::mt19937_64 rng(180);
  for (int t = 0; t < 500; ++t) {
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 5, false);
    const RigidTransform truth = RandomPose(rng, 0);  // near 180 degrees
    std::vector<Eigen::Vector3d> global;
    for (const auto& a : body) global.push_back(truth.Apply(a));
    const RigidBodyResult r = SolveSchut(body, global);
    ASSERT_TRUE(r.usable());
    ASSERT_NE(r.schut_fixed_parameter, 3);  // d was not the fixed parameter
    ASSERT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation), 1e-8);
  }
  // Exactly 180 degrees about z.
  const std::vector<Eigen::Vector3d> body = {{0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}, {0.1, 0.1, 0}};
  const RigidTransform half_turn{geometry::RotationZ(std::numbers::pi), Eigen::Vector3d(1, 2, 3)};
  std::vector<Eigen::Vector3d> global;
  for (const auto& a : body) global.push_back(half_turn.Apply(a));
  const RigidBodyResult r = SolveSchut(body, global);
  ASSERT_TRUE(r.usable());
  EXPECT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, half_turn.rotation), 1e-9);
}

TEST(RigidBody, NoiseGivesTheExpectedErrorLevel) {
  // sigma = 0.5 mm per coordinate on 8 markers spread ~0.1 m. To first order the rotation error
  // w (R = R_true Exp([w]x)) has covariance sigma^2 (tr(S) I - S)^-1 (rigid_body.h) and the
  // centroid sigma^2 / n I, so w^T C^-1 w and n |dc|^2 / sigma^2 are chi-square with 3 degrees
  // of freedom; the sum of squared residuals over sigma^2 is chi-square with 3n - 6.
  std::mt19937_64 rng(41);
  const double sigma = 5e-4;
  std::normal_distribution<double> noise(0.0, sigma);
  for (const Named& s : Solvers()) {
    double rot_chi2 = 0.0, centroid_chi2 = 0.0, residual_chi2 = 0.0, rot_sq = 0.0;
    const int trials = 2000;
    const int n = 8;
    for (int t = 0; t < trials; ++t) {
      const std::vector<Eigen::Vector3d> body = RandomBody(rng, n, false);
      const RigidTransform truth = RandomPose(rng, t + 1);
      std::vector<Eigen::Vector3d> global;
      for (const auto& a : body)
        global.push_back(truth.Apply(a) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      const RigidBodyResult r = s.solve(body, global);
      ASSERT_TRUE(r.usable());
      const Eigen::Vector3d w =
          geometry::VectorFromRotation(truth.rotation.transpose() * r.global_from_body.rotation);
      rot_chi2 += w.dot(r.markers.rotation_covariance_per_m2.inverse() * w) / (sigma * sigma);
      rot_sq += w.squaredNorm();
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& a : body) centroid += a / n;
      centroid_chi2 += n *
                       (r.global_from_body.Apply(centroid) - truth.Apply(centroid)).squaredNorm() /
                       (sigma * sigma);
      residual_chi2 += n * r.rms_residual_m * r.rms_residual_m / (sigma * sigma);
    }
    std::printf(
        "%s: rms rotation error %.5f rad; mean chi-square rotation %.3f (3), centroid "
        "%.3f (3), residuals %.2f (%d)\n",
        s.name,
        std::sqrt(rot_sq / trials),
        rot_chi2 / trials,
        centroid_chi2 / trials,
        residual_chi2 / trials,
        3 * n - 6);
    // Means of 2000 chi-square(3) draws: standard deviation sqrt(6 / 2000) = 0.055; of
    // chi-square(18): sqrt(36 / 2000) = 0.13. Windows of about 4 of those.
    EXPECT_NEAR(centroid_chi2 / trials, 3.0, 0.25) << s.name;
    if (std::string(s.name) == "schut") {
      // Schut's linear equations (2.41) are not the least squares of the point residuals:
      // measured 4.13, a rotation variance 1.38 times the optimum, and residuals 19.1.
      EXPECT_NEAR(rot_chi2 / trials, 4.13, 0.3) << s.name;
      EXPECT_NEAR(residual_chi2 / trials, 19.1, 0.55) << s.name;
    } else {
      EXPECT_NEAR(rot_chi2 / trials, 3.0, 0.25) << s.name;
      EXPECT_NEAR(residual_chi2 / trials, 3.0 * n - 6.0, 0.55) << s.name;
    }
  }
}

TEST(RigidBody, NearlyColinearMarkersAreRefusedWithTheReason) {
  // Issue 10, item 8: markers along a 0.3 m line, two of them off it by `width` times its
  // length. Conditioning is 3/sqrt(5) x width here; below 1e-2 the rotation about the line is
  // not determined at any realistic marker precision, and every solver must say so.
  const RigidTransform pose{geometry::RotationFromVector(Eigen::Vector3d(0.3, 0.2, -0.5)),
                            Eigen::Vector3d(1.0, 2.0, 3.0)};
  for (const Named& s : Solvers()) {
    double conditioning_at_1e6 = 0.0;
    for (double width : {1e-6, 1e-5, 1e-4, 1e-3, 5e-3, 1e-2, 0.1}) {
      const std::vector<Eigen::Vector3d> body = {
          {0.0, 0.0, 0.0}, {0.1, 0.0, 0.0}, {0.2, 0.3 * width, 0.0}, {0.3, 0.0, 0.3 * width}};
      std::vector<Eigen::Vector3d> global;
      for (const auto& a : body) global.push_back(pose.Apply(a));
      const RigidBodyResult r = s.solve(body, global);
      EXPECT_NEAR(r.markers.conditioning, AnalyseMarkers(body).conditioning, 1e-12);
      if (width == 1e-6) conditioning_at_1e6 = r.markers.conditioning;
      if (width <= 5e-3) {
        EXPECT_EQ(r.status, RigidBodyStatus::kIllConditioned) << s.name << " width " << width;
        EXPECT_FALSE(r.usable());
        EXPECT_LT(r.markers.conditioning, RigidBodyOptions{}.min_conditioning);
        EXPECT_EQ(ToString(r.status), "markers nearly colinear");
      } else {
        EXPECT_TRUE(r.usable()) << s.name << " width " << width;
        EXPECT_LT(geometry::RotationAngleBetween(r.global_from_body.rotation, pose.rotation), 1e-9);
      }
      // A caller may accept a thinner body; the result then says how thin.
      RigidBodyOptions lenient;
      lenient.min_conditioning = 1e-5;
      EXPECT_EQ(SolveKabsch(body, global, lenient).usable(), width >= 1e-5) << width;
    }
    // Conditioning is proportional to the width.
    EXPECT_NEAR(conditioning_at_1e6 / 1e-6, 3.0 / std::sqrt(5.0), 1e-6) << s.name;
  }
  // Three points 0.16 m long, the middle one 1 mm off their line: conditioning 7e-3.
  const std::vector<Eigen::Vector3d> three = {
      {0.0, 0.0, 0.0}, {0.08, 0.001, 0.0}, {0.16, 0.0, 0.0}};
  EXPECT_EQ(SolveKabsch(three, three).status, RigidBodyStatus::kIllConditioned);
}

TEST(RigidBody, ConditioningOfKnownShapes) {
  // Regular solid: 1; regular polygon: 1/sqrt(2); colinear: 0 (see MarkerConditioning).
  const double s = 0.1;
  EXPECT_NEAR(
      AnalyseMarkers({{s, s, s}, {s, -s, -s}, {-s, s, -s}, {-s, -s, s}}).conditioning, 1.0, 1e-12);
  EXPECT_NEAR(AnalyseMarkers({{s, 0, 0}, {0, s, 0}, {-s, 0, 0}, {0, -s, 0}}).conditioning,
              std::sqrt(0.5),
              1e-12);
  EXPECT_EQ(AnalyseMarkers({{0, 0, 0}, {s, 0, 0}, {2 * s, 0, 0}}).conditioning, 0.0);
  // Covariance of the square about its normal (z): sum of squared radii = 4 s^2.
  const MarkerConditioning square = AnalyseMarkers({{s, 0, 0}, {0, s, 0}, {-s, 0, 0}, {0, -s, 0}});
  EXPECT_NEAR(square.rotation_covariance_per_m2(2, 2), 1.0 / (4 * s * s), 1e-9);
  EXPECT_NEAR(square.rotation_covariance_per_m2(0, 0), 1.0 / (2 * s * s), 1e-9);
}

TEST(RigidBody, SolversAgreeUnderNoise) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 2e-4);
  int thin = 0;
  for (int t = 0; t < 1000; ++t) {
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 4 + t % 9, t % 3 == 0);
    const RigidTransform truth = RandomPose(rng, t + 1);
    std::vector<Eigen::Vector3d> global;
    for (const auto& a : body)
      global.push_back(truth.Apply(a) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    const RigidBodyResult k = SolveKabsch(body, global);
    const RigidBodyResult v = SolveVeldpaus(body, global);
    if (AnalyseMarkers(body).conditioning < RigidBodyOptions{}.min_conditioning) {
      // A random planar set can be nearly colinear (one case here, conditioning 3.4e-3).
      ASSERT_EQ(k.status, RigidBodyStatus::kIllConditioned) << t;
      ASSERT_EQ(v.status, RigidBodyStatus::kIllConditioned) << t;
      ++thin;
      continue;
    }
    ASSERT_TRUE(k.usable() && v.usable()) << t;
    // Veldpaus and Kabsch solve the same least-squares problem.
    ASSERT_LT(
        geometry::RotationAngleBetween(k.global_from_body.rotation, v.global_from_body.rotation),
        1e-9)
        << t;
    ASSERT_LE(k.rms_residual_m, SolveSchut(body, global).rms_residual_m + 1e-12);
  }
  EXPECT_LE(thin, 3);
}

TEST(RigidBody, BadInputIsFlagged) {
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  for (const Named& s : Solvers()) {
    EXPECT_EQ(s.solve({}, {}).status, RigidBodyStatus::kTooFewPoints) << s.name;
    EXPECT_EQ(s.solve({body[0], body[1]}, {body[0], body[1]}).status,
              RigidBodyStatus::kTooFewPoints);
    EXPECT_EQ(s.solve(body, {body[0], body[1], body[2]}).status, RigidBodyStatus::kInvalidInput);
    std::vector<Eigen::Vector3d> nan = body;
    nan[2].y() = std::nan("");
    EXPECT_EQ(s.solve(body, nan).status, RigidBodyStatus::kInvalidInput) << s.name;
    EXPECT_FALSE(s.solve(nan, body).usable());
    const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {0.1, 0, 0}, {0.2, 0, 0}, {0.3, 0, 0}};
    EXPECT_EQ(s.solve(line, line).status, RigidBodyStatus::kDegenerate) << s.name;
    const std::vector<Eigen::Vector3d> same(4, Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(s.solve(same, same).status, RigidBodyStatus::kDegenerate) << s.name;
  }
}

}  // namespace
}  // namespace lvt::photogrammetry
