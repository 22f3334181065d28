// The SELSPOT-class detector against its configured model (figure 3.2 noise, 3.3.1 bias,
// figures 4.2-4.7 distortion, 3.2 intensity), in isolation and end to end through the lab.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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

// The smooth part of the distortion alone (the rough residual non-linearity is tested below).
CameraSpec SmoothOnly() {
  CameraSpec spec;
  spec.nonlinearity_rms_su = 0.0;
  return spec;
}

TEST(SelspotSensor, DistortionMagnitudeSmoothnessAndAnisotropy) {
  const SelspotSensor sensor{SmoothOnly()};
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

// The true correction undoes the distortion, non-linearity and border included: its result,
// distorted again, is the raw reading, at the reference range and at a given one.
TEST(SelspotSensor, TrueUndistortedInvertsTheDistortion) {
  const SelspotSensor sensor{CameraSpec{}};
  double worst = 0.0;
  for (double range : {0.0, 1.5, 6.0}) {
    for (double u = 0.0; u <= 4095.0; u += 455.0) {
      for (double v = 0.0; v <= 4095.0; v += 455.0) {
        const Eigen::Vector2d raw(u, v);
        const Eigen::Vector2d ideal = sensor.TrueUndistortedSu(raw, range);
        worst = std::max(worst, (ideal + sensor.Distortion(ideal, range) - raw).norm());
        EXPECT_GT((ideal - raw).norm(), 0.0) << "the distortion is not zero anywhere here";
      }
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

// Residual non-linearity (resistive-layer non-uniformity, 4.2.1): fixed per camera by its
// own seed, its own field in each camera, the configured rms, and rough at the table scale.
double AxisRms(const SelspotSensor& sensor, int axis, double min_edge_su) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> where(min_edge_su, 4095.0 - min_edge_su);
  double sum_sq = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    sum_sq += std::pow(sensor.Nonlinearity({where(rng), where(rng)})[axis], 2);
  }
  return std::sqrt(sum_sq / n);
}

TEST(SelspotSensor, NonlinearityIsFixedPerCameraAndDiffersBetweenCameras) {
  CameraSpec a;
  CameraSpec b;
  b.nonlinearity_seed = 178;
  const SelspotSensor first(a), again(a), other(b);
  double dot = 0.0, aa = 0.0, bb = 0.0;
  for (double u = 300.0; u < 3800.0; u += 37.0) {
    for (double v = 300.0; v < 3800.0; v += 41.0) {
      const Eigen::Vector2d p(u, v);
      EXPECT_EQ(first.Nonlinearity(p), again.Nonlinearity(p));
      dot += first.Nonlinearity(p).dot(other.Nonlinearity(p));
      aa += first.Nonlinearity(p).squaredNorm();
      bb += other.Nonlinearity(p).squaredNorm();
    }
  }
  // Two independent fields: their correlation is near zero (one field with itself gives 1).
  EXPECT_LT(std::abs(dot / std::sqrt(aa * bb)), 0.15);
  // In the default lab each unit has its own field, and the lab's run seed does not change it.
  LabSpec spec = testing::DefaultLab2();
  const Lab lab(spec);
  spec.seed = 99;
  const Lab reseeded(spec);
  const Eigen::Vector2d p(1234.0, 2345.0);
  EXPECT_EQ(lab.unit(1).sensor().Nonlinearity(p), reseeded.unit(1).sensor().Nonlinearity(p));
  EXPECT_GT((lab.unit(1).sensor().Nonlinearity(p) - lab.unit(2).sensor().Nonlinearity(p)).norm(),
            1e-3);
}

TEST(SelspotSensor, NonlinearityHasTheConfiguredRms) {
  for (double rms : {0.7, 2.0}) {
    CameraSpec spec;
    spec.nonlinearity_rms_su = rms;
    const SelspotSensor sensor(spec);
    for (int axis = 0; axis < 2; ++axis) {
      EXPECT_NEAR(AxisRms(sensor, axis, 250.0) / rms, 1.0, 0.08) << "axis " << axis;
    }
  }
  CameraSpec off;
  off.nonlinearity_rms_su = 0.0;
  EXPECT_EQ(SelspotSensor(off).Nonlinearity({1000.0, 1000.0}), Eigen::Vector2d::Zero());
}

// Wavelengths of 100-500 SU: smooth over a few SU (a 20 SU grid follows it), rough at the
// correction table's 81 SU spacing (4.2.1: nodes at 23 + 81 i): bilinear interpolation of the
// field from the table's nodes leaves a large part of its variance.
TEST(SelspotSensor, NonlinearityIsCorrelatedBelowAndRoughAtTheTableSpacing) {
  const SelspotSensor sensor{CameraSpec{}};
  const auto left_over = [&](double first, double spacing) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> where(600.0, 3400.0);
    double field = 0.0, residual = 0.0;
    for (int k = 0; k < 5000; ++k) {
      const Eigen::Vector2d p(where(rng), where(rng));
      const double i = std::floor((p.x() - first) / spacing);
      const double j = std::floor((p.y() - first) / spacing);
      const double r = (p.x() - first) / spacing - i;
      const double s = (p.y() - first) / spacing - j;
      const auto node = [&](double di, double dj) {
        return sensor.Nonlinearity({first + (i + di) * spacing, first + (j + dj) * spacing});
      };
      const Eigen::Vector2d interpolated = (1 - r) * (1 - s) * node(0, 0) +
                                           r * (1 - s) * node(1, 0) + (1 - r) * s * node(0, 1) +
                                           r * s * node(1, 1);
      field += sensor.Nonlinearity(p).squaredNorm();
      residual += (sensor.Nonlinearity(p) - interpolated).squaredNorm();
    }
    return residual / field;
  };
  const double table = left_over(23.0, 81.0);
  const double fine = left_over(0.0, 20.0);
  std::printf(
      "variance left by bilinear interpolation: 81 SU table %.2f, 20 SU grid %.3f\n", table, fine);
  // Even from exact node values the table leaves ~40 % (the calibration's table, fitted from
  // neighbouring samples, leaves more than the whole field: docs/virtual-lab.md); a smooth
  // field like the lens' leaves < 1 %.
  EXPECT_GT(table, 0.3);
  EXPECT_LT(fine, 0.05);  // but it is a correlated field, not noise
}

TEST(SelspotSensor, NonlinearityGrowsInTheBorder) {
  CameraSpec spec;
  const SelspotSensor sensor(spec);
  spec.nonlinearity_border_gain = 0.0;
  const SelspotSensor flat(spec);
  EXPECT_DOUBLE_EQ(sensor.BorderGain({2048.0, 2048.0}), 1.0);
  EXPECT_DOUBLE_EQ(sensor.BorderGain({250.0, 2048.0}), 1.0);
  EXPECT_DOUBLE_EQ(sensor.BorderGain({0.0, 2048.0}), 3.0);
  EXPECT_DOUBLE_EQ(sensor.BorderGain({2048.0, 4095.0 - 125.0}), 2.0);
  EXPECT_DOUBLE_EQ(flat.BorderGain({0.0, 0.0}), 1.0);
  for (const Eigen::Vector2d& p :
       {Eigen::Vector2d(10.0, 1500.0), Eigen::Vector2d(3000.0, 4050.0)}) {
    EXPECT_LT((sensor.Nonlinearity(p) - sensor.BorderGain(p) * flat.Nonlinearity(p)).norm(), 1e-12);
  }
  // Over the outer 100 SU the residual is about 2.6 times the interior's.
  double outer = 0.0;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> along(0.0, 4095.0), in(0.0, 100.0);
  for (int k = 0; k < 20000; ++k) outer += sensor.Nonlinearity({in(rng), along(rng)}).squaredNorm();
  const double outer_rms = std::sqrt(outer / 20000 / 2);
  EXPECT_NEAR(outer_rms / spec.nonlinearity_rms_su, 2.6, 0.4);
}

// The lens' radial term depends on the source's depth: unchanged at the reference range, the
// mean of the plotter's two distances is the reference (the table's view), and off it the
// change is k (z_ref / z - 1) of the radial term.
TEST(SelspotSensor, RangeDependenceIsZeroAtTheReferenceRange) {
  CameraSpec spec;
  const SelspotSensor sensor(spec);
  const Eigen::Vector2d corner(300.0, 3800.0);
  EXPECT_EQ(sensor.Distortion(corner, spec.radial_reference_range_m), sensor.Distortion(corner));
  EXPECT_DOUBLE_EQ(sensor.RadialRangeFactor(spec.radial_reference_range_m), 1.0);
  EXPECT_DOUBLE_EQ(sensor.RadialRangeFactor(0.0), 1.0);
  EXPECT_LT((0.5 * (sensor.Distortion(corner, 1.5) + sensor.Distortion(corner, 2.5)) -
             sensor.Distortion(corner))
                .norm(),
            1e-12);
  const Eigen::Vector2d st = (corner - Eigen::Vector2d(2048, 2048)) / 2048.0;
  const Eigen::Vector2d radial = spec.distortion_radial_su * 0.5 * st.squaredNorm() * st;
  const Eigen::Vector2d change = sensor.Distortion(corner, 6.0) - sensor.Distortion(corner);
  EXPECT_LT((change - spec.radial_range_coefficient * (1.875 / 6.0 - 1.0) * radial).norm(), 1e-12);
  EXPECT_GT(change.norm(), 0.3);
  // A reading of a spot at 6 m carries that range's distortion.
  const SensorReading r = sensor.Read({{corner, 15.0, 6.0}}, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(r.range_m, 6.0);
  EXPECT_LT((r.mean_su - corner - sensor.Distortion(corner, 6.0)).norm(), 1e-12);
  spec.radial_range_coefficient = 0.0;
  const SelspotSensor fixed(spec);
  EXPECT_EQ(fixed.Distortion(corner, 6.0), fixed.Distortion(corner));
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
  spec.floor.gloss = 0.0;
  spec.reflectors.clear();
  spec.background.intensity = 0.0;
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
