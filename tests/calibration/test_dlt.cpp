// DLT (thesis 4.1) against the published dlt-cube data set (tests/data/dlt-cube/PROVENANCE.txt):
// 8 corners of a box seen by 4 cameras; coefficients, per-view RMS and the 0.1087 cm mean
// reconstruction error of the normalised-SVD formulation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "calibration/dlt.h"

namespace lvt::calibration {
namespace {

struct CubeData {
  std::vector<Eigen::Vector3d> xyz_cm;
  std::vector<std::vector<Eigen::Vector2d>> uv;  // per view
};

CubeData LoadCube() {
  const char* root = std::getenv("LVT_SOURCE_DIR");
  EXPECT_NE(root, nullptr);
  std::ifstream in(std::string(root ? root : ".") + "/tests/data/dlt-cube/cube_dlt_data.json");
  EXPECT_TRUE(in.good());
  const nlohmann::json j = nlohmann::json::parse(in);
  CubeData d;
  for (const auto& p : j.at("xyz_cm")) d.xyz_cm.emplace_back(p[0], p[1], p[2]);
  for (const char* key : {"uv1", "uv2", "uv3", "uv4"}) {
    std::vector<Eigen::Vector2d> view;
    for (const auto& p : j.at(key)) view.emplace_back(p[0], p[1]);
    d.uv.push_back(view);
  }
  return d;
}

// Expected values, tests/data/dlt-cube/expected.txt.
const double kExpectedRms[4] = {2.57965902006, 3.04214261951, 6.16791729721, 2.79210779319};
const double kExpectedL[4][11] = {{2.95265206e+01,
                                   -8.97370130e+00,
                                   -6.96531802e-01,
                                   1.30358419e+03,
                                   -4.06246400e+00,
                                   -8.02186056e+00,
                                   -2.44358618e+01,
                                   1.14686150e+03,
                                   4.94180751e-03,
                                   6.18568358e-03,
                                   -1.68242140e-03},
                                  {3.19407422e+01,
                                   1.26911035e+01,
                                   -4.63671185e+00,
                                   1.09701804e+03,
                                   1.86877074e+00,
                                   -9.99243817e+00,
                                   -2.56231471e+01,
                                   1.18695817e+03,
                                   1.43560285e-03,
                                   9.01401595e-03,
                                   -2.88449313e-03},
                                  {1.16209215e+01,
                                   2.44307350e+01,
                                   -8.06307139e-01,
                                   1.07849968e+03,
                                   5.33446749e+00,
                                   -5.99924577e+00,
                                   -2.22602954e+01,
                                   8.68588147e+02,
                                   -4.81341554e-03,
                                   3.71965408e-03,
                                   3.40587076e-04},
                                  {3.04486953e+01,
                                   2.06678879e+00,
                                   -1.52883726e+01,
                                   1.20481687e+03,
                                   -7.87459694e-01,
                                   -2.66125606e+01,
                                   -1.32016005e+01,
                                   1.50953468e+03,
                                   6.16247151e-04,
                                   2.74227353e-03,
                                   -1.03889378e-02}};
const double kExpectedRecon[8][3] = {{-8.09297218e-02, -7.60766130e-02, 8.18317612e-02},
                                     {6.14967987e-02, 1.23308395e+01, -3.34614720e-02},
                                     {1.43971386e+01, 1.22842067e+01, -1.01040774e-01},
                                     {1.46310434e+01, 6.92701815e-02, 5.15954438e-02},
                                     {9.68520833e-03, 6.59756252e-02, 1.44007915e+01},
                                     {1.07361971e-02, 1.22785425e+01, 1.45588380e+01},
                                     {1.45309228e+01, 1.23050727e+01, 1.45759737e+01},
                                     {1.44428869e+01, -6.01772394e-02, 1.44702910e+01}};

TEST(Dlt, ReproducesCubeCoefficientsAndErrors) {
  const CubeData d = LoadCube();
  ASSERT_EQ(d.xyz_cm.size(), 8u);
  std::vector<DltCoefficients> ls;
  for (int v = 0; v < 4; ++v) {
    const DltResult r = CalibrateDlt(d.xyz_cm, d.uv[v]);
    ASSERT_TRUE(r.usable()) << r.reason;
    // The expected values are printed with 12 significant digits (RMS) and 9 (L).
    EXPECT_NEAR(r.rms_residual, kExpectedRms[v], 1e-10) << "view " << v + 1;
    for (int k = 0; k < 11; ++k) {
      EXPECT_NEAR(r.L(k), kExpectedL[v][k], 1e-8 * std::abs(kExpectedL[v][k]) + 1e-15)
          << "view " << v + 1 << " L" << k + 1;
    }
    ls.push_back(r.L);
  }
  double mean_error_cm = 0.0;
  for (int i = 0; i < 8; ++i) {
    std::vector<DltView> views;
    for (int v = 0; v < 4; ++v) views.push_back({ls[v], d.uv[v][i]});
    const DltReconstruction rec = ReconstructDlt(views);
    ASSERT_TRUE(rec.usable()) << rec.reason;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(rec.point(k), kExpectedRecon[i][k], 1e-7 * std::abs(kExpectedRecon[i][k]) + 1e-9);
    }
    mean_error_cm += (rec.point - d.xyz_cm[i]).norm();
  }
  mean_error_cm /= 8.0;
  EXPECT_NEAR(mean_error_cm, 0.108730880148, 1e-10);
}

// A general projective camera looking at the unit cube from about 5 units away.
Eigen::Matrix<double, 3, 4> RandomCamera(std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Eigen::Vector3d axis(unit(rng), unit(rng), unit(rng));
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(3.0 * unit(rng), axis.normalized()).toRotationMatrix();
  const Eigen::Vector3d centre =
      -rot.transpose() * Eigen::Vector3d(0.3 * unit(rng), 0.3 * unit(rng), 5.0);
  Eigen::Matrix3d k;
  k << 800 + 100 * unit(rng), 5 * unit(rng), 300 + 50 * unit(rng), 0, 800 + 100 * unit(rng),
      200 + 50 * unit(rng), 0, 0, 1;
  Eigen::Matrix<double, 3, 4> p;
  p.leftCols<3>() = k * rot;
  p.col(3) = -k * rot * centre;
  return p;
}

Eigen::Vector2d Project(const Eigen::Matrix<double, 3, 4>& p, const Eigen::Vector3d& x) {
  const Eigen::Vector3d h = p * x.homogeneous();
  return h.head<2>() / h.z();
}

// Noise-free synthetic cameras: DLT must be exact for any general camera, and reconstruction
// from two or more of them exact.
TEST(Dlt, ExactOnRandomNoiseFreeCameras) {
  std::mt19937 rng(4711);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Matrix<double, 3, 4> p = RandomCamera(rng);
    std::vector<Eigen::Vector3d> xyz;
    std::vector<Eigen::Vector2d> uv;
    for (int i = 0; i < 12; ++i) {
      xyz.emplace_back(unit(rng), unit(rng), unit(rng));
      uv.push_back(Project(p, xyz.back()));
    }
    const DltResult r = CalibrateDlt(xyz, uv);
    ASSERT_TRUE(r.usable()) << r.reason;
    EXPECT_LT(r.rms_residual, 1e-7);
    for (int i = 0; i < 12; ++i) {
      Eigen::Vector2d back;
      ASSERT_TRUE(DltProject(r.L, xyz[i], &back));
      EXPECT_LT((back - uv[i]).norm(), 1e-6);
    }
  }
}

// Control points on a plane leave the 11 coefficients undetermined (a 3-dimensional null
// space: any homography of the plane plus an arbitrary multiple of its equation). The review
// found planes that do not contain the origin accepted in 375 of 1000 noise-free trials; the
// refusal must come from the points' own geometry, not from rounding in the SVD.
TEST(Dlt, RefusesCoplanarAndCollinearControlPointsByTheirGeometry) {
  std::mt19937 rng(1990);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int accepted_planar = 0, accepted_near_planar = 0, accepted_collinear = 0;
  int accepted_slab = 0;
  const int trials = 1000;
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::Matrix<double, 3, 4> p = RandomCamera(rng);
    // The review's case: 20 points on z = 0.7 for half the trials, a plane of random
    // orientation through a random point off the origin for the other half.
    Eigen::Matrix3d frame = Eigen::Matrix3d::Identity();
    Eigen::Vector3d origin(0.0, 0.0, 0.7);
    if (trial % 2 == 1) {
      const Eigen::Vector3d axis(unit(rng), unit(rng), unit(rng));
      frame = Eigen::AngleAxisd(3.0 * unit(rng), axis.normalized()).toRotationMatrix();
      origin = 0.5 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    }
    std::vector<Eigen::Vector3d> planar, near_planar, collinear, slab;
    std::vector<Eigen::Vector2d> uv_planar, uv_near, uv_line, uv_slab;
    for (int i = 0; i < 20; ++i) {
      const double a = unit(rng), b = unit(rng), c = unit(rng);
      planar.push_back(origin + frame * Eigen::Vector3d(a, b, 0.0));
      near_planar.push_back(origin + frame * Eigen::Vector3d(a, b, 1e-4 * c));
      collinear.push_back(origin + frame * Eigen::Vector3d(a, 0.0, 0.0));
      slab.push_back(origin + frame * Eigen::Vector3d(a, b, 0.2 * c));
      uv_planar.push_back(Project(p, planar.back()));
      uv_near.push_back(Project(p, near_planar.back()));
      uv_line.push_back(Project(p, collinear.back()));
      uv_slab.push_back(Project(p, slab.back()));
    }
    const DltResult r_planar = CalibrateDlt(planar, uv_planar);
    const DltResult r_near = CalibrateDlt(near_planar, uv_near);
    const DltResult r_line = CalibrateDlt(collinear, uv_line);
    const DltResult r_slab = CalibrateDlt(slab, uv_slab);
    accepted_planar += r_planar.usable();
    accepted_near_planar += r_near.usable();
    accepted_collinear += r_line.usable();
    accepted_slab += r_slab.usable();
    if (!r_planar.usable()) {
      EXPECT_NE(r_planar.reason.find("coplanar"), std::string::npos) << r_planar.reason;
    }
    if (!r_line.usable()) {
      EXPECT_NE(r_line.reason.find("collinear"), std::string::npos) << r_line.reason;
    }
    EXPECT_LT(r_planar.depth_ratio, 1e-9);
    // 20 random points: the sample ratio scatters about the population value 0.2.
    EXPECT_GT(r_slab.depth_ratio, 0.05);
    EXPECT_LT(r_slab.depth_ratio, 0.4);
  }
  EXPECT_EQ(accepted_planar, 0) << "of " << trials;
  EXPECT_EQ(accepted_near_planar, 0) << "of " << trials;
  EXPECT_EQ(accepted_collinear, 0) << "of " << trials;
  // A slab a fifth as deep as it is wide is a proper (if weak) 3D control field.
  EXPECT_EQ(accepted_slab, trials);
}

TEST(Dlt, RefusesBadInput) {
  std::vector<Eigen::Vector3d> xyz(5, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector2d> uv(5, Eigen::Vector2d::Zero());
  EXPECT_FALSE(CalibrateDlt(xyz, uv).usable());
  xyz.resize(8);
  EXPECT_FALSE(CalibrateDlt(xyz, uv).usable());  // size mismatch
  // Coplanar points: the 11 parameters are not determined.
  std::vector<Eigen::Vector3d> plane;
  std::vector<Eigen::Vector2d> img;
  for (int i = 0; i < 9; ++i) {
    plane.emplace_back(i % 3, i / 3, 0.0);
    img.emplace_back(100.0 + 10 * (i % 3) + 0.1 * i, 50.0 + 12 * (i / 3));
  }
  const DltResult r = CalibrateDlt(plane, img);
  EXPECT_FALSE(r.usable());
  EXPECT_FALSE(r.reason.empty());
  uv.assign(8, Eigen::Vector2d(std::nan(""), 0.0));
  EXPECT_FALSE(CalibrateDlt(xyz, uv).usable());
  EXPECT_FALSE(ReconstructDlt({}).usable());
}

}  // namespace
}  // namespace lvt::calibration
