// LVT calibration (5.3, 6.2) on the virtual lab's own calibration data (sim::Lab and
// sim::RunCalibration, the same protocol `lvt sim calibration-data` and `lvt demo` run), for
// random mount misalignments of the units. Where tests/calibration/physical_lab.h checks the
// mathematics on an idealised generator, this checks it on the lab: real servo positioning,
// SELSPOT noise, occlusion, the levelling error of the structure, LED standoff.
//
// The image model is the sensor's own (distortion removed by the truth, true principal point
// and distance), so that the camera frame is the truth's and M_cm, x_cm can be compared; the
// internal calibration (4.2.1) is tested on its own and makes the camera frame the plotter's.
//
// The 50 misalignments run by default (~0.5 s each); LVT_VIRTUAL_LAB_TRIALS=N changes
// the count.
#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <string>

#include "calibration/floor_plane.h"
#include "calibration/lvt_calibration.h"
#include "calibration/lvt_problem_builder.h"
#include "evaluation/truth_fit.h"
#include "geometry/rotation.h"
#include "sim/calibration_run.h"
#include "sim/effects.h"
#include "sim/lab.h"
#include "sim/scene.h"
#include "sim/spec_toml.h"
#include "virtual_lab_spec.h"

namespace lvt::calibration {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

sim::LabSpec LoadLab() { return testing::LoadVirtualLab2(); }

// The lab's effects that no LVT model term carries (sim/effects.h): the as-built structure,
// the table's and the LEDs' errors, the encoder's periodic error, the intensity bias, the
// background light and every reflection.
void SwitchOffUnmodelled(sim::LabSpec& spec) {
  for (const char* effect : {"structure-build",
                             "table-error",
                             "emission-shift",
                             "intensity-bias",
                             "background",
                             "floor-reflections",
                             "walls",
                             "panel"}) {
    ASSERT_TRUE(sim::SwitchOffEffect(spec, effect)) << effect;
  }
  for (sim::UnitSpec& u : spec.units) u.encoder.periodic_amplitude_rad = 0.0;
}

// The effects the thesis' model leaves in the images but that do not make a calibration
// meaningless, as opposed to the background light's field-wide pull (docs/virtual-lab.md,
// "Effects") and the floor's reflections (a fifth of the observations, which make the verdict
// marginal): those two are switched off where a test needs the verdict "good".
void SwitchOffBackgroundAndFloorReflections(sim::LabSpec& spec) {
  ASSERT_TRUE(sim::SwitchOffEffect(spec, "background"));
  ASSERT_TRUE(sim::SwitchOffEffect(spec, "floor-reflections"));
}

// Mount misalignments of the acceptance: axis tilt up to 1 deg, mirror tilt 45 +- 1
// deg, camera tilt up to 1 deg, offsets of centimetres.
void Misalign(sim::LabSpec& spec, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (sim::UnitSpec& u : spec.units) {
    const double tilt = 1.0 * kDeg * std::sqrt(0.5 * (unit(rng) + 1.0));
    const double dir = 3.14159265358979323846 * unit(rng);
    u.axis_tilt_rad = {tilt * std::cos(dir), tilt * std::sin(dir)};
    u.gamma_rad = (45.0 + unit(rng)) * kDeg;
    u.camera_misalignment_rad = {unit(rng) * kDeg, unit(rng) * kDeg, unit(rng) * kDeg};
    u.axis_offset_m = {0.01 * unit(rng), 0.01 * unit(rng)};
    u.mirror_offset_m = 0.003 * unit(rng);
    u.camera_centre_m += Eigen::Vector3d(0.03 * unit(rng), 0.03 * unit(rng), 0.03 * unit(rng));
  }
  spec.seed = seed;
}

struct Trial {
  LvtCalibrationResult result;
  std::vector<Eigen::Matrix<double, kUnitParameterCount, 1>> errors;  // truth - estimate
  double structure_error_m = 0.0;      // worst refined marker vs the true emission centre
  double structure_error_sigma = 0.0;  // the same over its reported sigma (worst)
  double structure_scale_error = 0.0;  // refined size / true size - 1 (linearised)
  double noise_of_mean_su = 0.0;       // the image noise the run measured (see RunTrial)
  // The floor's true up in the estimated global frame against the calibration's fit of it from
  // the placements (calibration/floor_plane.h), and against the frame's y axis (what taking
  // the first placement's table axis as vertical assumes), rad.
  double floor_fit_error_rad = 0.0;
  double floor_assumed_error_rad = 0.0;
};

// One calibration run in the lab and the solve; errors in the estimated global frame, which
// is placement 0's structure frame as the given (nominal) geometry defines it: the nominal
// markers' best fit to the true ones (the frame `lvt demo` scores in).
// `measured_diameters`: the eight diameters of the two circles (opposite markers) the run
// measured on the as-built structure, as a lab would with a caliper; they then fix the scale.
Trial RunTrial(const sim::LabSpec& spec,
               const LvtOptions& given_options,
               bool measured_diameters = false,
               bool state_image_noise = false) {
  sim::Lab lab(spec);
  sim::CalibrationRunOptions run_options;
  run_options.plotter = false;
  const sim::CalibrationRun run = sim::RunCalibration(lab, run_options);
  LvtProblemInput input;
  const std::vector<Eigen::Vector3d> nominal = sim::NominalStructureMarkers();
  for (std::size_t i = 0; i < nominal.size(); ++i)
    input.structure_m[static_cast<int>(i) + 1] = nominal[i];
  input.table_steps_per_rev = spec.structure.table_steps_per_rev;
  for (int id : lab.unit_ids()) {
    const auto& s = lab.unit(id).sensor().spec();
    input.units.push_back({id,
                           lab.unit(id).spec().encoder.counts_per_rev,
                           {s.principal_distance_su, s.principal_point_su},
                           nullptr});
  }
  std::vector<LvtImageRow> rows;
  for (const sim::LvtRecord& r : run.lvt) {
    rows.push_back({r.unit_id,
                    r.placement,
                    r.table_step,
                    r.encoder_count,
                    r.marker_index,
                    lab.unit(r.unit_id).sensor().TrueUndistortedSu(r.image.mean_su)});
  }
  // The run measured them (0.1 mm caliper error); without, the nominal size holds the scale.
  if (measured_diameters) {
    EXPECT_EQ(run.distances.size(), 8u);
    for (const sim::DistanceRecord& d : run.distances)
      input.measured_distances.push_back({d.marker_a, d.marker_b, d.distance_m, d.std_m});
  }
  // The image noise the run itself measured: the scatter of the frames averaged into each
  // observation, over their number (per axis, RMS over the observations).
  double noise_sq = 0.0;
  for (const sim::LvtRecord& r : run.lvt) {
    noise_sq += r.image.std_su.squaredNorm() / (2.0 * std::max(1, r.image.samples));
  }
  LvtOptions options = given_options;
  const double noise_su = run.lvt.empty() ? 0.0 : std::sqrt(noise_sq / run.lvt.size());
  if (state_image_noise) options.image_sigma_su = noise_su;
  LvtProblemBuild build = BuildLvtProblem(input, rows);
  EXPECT_TRUE(build.usable()) << build.error;
  Trial trial;
  trial.noise_of_mean_su = noise_su;
  trial.result = CalibrateLvt(build.problem, options);
  if (!trial.result.usable()) return trial;

  const sim::PlacementRecord& ref = run.placements.at(0);
  const auto& centres = lab.structure().emission_centres();
  std::vector<Eigen::Vector3d> true_global;
  for (const Eigen::Vector3d& c : centres) {
    true_global.push_back(ref.global_from_structure_rotation * c +
                          ref.global_from_structure_translation_m);
  }
  const std::optional<geometry::RigidTransform> datum = evaluation::ScoringDatum(
      input.structure_m,
      centres,
      1,
      {ref.global_from_structure_rotation, ref.global_from_structure_translation_m});
  EXPECT_TRUE(datum.has_value());
  if (!datum) return trial;
  const geometry::RigidTransform sim_from_est = *datum;
  const geometry::RigidTransform est_from_sim = sim_from_est.Inverse();
  for (std::size_t u = 0; u < build.unit_ids.size(); ++u) {
    const sim::ThesisUnitParameters t = lab.TrueThesisParameters(build.unit_ids[u]);
    UnitModel truth;
    truth.M_cm = t.M_cm;
    truth.x_cm = t.x_cm;
    truth.M_om = t.M_om * sim_from_est.rotation;
    truth.x_om = est_from_sim.Apply(t.x_om);
    truth.gamma_rad = t.gamma_rad;
    const UnitModel& est = trial.result.units[u].model;
    Eigen::Matrix<double, kUnitParameterCount, 1> e = Eigen::Matrix<double, 15, 1>::Zero();
    e.segment<3>(0) = geometry::VectorFromRotation(truth.M_cm * est.M_cm.transpose());
    e.segment<3>(3) = truth.x_cm - est.x_cm;
    e.segment<3>(6) = geometry::VectorFromRotation(truth.M_om * est.M_om.transpose());
    e.segment<3>(9) = truth.x_om - est.x_om;
    e(12) = truth.gamma_rad - est.gamma_rad;
    trial.errors.push_back(e);
  }
  const Eigen::Vector3d true_up = est_from_sim.rotation * Eigen::Vector3d::UnitZ();
  const FloorPlaneFit fit = FitFloorFromPlacements(trial.result.global_from_placement,
                                                   trial.result.placement_observed,
                                                   trial.result.structure.table_axis.direction);
  EXPECT_TRUE(fit.ok) << fit.reason;
  const auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b));
  };
  trial.floor_fit_error_rad = angle(fit.up_in_global, true_up);
  trial.floor_assumed_error_rad = angle(Eigen::Vector3d::UnitY(), true_up);
  const StructureRefinement& st = trial.result.structure;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& m : st.markers_m) centroid += m;
  centroid /= static_cast<double>(st.markers_m.size());
  double num = 0.0;
  double den = 0.0;
  for (std::size_t k = 0; k < st.markers_m.size(); ++k) {
    const Eigen::Vector3d truth = est_from_sim.Apply(true_global[build.marker_ids[k] - 1]);
    const Eigen::Vector3d r = st.markers_m[k] - centroid;
    num += r.dot(st.markers_m[k] - truth);
    den += r.squaredNorm();
  }
  trial.structure_scale_error = num / den;
  for (std::size_t k = 0; k < st.markers_m.size(); ++k) {
    const int index = build.marker_ids[k] - 1;
    const double err = (est_from_sim.Apply(true_global[index]) - st.markers_m[k]).norm();
    trial.structure_error_m = std::max(trial.structure_error_m, err);
    if (st.marker_sigma_m[k] > 0.0) {
      trial.structure_error_sigma =
          std::max(trial.structure_error_sigma, err / st.marker_sigma_m[k]);
    }
  }
  return trial;
}

int TrialCount(int fallback) {
  const char* env = std::getenv("LVT_VIRTUAL_LAB_TRIALS");
  return env ? std::max(1, std::atoi(env)) : fallback;
}

// Random misalignments; only the effects the calibration models (or that a gauge absorbs)
// are on, so the errors against the truth must be consistent with the reported covariance:
// structure built to nominal (plus the LED standoff, a translation), no encoder periodic
// error, no intensity-dependent centroid bias (3.3.1; it is a systematic error in the image
// that no LVT parameter can absorb, see the next test), an exact rotary table (4.2.2: the
// solver takes the nominal step angles) and emission centres that do not move with the view
// angle (3.3.2: no parameter for them either).
TEST(LvtVirtualLab, RandomMisalignmentsConvergeWithConsistentCovariance) {
  const sim::LabSpec base = LoadLab();
  const int trials = TrialCount(50);
  int usable = 0;
  int good = 0;
  int components = 0;
  int beyond_3_sigma = 0;
  double sum_sq = 0.0;
  std::vector<double> chi_square;  // per unit: e^T C^-1 e over the 13 parameters
  double worst_rot = 0.0;
  double worst_pos = 0.0;
  double worst_marker_sigma = 0.0;
  double worst_rms = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    sim::LabSpec spec = base;
    spec.calibration.frames_per_observation = 30;
    // Only what the LVT model carries may stay for its covariance to describe the errors.
    SwitchOffUnmodelled(spec);
    Misalign(spec, 500 + static_cast<std::uint64_t>(trial));
    LvtOptions options;
    options.harmonic = HarmonicMode::kOff;
    const Trial t = RunTrial(spec, options);
    const LvtCalibrationResult& r = t.result;
    EXPECT_TRUE(r.usable()) << "trial " << trial << ": " << r.reason;
    if (!r.usable()) continue;
    ++usable;
    if (r.verdict == LvtVerdict::kGood) ++good;
    EXPECT_TRUE(r.structure.refined);
    worst_rms = std::max(worst_rms, r.rms_su);
    worst_marker_sigma = std::max(worst_marker_sigma, t.structure_error_sigma);
    for (std::size_t u = 0; u < t.errors.size(); ++u) {
      const auto& e = t.errors[u];
      const Eigen::Matrix<double, 13, 13> c = r.units[u].covariance.topLeftCorner<13, 13>();
      chi_square.push_back(e.head<13>().dot(c.ldlt().solve(e.head<13>())));
      worst_rot = std::max({worst_rot, e.segment<3>(0).norm(), e.segment<3>(6).norm()});
      worst_pos = std::max({worst_pos, e.segment<3>(3).norm(), e.segment<3>(9).norm()});
      for (int i = 0; i < 13; ++i) {
        const double sigma = std::sqrt(r.units[u].covariance(i, i));
        ASSERT_GT(sigma, 0.0) << UnitParameterName(i);
        const double z = e(i) / sigma;
        sum_sq += z * z;
        ++components;
        if (std::abs(z) > 3.0) {
          ++beyond_3_sigma;
          std::printf("  trial %d unit %zu %s: error %.3g, sigma %.3g\n",
                      trial,
                      u,
                      UnitParameterName(i),
                      e(i),
                      sigma);
        }
      }
    }
  }
  double chi_square_mean = 0.0;
  for (double v : chi_square) chi_square_mean += v;
  chi_square_mean /= std::max<std::size_t>(1, chi_square.size());
  std::printf(
      "virtual lab, %d misalignments: usable %d, good %d, worst rms %.3f SU, worst rotation "
      "error %.3g mrad, worst position error %.3g mm, worst marker error %.2f sigma, "
      "unit chi-square (13 parameters) mean %.2f over %zu units, normalised errors: mean "
      "square %.3f, beyond 3 sigma %d of %d\n",
      trials,
      usable,
      good,
      worst_rms,
      worst_rot * 1e3,
      worst_pos * 1e3,
      worst_marker_sigma,
      chi_square_mean,
      chi_square.size(),
      components > 0 ? sum_sq / components : 0.0,
      beyond_3_sigma,
      components);
  EXPECT_EQ(usable, trials);
  EXPECT_EQ(good, trials);
  EXPECT_LT(worst_rms, 0.5);
  // The full chi-square of each unit's 13 parameters: 13 expected, and the mean of n units
  // has a standard deviation of sqrt(26 / n) (0.51 for 100). The lab gives 10.5: its
  // covariance is ~20 % conservative (not separated; one candidate is the SELSPOT noise,
  // which varies with intensity while sigma is one RMS). Bounds 3.5 standard deviations out:
  // below the achieved value (more conservative fails) and above 13 (too small fails).
  const double spread = 3.5 * std::sqrt(26.0 / std::max<std::size_t>(1, chi_square.size()));
  EXPECT_GT(chi_square_mean, 10.5 - spread);
  EXPECT_LT(chi_square_mean, 13.0 + spread);
  // Nearly all within 3 sigma (Gaussian: 0.27 %).
  EXPECT_LE(beyond_3_sigma, std::max(1, components / 100));
  EXPECT_LT(worst_marker_sigma, 4.0);
  EXPECT_LT(worst_rot, 1.2e-3);
  EXPECT_LT(worst_pos, 4e-3);
}

// The lab as configured (as-built structure of table 4.2, encoder periodic error, intensity
// bias): the refinement recovers the as-built shape to a fraction of a millimetre and the
// calibration is "good". What it cannot recover is the structure's scale (a similarity of the
// whole world leaves every image unchanged): the gauge takes the nominal size, and the
// as-built structure of table 4.2 is 0.076 % larger (docs/calibration.md).
TEST(LvtVirtualLab, LabAsConfiguredRefinesTheAsBuiltStructure) {
  const sim::LabSpec base = LoadLab();
  const int trials = std::min(TrialCount(2), 5);
  for (int trial = 0; trial < trials; ++trial) {
    sim::LabSpec spec = base;
    spec.calibration.frames_per_observation = 30;
    SwitchOffBackgroundAndFloorReflections(spec);
    Misalign(spec, 900 + static_cast<std::uint64_t>(trial));
    LvtOptions refined;
    const Trial t = RunTrial(spec, refined);
    ASSERT_TRUE(t.result.usable()) << t.result.reason;
    EXPECT_EQ(t.result.verdict, LvtVerdict::kGood) << t.result.reason;
    // The floor under the placements: its tilt in the estimated frame, as a reflector survey
    // needs it (docs/tracker.md, "Reflections"), to what the floor's relief allows (+-3 mm
    // under placements 2.9 m apart: up to 2 mrad; 1.1-1.6 mrad seen), and much better than
    // the first placement's table axis alone (4.6 mrad seen).
    std::printf("trial %d: floor up from the placements %.2f mrad off, the frame's y axis %.2f\n",
                trial,
                t.floor_fit_error_rad * 1e3,
                t.floor_assumed_error_rad * 1e3);
    EXPECT_LT(t.floor_fit_error_rad, 2.5e-3);
    EXPECT_LT(t.floor_fit_error_rad, 0.5 * t.floor_assumed_error_rad);
    LvtOptions fixed;
    fixed.refine_structure = false;
    const Trial f = RunTrial(spec, fixed);
    std::printf(
        "trial %d: refined rms %.3f SU, markers moved %.2f mm rms (max %.2f), worst marker "
        "error vs truth %.2f mm; nominal structure rms %.3f SU (%s)\n",
        trial,
        t.result.rms_su,
        t.result.structure.rms_change_m * 1e3,
        t.result.structure.max_change_m * 1e3,
        t.structure_error_m * 1e3,
        f.result.rms_su,
        ToString(f.result.verdict));
    // The as-built markers are up to ~9 mm off nominal (table 4.2; up to ~3 mm once their
    // best fit to nominal is taken out); after refinement the worst is the scale share
    // (0.076 % of 0.6 m ~ 0.45 mm) plus noise.
    EXPECT_GT(t.result.structure.max_change_m, 2e-3);
    EXPECT_LT(t.structure_error_m, 1.2e-3);
    EXPECT_LT(t.result.rms_su, 0.6 * f.result.rms_su);
    // The intensity bias (3.3.1) stays in the images and moves M_cm by a few mrad.
    for (const auto& e : t.errors) {
      EXPECT_LT(e.segment<3>(0).norm(), 5e-3);
      EXPECT_LT(e.segment<3>(6).norm(), 5e-3);
      EXPECT_LT(e.segment<3>(9).norm(), 1.5e-2);
    }
  }
}

// The scale is what the camera data cannot give: with the two circles' diameters measured on
// the as-built structure instead of the nominal size, the refined markers match the truth to
// the noise and the global-to-mirror positions lose the scale error.
TEST(LvtVirtualLab, MeasuredDiametersFixTheScale) {
  sim::LabSpec spec = LoadLab();
  spec.calibration.frames_per_observation = 30;
  SwitchOffBackgroundAndFloorReflections(spec);
  Misalign(spec, 901);
  const Trial nominal_size = RunTrial(spec, LvtOptions{});
  const Trial measured = RunTrial(spec, LvtOptions{}, true);
  ASSERT_TRUE(nominal_size.result.usable()) << nominal_size.result.reason;
  ASSERT_TRUE(measured.result.usable()) << measured.result.reason;
  EXPECT_TRUE(measured.result.structure.scale_from_distances);
  EXPECT_FALSE(nominal_size.result.structure.scale_from_distances);
  double x_om_nominal = 0.0;
  double x_om_measured = 0.0;
  for (size_t u = 0; u < measured.errors.size(); ++u) {
    x_om_nominal = std::max(x_om_nominal, nominal_size.errors[u].segment<3>(9).norm());
    x_om_measured = std::max(x_om_measured, measured.errors[u].segment<3>(9).norm());
  }
  std::printf(
      "scale from nominal size: structure scale error %.4f %%, worst marker error %.2f mm, "
      "worst x_om error %.2f mm; from measured diameters: %.4f %%, %.2f mm, %.2f mm\n",
      nominal_size.structure_scale_error * 100.0,
      nominal_size.structure_error_m * 1e3,
      x_om_nominal * 1e3,
      measured.structure_scale_error * 100.0,
      measured.structure_error_m * 1e3,
      x_om_measured * 1e3);
  // Table 4.2's as-built structure is 0.076 % larger than nominal.
  EXPECT_LT(nominal_size.structure_scale_error, -5e-4);
  EXPECT_GT(nominal_size.structure_scale_error, -1e-3);
  EXPECT_LT(std::abs(measured.structure_scale_error),
            0.25 * std::abs(nominal_size.structure_scale_error));
  // Same data, same fit quality: the scale does not change a single image.
  EXPECT_NEAR(measured.result.rms_su, nominal_size.result.rms_su, 0.01);
}

// Issue 10 item 6: in the lab as configured (centroid bias 3.3.1, as-built structure, encoder
// error) M_cm comes out ~3 mrad and x_om ~1 cm off, about ten sigma, yet the fit looks good
// (0.72 SU, under the 1.5 SU of "marginal"). The run measured its own image noise (the scatter
// of the averaged frames): stated, the residuals are 1.8 times it, which says that the images
// carry an error the model does not, and the verdict must say so. The same lab without those
// effects, its noise stated the same way, stays good.
TEST(LvtVirtualLab, BiasedLabIsNotRatedGoodWhenItsImageNoiseIsStated) {
  const sim::LabSpec base = LoadLab();
  sim::LabSpec biased = base;
  biased.calibration.frames_per_observation = 30;
  SwitchOffBackgroundAndFloorReflections(biased);
  Misalign(biased, 900);
  const Trial b = RunTrial(biased, LvtOptions{}, false, true);
  ASSERT_TRUE(b.result.usable()) << b.result.reason;
  double rot = 0.0;
  double pos = 0.0;
  for (const auto& e : b.errors) {
    rot = std::max(rot, e.segment<3>(0).norm());
    pos = std::max(pos, e.segment<3>(9).norm());
  }
  std::printf(
      "biased lab: rms %.3f SU, measured image noise %.3f SU (ratio %.2f), M_cm error "
      "%.2f mrad, x_om error %.1f mm, verdict %s: %s\n",
      b.result.rms_su,
      b.noise_of_mean_su,
      b.result.rms_su / b.noise_of_mean_su,
      rot * 1e3,
      pos * 1e3,
      ToString(b.result.verdict),
      b.result.reason.c_str());
  EXPECT_EQ(b.result.verdict, LvtVerdict::kMarginal);
  EXPECT_NE(b.result.reason.find("stated image noise"), std::string::npos) << b.result.reason;

  sim::LabSpec clean = base;
  clean.calibration.frames_per_observation = 30;
  SwitchOffUnmodelled(clean);
  Misalign(clean, 900);
  LvtOptions off;
  off.harmonic = HarmonicMode::kOff;
  const Trial c = RunTrial(clean, off, false, true);
  ASSERT_TRUE(c.result.usable()) << c.result.reason;
  std::printf("clean lab: rms %.3f SU, measured image noise %.3f SU (ratio %.2f), verdict %s\n",
              c.result.rms_su,
              c.noise_of_mean_su,
              c.result.rms_su / c.noise_of_mean_su,
              ToString(c.result.verdict));
  EXPECT_EQ(c.result.verdict, LvtVerdict::kGood) << c.result.reason;
}

}  // namespace
}  // namespace lvt::calibration
