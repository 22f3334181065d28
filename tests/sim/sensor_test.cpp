// The SELSPOT-class detector against its configured model (figure 3.2 noise, 3.3.1 bias,
// figures 4.2-4.7 distortion, 3.2 intensity), in isolation and end to end through the lab.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <vector>

#include "sim/lab.h"
#include "sim/random.h"
#include "sim/selspot_sensor.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

double SampleStd(const std::vector<double>& x) {
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double var = 0.0;
  for (double v : x) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(x.size() - 1));
}

TEST(SelspotSensor, NoiseFollowsIntensityModel) {
  const CameraSpec spec;
  const SelspotSensor sensor(spec);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> where(600.0, 3500.0);
  double previous_std = 1e9;
  for (double intensity : {1.2, 2.0, 3.0, 5.0, 8.0, 12.0, 15.0}) {
    const Eigen::Vector2d ideal(where(rng), where(rng));
    std::vector<double> u, v;
    for (int k = 0; k < 6000; ++k) {
      const std::uint64_t key = rng();
      const SensorReading r = sensor.Read({{ideal, intensity}},
                                          StandardNormal(HashKeys(1, Stream::kCameraNoiseU, key)),
                                          StandardNormal(HashKeys(1, Stream::kCameraNoiseV, key)));
      ASSERT_TRUE(r.detected);
      EXPECT_EQ(r.intensity, std::min(15, static_cast<int>(std::floor(intensity))));
      u.push_back(r.u_su);
      v.push_back(r.v_su);
    }
    // Rounding to whole SU adds 1/12 SU^2 of variance.
    const double model = std::sqrt(std::pow(sensor.NoiseStd(intensity).x(), 2) + 1.0 / 12.0);
    EXPECT_NEAR(SampleStd(u) / model, 1.0, 0.05) << "intensity " << intensity;
    EXPECT_NEAR(SampleStd(v) / model, 1.0, 0.05) << "intensity " << intensity;
    EXPECT_LT(SampleStd(u), previous_std);
    previous_std = SampleStd(u);
  }
  // Figure 3.2's shape: about 1 SU at high intensity, several SU at the lowest.
  EXPECT_NEAR(sensor.NoiseStd(15.0).x(), 0.8, 0.2);
  EXPECT_GT(sensor.NoiseStd(1.0).x(), 3.5);
  EXPECT_LT(sensor.NoiseStd(1.0).x(), 8.0);
}

TEST(SelspotSensor, BelowThresholdNothingAndAboveFullScaleSaturates) {
  const SelspotSensor sensor{CameraSpec{}};
  EXPECT_FALSE(sensor.Read({{{2048, 2048}, 0.5}}, 0.0, 0.0).detected);
  EXPECT_FALSE(sensor.Read({}, 0.0, 0.0).detected);
  const SensorReading bright = sensor.Read({{{3500, 3500}, 40.0}}, 0.0, 0.0);
  ASSERT_TRUE(bright.detected);
  EXPECT_TRUE(bright.saturated);
  EXPECT_EQ(bright.intensity, 15);
  // Off the detector: not a reading.
  EXPECT_FALSE(sensor.Read({{{4300, 2000}, 10.0}}, 0.0, 0.0).detected);
}

TEST(SelspotSensor, DistortionMagnitudeSmoothnessAndAnisotropy) {
  const SelspotSensor sensor{CameraSpec{}};
  double max_edge = 0.0;
  double max_centre = 0.0;
  double max_step = 0.0;
  double asymmetry = 0.0;
  const int n = 51;
  const double spacing = 4095.0 / (n - 1);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d p(i * spacing, j * spacing);
      const Eigen::Vector2d d = sensor.Distortion(p);
      const Eigen::Vector2d st = (p - Eigen::Vector2d(2048, 2048)) / 2048.0;
      if (st.cwiseAbs().maxCoeff() > 0.9) max_edge = std::max(max_edge, d.norm());
      if (st.cwiseAbs().maxCoeff() < 0.2) max_centre = std::max(max_centre, d.norm());
      if (i + 1 < n) {
        max_step =
            std::max(max_step, (sensor.Distortion(p + Eigen::Vector2d(spacing, 0)) - d).norm());
      }
      // Anisotropic: the field is not the same under swapping u and v.
      const Eigen::Vector2d swapped = sensor.Distortion(Eigen::Vector2d(p.y(), p.x()));
      asymmetry = std::max(asymmetry, (Eigen::Vector2d(swapped.y(), swapped.x()) - d).norm());
    }
  }
  EXPECT_GT(max_edge, 8.0);
  EXPECT_LT(max_edge, 14.0);
  EXPECT_GT(max_centre, 0.5);
  EXPECT_LT(max_centre, 2.5);
  EXPECT_LT(max_step, 1.5);  // smooth at the 51 x 51 grid spacing the LUT interpolates over
  EXPECT_GT(asymmetry, 1.0);
}

// The true correction undoes the distortion: its result, distorted again, is the raw reading.
TEST(SelspotSensor, TrueUndistortedInvertsTheDistortion) {
  const SelspotSensor sensor{CameraSpec{}};
  double worst = 0.0;
  for (double u = 0.0; u <= 4095.0; u += 455.0) {
    for (double v = 0.0; v <= 4095.0; v += 455.0) {
      const Eigen::Vector2d raw(u, v);
      const Eigen::Vector2d ideal = sensor.TrueUndistortedSu(raw);
      worst = std::max(worst, (ideal + sensor.Distortion(ideal) - raw).norm());
      EXPECT_GT((ideal - raw).norm(), 0.0) << "the distortion is not zero anywhere here";
    }
  }
  EXPECT_LT(worst, 1e-6);
  const Eigen::Vector2d n = sensor.TrueNormalized({2048.0, 2048.0});
  const Eigen::Vector2d ideal = sensor.TrueUndistortedSu({2048.0, 2048.0});
  EXPECT_NEAR(
      n.x(),
      (ideal.x() - sensor.spec().principal_point_su.x()) / sensor.spec().principal_distance_su,
      1e-15);
}

TEST(SelspotSensor, IntensityBiasOrderAndSaturationPull) {
  const SelspotSensor sensor{CameraSpec{}};
  // Zero at full scale, 1-2 SU near the centre and ~10 SU at the edge at the lowest level.
  EXPECT_LT(sensor.IntensityBias({3900, 2048}, 15.0).norm(), 1e-12);
  EXPECT_NEAR(sensor.IntensityBias({2100, 2000}, 0.0).norm(), 1.5, 0.1);
  EXPECT_NEAR(sensor.IntensityBias({4095, 2048}, 0.0).norm(), 10.0, 0.1);
  EXPECT_NEAR(sensor.IntensityBias({4095, 2048}, 7.5).norm(), 5.0, 0.1);
  const Eigen::Vector2d pull = sensor.IntensityBias({3800, 3000}, 45.0);
  EXPECT_LT(pull.dot(Eigen::Vector2d(3800 - 2048, 3000 - 2048)), 0.0);
}

TEST(SelspotSensor, CentroidOfTwoSpotsIsIntensityWeighted) {
  CameraSpec spec;
  spec.distortion_radial_su = spec.distortion_anisotropy_su = spec.distortion_tangential_su =
      spec.distortion_ripple_su = 0.0;
  spec.intensity_bias_centre_su = spec.intensity_bias_edge_su = 0.0;
  const SelspotSensor sensor(spec);
  const SensorReading r = sensor.Read({{{1000, 1000}, 9.0}, {{2000, 1600}, 3.0}}, 0.0, 0.0);
  ASSERT_TRUE(r.detected);
  EXPECT_NEAR(r.centroid_ideal_su.x(), 1250.0, 1e-9);
  EXPECT_NEAR(r.centroid_ideal_su.y(), 1150.0, 1e-9);
  EXPECT_EQ(r.intensity, 12);
}

// End to end: the structure at several ranges from unit 1; the frame-to-frame scatter of
// every marker matches the model at the intensity the lab computed for it, and intensity
// falls with the inverse square of the range.
TEST(LabCamera, MeasuredNoiseMatchesModelAcrossRanges) {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "none";
  spec.floor.reflectance = 0.0;
  spec.reflectors.clear();
  Lab lab(spec);
  const MirrorUnit& unit = lab.unit(1);
  std::map<double, double> intensity_at_range;
  double ratio_sum = 0.0;
  int ratio_count = 0;
  for (double range : {3.0, 4.5, 6.0, 7.5}) {
    const Eigen::Vector2d xy = unit.camera_centre_m().head<2>() + Eigen::Vector2d(0.0, range);
    lab.PlaceStructure(xy, -0.5 * std::numbers::pi);
    lab.SetMirrorAngle(1, 0.0);
    std::map<int, std::vector<double>> u;
    std::map<int, double> model;
    std::map<int, double> level;
    const std::int64_t period = lab.frame_period_ns(1);
    for (int f = 0; f < 400; ++f) {
      const std::int64_t t = lab.now_ns();
      lab.Step(t + period);
      std::vector<SampleTruth> samples;
      const CameraFrame frame = lab.CaptureFrame(1, t, &samples);
      for (const RawPoint& p : frame.points) u[p.marker_id].push_back(p.u_su);
      for (const SampleTruth& s : samples) {
        if (!s.detected) continue;
        model[s.marker_id] = std::sqrt(std::pow(s.noise_std_su.x(), 2) + 1.0 / 12.0);
        level[s.marker_id] = s.continuous_intensity;
      }
    }
    ASSERT_GE(u.size(), 10u) << "range " << range;
    for (const auto& [id, values] : u) {
      if (values.size() < 390) continue;
      ratio_sum += SampleStd(values) / model[id];
      ++ratio_count;
    }
    intensity_at_range[range] = level[Lab::kStructureFirstId + 1];
  }
  ASSERT_GT(ratio_count, 40);
  EXPECT_NEAR(ratio_sum / ratio_count, 1.0, 0.05);
  // Inverse square: intensity x range^2 constant for the same marker, straight on.
  const double k3 = intensity_at_range[3.0] * 9.0;
  for (const auto& [range, value] : intensity_at_range) {
    EXPECT_NEAR(value * range * range / k3, 1.0, 0.08) << "range " << range;
  }
}

}  // namespace
}  // namespace lvt::sim
