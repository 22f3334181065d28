// The image of a marker through the mirror against independent checks (MIRROR-MODEL.md):
// a ray traced back from the camera and reflected off the physical plane must pass through
// the marker; the thesis-form truth (5.21) and the physical virtual camera must agree.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "sim/lab.h"
#include "sim/mirror_unit.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

UnitSpec RandomUnit(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> small(-1.0, 1.0);
  UnitSpec u;
  u.camera_centre_m = {3.0 * small(rng), 3.0 * small(rng), 0.8 + 0.3 * small(rng)};
  u.look_azimuth_rad = std::numbers::pi * small(rng);
  u.camera_misalignment_rad = Eigen::Vector3d(small(rng), small(rng), small(rng)) * 0.6 * kDeg;
  u.axis_offset_m = Eigen::Vector2d(small(rng), small(rng)) * 0.004;
  u.axis_tilt_rad = Eigen::Vector2d(small(rng), small(rng)) * 0.2 * kDeg;
  u.gamma_rad = (45.0 + 1.0 * small(rng)) * kDeg;
  u.mirror_offset_m = 0.003 * small(rng);
  u.camera_model.principal_point_su =
      Eigen::Vector2d(2048, 2048) + 10.0 * Eigen::Vector2d(small(rng), small(rng));
  return u;
}

// Point-to-line distance of p from the ray o + s d (s >= 0), d unit.
double DistanceFromRay(const Eigen::Vector3d& o,
                       const Eigen::Vector3d& d,
                       const Eigen::Vector3d& p) {
  const double s = (p - o).dot(d);
  EXPECT_GT(s, 0.0);
  return (p - o - s * d).norm();
}

TEST(MirrorGeometry, ImageEqualsIndependentRayTrace) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const MirrorUnit unit(RandomUnit(rng));
    for (int k = 0; k < 40; ++k) {
      const double angle = std::numbers::pi * uniform(rng);
      // A marker somewhere in front of the virtual camera, 2-9 m away.
      const double azimuth = unit.spec().look_azimuth_rad + angle + 0.25 * uniform(rng);
      const double range = 5.5 + 3.5 * uniform(rng);
      const Eigen::Vector3d marker =
          unit.camera_centre_m() + Eigen::Vector3d(range * std::cos(azimuth),
                                                   range * std::sin(azimuth),
                                                   0.1 + 1.5 * uniform(rng));
      const OpticalPath path = unit.ThroughMirror(marker, angle);
      if (!path.valid) continue;
      ++checked;
      // Trace back: the camera-frame direction through the ideal image point, to global.
      const Eigen::Vector3d d_camera = unit.sensor().DirectionThrough(path.ideal_su).normalized();
      const Eigen::Vector3d d = unit.camera_from_global().transpose() * d_camera;
      const Eigen::Vector3d c = unit.camera_centre_m();
      // The mirror plane the test builds itself from the spec: the zero-angle normal
      // (cos g look - sin g up), tilted with the drive, turned about the axis.
      const UnitSpec& s = unit.spec();
      const Eigen::Vector3d look(std::cos(s.look_azimuth_rad), std::sin(s.look_azimuth_rad), 0.0);
      const Eigen::Matrix3d tilt =
          (Eigen::AngleAxisd(s.axis_tilt_rad.y(), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(s.axis_tilt_rad.x(), Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      const Eigen::Vector3d axis = tilt * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d pivot =
          c + Eigen::Vector3d(s.axis_offset_m.x(), s.axis_offset_m.y(), 0.0);
      const Eigen::Vector3d n0 =
          (tilt * (std::cos(s.gamma_rad) * look - std::sin(s.gamma_rad) * Eigen::Vector3d::UnitZ()))
              .normalized();
      const Eigen::Vector3d q0 = pivot + s.mirror_height_m * axis + s.mirror_offset_m * n0;
      const Eigen::AngleAxisd turn(angle, axis);
      const Eigen::Vector3d n = turn * n0;
      const Eigen::Vector3d q = pivot + turn * (q0 - pivot);
      // Hit the plane, reflect by the law of reflection, and the ray must meet the marker.
      const double t = (q - c).dot(n) / d.dot(n);
      ASSERT_GT(t, 0.0);
      const Eigen::Vector3d hit = c + t * d;
      EXPECT_LE((hit - q).norm(), s.mirror_radius_m + 1e-9);
      const Eigen::Vector3d reflected = d - 2.0 * d.dot(n) * n;
      EXPECT_LT(DistanceFromRay(hit, reflected, marker), 1e-9 * range);
    }
  }
  EXPECT_GT(checked, 5000);
}

TEST(MirrorGeometry, ThesisParametersReproduceTheVirtualCamera) {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "none";
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    spec.units[0] = RandomUnit(rng);
    spec.units[0].id = 1;
    const Lab lab(spec);
    const ThesisUnitParameters p = lab.TrueThesisParameters(1);
    // Orthonormal, proper mirror frame; gamma near the as-built value.
    EXPECT_LT((p.M_om * p.M_om.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(p.M_om.determinant(), 1.0, 1e-12);
    EXPECT_NEAR(p.gamma_rad, spec.units[0].gamma_rad, 1e-9);
    for (double theta : {-2.0, -0.6, 0.0, 0.3, 1.7}) {
      // 5.17-5.19 and 5.21, written out here and only here.
      Eigen::Matrix3d m_gamma;
      m_gamma << 1, 0, 0, 0, std::cos(p.gamma_rad), std::sin(p.gamma_rad), 0,
          -std::sin(p.gamma_rad), std::cos(p.gamma_rad);
      Eigen::Matrix3d m_theta;
      m_theta << std::cos(theta), 0, -std::sin(theta), 0, 1, 0, std::sin(theta), 0, std::cos(theta);
      const Eigen::Matrix3d m_big_theta = m_gamma * m_theta * m_gamma.transpose();
      const Eigen::Matrix3d r = Eigen::Vector3d(1, 1, -1).asDiagonal();
      const Eigen::Matrix3d m =
          p.M_cm.transpose() * m_big_theta.transpose() * r * m_big_theta * p.M_om;
      const Eigen::Vector3d x_oc = p.x_om - m.transpose() * p.x_cm;  // (5.22 corrected)
      const VirtualCameraTruth v = lab.TrueVirtualCamera(1, theta);
      EXPECT_LT((m - v.M).norm(), 1e-9);
      EXPECT_LT((x_oc - v.x_oc).norm(), 1e-9);
      EXPECT_NEAR(v.M.determinant(), -1.0, 1e-9);
      // And the virtual camera projects markers where the physical reflection does.
      const MirrorUnit& unit = lab.unit(1);
      const double azimuth = spec.units[0].look_azimuth_rad + theta;
      const Eigen::Vector3d marker =
          unit.camera_centre_m() +
          Eigen::Vector3d(4 * std::cos(azimuth), 4 * std::sin(azimuth), 0.3);
      const OpticalPath path = unit.ThroughMirror(marker, theta);
      ASSERT_TRUE(path.valid);
      const Eigen::Vector3d x_c = v.M * (marker - v.x_oc);
      const Eigen::Vector2d image = unit.sensor().IdealImage(x_c);
      EXPECT_LT((image - path.ideal_su).norm(), 1e-6);
    }
  }
}

TEST(MirrorGeometry, MarkersBehindTheMirrorOrOutsideItAreNotSeen) {
  std::mt19937_64 rng(9);
  const MirrorUnit unit(RandomUnit(rng));
  const double az = unit.spec().look_azimuth_rad;
  const Eigen::Vector3d c = unit.camera_centre_m();
  // Straight behind the virtual view direction.
  EXPECT_FALSE(
      unit.ThroughMirror(c - Eigen::Vector3d(4 * std::cos(az), 4 * std::sin(az), 0.0), 0.0).valid);
  // Far outside the 30 deg field: the ray would miss the 15 cm mirror or the detector.
  const OpticalPath wide = unit.ThroughMirror(
      c + Eigen::Vector3d(4 * std::cos(az + 1.2), 4 * std::sin(az + 1.2), 0.0), 0.0);
  EXPECT_TRUE(!wide.valid || wide.ideal_su.x() < 0 || wide.ideal_su.x() > 4095 ||
              wide.ideal_su.y() < 0 || wide.ideal_su.y() > 4095);
}

}  // namespace
}  // namespace lvt::sim
