// Mirror drive and encoder against their configured model (thesis 6.1.1, figure 6.2).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "sim/lab.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kArcsec = kPi / (180.0 * 3600.0);

Lab MakeLab() {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "none";
  return Lab(spec);
}

double CountsToRad(const Lab& lab, int unit, std::int64_t count) {
  return 2.0 * kPi * static_cast<double>(count) /
         static_cast<double>(lab.unit(unit).spec().encoder.counts_per_rev);
}

// 6.1.1 asked for 0 -> 90 deg, stopped to stopped, in 0.5 s, "approximately 25 rad/s^2".
// The exact figure is 4 (pi/2) / 0.5^2 = 8 pi = 25.13 rad/s^2 (at 25.0 exactly the ideal move
// takes 0.5013 s). The test drives the servo as the MCC does (figure 6.2): a time-optimal
// reference at 25.3 rad/s^2, its velocity fed forward one loop time constant early, plus a
// proportional correction on the encoder, updated every physics step.
TEST(Servo, NinetyDegreeStepWithinHalfASecondInsideTheAccelerationLimit) {
  Lab lab = MakeLab();
  const int unit = 1;
  const double target = 0.5 * kPi;
  const double accel = 25.3;
  const double gain = lab.unit(unit).spec().servo.velocity_gain_per_s;
  const double half_time = std::sqrt(target / accel);
  auto reference = [&](double t, double& angle, double& velocity) {
    if (t <= 0.0) {
      angle = velocity = 0.0;
    } else if (t < half_time) {
      angle = 0.5 * accel * t * t;
      velocity = accel * t;
    } else if (t < 2.0 * half_time) {
      const double r = 2.0 * half_time - t;
      angle = target - 0.5 * accel * r * r;
      velocity = accel * r;
    } else {
      angle = target;
      velocity = 0.0;
    }
  };
  double peak_accel = 0.0;
  double peak_speed = 0.0;
  std::int64_t settled_ns = -1;
  const std::int64_t step_ns = lab.physics_step_ns();
  for (int k = 0; k < 8000; ++k) {
    const double t = static_cast<double>(lab.now_ns()) * 1e-9;
    double angle = 0.0, velocity = 0.0, lead_angle = 0.0, lead_velocity = 0.0;
    reference(t, angle, velocity);
    reference(t + 1.0 / gain, lead_angle, lead_velocity);
    const double measured = CountsToRad(lab, unit, lab.ReadEncoder(unit, lab.now_ns()).count);
    lab.CommandServoVelocity(unit, lead_velocity + 20.0 * (angle - measured));
    lab.Step(lab.now_ns() + step_ns);
    peak_accel = std::max(peak_accel, std::abs(lab.unit(unit).state().acceleration_rad_s2));
    peak_speed = std::max(peak_speed, std::abs(lab.unit(unit).state().velocity_rad_s));
    const double truth = lab.TrueMirrorAngle(unit, lab.now_ns());
    if (std::abs(truth - target) < 0.05 * kPi / 180.0 &&
        std::abs(lab.unit(unit).state().velocity_rad_s) < 0.05) {
      if (settled_ns < 0) settled_ns = lab.now_ns();
    } else {
      settled_ns = -1;
    }
  }
  ASSERT_GE(settled_ns, 0);
  std::printf(
      "0->90 deg: within 0.05 deg and < 0.05 rad/s from %.1f ms; peak %.2f rad/s^2, %.2f rad/s\n",
      settled_ns * 1e-6,
      peak_accel,
      peak_speed);
  EXPECT_LE(settled_ns, 500000000) << "settled at " << settled_ns * 1e-6 << " ms";
  EXPECT_LE(peak_accel, 8.0 * kPi * 1.03) << "peak " << peak_accel;
  EXPECT_LE(peak_speed, 4.0 * kPi + 1e-9);
  EXPECT_NEAR(lab.TrueMirrorAngle(unit, lab.now_ns()), target, 0.05 * kPi / 180.0);
}

TEST(Servo, VelocityLoopSpeedLimitAndStaticFriction) {
  Lab lab = MakeLab();
  const ServoSpec& servo = lab.unit(1).spec().servo;
  // Below the breakaway torque the rotor does not move at all (the dead band the MCC has to
  // compensate, 6.1.4)...
  const double breakaway =
      servo.static_friction_nm / (servo.inertia_kg_m2 * servo.velocity_gain_per_s);
  lab.CommandServoVelocity(1, 0.8 * breakaway);
  lab.Step(lab.now_ns() + 500000000);
  EXPECT_EQ(lab.TrueMirrorAngle(1, lab.now_ns()), 0.0);
  // ... above it, it turns.
  lab.CommandServoVelocity(1, 2.0 * breakaway);
  lab.Step(lab.now_ns() + 500000000);
  EXPECT_GT(lab.TrueMirrorAngle(1, lab.now_ns()), 0.0);
  // First-order velocity response: 63% of a 1 rad/s step after one time constant 1/G.
  lab.SetMirrorAngle(1, 0.0);
  lab.CommandServoVelocity(1, 1.0);
  const std::int64_t tau_ns = static_cast<std::int64_t>(1e9 / servo.velocity_gain_per_s);
  lab.Step(lab.now_ns() + tau_ns);
  EXPECT_NEAR(lab.unit(1).state().velocity_rad_s, 1.0 - std::exp(-1.0), 0.05);
  // Commands beyond 2 rev/s are limited.
  lab.CommandServoVelocity(1, 100.0);
  lab.Step(lab.now_ns() + 2000000000);
  // (running friction leaves a velocity error of coulomb / (J G) below the limit)
  EXPECT_LE(lab.unit(1).state().velocity_rad_s, servo.max_speed_rad_s + 1e-9);
  EXPECT_GT(lab.unit(1).state().velocity_rad_s,
            servo.max_speed_rad_s - 1.5 * servo.coulomb_friction_nm /
                                        (servo.inertia_kg_m2 * servo.velocity_gain_per_s));
  // Non-finite commands are refused, not used.
  lab.CommandServoVelocity(1, std::nan(""));
  EXPECT_EQ(lab.unit(1).commanded_velocity(), 100.0);
}

TEST(Encoder, PeriodicErrorAndNoiseMatchTheModel) {
  Lab lab = MakeLab();
  const EncoderSpec& e = lab.unit(1).spec().encoder;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  double max_periodic = 0.0;
  double sum_sq = 0.0;
  int n = 0;
  double fit_sin = 0.0, fit_cos = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double truth = angle(rng);
    lab.SetMirrorAngle(1, truth);
    std::vector<double> errors;
    for (int r = 0; r < 50; ++r) {
      lab.Step(lab.now_ns() + 1000000);
      errors.push_back(CountsToRad(lab, 1, lab.ReadEncoder(1, lab.now_ns()).count) - truth);
    }
    double mean = 0.0;
    for (double x : errors) mean += x;
    mean /= static_cast<double>(errors.size());
    for (double x : errors) {
      sum_sq += (x - mean) * (x - mean);
      ++n;
    }
    max_periodic = std::max(max_periodic, std::abs(mean));
    fit_sin += mean * std::sin(e.periodic_cycles_per_rev * truth + e.periodic_phase_rad);
    fit_cos += mean * std::cos(e.periodic_cycles_per_rev * truth + e.periodic_phase_rad);
  }
  // +-30 arcsec accuracy: the mean error stays inside it (plus a little noise).
  EXPECT_LT(max_periodic, 31.0 * kArcsec);
  EXPECT_GT(max_periodic, 25.0 * kArcsec);
  // Least-squares amplitude of the configured harmonic.
  const double amplitude = 2.0 * fit_sin / 400.0;
  EXPECT_NEAR(amplitude / e.periodic_amplitude_rad, 1.0, 0.1);
  EXPECT_LT(std::abs(2.0 * fit_cos / 400.0), 0.1 * e.periodic_amplitude_rad);
  // +-2 arcsec repeatability: noise std 1 arcsec plus the count quantisation (1.98 arcsec
  // steps add 1/12 of a count squared).
  const double count_rad = 2.0 * kPi / static_cast<double>(e.counts_per_rev);
  const double expected =
      std::sqrt(e.noise_std_rad * e.noise_std_rad + count_rad * count_rad / 12.0);
  EXPECT_NEAR(std::sqrt(sum_sq / n) / expected, 1.0, 0.1);
}

}  // namespace
}  // namespace lvt::sim
