// Internal camera calibration (thesis 4.2.1) from X-Y plotter observations at two (or more)
// plotter distances: the camera looks straight at the plotter bed; the LED is stepped over a
// grid and its raw image recorded.
//
//  1. Centre of projection by ray convergence: for an image point seen at both distances, the
//     two plotter positions that produce it lie on one ray; all such rays meet at the centre.
//     Plotter positions at arbitrary image points are interpolated from the observed grid (a
//     local quadratic fit of plotter x, y over image u, v). The thesis used ~1000 rays from a
//     "toroidal" selection; we use every observed point of the first distance.
//  2. With the centre known and M = I (the plotter frame is the calibrated camera frame: any
//     small misalignment of the bed is absorbed into the corrections, 4.2.1 footnote), the
//     principal distance d is the least-squares value that minimises the corrections
//     (ubar = d u' with du = 0), principal point fixed at (2048, 2048).
//  3. The 51 x 51 correction table: at each node's image position, du = d u'_ideal - ubar,
//     averaged over the distances; nodes outside the observed field stay invalid.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "photogrammetry/camera_model.h"
#include "photogrammetry/lut_correction.h"

namespace lvt::calibration {

struct PlotterSample {
  int distance_index = 0;
  double distance_m = 0.0;  // nominal camera-to-bed distance of that plotter displacement
  Eigen::Vector2d target_m = Eigen::Vector2d::Zero();  // plotter x, y (bed frame)
  Eigen::Vector2d raw_su = Eigen::Vector2d::Zero();    // mean raw image
};

struct InternalCalibrationOptions {
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Constant(photogrammetry::kSelspotCentreSu);
  int neighbours = 12;  // samples in each local interpolation fit
  // A node is set only if its image lies within this distance (SU) of an observed sample.
  double max_extrapolation_su = 60.0;
};

struct InternalCalibrationResult {
  photogrammetry::InternalCorrectionTable table;
  double principal_distance_su = 0.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Constant(photogrammetry::kSelspotCentreSu);
  Eigen::Vector3d centre_in_plotter_m = Eigen::Vector3d::Zero();  // bed frame, z from d
  double ray_convergence_rms_m = 0.0;  // RMS distance of the rays from the centre
  int rays = 0;
  int valid_nodes = 0;
  // Residuals of the observed samples after correction, against the plotter geometry (SU).
  double residual_rms_su = 0.0;
  double residual_max_su = 0.0;
  bool ok = false;
  std::string reason;
  bool usable() const { return ok; }
};

InternalCalibrationResult CalibrateInternal(const std::vector<PlotterSample>& samples,
                                            const InternalCalibrationOptions& options = {});

// The thesis' validation: for plotter points (bed frame, z = distance) and their raw images,
// the difference (SU) between the corrected image and the image predicted from the calibrated
// centre and principal distance. Points the table rejects are skipped (count in `used`).
// Statistics of the norm e = |corrected - predicted| of that 2D difference: rms, max, mean
// and standard deviation of e.
struct InternalValidation {
  int used = 0;
  double rms_su = 0.0;
  double max_su = 0.0;
  double std_su = 0.0;
  double mean_su = 0.0;
};
// With `min_edge_distance_su` > 0 only points whose raw image is at least that far from
// every detector edge (0 and 4095 SU) count: 4.2.1 validated "aside from a field of view
// border of 250 camera units" (kThesisValidationBorderSu).
inline constexpr double kThesisValidationBorderSu = 250.0;
InternalValidation ValidateInternal(const InternalCalibrationResult& calibration,
                                    const std::vector<Eigen::Vector3d>& plotter_points_m,
                                    const std::vector<Eigen::Vector2d>& raw_su,
                                    double min_edge_distance_su = 0.0);

}  // namespace lvt::calibration
