#include "photogrammetry/rigid_body.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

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
      {"schut", SolveSchut}, {"veldpaus", SolveVeldpaus}, {"kabsch", SolveKabsch}};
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
  // sigma = 0.5 mm per coordinate on markers spread ~0.1 m: rotation error ~ sigma/(spread
  // sqrt(n)) and translation ~ sigma/sqrt(n). The three solvers agree to a fraction of that.
  std::mt19937_64 rng(41);
  const double sigma = 5e-4;
  std::normal_distribution<double> noise(0.0, sigma);
  for (const Named& s : Solvers()) {
    double rot_sq = 0.0, tr_sq = 0.0, rms_sum = 0.0;
    const int trials = 1000;
    const int n = 8;
    for (int t = 0; t < trials; ++t) {
      const std::vector<Eigen::Vector3d> body = RandomBody(rng, n, false);
      const RigidTransform truth = RandomPose(rng, t + 1);
      std::vector<Eigen::Vector3d> global;
      for (const auto& a : body)
        global.push_back(truth.Apply(a) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      const RigidBodyResult r = s.solve(body, global);
      ASSERT_TRUE(r.usable());
      const double rot =
          geometry::RotationAngleBetween(r.global_from_body.rotation, truth.rotation);
      rot_sq += rot * rot;
      // Error of the body centroid, the quantity with sigma/sqrt(n) behaviour.
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& a : body) centroid += a / n;
      tr_sq += (r.global_from_body.Apply(centroid) - truth.Apply(centroid)).squaredNorm();
      rms_sum += r.rms_residual_m;
    }
    const double rot_rms = std::sqrt(rot_sq / trials);
    const double centroid_rms = std::sqrt(tr_sq / trials);
    EXPECT_LT(centroid_rms, 1.3 * sigma * std::sqrt(3.0 / n)) << s.name;
    EXPECT_GT(centroid_rms, 0.7 * sigma * std::sqrt(3.0 / n)) << s.name;
    EXPECT_LT(rot_rms, 0.05) << s.name;  // ~1e-2 rad for this spread; a bound, not a fit
    // RMS residual of n points with 6 dof fitted: sigma * sqrt(3 - 6/n) per point.
    EXPECT_NEAR(rms_sum / trials, sigma * std::sqrt(3.0 - 6.0 / n), 0.15 * sigma) << s.name;
  }
}

TEST(RigidBody, SolversAgreeUnderNoise) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 2e-4);
  for (int t = 0; t < 1000; ++t) {
    const std::vector<Eigen::Vector3d> body = RandomBody(rng, 4 + t % 9, t % 3 == 0);
    const RigidTransform truth = RandomPose(rng, t + 1);
    std::vector<Eigen::Vector3d> global;
    for (const auto& a : body)
      global.push_back(truth.Apply(a) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    const RigidBodyResult k = SolveKabsch(body, global);
    const RigidBodyResult v = SolveVeldpaus(body, global);
    ASSERT_TRUE(k.usable() && v.usable());
    // Veldpaus and Kabsch solve the same least-squares problem.
    ASSERT_LT(
        geometry::RotationAngleBetween(k.global_from_body.rotation, v.global_from_body.rotation),
        1e-9)
        << t;
    ASSERT_LE(k.rms_residual_m, SolveSchut(body, global).rms_residual_m + 1e-12);
  }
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
