// A calibration plan (docs/calibrator.md, "Plans"): the procedure `lvt-calibrator` runs over
// DDS, as a TOML file a lab keeps beside its lab config (deploy/plans/). Read without DDS so that
// `lvt calibrate` and tests can check a plan before anything starts.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "config/config_error.h"

namespace lvt::calibrator {

// A distance measured on the as-built structure between two LED centres (caliper or tape): the
// scale no camera sees (docs/calibration-data.md, [structure_distances]).
struct MeasuredDistance {
  int marker_a = 0;  // LED ids, as the structure [[body]]'s marker_ids
  int marker_b = 0;
  double distance_m = 0.0;
  double std_m = 0.0;
};

// How each mirror finds the structure at a new placement: a GOTO scan over its travel in
// steps smaller than the camera's 30 deg field, then secant steps that bring the structure's
// image centroid to the detector centre (the LVT analogue of the operator aiming the mirror).
struct AcquirePlan {
  double scan_step_rad = 0.349;   // 20 deg
  double scan_margin_rad = 0.05;  // kept from the soft limits
  int min_markers = 8;            // structure markers a unit must see to call it found
  int frames = 3;                 // frames looked at per scan angle
  double probe_rad = 0.0349;      // 2 deg: the step that measures d(centroid)/d(angle)
  double centred_su = 40.0;       // done when the centroid is this close along the motion
  int max_centring_steps = 4;
};

// kind "lvt": the LVT run of thesis 5.3 / 6.2.2: the structure at each placement, turned to
// each table angle, each mirror at each offset from aiming at it, `frames_per_step` frames
// averaged per observation (300 in thesis 4.2.3).
// kind "verify": the test of the calibration of 6.2.2 (figures 6.4-6.11): the structure at each
// placement as placed, every mirror aimed at it and held, `frames_per_step` of the tracker's
// poses of it averaged.
struct CalibrationPlan {
  std::filesystem::path path;  // the file it was read from
  std::string name;
  std::string kind = "lvt";  // "lvt" or "verify" (docs/calibrator.md)
  std::string description;
  int frames_per_step = 100;
  double min_detected_fraction = 0.5;  // a marker seen in fewer frames is no observation
  double settle_s = 0.1;               // after the mirror reports in_position
  double step_timeout_s = 20.0;        // a mirror or rig that does not arrive by then fails the run
  std::string structure_body = "structure";  // the lab config [[body]] with its nominal geometry
  std::int64_t table_steps_per_rev = 36000;  // the rotary table's resolution (thesis 5.3)
  std::vector<int> placements;  // rig placement indices; the first defines the global frame
  std::vector<double> table_angles_rad;
  std::vector<double> mirror_offsets_rad;
  std::vector<MeasuredDistance> distances;
  AcquirePlan acquire;
  // Verdicts of `lvt calib lvt` that are published (UnitCalibration); others are kept on disk.
  std::vector<std::string> publish_verdicts = {"good"};
  // How well every unit's parameters must be determined (one sigma, from the solve's
  // covariance) to be published: a plan with too few placements fits the images as well as a
  // good one but leaves the units' poses unknown to centimetres (docs/calibrator.md).
  double max_rotation_sigma_rad = 0.002;
  double max_position_sigma_m = 0.010;
  double max_gamma_sigma_rad = 0.001;
  std::string harmonic = "auto";  // `lvt calib lvt --harmonic`
  int harmonic_cycles = 1;        // `lvt calib lvt --harmonic-cycles`

  int steps() const {
    return static_cast<int>(placements.size() * table_angles_rad.size() *
                            mirror_offsets_rad.size());
  }
};

struct PlanResult {
  CalibrationPlan plan;
  std::vector<config::ConfigError> errors;  // every problem, with key path and line
  bool usable() const { return errors.empty(); }
  std::string ErrorText() const;
};

PlanResult LoadPlan(const std::filesystem::path& path);
PlanResult ParsePlan(const std::string& text, const std::filesystem::path& source_name);

}  // namespace lvt::calibrator
