// 6-DOF resection (thesis 4.2.2): random proper and improper cameras, planar and volumetric
// control, and Zhang's real planar-target data (tests/data/zhang1998/PROVENANCE.txt).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include "calibration/resection.h"
#include "physical_lab.h"

namespace lvt::calibration {
namespace {

struct Scene {
  photogrammetry::CameraPose truth;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
};

// A camera 2-6 m from a cloud (or plane) of control points it sees within +-0.25 (u').
Scene MakeScene(std::mt19937& rng, bool planar, bool improper, double noise, int n) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Scene s;
  const Eigen::Matrix3d rot = testing::RandomSmallRotation(rng, testing::kPi);
  s.truth.M = improper ? Eigen::Matrix3d(Eigen::Vector3d(1, 1, -1).asDiagonal() * rot) : rot;
  s.truth.x_oc = Eigen::Vector3d(3 * sym(rng), 3 * sym(rng), 3 * sym(rng));
  const double range = 2.0 + 4.0 * std::abs(sym(rng));
  // Plane through the look-at point, tilted up to 60 deg from fronto-parallel.
  const Eigen::Matrix3d tilt = testing::RandomSmallRotation(rng, testing::Deg(60.0));
  while (static_cast<int>(s.points.size()) < n) {
    Eigen::Vector3d local(
        0.25 * range * sym(rng), 0.25 * range * sym(rng), planar ? 0.0 : 0.2 * range * sym(rng));
    local = tilt * local;
    local.z() += range;
    const Eigen::Vector3d x = s.truth.x_oc + s.truth.M.transpose() * local;
    const Eigen::Vector3d xc = s.truth.M * (x - s.truth.x_oc);
    if (xc.z() < 0.5) continue;
    s.points.push_back(x);
    s.uv.push_back(xc.head<2>() / xc.z() + noise * Eigen::Vector2d(gauss(rng), gauss(rng)));
  }
  return s;
}

double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // a b^T is proper when both have the same handedness.
  return Eigen::AngleAxisd(Eigen::Matrix3d(a * b.transpose())).angle();
}

TEST(Resection, RecoversRandomPosesExactly) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 400; ++trial) {
    const bool planar = trial % 2 == 0;
    const bool improper = (trial / 2) % 2 == 0;
    const Scene s = MakeScene(rng, planar, improper, 0.0, 16);
    ResectionOptions options;
    options.handedness = improper ? Handedness::kImproper : Handedness::kProper;
    const ResectionResult r = Resect(s.points, s.uv, options);
    ASSERT_TRUE(r.usable()) << r.reason << " trial " << trial;
    EXPECT_EQ(r.planar, planar);
    EXPECT_NEAR(r.pose.M.determinant(), improper ? -1.0 : 1.0, 1e-9);
    EXPECT_LT(AngleBetween(r.pose.M, s.truth.M), 1e-8) << "trial " << trial;
    EXPECT_LT((r.pose.x_oc - s.truth.x_oc).norm(), 1e-7) << "trial " << trial;
    EXPECT_LT(r.rms_residual, 1e-10);
    // Without noise the linear steps already land on the solution.
    EXPECT_LT(r.linear_rms_residual, 1e-8);
  }
}

TEST(Resection, AutoHandednessFromVolumetricData) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 100; ++trial) {
    const bool improper = trial % 2 == 1;
    const Scene s = MakeScene(rng, false, improper, 1e-4, 20);
    const ResectionResult r = Resect(s.points, s.uv);
    ASSERT_TRUE(r.usable()) << r.reason;
    EXPECT_EQ(r.pose.M.determinant() < 0.0, improper);
    // Asking for the wrong handedness is refused, not silently "fixed".
    ResectionOptions wrong;
    wrong.handedness = improper ? Handedness::kProper : Handedness::kImproper;
    const ResectionResult bad = Resect(s.points, s.uv, wrong);
    EXPECT_FALSE(bad.usable());
    EXPECT_FALSE(bad.reason.empty());
  }
}

// With noise the errors against the truth agree with the reported covariance: the squared
// Mahalanobis distance of the 6-vector is chi-square with 6 dof (mean 6).
TEST(Resection, ErrorsConsistentWithCovariance) {
  std::mt19937 rng(13);
  const double sigma = 2e-4;  // ~0.6 SU at d = 3000 SU
  double sum_chi2 = 0.0;
  int above_99 = 0;
  const int trials = 300;
  for (int trial = 0; trial < trials; ++trial) {
    const bool planar = trial % 2 == 0;
    const bool improper = (trial / 2) % 2 == 0;
    const Scene s = MakeScene(rng, planar, improper, sigma, 32);
    ResectionOptions options;
    options.handedness = improper ? Handedness::kImproper : Handedness::kProper;
    options.image_sigma = sigma;
    const ResectionResult r = Resect(s.points, s.uv, options);
    ASSERT_TRUE(r.usable()) << r.reason;
    ASSERT_TRUE(r.refined);
    // Left perturbation: M_true = Rot(dw) M_est.
    const Eigen::AngleAxisd dw(Eigen::Matrix3d(s.truth.M * r.pose.M.transpose()));
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = dw.angle() * dw.axis();
    e.tail<3>() = s.truth.x_oc - r.pose.x_oc;
    const double chi2 = e.dot(r.covariance.ldlt().solve(e));
    sum_chi2 += chi2;
    if (chi2 > 16.81) ++above_99;  // chi2(6) 99th percentile
  }
  const double mean_chi2 = sum_chi2 / trials;
  EXPECT_GT(mean_chi2, 4.5);
  EXPECT_LT(mean_chi2, 7.5);
  EXPECT_LT(above_99, trials / 20);
}

// Ceres calls a solve stopped by its iteration limit "usable"; its pose is then wherever the
// iterations stopped and the covariance describes no minimum. Only CONVERGENCE is accepted.
TEST(Resection, UnconvergedRefinementIsRefusedWithItsReason) {
  std::mt19937 rng(15);
  int refused = 0, accepted_default = 0;
  const int trials = 50;
  for (int trial = 0; trial < trials; ++trial) {
    const Scene s = MakeScene(rng, trial % 2 == 0, true, 2e-3, 24);
    ResectionOptions options;
    options.handedness = Handedness::kImproper;
    options.max_small_angle_iterations = 0;  // refinement starts from the linear estimate
    options.max_refine_iterations = 1;
    const ResectionResult r = Resect(s.points, s.uv, options);
    if (!r.usable()) {
      ++refused;
      EXPECT_NE(r.reason.find("NO_CONVERGENCE"), std::string::npos) << r.reason;
      EXPECT_FALSE(r.refined);
    }
    ResectionOptions defaults;
    defaults.handedness = Handedness::kImproper;
    accepted_default += Resect(s.points, s.uv, defaults).usable();
  }
  EXPECT_EQ(refused, trials);
  EXPECT_EQ(accepted_default, trials);
}

// Reflections merged into a few markers' images (thesis 3.2) pull a plain resection off; the
// leave-worst-out resection finds exactly those points and recovers the pose to the noise.
TEST(Resection, LeavesOutGrossOutliers) {
  std::mt19937 rng(16);
  std::uniform_int_distribution<int> pick(0, 15);
  std::uniform_real_distribution<double> shift(0.005, 0.03);  // ~40-230 SU at d = 7650 SU
  const double sigma = 1.5e-4;                                // ~1.1 SU
  const double gate = 10.0 / 7650.0;                          // the LVT bundle's 10 SU
  int plain_off = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const bool planar = trial % 2 == 0;
    Scene s = MakeScene(rng, planar, true, sigma, 16);
    std::vector<bool> bad(16, false);
    for (int k = 0; k < 1 + trial % 4; ++k) bad[static_cast<std::size_t>(pick(rng))] = true;
    for (std::size_t i = 0; i < 16; ++i) {
      if (bad[i]) s.uv[i].y() -= shift(rng);  // floor images lie below: one-sided pull
    }
    ResectionOptions options;
    options.handedness = Handedness::kImproper;
    const OutlierResistantResection r = ResectLeavingOutOutliers(s.points, s.uv, gate, 8, options);
    ASSERT_TRUE(r.resection.usable()) << r.resection.reason;
    std::vector<bool> good(16);
    for (std::size_t i = 0; i < 16; ++i) good[i] = !bad[i];
    EXPECT_EQ(r.kept, good) << "trial " << trial;
    EXPECT_LT(AngleBetween(r.resection.pose.M, s.truth.M), 5e-3) << "trial " << trial;
    const ResectionResult plain = Resect(s.points, s.uv, options);
    if (plain.usable() && plain.rms_residual > gate / 2.0) ++plain_off;
  }
  EXPECT_GT(plain_off, 90);  // the outliers do move a plain resection
}

TEST(Resection, RefusesDegenerateInput) {
  std::vector<Eigen::Vector3d> pts = {{0, 0, 5}, {1, 0, 5}, {2, 0, 5}, {3, 0, 5}, {4, 0, 5}};
  std::vector<Eigen::Vector2d> uv = {{0, 0}, {0.2, 0}, {0.4, 0}, {0.6, 0}, {0.8, 0}};
  EXPECT_FALSE(Resect(pts, uv).usable());  // collinear
  pts.resize(3);
  uv.resize(3);
  EXPECT_FALSE(Resect(pts, uv).usable());  // too few
  uv.resize(2);
  EXPECT_FALSE(Resect(pts, uv).usable());  // mismatch
  std::mt19937 rng(14);
  Scene s = MakeScene(rng, false, false, 0.0, 10);
  s.uv[3].x() = std::nan("");
  EXPECT_FALSE(Resect(s.points, s.uv).usable());
}

// --- Zhang (1998) real data: published intrinsics, distortion and per-view extrinsics. ---

std::vector<double> ReadNumbers(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<double> out;
  double x;
  while (in >> x) out.push_back(x);
  return out;
}

TEST(Resection, ReproducesZhangExtrinsics) {
  const char* root_env = std::getenv("LVT_SOURCE_DIR");
  ASSERT_NE(root_env, nullptr);
  const std::string dir = std::string(root_env) + "/tests/data/zhang1998/";
  const std::vector<double> model = ReadNumbers(dir + "Model.txt");
  ASSERT_EQ(model.size(), 512u);
  const std::vector<double> result =
      ReadNumbers(dir + "calibration-result-zhang-withdistortion.txt");
  ASSERT_EQ(result.size(), 5u + 2u + 5u * 12u);
  const double alpha = result[0], skew = result[1], beta = result[2], u0 = result[3],
               v0 = result[4];
  const double k1 = result[5], k2 = result[6];
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 256; ++i) points.emplace_back(model[2 * i], model[2 * i + 1], 0.0);

  const double expected_rms_px[5] = {0.347, 0.231, 0.540, 0.236, 0.211};
  for (int view = 0; view < 5; ++view) {
    const std::vector<double> data = ReadNumbers(dir + "data" + std::to_string(view + 1) + ".txt");
    ASSERT_EQ(data.size(), 512u);
    // Zhang eqs 11-12 inverted: pixels -> distorted normalised -> undistorted (fixed point).
    std::vector<Eigen::Vector2d> uv;
    for (int i = 0; i < 256; ++i) {
      const double yd = (data[2 * i + 1] - v0) / beta;
      const double xd = (data[2 * i] - u0 - skew * yd) / alpha;
      Eigen::Vector2d p(xd, yd);
      for (int it = 0; it < 50; ++it) {
        const double r2 = p.squaredNorm();
        p = Eigen::Vector2d(xd, yd) / (1.0 + k1 * r2 + k2 * r2 * r2);
      }
      uv.push_back(p);
    }
    const ResectionResult r = Resect(points, uv);
    ASSERT_TRUE(r.usable()) << r.reason;
    EXPECT_TRUE(r.planar);
    const double* rt = &result[7 + 12 * view];
    Eigen::Matrix3d rot;
    rot << rt[0], rt[1], rt[2], rt[3], rt[4], rt[5], rt[6], rt[7], rt[8];
    const Eigen::Vector3d t(rt[9], rt[10], rt[11]);
    // Zhang: x_c = R X + t, so M = R and x_oc = -R^T t (R is printed to 6 digits, so
    // orthogonal only to ~1e-6).
    const Eigen::Vector3d x_oc = -rot.transpose() * t;
    // Back to pixels (distorted, through Zhang's model) for the residual he reports.
    double sum_sq = 0.0;
    for (int i = 0; i < 256; ++i) {
      const Eigen::Vector3d xc = r.pose.M * (points[i] - r.pose.x_oc);
      const Eigen::Vector2d p = xc.head<2>() / xc.z();
      const double r2 = p.squaredNorm();
      const Eigen::Vector2d pd = p * (1.0 + k1 * r2 + k2 * r2 * r2);
      const Eigen::Vector2d px(u0 + alpha * pd.x() + skew * pd.y(), v0 + beta * pd.y());
      sum_sq += (px - Eigen::Vector2d(data[2 * i], data[2 * i + 1])).squaredNorm();
    }
    const double rms_px = std::sqrt(sum_sq / 256.0);
    const Eigen::AngleAxisd dw(Eigen::Matrix3d(rot * r.pose.M.transpose()));
    const double angle_err_deg = dw.angle() * 180.0 / testing::kPi;
    const double sigma_angle_deg =
        std::sqrt(r.covariance.block<3, 3>(0, 0).trace()) * 180.0 / testing::kPi;
    const double centre_err_in = (x_oc - r.pose.x_oc).norm();
    const double sigma_centre_in = std::sqrt(r.covariance.block<3, 3>(3, 3).trace());
    std::printf(
        "zhang view %d: rms %.3f px (Zhang %.3f), rotation diff %.4f deg (sigma %.4f), "
        "centre diff %.4f in (sigma %.4f), |x_oc| %.2f in\n",
        view + 1,
        rms_px,
        expected_rms_px[view],
        angle_err_deg,
        sigma_angle_deg,
        centre_err_in,
        sigma_centre_in,
        x_oc.norm());
    // Our residual is at most Zhang's (we fit the pose alone, with his intrinsics).
    EXPECT_LT(rms_px, expected_rms_px[view] + 0.01);
    // His pose and ours differ by no more than the data's noise allows: within 4 sigma of
    // the pose uncertainty plus the 6-digit rounding of the published R (~1e-6 rad).
    EXPECT_LT(angle_err_deg, 4.0 * sigma_angle_deg + 1e-4);
    EXPECT_LT(centre_err_in, 4.0 * sigma_centre_in + 1e-4);
    // Measured: 0.001-0.002 deg and 0.0003-0.0005 in (the remaining gap is that we fit in
    // undistorted normalised coordinates, Zhang in distorted pixels).
    EXPECT_LT(angle_err_deg, 0.005);
    EXPECT_LT(centre_err_in, 0.001);
  }
}

}  // namespace
}  // namespace lvt::calibration
