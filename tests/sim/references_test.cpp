// The calibration references and the frame's encoder latch are as imperfect as the thesis'
// (docs/virtual-lab.md, "Calibration references and encoder timing"): the rotary table's
// 3.0 arcmin (4.2.2), the LED emission centre moving with the view angle (3.3.2), distances
// measured between LED centres to 0.4 mm, and the count a frame gets latched after the sync
// interrupt (appendix C).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "sim/scene.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

using testing::DefaultLab2;

constexpr double kPi = std::numbers::pi;
constexpr double kArcsec = kPi / (180.0 * 3600.0);

TEST(RotaryTable, ErrorHasTheThesisSizeHarmonicsAndStepScatter) {
  const LabSpec spec = DefaultLab2();
  const StructureRig rig(spec.structure, spec.floor, spec.seed);
  const std::int64_t n = spec.structure.table_steps_per_rev;
  std::vector<double> error(static_cast<std::size_t>(n));
  double sum_sq = 0.0, max_abs = 0.0;
  // Fit of the once- and twice-per-rev harmonics by projection (orthogonal over a full rev).
  Eigen::Vector4d projection = Eigen::Vector4d::Zero();
  for (std::int64_t k = 0; k < n; ++k) {
    const double e = rig.TableAngleError(k);
    error[static_cast<std::size_t>(k)] = e;
    sum_sq += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    const double a = 2.0 * kPi * static_cast<double>(k) / static_cast<double>(n);
    projection += e * Eigen::Vector4d(std::sin(a), std::cos(a), std::sin(2 * a), std::cos(2 * a));
  }
  projection *= 2.0 / static_cast<double>(n);
  const double rms = std::sqrt(sum_sq / static_cast<double>(n));
  // 110 and 40 arcsec harmonics and 10 arcsec per step: rms sqrt(110^2/2 + 40^2/2 + 10^2).
  EXPECT_NEAR(rms / kArcsec, std::sqrt(110.0 * 110.0 / 2 + 40.0 * 40.0 / 2 + 100.0), 2.0);
  EXPECT_NEAR(projection.head<2>().norm() / kArcsec, 110.0, 1.0);
  EXPECT_NEAR(projection.tail<2>().norm() / kArcsec, 40.0, 1.0);
  // The thesis' 3.0 arcmin accuracy bounds it (about 3 sigma of the sum), and it is not far
  // below: the table is as bad as the thesis says, not better.
  EXPECT_LE(max_abs / kArcsec, 200.0);
  EXPECT_GE(max_abs / kArcsec, 140.0);
  // What is left after the harmonics is the per-step scatter, 10 arcsec, uncorrelated.
  double residual_sq = 0.0, lag_product = 0.0;
  double previous = 0.0;
  for (std::int64_t k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * static_cast<double>(k) / static_cast<double>(n);
    const double r =
        error[static_cast<std::size_t>(k)] -
        projection.dot(Eigen::Vector4d(std::sin(a), std::cos(a), std::sin(2 * a), std::cos(2 * a)));
    residual_sq += r * r;
    if (k > 0) lag_product += r * previous;
    previous = r;
  }
  EXPECT_NEAR(std::sqrt(residual_sq / static_cast<double>(n)) / kArcsec, 10.0, 0.3);
  EXPECT_LT(std::abs(lag_product / residual_sq), 0.03);
}

TEST(RotaryTable, ErrorIsFixedPerStepAndSeedAndMovesTheMarkers) {
  LabSpec spec = DefaultLab2();
  StructureRig a(spec.structure, spec.floor, spec.seed);
  const StructureRig same(spec.structure, spec.floor, spec.seed);
  const StructureRig other(spec.structure, spec.floor, spec.seed + 1);
  int differ = 0;
  for (std::int64_t step : {-3000, 0, 3000, 12345}) {
    EXPECT_EQ(a.TableAngleError(step), same.TableAngleError(step));
    // The same tooth a revolution later.
    EXPECT_NEAR(a.TableAngleError(step), a.TableAngleError(step + 36000), 1e-15);
    if (a.TableAngleError(step) != other.TableAngleError(step)) ++differ;
  }
  EXPECT_EQ(differ, 4);
  // The structure turns by the true angle: the outer markers (~0.6 m out) move by r e.
  a.Place({3.0, 1.5}, -0.5 * kPi);
  a.SetTableStep(3000);
  EXPECT_NEAR(a.TableAngle(), a.NominalTableAngle() + a.TableAngleError(3000), 1e-15);
  EXPECT_NEAR(a.NominalTableAngle(), kPi / 6.0, 1e-15);
  spec.structure.table_error_once_rad = 0.0;
  spec.structure.table_error_twice_rad = 0.0;
  spec.structure.table_error_step_std_rad = 0.0;
  StructureRig exact(spec.structure, spec.floor, spec.seed);
  exact.Place({3.0, 1.5}, -0.5 * kPi);
  exact.SetTableStep(3000);
  EXPECT_EQ(exact.TableAngle(), exact.NominalTableAngle());
  SceneState with, without;
  a.Evaluate(101, with);
  exact.Evaluate(101, without);
  // Marker 11 (545 mm from the axis, table 4.2).
  const double moved = (with.sources[10].position_m - without.sources[10].position_m).norm();
  // As built (543.6, 100.5, -109.6) mm, emission centre 1 mm further out: its distance from
  // the table axis (y_s) is hypot(x, z).
  const double radius = std::hypot(0.5436, 0.1106);
  EXPECT_NEAR(moved, std::abs(a.TableAngleError(3000)) * radius, 2e-6);
  EXPECT_GT(moved, 1e-5);
}

TEST(LedEmission, ShiftIsBoundedBySinOfTheViewAngleAndFixedInTheBody) {
  const double shift_max = 0.00025;
  LightSource led;
  led.marker_id = 7;
  led.position_m = {1.0, 2.0, 0.5};
  const Eigen::Matrix3d body =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d axis_in_body = Eigen::Vector3d(0.2, 0.9, -0.1).normalized();
  led.normal = body * axis_in_body;
  const Eigen::Vector3d u = led.normal.unitOrthogonal();
  const Eigen::Vector3d v = led.normal.cross(u);
  // On the axis: no shift.
  EXPECT_LT((LedEmissionPoint(led, body, led.position_m + 3.0 * led.normal, shift_max, 1) -
             led.position_m)
                .norm(),
            1e-12);
  for (double alpha_deg : {10.0, 30.0, 60.0, 80.0}) {
    const double alpha = alpha_deg * kPi / 180.0;
    double largest = 0.0;
    Eigen::Vector3d first_direction = Eigen::Vector3d::Zero();
    for (int k = 0; k < 360; ++k) {
      const double phi = 2.0 * kPi * k / 360.0;
      const Eigen::Vector3d view =
          std::cos(alpha) * led.normal + std::sin(alpha) * (std::cos(phi) * u + std::sin(phi) * v);
      const Eigen::Vector3d shift =
          LedEmissionPoint(led, body, led.position_m + 4.0 * view, shift_max, 1) - led.position_m;
      EXPECT_LE(shift.norm(), shift_max * std::sin(alpha) + 1e-12);
      EXPECT_LT(std::abs(shift.dot(led.normal)), 1e-12);  // in the LED's face
      if (first_direction.isZero() && shift.norm() > 1e-6) first_direction = shift.normalized();
      if (shift.norm() > 1e-6) {
        EXPECT_GT(std::abs(shift.normalized().dot(first_direction)), 1.0 - 1e-9);  // one line
      }
      largest = std::max(largest, shift.norm());
    }
    EXPECT_NEAR(largest, shift_max * std::sin(alpha), shift_max * 1e-3) << alpha_deg;
  }
  // The direction turns with the body: turn body and view together, the shift turns too.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d view = (led.normal + 0.8 * u).normalized();
  LightSource turned = led;
  turned.normal = turn * led.normal;
  turned.position_m = turn * led.position_m;
  const Eigen::Vector3d s1 =
      LedEmissionPoint(led, body, led.position_m + 3.0 * view, shift_max, 1) - led.position_m;
  const Eigen::Vector3d s2 =
      LedEmissionPoint(turned, turn * body, turned.position_m + 3.0 * (turn * view), shift_max, 1) -
      turned.position_m;
  EXPECT_LT((turn * s1 - s2).norm(), 1e-12);
  EXPECT_GT(s1.norm(), 0.0);
  // Each marker has its own direction; 0 switches the effect off.
  LightSource another = led;
  another.marker_id = 8;
  const Eigen::Vector3d s3 =
      LedEmissionPoint(another, body, led.position_m + 3.0 * view, shift_max, 1) - led.position_m;
  EXPECT_GT((s1 - s3).norm(), 1e-6);
  EXPECT_EQ(LedEmissionPoint(led, body, led.position_m + 3.0 * view, 0.0, 1), led.position_m);
}

// In a frame: the structure seen by a camera moves by up to 0.25 mm sin(alpha) / range in the
// image, and not at all with the shift off.
TEST(LedEmission, MovesTheImagesOfTheStructure) {
  LabSpec spec = DefaultLab2();
  spec.subject.scenario = "none";
  auto ideal = [&](double shift_max) {
    spec.led.emission_shift_max_m = shift_max;
    Lab lab(spec);
    lab.PlaceStructure({2.5, 1.0}, -0.4 * kPi);
    lab.SetTableStep(3000);
    for (int id : lab.unit_ids()) {
      lab.SetMirrorAngle(id, AimAngle(lab.unit(id), lab.structure().Origin()));
    }
    lab.Step(10'000'000);
    std::vector<SampleTruth> samples, all;
    for (int id : lab.unit_ids()) {
      lab.CaptureFrame(id, 5'000'000, &samples);
      all.insert(all.end(), samples.begin(), samples.end());
    }
    return all;
  };
  const std::vector<SampleTruth> on = ideal(0.00025);
  const std::vector<SampleTruth> off = ideal(0.0);
  ASSERT_EQ(on.size(), off.size());
  double largest = 0.0;
  int seen = 0;
  for (std::size_t k = 0; k < on.size(); ++k) {
    if (!on[k].direct_path_visible || !off[k].direct_path_visible) continue;
    ++seen;
    const double moved_su = (on[k].ideal_su - off[k].ideal_su).norm();
    // 0.25 mm at the range, d = 7643 SU.
    EXPECT_LE(moved_su, 0.00025 / on[k].range_m * 7643.2 * 1.05) << on[k].marker_id;
    largest = std::max(largest, moved_su);
  }
  EXPECT_GE(seen, 10);
  EXPECT_GT(largest, 0.05);  // seen 20-50 deg off axis from ~3 m: ~0.1-0.4 SU
}

TEST(MeasuredDistances, ErrorIsDrawnWithTheConfiguredStd) {
  LabSpec spec = DefaultLab2();
  spec.subject.scenario = "none";
  spec.calibration.measured_distances.clear();
  for (int a = 1; a <= 16; ++a) {
    for (int b = a + 1; b <= 16; ++b) spec.calibration.measured_distances.emplace_back(a, b);
  }
  spec.calibration.frames_per_observation = 1;
  spec.calibration.table_steps = {0};
  spec.calibration.mirror_offsets_rad = {0.0};
  spec.calibration.placements.resize(1);
  for (double std_m : {0.0004, 0.0001}) {
    spec.calibration.distance_std_m = std_m;
    double sum = 0.0, sum_sq = 0.0;
    int n = 0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      spec.seed = seed;
      Lab lab(spec);
      const CalibrationRun run = RunCalibration(lab, {.plotter = false, .lvt = true});
      ASSERT_EQ(run.distances.size(), 120u);
      const auto& centres = lab.structure().emission_centres();
      for (const DistanceRecord& d : run.distances) {
        EXPECT_EQ(d.std_m, std_m);
        const double truth = (centres[static_cast<std::size_t>(d.marker_a - 1)] -
                              centres[static_cast<std::size_t>(d.marker_b - 1)])
                                 .norm();
        const double e = d.distance_m - truth;
        sum += e;
        sum_sq += e * e;
        ++n;
      }
    }
    const double mean = sum / n;
    const double std = std::sqrt(sum_sq / n - mean * mean);
    // 600 draws: the std within 4 of its own standard errors (2.9 %), the mean within 4.
    EXPECT_NEAR(std, std_m, 0.12 * std_m) << std_m;
    EXPECT_LT(std::abs(mean), 4.0 * std_m / std::sqrt(n)) << std_m;
  }
}

// The count a frame gets is the angle at sync + latency: on a moving mirror it leads the
// angle at the sync by omega latency, scattered by omega jitter.
TEST(FrameSyncEncoder, LatchedAngleOfAMovingMirrorLeadsByOmegaLatency) {
  auto offsets = [](double latency_s, double jitter_s, double* omega_out) {
    LabSpec spec = DefaultLab2();
    spec.subject.scenario = "none";
    for (UnitSpec& u : spec.units) {
      u.encoder.frame_latch_latency_s = latency_s;
      u.encoder.frame_latch_jitter_std_s = jitter_s;
    }
    Lab lab(spec);
    const int unit = lab.unit_ids().front();
    const EncoderSpec& e = lab.unit(unit).spec().encoder;
    const double rad_per_count = 2.0 * kPi / static_cast<double>(e.counts_per_rev);
    lab.CommandServoVelocity(unit, 8.0);
    lab.Step(300'000'000);  // up to speed (6.7 ms velocity loop)
    std::vector<double> out;
    double omega_sum = 0.0;
    const std::int64_t period = lab.frame_period_ns(unit);
    for (int f = 0; f < 400; ++f) {
      const std::int64_t sync = 300'000'000 + f * period;
      lab.Step(sync + period);
      const CameraFrame frame = lab.CaptureFrame(unit, sync);
      EXPECT_EQ(frame.sync_encoder.count, lab.FrameSyncEncoder(unit, sync).count);
      EXPECT_GE(frame.sync_encoder.t_ns, sync);
      // Against the 1 kHz feed's reading at the sync itself (same encoder error, 30 arcsec
      // periodic, changes by < 0.1 arcsec over the 50 us).
      const double latched = static_cast<double>(frame.sync_encoder.count) * rad_per_count;
      const double at_sync = static_cast<double>(lab.ReadEncoder(unit, sync).count) * rad_per_count;
      out.push_back(latched - at_sync);
      omega_sum += lab.Truth(sync).mirrors.front().velocity_rad_s;
    }
    *omega_out = omega_sum / 400.0;
    return out;
  };
  auto mean_std = [](const std::vector<double>& v) {
    double s = 0.0, q = 0.0;
    for (double x : v) s += x;
    const double m = s / static_cast<double>(v.size());
    for (double x : v) q += (x - m) * (x - m);
    return std::pair{m, std::sqrt(q / static_cast<double>(v.size() - 1))};
  };
  double omega = 0.0;
  const auto [mean, std] = mean_std(offsets(50e-6, 5e-6, &omega));
  ASSERT_GT(omega, 7.0);
  // omega latency = 400 urad (83 arcsec); the reading noise (2 x 1 arcsec, 2 arcsec counts)
  // averages out over 400 frames to < 0.2 urad.
  EXPECT_NEAR(mean, omega * 50e-6, 0.03 * omega * 50e-6);
  // Jitter omega 5 us = 40 urad, with the readings' own ~9 urad.
  EXPECT_NEAR(std, std::hypot(omega * 5e-6, 9e-6), 0.2 * omega * 5e-6);
  // Switched off, the frame's count is the one at the sync.
  const auto [mean0, std0] = mean_std(offsets(0.0, 0.0, &omega));
  EXPECT_LT(std::abs(mean0), 2e-6);
  EXPECT_LT(std0, 15e-6);
}

}  // namespace
}  // namespace lvt::sim
