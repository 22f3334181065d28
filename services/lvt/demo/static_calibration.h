// The static map's first half (docs/demo.md, "Static map", steps 1-2), in process: the lab
// config read twice, as the product does, and the calibrations from a calibration run in
// the virtual lab. The [sim] truth builds the lab and scores the results; the measuring
// side sees only what a real lab has: raw SELSPOT points, encoder counts, the lab config and
// the nominal structure geometry of its [[body]] "structure".
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/intensity_calibration.h"
#include "calibration/internal_calibration.h"
#include "calibration/lvt_calibration.h"
#include "calibration/mirror_model.h"
#include "config/lab_config.h"
#include "demo/demo.h"
#include "demo/report.h"
#include "geometry/rigid_transform.h"
#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "sim/spec.h"

namespace lvt::demo {

// The lab as both sides read it: runtime's view (what every service reads: units, encoder
// counts per revolution, the [[body]] list) and the [sim] physical truth.
struct StaticLab {
  config::LabConfig config = {};
  sim::LabSpec spec = {};
  std::map<int, Eigen::Vector3d> structure_nominal = {};  // marker id -> structure frame, m
};

// Nothing with `error` (exit code 2) when the lab cannot be used for the map.
std::optional<StaticLab> LoadStaticLab(const DemoOptions& options, std::string& error);

// A unit as the measuring side knows it after calibration: internal table and principal
// distance (4.2.1) and the LVT unit model (5.3).
struct MeasuredUnit {
  int unit_id = 0;
  double counts_per_rev = 0.0;  // from the lab config (runtime), not the [sim] truth
  calibration::InternalCalibrationResult internal = {};
  // From the filter run (3.3.1); empty when the run had none or it failed.
  calibration::IntensityCalibrationResult intensity = {};
  // What the calibration and the map subtract from raw images (null: nothing).
  const photogrammetry::IntensityCorrectionTable* IntensityTable() const {
    return use_intensity && intensity.ok ? &intensity.table : nullptr;
  }
  bool use_intensity = false;
  calibration::UnitModel model = {};
};

struct StaticCalibration {
  bool intensity_correction = false;  // StaticMapOptions::intensity_correction, set by the caller
  sim::CalibrationRun run = {};
  std::map<int, MeasuredUnit> units = {};
  calibration::LvtCalibrationResult lvt = {};
};

// The calibration run, then per unit the internal calibration and the LVT calibration of
// every unit together; progress on stdout. False with `error` (exit code 1) when a step
// fails; a rejected LVT calibration is not a failure here (`lvt.usable()` says it).
// `thesis_method`: as StaticMapOptions::thesis_calibration.
bool CalibrateInProcess(sim::Lab& lab,
                        const StaticLab& static_lab,
                        bool thesis_method,
                        const Stopwatch& clock,
                        StaticCalibration& out,
                        std::string& error);

// A unit's estimated parameters against the truth: M_cm, x_cm and gamma are frame free;
// M_om and x_om are compared in the estimated global frame (`sim_from_estimated`, the
// scoring datum). Each unit's line is printed as it is compared.
struct UnitParameterErrors {
  int unit_id = 0;
  double rms_su = 0.0;
  double principal_distance_su = 0.0;
  double internal_residual_rms_su = 0.0;
  double M_cm_error_deg = 0.0;
  double x_cm_error_mm = 0.0;
  double M_om_error_deg = 0.0;
  double x_om_error_mm = 0.0;
  double gamma_error_deg = 0.0;
};
std::vector<UnitParameterErrors> CompareWithTruth(
    const sim::Lab& lab,
    const StaticCalibration& calibration,
    const geometry::RigidTransform& sim_from_estimated);

}  // namespace lvt::demo
