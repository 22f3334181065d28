// Internal calibration (thesis 4.2.1) on a simulated plotter rig: a camera with a known,
// non-symmetric distortion field and an offset principal point, a slightly misaligned plotter
// bed at two distances; validated as the thesis did, at random plotter positions.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "calibration/internal_calibration.h"

namespace lvt::calibration {
namespace {

struct TrueCamera {
  double d_su = 7600.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d(2055.0, 2041.0);
  Eigen::Matrix3d camera_from_plotter = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_from_plotter_t = Eigen::Vector3d(0.002, -0.001, 0.003);
  double k1 = 0.02;
  double wave_su = 4.0;

  // Raw image (SU) of a plotter point, or false when it is off the sensor.
  bool Image(const Eigen::Vector3d& plotter_point, Eigen::Vector2d* raw) const {
    const Eigen::Vector3d xc = camera_from_plotter * plotter_point + camera_from_plotter_t;
    const Eigen::Vector2d u = xc.head<2>() / xc.z();
    const double r2 = u.squaredNorm();
    Eigen::Vector2d distortion = d_su * k1 * r2 * u;
    distortion.x() += wave_su * std::sin(11.0 * u.x()) * std::cos(7.0 * u.y());
    distortion.y() += 0.5 * wave_su * std::cos(9.0 * u.x() + 2.0 * u.y());
    *raw = principal_point_su + d_su * u + distortion;
    return raw->minCoeff() >= 0.0 && raw->maxCoeff() <= 4095.0;
  }
};

TEST(InternalCalibration, RecoversDistortionToNoiseLevel) {
  std::mt19937 rng(31);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit01(0.0, 1.0);
  TrueCamera cam;
  cam.camera_from_plotter =
      Eigen::AngleAxisd(0.005, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  const double noise_su = 0.1;  // averaged frames
  const double distances[2] = {1.5, 2.0};
  std::vector<PlotterSample> samples;
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 51; ++j) {
      for (int i = 0; i < 51; ++i) {
        // Commanded so that an ideal camera would see the grid nodes.
        const Eigen::Vector2d node(23.0 + 81.0 * i, 23.0 + 81.0 * j);
        PlotterSample s;
        s.distance_index = k;
        s.distance_m = distances[k];
        s.target_m = (node - Eigen::Vector2d(2048, 2048)) / cam.d_su * distances[k];
        Eigen::Vector2d raw;
        if (!cam.Image(Eigen::Vector3d(s.target_m.x(), s.target_m.y(), distances[k]), &raw))
          continue;
        s.raw_su = raw + noise_su * Eigen::Vector2d(gauss(rng), gauss(rng));
        samples.push_back(s);
      }
    }
  }
  const InternalCalibrationResult r = CalibrateInternal(samples);
  ASSERT_TRUE(r.usable()) << r.reason;
  EXPECT_GT(r.valid_nodes, 2000);
  // The centre of projection in the plotter frame is where the camera really is.
  const Eigen::Vector3d true_centre =
      -cam.camera_from_plotter.transpose() * cam.camera_from_plotter_t;
  EXPECT_LT((r.centre_in_plotter_m - true_centre).norm(), 1e-3);
  EXPECT_NEAR(r.principal_distance_su, cam.d_su, 0.01 * cam.d_su);

  // Thesis validation: 2000 random plotter positions (here also at an intermediate distance),
  // averaged samples, corrected and compared with the prediction.
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> raw;
  while (pts.size() < 2000) {
    const double dist = 1.5 + 0.5 * unit01(rng);
    const Eigen::Vector3d p(
        (unit01(rng) - 0.5) * 0.55 * dist, (unit01(rng) - 0.5) * 0.55 * dist, dist);
    Eigen::Vector2d q;
    if (!cam.Image(p, &q)) continue;
    pts.push_back(p);
    raw.push_back(q + noise_su * Eigen::Vector2d(gauss(rng), gauss(rng)));
  }
  const InternalValidation v = ValidateInternal(r, pts, raw);
  std::printf(
      "internal calibration: d %.1f SU (true %.1f), centre error %.2f mm, %d rays, "
      "validation over %d points: rms %.3f SU, max %.3f SU, std %.3f SU\n",
      r.principal_distance_su,
      cam.d_su,
      (r.centre_in_plotter_m - true_centre).norm() * 1e3,
      r.rays,
      v.used,
      v.rms_su,
      v.max_su,
      v.std_su);
  EXPECT_GT(v.used, 1500);
  // Noise 0.1 SU per axis (0.14 SU as a 2D norm) plus the table's interpolation error.
  EXPECT_LT(v.rms_su, 0.3);
  EXPECT_LT(v.max_su, 1.0);
  // Without the table the same points are off by the distortion (several SU).
  InternalCalibrationResult no_table = r;
  no_table.table = photogrammetry::InternalCorrectionTable();
  EXPECT_GT(ValidateInternal(no_table, pts, raw).rms_su, 2.0);
}

TEST(InternalCalibration, RefusesOneDistance) {
  std::vector<PlotterSample> samples(100);
  for (auto& s : samples) s.distance_m = 1.5;
  const InternalCalibrationResult r = CalibrateInternal(samples);
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.reason.find("two"), std::string::npos);
}

}  // namespace
}  // namespace lvt::calibration
