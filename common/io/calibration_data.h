// The calibration-data file: what a calibration run collects (docs/calibration-data.md).
//
// One text file of CSV sections. It carries the observations a calibration needs and
// nothing of the truth: the X-Y plotter run for the internal calibration (thesis 4.2.1,
// 51 x 51 grid at two plotter distances) and the LVT run for the camera-to-mirror and
// global-to-mirror transforms (5.3: structure placements x table steps x mirror encoder
// counts, frames averaged). A simulator or a real rig writes it; `lvt calib internal` and
// `lvt calib lvt` read it. The truth of a simulated run lives in a separate JSON file
// (io/calibration_truth.h) so that a solver can never read it by accident.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/mirror_model.h"

namespace lvt::io {

// Outcome of a read or write. A failed read names the file, the 1-based line and column
// of the first offending field (0 when the error is not tied to a position, e.g. a file
// that cannot be opened or a missing section) and what was wrong.
struct IoStatus {
  bool ok = true;
  std::string file;
  int line = 0;
  int column = 0;
  std::string message;

  bool usable() const { return ok; }
  // "file:line:column: message" (line/column omitted when 0), or "ok".
  std::string ToString() const;

  static IoStatus Ok() { return {}; }
  static IoStatus Error(std::string file, int line, int column, std::string message);
};

// Version 2 added the optional [structure_distances] section; version 1 files (without it)
// are still read.
inline constexpr int kCalibrationDataFormatVersion = 2;

// Header metadata: [metadata] section, one `key,value` row each.
struct CalibrationMetadata {
  int format_version = kCalibrationDataFormatVersion;
  std::string lab_name;
  // Who wrote the file, e.g. "lvt sim calibration-data 0.1.0" or a rig program's name.
  std::string generator;
  // Seed of the simulated run (0 for hardware runs).
  std::uint64_t seed = 0;
  // Rotary table of the calibration structure: steps per revolution (36000 in the thesis
  // rig) and the number of camera frames averaged into each observation (300 in 4.2.3).
  std::int64_t table_steps_per_rev = 36000;
  int frames_per_observation = 0;
  // Where the nominal structure geometry in [structure] comes from.
  std::string structure_reference;
  // Any other key, kept so that a reader round-trips what it does not understand.
  std::map<std::string, std::string> extra;
};

// [units] section: one row per camera/mirror unit taking part.
struct UnitInfo {
  int unit_id = 0;
  std::string camera;
  // The encoder's nominal counts per revolution: mirror_angle_rad = 2 pi count / this.
  std::int64_t encoder_counts_per_rev = calibration::kThesisEncoderCountsPerRev;
  double frame_rate_hz = 0.0;
};

// [structure] section: nominal (as designed) marker positions of the calibration structure,
// in the structure frame (m): origin at the top centre of the central post, on the table's
// rotation axis; y along the rotation axis, up; z the marker-plane normal (thesis table 4.2
// convention: all markers at z = -0.1025 m).
struct StructureMarker {
  int marker_id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
};

// [structure_distances] section (optional): distances between pairs of structure markers
// measured on the real structure (caliper, tape), with the measurement's standard deviation.
// The cameras cannot see the structure's scale (a similarity of the whole world leaves every
// image unchanged); these distances give it to the LVT calibration (docs/calibration.md).
struct StructureDistance {
  int marker_a = 0;  // as in [structure]
  int marker_b = 0;
  double distance_m = 0.0;
  double std_m = 0.0;  // of the measurement, >= 0
};

// [plotter] section: one row per unit x plotter distance x grid node where the marker was
// seen. The camera looks straight at the plotter bed (no mirror: internal calibration is of
// the camera alone, 4.2.1); the target is the plotter's LED at (target_x, target_y) in the
// plotter's own frame: x, y in the bed plane, nominally parallel to the camera's x_c, y_c
// (4.2.1 aligns the bed perpendicular to z_c), origin where the principal axis was aligned,
// z = x cross y, pointing away from the camera.
struct PlotterObservation {
  int unit_id = 0;
  int distance_index = 0;           // 0, 1, ... one per plotter displacement d_p, d_p'
  double nominal_distance_m = 0.0;  // nominal camera-to-bed distance of that displacement
  int node_i = 0;                   // grid column 0..50 (plotter x)
  int node_j = 0;                   // grid row 0..50 (plotter y)
  Eigen::Vector2d target_m = Eigen::Vector2d::Zero();      // commanded plotter x, y (m)
  Eigen::Vector2d image_su = Eigen::Vector2d::Zero();      // mean raw u, v (SU, 0..4095)
  Eigen::Vector2d image_std_su = Eigen::Vector2d::Zero();  // sample std of u, v (SU)
  double intensity = 0.0;                                  // mean 4-bit intensity (0..15)
  int sample_count = 0;  // frames in which the marker was detected (>= 1)
};

// [plotter_filter] section (optional): the intensity run of 3.3.1. At a coarser grid of
// plotter positions on the first plotter distance, the LED read through a variable-density
// filter of each transmission (1 = unfiltered, the plotter run's own intensity).
struct PlotterFilterObservation {
  int unit_id = 0;
  int node_i = 0;                                      // grid column (plotter x)
  int node_j = 0;                                      // grid row (plotter y)
  Eigen::Vector2d target_m = Eigen::Vector2d::Zero();  // commanded plotter x, y (m)
  int filter_index = 0;                                // 0, 1, ... one per filter setting
  double transmission = 1.0;                           // (0, 1]
  Eigen::Vector2d image_su = Eigen::Vector2d::Zero();
  Eigen::Vector2d image_std_su = Eigen::Vector2d::Zero();
  double intensity = 0.0;
  int sample_count = 0;
};

// [lvt] section: one row per unit x structure placement x table step x mirror encoder
// count x marker where the marker was seen.
struct LvtObservation {
  int unit_id = 0;
  int placement = 0;               // index of the structure placement on the floor
  std::int64_t table_step = 0;     // rotary table position in steps
  double table_angle_rad = 0.0;    // 2 pi table_step / table_steps_per_rev
  std::int64_t encoder_count = 0;  // mean mirror encoder reading while averaging (rounded)
  double mirror_angle_rad = 0.0;   // 2 pi encoder_count / encoder_counts_per_rev
  int marker_id = 0;               // structure marker id, as in [structure]
  Eigen::Vector2d image_su = Eigen::Vector2d::Zero();
  Eigen::Vector2d image_std_su = Eigen::Vector2d::Zero();
  double intensity = 0.0;
  int sample_count = 0;
};

struct CalibrationData {
  CalibrationMetadata metadata;
  std::vector<UnitInfo> units;
  std::vector<StructureMarker> structure;
  std::vector<StructureDistance> structure_distances;
  std::vector<PlotterObservation> plotter;
  std::vector<PlotterFilterObservation> plotter_filter;
  std::vector<LvtObservation> lvt;
};

struct CalibrationDataResult {
  CalibrationData data;
  IoStatus status;
  bool usable() const { return status.ok; }
};

// Reads and validates (sections present, exact column headers, every field parsed, ids and
// counts in range, every unit and marker id referenced by an observation declared).
CalibrationDataResult ReadCalibrationData(const std::filesystem::path& path);
// Same from text; `source_name` stands for the file name in errors.
CalibrationDataResult ParseCalibrationData(std::string_view text, std::string_view source_name);

// Text of the file. Numbers are written in shortest round-trip form, so the same data gives
// the same bytes and a read of the text gives back exactly the same doubles.
std::string FormatCalibrationData(const CalibrationData& data);
IoStatus WriteCalibrationData(const CalibrationData& data, const std::filesystem::path& path);

}  // namespace lvt::io
