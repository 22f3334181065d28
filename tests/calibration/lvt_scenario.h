// LVT calibration scenarios for tests and benchmarks: units and structure placements laid out
// as in the thesis (6.2.2, figure 6.4), images made by physical reflection (physical_lab.h).
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "calibration/lvt_calibration.h"
#include "physical_lab.h"

namespace lvt::calibration::testing {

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
  // Placements on a ring around the lab centre instead of in front of the units (wide
  // mirror-angle span, so that the encoder harmonic is observable).
  bool ring = false;
};

struct LvtScenario {
  LvtProblem problem;
  std::vector<PhysicalUnit> physical;
  std::vector<UnitModel> truth;
  std::vector<geometry::RigidTransform> truth_placements;
};

inline LvtScenario MakeLvtScenario(unsigned seed, const ScenarioOptions& so) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::uniform_real_distribution<double> unit01(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  LvtScenario sc;
  sc.problem.structure_markers = ThesisStructure();
  sc.problem.num_placements = so.num_placements;
  const double spacing = so.num_units <= 2 ? 3.0 : 2.0;
  for (int u = 0; u < so.num_units; ++u) {
    UnitLayout layout = so.layout;
    layout.camera_centre = Eigen::Vector3d((u - (so.num_units - 1) / 2.0) * spacing, 0.0, 0.0);
    PhysicalUnit phys = MakeUnit(rng, layout);
    phys.principal_distance_su = so.principal_distance_su;
    phys.harmonic_amplitude_rad = so.harmonic_amplitude_rad;
    phys.harmonic_cycles = so.harmonic_cycles;
    phys.harmonic_phase_rad = 3.0 * sym(rng);
    sc.physical.push_back(phys);
    // The model's reference orientation is where the encoder reads zero (the gauge).
    UnitModel truth = UnitFromPhysical(phys.camera,
                                       phys.axis_direction,
                                       phys.mirror_origin,
                                       PhysicalNormal(phys, phys.encoder_offset_rad));
    truth.encoder_harmonic_cycles = phys.harmonic_cycles;
    truth.encoder_harmonic_sin_rad =
        phys.harmonic_amplitude_rad * std::cos(phys.harmonic_phase_rad);
    truth.encoder_harmonic_cos_rad =
        phys.harmonic_amplitude_rad * std::sin(phys.harmonic_phase_rad);
    sc.truth.push_back(truth);
    sc.problem.units.push_back({u + 1, so.principal_distance_su});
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
        const double angle = PhysicalAngle(phys, encoder);
        for (double table : so.table_angles_rad) {
          for (int m = 0; m < static_cast<int>(sc.problem.structure_markers.size()); ++m) {
            const Eigen::Vector3d x = sc.truth_placements[p].Apply(
                StructurePointAtTableAngle(sc.problem.structure_markers[m], table));
            const auto uv = ObserveThroughMirror(phys, angle, x);
            if (!uv) continue;
            LvtObservation o;
            o.unit = u;
            o.placement = p;
            o.table_angle_rad = table;
            o.encoder_angle_rad = encoder;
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

}  // namespace lvt::calibration::testing
