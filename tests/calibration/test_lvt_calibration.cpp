// LVT calibration (thesis 5.3, 6.2) on simulated labs made by physical reflection.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <string>

#include "calibration/lvt_calibration.h"
#include "calibration/lvt_problem_builder.h"
#include "lvt_scenario.h"

namespace lvt::calibration {
namespace {

using testing::Deg;

constexpr double kArcsec = 3.14159265358979323846 / (180.0 * 3600.0);

TEST(LvtCalibration, ClosedFormExactWithoutNoiseAtNominalTilt) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    testing::ScenarioOptions so;
    so.noise_su = 0.0;
    so.layout.gamma_dev_max = 0.0;  // the closed form assumes the nominal tilt
    const testing::LvtScenario sc = testing::MakeLvtScenario(seed, so);
    const LvtClosedFormResult cf = LvtClosedForm(sc.problem);
    ASSERT_TRUE(cf.usable()) << cf.reason;
    for (size_t u = 0; u < sc.truth.size(); ++u) {
      const auto e = testing::UnitError(sc.truth[u], cf.units[u]);
      EXPECT_LT(e.segment<3>(0).norm(), 1e-7) << "seed " << seed;
      EXPECT_LT(e.segment<3>(3).norm(), 1e-7) << "seed " << seed;
      EXPECT_LT(e.segment<3>(6).norm(), 1e-7) << "seed " << seed;
      EXPECT_LT(e.segment<3>(9).norm(), 1e-7) << "seed " << seed;
    }
  }
}

// The acceptance test of issue 5: 50 random mount misalignments (axis tilt up to 1 deg,
// mirror tilt 45 +- 1 deg, offsets of centimetres, camera tilt up to 1 deg), thesis-sized
// data (2 units, 5 placements x 3 table angles x 3 mirror angles x 16 markers), 0.3 SU noise.
TEST(LvtCalibration, ConvergesForFiftyRandomMisalignmentsWithConsistentCovariance) {
  const int trials = 50;
  int usable = 0;
  int components = 0;
  int beyond_3_sigma = 0;
  double sum_sq_normalised = 0.0;
  double worst_rot_rad = 0.0;
  double worst_pos_m = 0.0;
  std::vector<double> chi_square;  // per unit: e^T C^-1 e over the 13 parameters
  for (int trial = 0; trial < trials; ++trial) {
    testing::ScenarioOptions so;
    const testing::LvtScenario sc = testing::MakeLvtScenario(1000 + trial, so);
    LvtOptions options;
    options.image_sigma_su = so.noise_su;
    const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
    ASSERT_TRUE(r.usable()) << "trial " << trial << ": " << r.reason;
    ++usable;
    EXPECT_EQ(r.verdict, LvtVerdict::kGood) << r.reason;
    EXPECT_LT(r.rms_su, 0.5);
    for (size_t u = 0; u < sc.truth.size(); ++u) {
      const LvtUnitResult& ur = r.units[u];
      const auto e = testing::UnitError(sc.truth[u], ur.model);
      worst_rot_rad = std::max({worst_rot_rad, e.segment<3>(0).norm(), e.segment<3>(6).norm()});
      worst_pos_m = std::max({worst_pos_m, e.segment<3>(3).norm(), e.segment<3>(9).norm()});
      for (int i = 0; i < 13; ++i) {
        const double sigma = std::sqrt(ur.covariance(i, i));
        ASSERT_GT(sigma, 0.0) << UnitParameterName(i);
        const double z = e(i) / sigma;
        sum_sq_normalised += z * z;
        ++components;
        if (std::abs(z) > 3.0) ++beyond_3_sigma;
      }
      chi_square.push_back(testing::UnitChiSquare(e, ur.covariance));
    }
  }
  double chi_square_mean = 0.0;
  for (double v : chi_square) chi_square_mean += v;
  chi_square_mean /= static_cast<double>(chi_square.size());
  std::printf(
      "LVT 50 trials: usable %d/%d, worst rotation error %.3g mrad, worst position "
      "error %.3g mm, unit chi-square (13 parameters) mean %.2f over %zu units, normalised "
      "errors: mean square %.3f, beyond 3 sigma %d of %d\n",
      usable,
      trials,
      worst_rot_rad * 1e3,
      worst_pos_m * 1e3,
      chi_square_mean,
      chi_square.size(),
      sum_sq_normalised / components,
      beyond_3_sigma,
      components);
  EXPECT_EQ(usable, trials);
  // Gaussian: 0.27% beyond 3 sigma; allow up to 1%.
  EXPECT_LE(beyond_3_sigma, components / 100);
  // The full chi-square of each unit's 13 parameters: 13 expected, the mean of 100 units
  // within 3.5 standard deviations, 3.5 sqrt(26 / 100).
  EXPECT_NEAR(chi_square_mean, 13.0, 3.5 * std::sqrt(26.0 / chi_square.size()));
  EXPECT_LT(worst_rot_rad, 2e-3);
  EXPECT_LT(worst_pos_m, 5e-3);
}

TEST(LvtCalibration, FailsLoudlyWithOneMirrorAngle) {
  testing::ScenarioOptions so;
  so.mirror_offsets_rad = {0.0};
  // Every placement at the same encoder reading: one mirror angle per unit.
  const testing::LvtScenario base = testing::MakeLvtScenario(7, so);
  testing::LvtScenario sc = base;
  for (auto& o : sc.problem.observations) o.encoder_angle_rad = 0.1;
  const LvtCalibrationResult r = CalibrateLvt(sc.problem);
  EXPECT_FALSE(r.usable());
  EXPECT_EQ(r.verdict, LvtVerdict::kRejected);
  EXPECT_NE(r.reason.find("mirror angle"), std::string::npos) << r.reason;
  // One mirror angle per placement (but different between placements): the closed form
  // has no pair to work with and says so.
  const LvtCalibrationResult r2 = CalibrateLvt(base.problem);
  EXPECT_FALSE(r2.usable());
  EXPECT_FALSE(r2.reason.empty());
  std::printf("one angle: %s\none angle per placement: %s\n", r.reason.c_str(), r2.reason.c_str());
}

TEST(LvtCalibration, RobustToReflections) {
  testing::ScenarioOptions so;
  so.outlier_fraction = 0.03;
  const testing::LvtScenario sc = testing::MakeLvtScenario(21, so);
  const LvtCalibrationResult r = CalibrateLvt(sc.problem);
  ASSERT_TRUE(r.usable()) << r.reason;
  EXPECT_GT(r.num_outliers, 0);
  EXPECT_LT(r.rms_su, 0.5);
  for (size_t u = 0; u < sc.truth.size(); ++u) {
    const auto e = testing::UnitError(sc.truth[u], r.units[u].model);
    EXPECT_LT(e.segment<3>(0).norm(), 2e-3);
    EXPECT_LT(e.segment<3>(9).norm(), 5e-3);
  }
}

// Placements on a ring around the units: the mirror angles span 360 deg and one harmonic of
// the encoder error (30 arcsec, once per revolution) becomes observable and is recovered.
TEST(LvtCalibration, EstimatesEncoderHarmonicWhenAnglesSpanTheCircle) {
  testing::ScenarioOptions so;
  so.ring = true;
  so.num_placements = 8;
  so.harmonic_amplitude_rad = Deg(30.0 / 3600.0);
  so.noise_su = 0.2;
  const testing::LvtScenario sc = testing::MakeLvtScenario(17, so);
  LvtOptions options;
  options.image_sigma_su = so.noise_su;
  const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
  ASSERT_TRUE(r.usable()) << r.reason;
  for (size_t u = 0; u < sc.truth.size(); ++u) {
    const LvtUnitResult& ur = r.units[u];
    ASSERT_TRUE(ur.harmonic_estimated);
    const auto e = testing::UnitError(sc.truth[u], ur.model);
    for (int i = 13; i < 15; ++i) {
      EXPECT_LT(std::abs(e(i)), 4.0 * std::sqrt(ur.covariance(i, i))) << UnitParameterName(i);
    }
    // Determined well below the amplitude itself.
    EXPECT_LT(std::sqrt(ur.covariance(13, 13)), 0.3 * so.harmonic_amplitude_rad);
  }
  // The same data with the harmonic held at zero fit worse.
  LvtOptions off = options;
  off.harmonic = HarmonicMode::kOff;
  const LvtCalibrationResult r_off = CalibrateLvt(sc.problem, off);
  ASSERT_TRUE(r_off.usable()) << r_off.reason;
  EXPECT_GT(r_off.rms_su, r.rms_su * 1.02);
  std::printf("harmonic: rms %.3f SU estimated, %.3f SU held at zero\n", r.rms_su, r_off.rms_su);
}

TEST(LvtCalibration, RejectsInvalidProblems) {
  testing::ScenarioOptions so;
  testing::LvtScenario sc = testing::MakeLvtScenario(3, so);
  sc.problem.observations[5].marker = 99;
  const LvtCalibrationResult r = CalibrateLvt(sc.problem);
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.reason.find("marker"), std::string::npos);
  sc = testing::MakeLvtScenario(3, so);
  sc.problem.observations[0].normalized.x() = std::nan("");
  EXPECT_FALSE(CalibrateLvt(sc.problem).usable());
}

TEST(LvtCalibration, ReportsSkewAndResidualsInSu) {
  testing::ScenarioOptions so;
  so.noise_su = 0.5;
  const testing::LvtScenario sc = testing::MakeLvtScenario(5, so);
  const LvtCalibrationResult r = CalibrateLvt(sc.problem);
  ASSERT_TRUE(r.usable()) << r.reason;
  EXPECT_NEAR(r.rms_su, 0.5, 0.05);
  EXPECT_NEAR(r.sigma_su, 0.5, 0.05);
  EXPECT_GT(r.skew.pairs, 100);
  // 0.5 SU at d = 7600 SU and ~4 m range: rays miss each other by a fraction of a millimetre.
  EXPECT_LT(r.skew.mean_m, 1e-3);
  EXPECT_GT(r.skew.mean_m, 0.0);
}

// Issue 10 item 2: only a converged bundle adjustment is usable. Stopped after a few
// iterations the parameters are millimetres from the minimum and the covariance is computed
// away from it: rejected, with the solver's own reason.
TEST(LvtCalibration, BundleThatDidNotConvergeIsRejectedWithTheReason) {
  testing::ScenarioOptions so;
  const testing::LvtScenario sc = testing::MakeLvtScenario(1000, so);
  LvtOptions options;
  options.image_sigma_su = so.noise_su;
  const LvtCalibrationResult converged = CalibrateLvt(sc.problem, options);
  ASSERT_TRUE(converged.usable()) << converged.reason;
  EXPECT_LT(converged.iterations, options.max_iterations);
  for (int iterations : {2, 3}) {
    options.max_iterations = iterations;
    const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
    double x_om_error = 0.0;  // of the model a usable result would carry
    if (r.usable()) {
      for (size_t u = 0; u < sc.truth.size(); ++u) {
        x_om_error = std::max(
            x_om_error, testing::UnitError(sc.truth[u], r.units[u].model).segment<3>(9).norm());
      }
    }
    std::printf("max %d iterations: verdict %s, worst x_om error %.2f mm, reason: %s\n",
                iterations,
                ToString(r.verdict),
                x_om_error * 1e3,
                r.reason.c_str());
    EXPECT_FALSE(r.usable()) << iterations << " iterations";
    EXPECT_NE(r.reason.find("did not converge"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("iteration"), std::string::npos) << r.reason;
  }
}

// Issue 10 item 5: placement ids with a gap ({0, 1, 3, 4, 5}, or a placement whose rows were
// all refused) are solved as the compact problem would be; the gap is reported, not a failure.
TEST(LvtCalibration, PlacementIdsNeedNotBeContiguous) {
  testing::ScenarioOptions so;
  so.num_placements = 6;
  const testing::LvtScenario sc = testing::MakeLvtScenario(31, so);
  LvtProblem gap = sc.problem;
  LvtProblem compact = sc.problem;
  gap.observations.clear();
  compact.observations.clear();
  compact.num_placements = 5;
  for (const LvtObservation& o : sc.problem.observations) {
    if (o.placement == 2) continue;
    gap.observations.push_back(o);
    LvtObservation c = o;
    if (c.placement > 2) --c.placement;
    compact.observations.push_back(c);
  }
  LvtOptions options;
  options.image_sigma_su = so.noise_su;
  const LvtCalibrationResult rc = CalibrateLvt(compact, options);
  ASSERT_TRUE(rc.usable()) << rc.reason;
  const LvtCalibrationResult rg = CalibrateLvt(gap, options);
  std::printf("placements {0,1,3,4,5}: verdict %s, reason: %s\n",
              ToString(rg.verdict),
              rg.reason.empty() ? "-" : rg.reason.c_str());
  ASSERT_TRUE(rg.usable()) << rg.reason;
  EXPECT_EQ(rg.verdict, rc.verdict);
  ASSERT_EQ(rg.global_from_placement.size(), 6u);
  ASSERT_EQ(rg.placement_observed.size(), 6u);
  EXPECT_FALSE(rg.placement_observed[2]);
  double worst = 0.0;
  for (int p = 0; p < 6; ++p) {
    if (p == 2) continue;
    EXPECT_TRUE(rg.placement_observed[p]);
    const geometry::RigidTransform& a = rg.global_from_placement[p];
    const geometry::RigidTransform& b = rc.global_from_placement[p > 2 ? p - 1 : p];
    worst =
        std::max({worst, (a.rotation - b.rotation).norm(), (a.translation - b.translation).norm()});
  }
  for (size_t u = 0; u < rc.units.size(); ++u) {
    worst = std::max(worst, testing::UnitError(rc.units[u].model, rg.units[u].model).norm());
    worst = std::max(
        worst,
        (rc.units[u].covariance - rg.units[u].covariance).norm() / rc.units[u].covariance.norm());
  }
  EXPECT_LT(worst, 1e-9);
  bool warned = false;
  for (const std::string& w : rg.warnings) warned |= w.find("placement 2") != std::string::npos;
  EXPECT_TRUE(warned);
  // The reference placement must have been seen: it defines the global frame.
  LvtProblem no_reference = gap;
  no_reference.reference_placement = 2;
  const LvtCalibrationResult rn = CalibrateLvt(no_reference, options);
  EXPECT_FALSE(rn.usable());
  EXPECT_NE(rn.reason.find("reference placement 2"), std::string::npos) << rn.reason;
}

// Issue 10 item 10: the span of the mirror angles is measured on the circle. An absolute
// encoder reporting 0 .. 655359, or angles reported in (-pi, pi] around pi, must not turn a
// span of ~40 deg into ~357 deg (and so switch on the harmonic without a warning).
TEST(LvtCalibration, EncoderSpanIsMeasuredOnTheCircle) {
  testing::ScenarioOptions so;
  const testing::LvtScenario base = testing::MakeLvtScenario(51, so);
  LvtOptions options;
  options.image_sigma_su = so.noise_su;
  const LvtCalibrationResult rb = CalibrateLvt(base.problem, options);
  ASSERT_TRUE(rb.usable()) << rb.reason;
  for (const auto& [readout, centre] :
       {std::pair{testing::EncoderReadout::kAbsolute, 0.0},
        std::pair{testing::EncoderReadout::kSigned, testing::kPi}}) {
    testing::ScenarioOptions wrapped = so;
    wrapped.readout = readout;
    wrapped.encoder_reading_centre_rad = centre;
    const testing::LvtScenario sc = testing::MakeLvtScenario(51, wrapped);
    const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
    ASSERT_TRUE(r.usable()) << r.reason;
    for (size_t u = 0; u < r.units.size(); ++u) {
      std::printf(
          "readout %d: unit %zu span %.2f deg (continuous readings: %.2f deg), "
          "harmonic %s\n",
          static_cast<int>(readout),
          u,
          r.units[u].encoder_span_rad / Deg(1.0),
          rb.units[u].encoder_span_rad / Deg(1.0),
          r.units[u].harmonic_estimated ? "estimated" : "not estimated");
      EXPECT_NEAR(r.units[u].encoder_span_rad, rb.units[u].encoder_span_rad, 1e-9);
      EXPECT_LT(r.units[u].encoder_span_rad, Deg(90.0));
      EXPECT_FALSE(r.units[u].harmonic_estimated);
      // The same physics, so the same solution. The positions and gamma do not depend on the
      // encoder zero (the rotations do: the zero's gauge turns them by M_Theta(gamma, pi)).
      const auto e = testing::UnitError(sc.truth[u], r.units[u].model);
      const auto eb = testing::UnitError(base.truth[u], rb.units[u].model);
      for (int i : {3, 4, 5, 9, 10, 11, 12}) {
        EXPECT_NEAR(e(i), eb(i), 1e-3 * std::sqrt(rb.units[u].covariance(i, i)))
            << UnitParameterName(i);
      }
    }
    EXPECT_NEAR(r.rms_su, rb.rms_su, 1e-8);
    EXPECT_EQ(r.warnings.size(), rb.warnings.size());
  }
}

// The truth of a scenario whose real structure differs from the nominal one, expressed in the
// frame the calibration reports in: the reference placement's structure frame as the nominal
// markers define it, i.e. the one in which the as-built markers fit the nominal ones best
// (docs/calibration.md, "Structure refinement and its gauge"). Eigen's Umeyama fit, so the
// datum is computed independently of the solver.
std::vector<UnitModel> TruthInReportedFrame(const testing::LvtScenario& sc) {
  const int n = static_cast<int>(sc.as_built.size());
  Eigen::Matrix3Xd a(3, n);
  Eigen::Matrix3Xd nominal(3, n);
  for (int i = 0; i < n; ++i) {
    a.col(i) = sc.as_built[i];
    nominal.col(i) = sc.problem.structure_markers[i];
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, nominal, false);  // nominal ~ T as_built
  const geometry::RigidTransform& g = sc.problem.global_from_reference_structure;
  // x_reported = G T G^-1 x_true
  const Eigen::Matrix3d r = g.rotation * t.topLeftCorner<3, 3>() * g.rotation.transpose();
  const Eigen::Vector3d shift =
      g.rotation * t.topRightCorner<3, 1>() + g.translation - r * g.translation;
  std::vector<UnitModel> out = sc.truth;
  for (UnitModel& m : out) {
    m.x_om = r * m.x_om + shift;
    m.M_om = m.M_om * r.transpose();
  }
  return out;
}

// Issue 10 item 11: the measured distances fix the scale exactly, not through a constraint
// linearised at the nominal geometry. Perfect images of a structure built 3 mm (per axis) off
// nominal, on a table 1.5 mrad off level, exact distances: the refined structure must meet
// them, and the unit parameters must come out exact.
TEST(LvtCalibration, MeasuredDistancesAreMetExactly) {
  testing::ScenarioOptions so;
  so.noise_su = 0.0;
  so.as_built_error_m = 0.003;
  so.table_axis_tilt_rad = 0.0015;
  so.measured_distances = testing::ThesisDiameters();
  double worst_sum = 0.0;
  double worst_distance = 0.0;
  double worst_x_om = 0.0;
  for (unsigned seed = 61; seed < 64; ++seed) {
    const testing::LvtScenario sc = testing::MakeLvtScenario(seed, so);
    LvtOptions options;
    options.image_sigma_su = 0.1;
    const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
    ASSERT_TRUE(r.usable()) << r.reason;
    ASSERT_TRUE(r.structure.scale_from_distances);
    double sum_refined = 0.0;
    double sum_measured = 0.0;
    for (const StructureDistance& d : sc.problem.structure_distances) {
      const double refined =
          (r.structure.markers_m[d.marker_a] - r.structure.markers_m[d.marker_b]).norm();
      sum_refined += refined;
      sum_measured += d.distance_m;
      worst_distance = std::max(worst_distance, std::abs(refined - d.distance_m));
    }
    worst_sum = std::max(worst_sum, std::abs(sum_refined - sum_measured));
    const std::vector<UnitModel> truth = TruthInReportedFrame(sc);
    for (size_t u = 0; u < truth.size(); ++u) {
      worst_x_om =
          std::max(worst_x_om, testing::UnitError(truth[u], r.units[u].model).segment<3>(9).norm());
    }
  }
  std::printf(
      "perfect data, as-built 3 mm: refined sum of distances off by %.3g um, worst "
      "distance %.3g um, worst x_om error %.3g um\n",
      worst_sum * 1e6,
      worst_distance * 1e6,
      worst_x_om * 1e6);
  // Rounding level (measured: 2e-15, 3e-13 and 6e-10 m; linearised at the nominal geometry
  // the sum was 192 um long, a distance 31 um, x_om 111 um).
  EXPECT_LT(worst_sum, 1e-12);
  EXPECT_LT(worst_distance, 1e-11);
  EXPECT_LT(worst_x_om, 5e-9);
}

// Mean over the units of `runs` scenarios of the full 13-parameter chi-square of the unit
// errors against the reported covariance (13 expected), its standard error, and the bound a
// right covariance keeps the mean within: 3.5 standard deviations of the mean of that many
// chi-square(13) values, 3.5 sqrt(26 / units).
struct ChiSquare {
  double mean = 0.0;
  double standard_error = 0.0;
  int units = 0;
  double bound() const { return 3.5 * std::sqrt(26.0 / std::max(1, units)); }
};
template <typename Configure>
ChiSquare MeanUnitChiSquare(int runs, unsigned first_seed, Configure configure) {
  std::vector<double> values;
  for (int run = 0; run < runs; ++run) {
    testing::ScenarioOptions so;
    LvtOptions options;
    configure(so, options);
    const testing::LvtScenario sc = testing::MakeLvtScenario(first_seed + run, so);
    const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
    EXPECT_TRUE(r.usable()) << "seed " << first_seed + run << ": " << r.reason;
    if (!r.usable()) continue;
    // The errors it models do not count against the fit (image_sigma_su is the image noise).
    EXPECT_EQ(r.verdict, LvtVerdict::kGood) << "seed " << first_seed + run << ": " << r.reason;
    for (size_t u = 0; u < sc.truth.size(); ++u) {
      values.push_back(testing::UnitChiSquare(testing::UnitError(sc.truth[u], r.units[u].model),
                                              r.units[u].covariance));
    }
  }
  ChiSquare out;
  out.units = static_cast<int>(values.size());
  if (values.empty()) return out;
  for (double v : values) out.mean += v;
  out.mean /= static_cast<double>(values.size());
  double var = 0.0;
  for (double v : values) var += (v - out.mean) * (v - out.mean);
  out.standard_error = std::sqrt(var / std::max<size_t>(1, values.size() - 1) / values.size());
  return out;
}

// Issue 10 item 12: the reported covariance includes the error of the measured distances (they
// fix the scale, so their error moves every position) and of the encoder readings. At 0.1 SU
// both are larger than the image noise's share; the chi-square of the 13 unit parameters
// must then still have its expected mean of 13.
TEST(LvtCalibration, CovarianceIncludesTheDistanceError) {
  const ChiSquare c = MeanUnitChiSquare(12, 71, [](testing::ScenarioOptions& so, LvtOptions& o) {
    so.noise_su = 0.1;
    so.measured_distances = testing::ThesisDiameters();
    so.distance_std_m = 1e-4;
    o.image_sigma_su = so.noise_su;
  });
  std::printf(
      "0.1 SU, distances +-0.1 mm: mean unit chi-square %.1f +- %.1f over %d units "
      "(13 expected)\n",
      c.mean,
      c.standard_error,
      c.units);
  EXPECT_NEAR(c.mean, 13.0, c.bound());
}

TEST(LvtCalibration, CovarianceIncludesTheEncoderNoise) {
  const ChiSquare c = MeanUnitChiSquare(12, 81, [](testing::ScenarioOptions& so, LvtOptions& o) {
    so.noise_su = 0.1;
    so.encoder_noise_rad = 2.0 * kArcsec;
    o.image_sigma_su = so.noise_su;
  });
  std::printf(
      "0.1 SU, encoder +-2 arcsec: mean unit chi-square %.1f +- %.1f over %d units "
      "(13 expected)\n",
      c.mean,
      c.standard_error,
      c.units);
  EXPECT_NEAR(c.mean, 13.0, c.bound());
}

// Issue 10 item 6: the verdict judges how well each parameter is determined. A harmonic of
// the encoder error forced on data whose mirror angles span ~40 deg comes out with a sigma
// about as large as its 30 arcsec amplitude (docs/calibration.md, finding 4): marginal, and
// named.
TEST(LvtCalibration, PoorlyDeterminedParameterIsNamedInTheVerdict) {
  testing::ScenarioOptions so;
  so.harmonic_amplitude_rad = 30.0 * kArcsec;
  so.harmonic_cycles = 2;
  const testing::LvtScenario sc = testing::MakeLvtScenario(41, so);
  LvtOptions options;
  options.image_sigma_su = so.noise_su;
  options.harmonic = HarmonicMode::kOn;
  options.harmonic_cycles_per_rev = 2;
  const LvtCalibrationResult r = CalibrateLvt(sc.problem, options);
  ASSERT_TRUE(r.usable()) << r.reason;
  double worst_sigma = 0.0;
  for (const LvtUnitResult& ur : r.units) {
    worst_sigma =
        std::max({worst_sigma, std::sqrt(ur.covariance(13, 13)), std::sqrt(ur.covariance(14, 14))});
  }
  std::printf("forced harmonic: largest sigma %.1f arcsec (amplitude 30), verdict %s: %s\n",
              worst_sigma / kArcsec,
              ToString(r.verdict),
              r.reason.c_str());
  EXPECT_GT(worst_sigma, 0.8 * so.harmonic_amplitude_rad);
  EXPECT_EQ(r.verdict, LvtVerdict::kMarginal);
  EXPECT_NE(r.reason.find("encoder_harmonic"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("poorly determined"), std::string::npos) << r.reason;
  // The same data without the harmonic are well determined.
  options.harmonic = HarmonicMode::kAuto;
  const LvtCalibrationResult auto_mode = CalibrateLvt(sc.problem, options);
  ASSERT_TRUE(auto_mode.usable()) << auto_mode.reason;
  EXPECT_EQ(auto_mode.verdict, LvtVerdict::kGood) << auto_mode.reason;
  // Every parameter is judged: with a limit below what these data give, the rotations and
  // positions are named too.
  double largest_rotation = 0.0;
  double largest_position = 0.0;
  for (const LvtUnitResult& ur : auto_mode.units) {
    for (int i : {0, 1, 2, 6, 7, 8})
      largest_rotation = std::max(largest_rotation, std::sqrt(ur.covariance(i, i)));
    for (int i : {3, 4, 5, 9, 10, 11})
      largest_position = std::max(largest_position, std::sqrt(ur.covariance(i, i)));
  }
  LvtOptions strict = options;
  strict.max_rotation_sigma_rad = 0.9 * largest_rotation;
  strict.max_position_sigma_m = 0.9 * largest_position;
  const LvtCalibrationResult r_strict = CalibrateLvt(sc.problem, strict);
  EXPECT_EQ(r_strict.verdict, LvtVerdict::kMarginal);
  EXPECT_NE(r_strict.reason.find(".w"), std::string::npos) << r_strict.reason;
  EXPECT_NE(r_strict.reason.find("mrad"), std::string::npos) << r_strict.reason;
  EXPECT_NE(r_strict.reason.find(" mm"), std::string::npos) << r_strict.reason;
  std::printf("largest sigmas: rotation %.3f mrad, position %.3f mm; with limits 10%% below: %s\n",
              largest_rotation * 1e3,
              largest_position * 1e3,
              r_strict.reason.c_str());
}

// Issue 10 item 12, the builder's share: the distances' std_m and the encoder readings' error
// (the rounding of the count plus a stated repeatability) reach the problem the solver takes.
TEST(LvtProblemBuilder, CarriesTheMeasurementErrors) {
  LvtProblemInput input;
  input.structure_m = {{1, Eigen::Vector3d(0.0, 0.0, 0.0)}, {5, Eigen::Vector3d(0.6, 0.0, 0.0)}};
  input.measured_distances = {{1, 5, 0.6001, 1e-4}};
  LvtUnitImaging imaging;
  imaging.unit_id = 3;
  imaging.encoder_counts_per_rev = 655360;
  imaging.intrinsics.principal_distance_su = 7600.0;
  imaging.encoder_repeatability_rad = 1.0 * kArcsec;
  input.units = {imaging};
  const std::vector<LvtImageRow> rows = {{3, 0, 0, 1000, 1, Eigen::Vector2d(2048.0, 2048.0)},
                                         {3, 0, 0, 1000, 5, Eigen::Vector2d(2100.0, 2048.0)}};
  const LvtProblemBuild build = BuildLvtProblem(input, rows);
  ASSERT_TRUE(build.usable()) << build.error;
  ASSERT_EQ(build.problem.structure_distances.size(), 1u);
  EXPECT_EQ(build.problem.structure_distances[0].std_m, 1e-4);
  ASSERT_EQ(build.problem.units.size(), 1u);
  const double count_rad = 2.0 * testing::kPi / 655360.0;
  EXPECT_NEAR(build.problem.units[0].encoder_sigma_rad,
              std::hypot(1.0 * kArcsec, count_rad / std::sqrt(12.0)),
              1e-15);
  input.measured_distances[0].std_m = -1e-4;
  const LvtProblemBuild bad = BuildLvtProblem(input, rows);
  EXPECT_FALSE(bad.usable());
  EXPECT_NE(bad.error.find("standard deviation"), std::string::npos) << bad.error;
}

}  // namespace
}  // namespace lvt::calibration
