// External 6-DOF calibration of one camera (thesis 4.2.2): given control points in the global
// frame and their normalised image coordinates u' = ubar/d (interior orientation known),
// find M and x_oc of x_c = M (x_o - x_oc).
//
//  Step 1, linear start. Non-planar points: the 11 "barred" unknowns of eq. 4.9 (the 12
//    unknowns of 4.8 divided by z_co), then |det M| = 1 fixes z_co = |det Mbar|^(-1/3) (the
//    OCR'd 4.9 prints the exponent wrongly). Planar points (the thesis' structure is planar at
//    any one table angle; Zhang's target is planar): 4.9 is rank-deficient there, so a plane
//    homography gives the first two columns of M in the plane's frame and the third column is
//    their cross product, with the sign the requested handedness asks for.
//  Step 2, polar decomposition (appendix A) of the estimate: the nearest orthogonal matrix,
//    with the sign of its determinant kept (improper M through a mirror is fine).
//  Step 3, small-angle iterations (eqs 4.15-4.17) until the correction B is orthogonal to
//    within tolerance; each row is divided by the current depth so the linear system is the
//    first-order image residual rather than the depth-weighted one of 4.17.
//  Step 4, a Ceres refinement of the six pose parameters on image residuals.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "photogrammetry/camera_model.h"

namespace lvt::calibration {

enum class Handedness {
  kAuto,      // from the data (non-planar points); planar points then assume kProper
  kProper,    // det M = +1: a camera seen directly
  kImproper,  // det M = -1: a virtual camera through a mirror (5.21)
};

struct ResectionOptions {
  Handedness handedness = Handedness::kAuto;
  // Relative thickness (smallest / largest principal spread) below which the control points
  // are treated as coplanar.
  double planarity_threshold = 1e-4;
  int max_small_angle_iterations = 30;
  // Stop step 3 when the correction angle and the relative translation step are below this.
  double small_angle_tolerance = 1e-12;
  bool refine = true;  // step 4
  // Iteration limit of step 4. A refinement that has not converged within it makes the
  // result unusable (its pose is not the minimum and its covariance describes nothing).
  int max_refine_iterations = 50;
  // Standard deviation of the normalised image coordinates, for the reported covariance;
  // <= 0 estimates it from the residuals.
  double image_sigma = 0.0;
};

struct ResectionResult {
  photogrammetry::CameraPose pose;
  double rms_residual = 0.0;         // sqrt(mean(du'^2 + dv'^2)), normalised image units
  double linear_rms_residual = 0.0;  // after steps 1-3, before refinement
  bool planar = false;
  // Largest |eigenvalue - 1| of the symmetric polar factor of step 2: how far the linear
  // estimate was from orthogonal (a data-quality indicator, 4.2.2 step 2).
  double linear_stretch = 0.0;
  int small_angle_iterations = 0;
  bool small_angle_converged = false;
  bool refined = false;
  // Covariance of (rotation vector of a left perturbation of M, x_oc), 6x6, from the Ceres
  // refinement; zero when not refined.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int num_points = 0;
  bool ok = false;
  std::string reason;
  bool usable() const { return ok; }
};

ResectionResult Resect(const std::vector<Eigen::Vector3d>& points_global,
                       const std::vector<Eigen::Vector2d>& normalized,
                       const ResectionOptions& options = {});

// Resection that leaves gross outliers out, one at a time (a reflection merged into a marker's
// image moves it by tens to hundreds of SU, thesis 3.2): after each solve the point with the
// largest reprojection residual is dropped while that residual exceeds `gate` (normalised
// image units) and more than `min_points` remain, then the rest is solved again. With one
// outlier among many the worst residual is almost always the outlier's; several are found in
// turn as long as they do not outnumber the good points.
struct OutlierResistantResection {
  ResectionResult resection;  // of the points kept
  std::vector<bool> kept;     // per input point
  int num_left_out = 0;
};
OutlierResistantResection ResectLeavingOutOutliers(
    const std::vector<Eigen::Vector3d>& points_global,
    const std::vector<Eigen::Vector2d>& normalized,
    double gate,
    int min_points,
    const ResectionOptions& options = {});

// RMS normalised reprojection residual of a pose; +inf when a point is not in front.
double ReprojectionRms(const photogrammetry::CameraPose& pose,
                       const std::vector<Eigen::Vector3d>& points_global,
                       const std::vector<Eigen::Vector2d>& normalized);

namespace internal {
// Step 4 (resection_refine.cpp, the Ceres translation unit). Returns false, with Ceres'
// termination in `why_not`, unless Ceres reports CONVERGENCE; `pose` is then unchanged.
bool RefineResection(const std::vector<Eigen::Vector3d>& points_global,
                     const std::vector<Eigen::Vector2d>& normalized,
                     double image_sigma,
                     int max_iterations,
                     photogrammetry::CameraPose* pose,
                     Eigen::Matrix<double, 6, 6>* covariance,
                     std::string* why_not);
}  // namespace internal

}  // namespace lvt::calibration
