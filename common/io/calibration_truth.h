// The truth beside a simulated calibration-data file (docs/calibration-data.md, "Truth").
//
// JSON, written by `lvt sim calibration-data` next to the observations so that a test can
// compare what a calibration recovered with what the virtual lab had built. Software under
// test must never read it to compute a result.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "io/calibration_data.h"

namespace lvt::io {

// A sample of the camera's true image-plane error at one ideal (distortion-free pinhole)
// image point: raw = ideal + distortion (no intensity bias included; that is listed apart).
struct DistortionSample {
  Eigen::Vector2d ideal_su = Eigen::Vector2d::Zero();
  Eigen::Vector2d distortion_su = Eigen::Vector2d::Zero();
};

struct UnitTruth {
  int unit_id = 0;
  // Real camera, thesis eq. 2.4: x_c = camera_from_global (x_o - camera_centre_m).
  Eigen::Matrix3d camera_from_global = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_centre_m = Eigen::Vector3d::Zero();
  double principal_distance_su = 0.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Zero();
  // Physical mirror drive in global coordinates: the rotation axis as a line (unit
  // direction, positive rotation by the right-hand rule) and the mirror plane at physical
  // angle zero (a point on the reflecting surface and its unit normal into real space).
  Eigen::Vector3d axis_point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_direction = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d mirror_point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d mirror_normal = Eigen::Vector3d::UnitX();
  // The same unit in the thesis' parameters (5.8, 5.9, 5.17-5.20) with the reference
  // orientation at physical angle zero, which is also where the ideal encoder reads 0:
  // x_m = M_cm (x_c - x_cm), x_m = M_om (x_o - x_om), M_Theta = M_gamma M_theta M_gamma^-1.
  Eigen::Matrix3d M_cm = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_cm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d M_om = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_om = Eigen::Vector3d::Zero();
  double gamma_rad = 0.0;
  // Encoder: periodic error amplitude (rad), cycles per revolution, phase (rad), noise std.
  double encoder_periodic_amplitude_rad = 0.0;
  int encoder_periodic_cycles_per_rev = 0;
  double encoder_periodic_phase_rad = 0.0;
  double encoder_noise_std_rad = 0.0;
  // The plotter bed pose per plotter distance: x_c = camera_from_plotter_rotation x_p +
  // camera_from_plotter_translation_m (x_p in the plotter frame of [plotter]).
  std::vector<Eigen::Matrix3d> camera_from_plotter_rotation;
  std::vector<Eigen::Vector3d> camera_from_plotter_translation_m;
  // True distortion on a grid of ideal image points.
  std::vector<DistortionSample> distortion;
};

// One structure placement: structure frame to global at table step 0, and the table axis.
struct PlacementTruth {
  int placement = 0;
  Eigen::Matrix3d global_from_structure_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d global_from_structure_translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d table_axis_direction = Eigen::Vector3d::UnitZ();
};

struct CalibrationTruth {
  std::string lab_name;
  std::uint64_t seed = 0;
  std::vector<UnitTruth> units;
  // As built (manufacturing error included), structure frame, m.
  std::vector<StructureMarker> structure_true;
  std::vector<PlacementTruth> placements;
  // The virtual lab's effects switched off for the run (sim/effects.h names; optional in the
  // file, empty when none were).
  std::vector<std::string> effects_switched_off;
};

std::string FormatCalibrationTruth(const CalibrationTruth& truth);
IoStatus WriteCalibrationTruth(const CalibrationTruth& truth, const std::filesystem::path& path);
struct CalibrationTruthResult {
  CalibrationTruth truth;
  IoStatus status;
  bool usable() const { return status.ok; }
};
CalibrationTruthResult ReadCalibrationTruth(const std::filesystem::path& path);
CalibrationTruthResult ParseCalibrationTruth(std::string_view text, std::string_view source_name);

}  // namespace lvt::io
