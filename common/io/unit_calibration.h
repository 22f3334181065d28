// The per-unit calibration files (docs/calibration.md "Unit calibration files"):
//   unit<ID>-internal.json  the camera's internal calibration (thesis 4.2.1): principal
//                           distance and point, centre-of-projection estimate, the 51 x 51
//                           correction table with its validity flags, residual statistics;
//   unit<ID>-lvt.json       the unit's LVT calibration (5.3): camera-to-mirror and
//                           global-to-mirror transforms, mirror tilt, encoder model,
//                           covariance, residuals, verdict, and the intrinsics it was solved
//                           with.
// `lvt calib internal` and `lvt calib lvt` write them; the tracker and the calibrator
// services read them. A read never throws: a bad file comes back with an IoStatus naming the
// file and the JSON key (e.g. "correction_table.du_su[3][7]").
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/mirror_model.h"
#include "io/calibration_data.h"  // IoStatus
#include "photogrammetry/camera_model.h"
#include "photogrammetry/intensity_correction.h"
#include "photogrammetry/lut_correction.h"

namespace lvt::io {

inline constexpr int kUnitCalibrationFormatVersion = 1;
inline constexpr const char* kInternalCalibrationFormat = "lvt-internal-calibration";
inline constexpr const char* kLvtUnitCalibrationFormat = "lvt-unit-calibration";

// Residual statistics of image points after correction against the plotter geometry (SU).
struct ResidualStatistics {
  int used = 0;  // points inside the valid part of the table
  double rms_su = 0.0;
  double max_su = 0.0;
  double std_su = 0.0;
};

struct InternalCalibrationFile {
  int unit_id = 0;
  std::string camera;  // as in the lab config / calibration-data [units]; may be empty
  std::string source;  // the calibration-data file it was computed from; may be empty
  double principal_distance_su = 0.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Constant(photogrammetry::kSelspotCentreSu);
  // Centre of projection in the plotter frame of distance index 0 (m) and how well the rays
  // met there (4.2.1 ray convergence).
  Eigen::Vector3d centre_in_plotter_m = Eigen::Vector3d::Zero();
  double ray_convergence_rms_m = 0.0;
  int rays = 0;
  photogrammetry::InternalCorrectionTable table;
  // On the plotter samples the table was built from, and on the thesis-style validation
  // (random plotter positions, not the grid nodes) when the writer ran one.
  ResidualStatistics fit;
  ResidualStatistics validation;
  // The intensity-bias table of 3.3.1, when the calibration data held an intensity run
  // (optional key "intensity_correction"), with how well it reproduced that run.
  struct IntensityFit {
    int positions = 0;
    int readings = 0;
    double shift_rms_su = 0.0;     // measured shifts from the unfiltered reading
    double residual_rms_su = 0.0;  // left after the table
  };
  std::optional<photogrammetry::IntensityCorrectionTable> intensity_table;
  IntensityFit intensity_fit;

  photogrammetry::CameraIntrinsics Intrinsics() const {
    return {principal_distance_su, principal_point_su};
  }
};

struct InternalCalibrationFileResult {
  InternalCalibrationFile data;
  IoStatus status;
  bool usable() const { return status.ok; }
};

struct LvtUnitCalibrationFile {
  int unit_id = 0;
  // The solved unit (5.3): M_cm, x_cm, M_om, x_om, gamma and the encoder model, as the mirror
  // model and every service use it. On disk its fields are top-level keys (M_cm, ...,
  // encoder_harmonic), docs/calibration.md.
  calibration::UnitModel model;
  bool harmonic_estimated = false;  // the harmonic was solved for, not fixed at zero
  std::vector<std::string> covariance_parameters;
  Eigen::MatrixXd covariance;  // square, one row per covariance_parameters entry
  double rms_su = 0.0;
  int num_observations = 0;
  int num_outliers = 0;
  std::string verdict;  // "good" | "marginal" (a rejected calibration is never written)
  // The image model the observations were reduced with: u' = (u + du(u) - u_p) / d.
  double principal_distance_su = 0.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Constant(photogrammetry::kSelspotCentreSu);
  // The internal-calibration file whose table was applied (empty: none, raw u - u_p), and
  // how many observations its table rejected (invalid border) before the solve.
  std::string internal_calibration;
  int num_rejected_by_table = 0;
};

struct LvtUnitCalibrationFileResult {
  LvtUnitCalibrationFile data;
  IoStatus status;
  bool usable() const { return status.ok; }
};

// Readers validate: format and version, every key present with the right type and finite
// values, 51 x 51 table arrays, the outer two rings invalid (4.2.1), positive principal
// distance, orthonormal M_cm and M_om, covariance square and matching its parameter names.
InternalCalibrationFileResult ReadInternalCalibration(const std::filesystem::path& path);
InternalCalibrationFileResult ParseInternalCalibration(std::string_view text,
                                                       std::string_view source_name);
std::string FormatInternalCalibration(const InternalCalibrationFile& file);
IoStatus WriteInternalCalibration(const InternalCalibrationFile& file,
                                  const std::filesystem::path& path);

LvtUnitCalibrationFileResult ReadLvtUnitCalibration(const std::filesystem::path& path);
LvtUnitCalibrationFileResult ParseLvtUnitCalibration(std::string_view text,
                                                     std::string_view source_name);
std::string FormatLvtUnitCalibration(const LvtUnitCalibrationFile& file);
IoStatus WriteLvtUnitCalibration(const LvtUnitCalibrationFile& file,
                                 const std::filesystem::path& path);

}  // namespace lvt::io
