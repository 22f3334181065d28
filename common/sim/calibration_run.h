// What a calibration session in the virtual lab collects (thesis 4.2.1 plotter run; 6.2.2
// structure placements x table angles x mirror angles), with every observation the average
// of many frames. The result maps one to one onto io/calibration_data.h rows (the tool that
// writes files does the mapping; sim does no file I/O).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sim/lab.h"

namespace lvt::sim {

struct AveragedImage {
  Eigen::Vector2d mean_su = Eigen::Vector2d::Zero();
  Eigen::Vector2d std_su = Eigen::Vector2d::Zero();
  double intensity = 0.0;
  int samples = 0;
};

struct PlotterRecord {
  int unit_id = 0;
  int distance_index = 0;
  double nominal_distance_m = 0.0;
  int node_i = 0;
  int node_j = 0;
  Eigen::Vector2d target_m = Eigen::Vector2d::Zero();
  AveragedImage image;
};

// One position of the 3.3.1 intensity run read through one filter.
struct PlotterFilterRecord {
  int unit_id = 0;
  int node_i = 0;  // 0..filter_grid_nodes-1, along plotter x
  int node_j = 0;
  Eigen::Vector2d target_m = Eigen::Vector2d::Zero();
  int filter_index = 0;  // into spec().plotter.filter_transmissions
  double transmission = 1.0;
  AveragedImage image;
};

struct LvtRecord {
  int unit_id = 0;
  int placement = 0;
  std::int64_t table_step = 0;
  std::int64_t encoder_count = 0;  // mean reading over the frames, rounded
  int marker_index = 0;            // 1..16, the structure's own numbering (table 4.2)
  AveragedImage image;
};

struct PlacementRecord {
  int placement = 0;
  Eigen::Matrix3d global_from_structure_rotation = Eigen::Matrix3d::Identity();  // step 0
  Eigen::Vector3d global_from_structure_translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d table_axis_direction = Eigen::Vector3d::UnitZ();
};

// A distance the lab measured on the as-built structure, between two LED emission centres
// (spec().calibration.measured_distances), with the measurement's own error.
struct DistanceRecord {
  int marker_a = 0;  // 1..16, as LvtRecord::marker_index
  int marker_b = 0;
  double distance_m = 0.0;
  double std_m = 0.0;
};

struct CalibrationRunOptions {
  bool plotter = true;
  bool plotter_filter = true;  // the 3.3.1 intensity run (with the plotter run)
  bool lvt = true;
  // A marker is reported only if detected in at least this fraction of the frames: a
  // flickering marker (edge of the field, grazing angle) is not a usable observation.
  double min_detected_fraction = 0.5;
};

struct CalibrationRun {
  int frames_per_observation = 0;
  std::vector<PlotterRecord> plotter;
  std::vector<PlotterFilterRecord> plotter_filter;
  std::vector<LvtRecord> lvt;
  std::vector<PlacementRecord> placements;
  std::vector<DistanceRecord> distances;  // with the LVT run
};

// Runs the protocol of spec().calibration on the lab (drives the servos with a simple
// position loop on the encoder, as the calibrator would). Leaves the lab with the structure
// removed, the plotter unmounted and subjects off.
CalibrationRun RunCalibration(Lab& lab, const CalibrationRunOptions& options);

// Physical mirror angle that points the unit's virtual camera at a point (horizontal aim).
double AimAngle(const MirrorUnit& unit, const Eigen::Vector3d& target_m);

// Default placements when the lab config lists none: five spread over the area in front of
// the units, facing the units' centroid (6.2.2 used five).
std::vector<PlacementSpec> DefaultPlacements(const LabSpec& spec);

}  // namespace lvt::sim
