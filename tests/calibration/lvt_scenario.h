// LVT calibration scenarios for tests and benchmarks: units and structure placements laid out
// as in the thesis (6.2.2, figure 6.4), images made by physical reflection (physical_lab.h).
//
// The data come from the physical model only: the structure turns about its physical table
// axis (Eigen, not the solver's StructurePointAtTableAngle), the mirror turns about its
// physical axis, images are reflections across the physical mirror plane. calibration:: code
// appears only in the types of the problem handed to the solver and in the truth models
// (UnitFromPhysical, checked against these images in calibration/mirror_model), never in an
// observation.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <utility>
#include <vector>

#include "calibration/lvt_calibration.h"
#include "physical_lab.h"

namespace lvt::calibration::testing {

// How the encoder readings are reported to the solver.
enum class EncoderReadout {
  kContinuous,  // as the rig's counter accumulates them (here within about +-40 deg of zero)
  kAbsolute,    // an absolute encoder's 0 .. counts_per_rev - 1: angles in [0, 2 pi)
  kSigned,      // angles in (-pi, pi]
};

struct ScenarioOptions {
  int num_units = 2;
  int num_placements = 5;
  std::vector<double> table_angles_rad = {Deg(-30.0), 0.0, Deg(30.0)};
  std::vector<double> mirror_offsets_rad = {Deg(-3.0), 0.0, Deg(3.0)};
  double noise_su = 0.3;
  double principal_distance_su = 7600.0;  // 4096 SU over a ~30 deg field
  UnitLayout layout;                      // misalignment ranges
  double outlier_fraction = 0.0;          // gross errors (reflections), 20-80 SU
  double harmonic_amplitude_rad = 0.0;
  int harmonic_cycles = 1;
  EncoderErrorForm harmonic_form = EncoderErrorForm::kAngleCorrection;
  // Placements on a ring around the lab centre instead of in front of the units (wide
  // mirror-angle span, so that the encoder harmonic is observable).
  bool ring = false;

  // The options below draw from their own random stream, so that leaving them at their
  // defaults reproduces the scenarios the tests were written against.
  //
  // Random error of each encoder reading about the physical angle (one reading per unit,
  // placement, table angle and mirror angle: the rig re-aims the mirror after each table step,
  // as sim::RunCalibration does), told to the solver as LvtUnitSetup::encoder_sigma_rad.
  double encoder_noise_rad = 0.0;
  EncoderReadout readout = EncoderReadout::kContinuous;
  // Moves every unit's encoder zero so that its readings lie around this angle.
  double encoder_reading_centre_rad = 0.0;
  // The real structure: the nominal markers plus N(0, as_built_error_m) per axis; the solver is
  // given the nominal ones. Its table axis is tilted by table_axis_tilt_rad about structure x.
  double as_built_error_m = 0.0;
  double table_axis_tilt_rad = 0.0;
  // Distances measured on the real structure (marker index pairs) with N(0, distance_std_m)
  // error, handed to the solver with that standard deviation.
  std::vector<std::pair<int, int>> measured_distances;
  double distance_std_m = 0.0;
};

// The eight diameters of the thesis structure's two circles (opposite markers, table 4.2
// numbers 1-5, 2-6, ..., 12-16), as marker indices.
inline std::vector<std::pair<int, int>> ThesisDiameters() {
  return {{0, 4}, {1, 5}, {2, 6}, {3, 7}, {8, 12}, {9, 13}, {10, 14}, {11, 15}};
}

struct LvtScenario {
  LvtProblem problem;
  std::vector<PhysicalUnit> physical;
  std::vector<UnitModel> truth;
  std::vector<geometry::RigidTransform> truth_placements;
  std::vector<Eigen::Vector3d> as_built;  // the real structure's markers, structure frame
};

inline double WrapReading(double angle, EncoderReadout readout) {
  if (readout == EncoderReadout::kContinuous) return angle;
  double a = std::fmod(angle, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  if (readout == EncoderReadout::kSigned && a > kPi) a -= 2.0 * kPi;
  return a;
}

inline LvtScenario MakeLvtScenario(unsigned seed, const ScenarioOptions& so) {
  std::mt19937 rng(seed);
  std::mt19937 aux(seed * 2654435761u + 97u);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::uniform_real_distribution<double> unit01(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  // A distribution keeps the second value of each pair it draws: one per stream.
  std::normal_distribution<double> aux_gauss(0.0, 1.0);
  LvtScenario sc;
  sc.problem.structure_markers = ThesisStructure();
  sc.problem.num_placements = so.num_placements;
  for (const Eigen::Vector3d& n : sc.problem.structure_markers) {
    sc.as_built.push_back(n + so.as_built_error_m *
                                  Eigen::Vector3d(aux_gauss(aux), aux_gauss(aux), aux_gauss(aux)));
  }
  for (const auto& [a, b] : so.measured_distances) {
    const double measured =
        (sc.as_built[a] - sc.as_built[b]).norm() + so.distance_std_m * aux_gauss(aux);
    sc.problem.structure_distances.push_back({a, b, measured, so.distance_std_m});
  }
  const Eigen::Vector3d table_axis =
      Eigen::AngleAxisd(so.table_axis_tilt_rad, Eigen::Vector3d::UnitX()) *
      Eigen::Vector3d::UnitY();
  const double spacing = so.num_units <= 2 ? 3.0 : 2.0;
  for (int u = 0; u < so.num_units; ++u) {
    UnitLayout layout = so.layout;
    layout.camera_centre = Eigen::Vector3d((u - (so.num_units - 1) / 2.0) * spacing, 0.0, 0.0);
    PhysicalUnit phys = MakeUnit(rng, layout);
    phys.encoder_offset_rad -= so.encoder_reading_centre_rad;
    phys.principal_distance_su = so.principal_distance_su;
    phys.harmonic_form = so.harmonic_form;
    phys.harmonic_amplitude_rad = so.harmonic_amplitude_rad;
    phys.harmonic_cycles = so.harmonic_cycles;
    phys.harmonic_phase_rad = 3.0 * sym(rng);
    sc.physical.push_back(phys);
    // The model's reference orientation is where the encoder reads zero (the gauge).
    UnitModel truth = UnitFromPhysical(phys.camera,
                                       phys.axis_direction,
                                       phys.mirror_origin,
                                       PhysicalNormal(phys, phys.encoder_offset_rad));
    // The model adds c cos(k r) + s sin(k r) to the reading r. The correction form is that
    // with c = A sin(phase), s = A cos(phase); a reading error A sin(k psi + phase) is undone,
    // to first order in A, by its negative.
    const double sign = phys.harmonic_form == EncoderErrorForm::kAngleCorrection ? 1.0 : -1.0;
    truth.encoder_harmonic_cycles = phys.harmonic_cycles;
    truth.encoder_harmonic_sin_rad =
        sign * phys.harmonic_amplitude_rad * std::cos(phys.harmonic_phase_rad);
    truth.encoder_harmonic_cos_rad =
        sign * phys.harmonic_amplitude_rad * std::sin(phys.harmonic_phase_rad);
    sc.truth.push_back(truth);
    LvtUnitSetup setup;
    setup.unit_id = u + 1;
    setup.principal_distance_su = so.principal_distance_su;
    setup.encoder_sigma_rad = so.encoder_noise_rad;
    sc.problem.units.push_back(setup);
  }
  for (int p = 0; p < so.num_placements; ++p) {
    Eigen::Vector3d centre;
    if (so.ring) {
      const double azimuth = 2.0 * kPi * p / so.num_placements;
      centre = Eigen::Vector3d(4.0 * std::sin(azimuth), 0.3, 4.0 * std::cos(azimuth));
    } else if (p == 0) {
      centre = Eigen::Vector3d(0.0, 0.3, 4.0);
    } else {
      centre = Eigen::Vector3d(2.0 * sym(rng), 0.1 + 0.4 * unit01(rng), 3.2 + 2.3 * unit01(rng));
    }
    // Structure y up, its marker side (-z_s) towards the units, roughly level.
    const double yaw = std::atan2(centre.x(), centre.z()) + Deg(15.0) * sym(rng);
    geometry::RigidTransform gp;
    gp.rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                  RandomSmallRotation(rng, Deg(1.0));
    gp.translation = centre;
    sc.truth_placements.push_back(gp);
  }
  sc.problem.reference_placement = 0;
  sc.problem.global_from_reference_structure = sc.truth_placements[0];

  for (int u = 0; u < so.num_units; ++u) {
    const PhysicalUnit& phys = sc.physical[u];
    for (int p = 0; p < so.num_placements; ++p) {
      const double centre_encoder = EncoderPointingAt(phys, sc.truth_placements[p].translation);
      for (double offset : so.mirror_offsets_rad) {
        // Encoder readings are integer counts (655360 per revolution).
        const double counts = std::round((centre_encoder + offset) / (2.0 * kPi) * 655360.0);
        const double encoder = counts * 2.0 * kPi / 655360.0;
        for (double table : so.table_angles_rad) {
          const double angle = PhysicalAngle(phys, encoder) + so.encoder_noise_rad * aux_gauss(aux);
          const Eigen::Matrix3d turn = Eigen::AngleAxisd(table, table_axis).toRotationMatrix();
          for (int m = 0; m < static_cast<int>(sc.as_built.size()); ++m) {
            const geometry::RigidTransform& gp = sc.truth_placements[p];
            const Eigen::Vector3d x = gp.rotation * (turn * sc.as_built[m]) + gp.translation;
            const auto uv = ObserveThroughMirror(phys, angle, x);
            if (!uv) continue;
            LvtObservation o;
            o.unit = u;
            o.placement = p;
            o.table_angle_rad = table;
            o.encoder_angle_rad = WrapReading(encoder, so.readout);
            o.marker = m;
            const double sigma = so.noise_su / so.principal_distance_su;
            o.normalized = *uv + sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
            if (so.outlier_fraction > 0.0 && unit01(rng) < so.outlier_fraction) {
              const double gross = (20.0 + 60.0 * unit01(rng)) / so.principal_distance_su;
              o.normalized += gross * Eigen::Vector2d(sym(rng), sym(rng)).normalized();
            }
            sc.problem.observations.push_back(o);
          }
        }
      }
    }
  }
  return sc;
}

// Error of an estimate against the truth in the parameterisation of LvtUnitResult::covariance.
inline Eigen::Matrix<double, kUnitParameterCount, 1> UnitError(const UnitModel& truth,
                                                               const UnitModel& est) {
  Eigen::Matrix<double, kUnitParameterCount, 1> e;
  const Eigen::AngleAxisd wcm(Eigen::Matrix3d(truth.M_cm * est.M_cm.transpose()));
  const Eigen::AngleAxisd wom(Eigen::Matrix3d(truth.M_om * est.M_om.transpose()));
  e.segment<3>(0) = wcm.angle() * wcm.axis();
  e.segment<3>(3) = truth.x_cm - est.x_cm;
  e.segment<3>(6) = wom.angle() * wom.axis();
  e.segment<3>(9) = truth.x_om - est.x_om;
  e(12) = truth.gamma_rad - est.gamma_rad;
  e(13) = truth.encoder_harmonic_cos_rad - est.encoder_harmonic_cos_rad;
  e(14) = truth.encoder_harmonic_sin_rad - est.encoder_harmonic_sin_rad;
  return e;
}

// e^T C^-1 e over the first n unit parameters (13: without the encoder harmonic): chi-square
// with n degrees of freedom when the covariance is right.
inline double UnitChiSquare(
    const Eigen::Matrix<double, kUnitParameterCount, 1>& e,
    const Eigen::Matrix<double, kUnitParameterCount, kUnitParameterCount>& c,
    int n = 13) {
  const Eigen::VectorXd head = e.head(n);
  return head.dot(Eigen::MatrixXd(c.topLeftCorner(n, n)).ldlt().solve(head));
}

}  // namespace lvt::calibration::testing
