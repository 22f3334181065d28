// 3D points from two or more camera rays, thesis section 2.2.
//
// - TriangulateLinear: the n-camera least squares of eqs 2.20-2.24. Each camera gives the
//   two plane equations 2.14/2.15, (m1 - u' m3).x_o = b_u and (m2 - v' m3).x_o = b_v. The
//   two planes meet in the ray but their normals are neither unit nor orthogonal (their Gram
//   matrix is [1+u'^2, u'v'; u'v', 1+v'^2]), so the plain normal equations weight the two
//   directions across a ray differently by up to 1+u'^2+v'^2. With RowMetric::kOrthonormal
//   (default) each camera's pair is whitened by that Gram matrix; the normal matrix is then
//   sum_i w_i (I - d_i d_i^T), the sum of squared perpendicular distances to the rays, and
//   for two rays the answer is exactly the midpoint of their common perpendicular - the
//   algebraic identity with the two-camera form that section 2.2.2 states. RowMetric::kThesis
//   keeps the rows exactly as printed in eq. 2.21.
// - TriangulateTwoRay: the two-camera form 2.25-2.27: solve for the depths z_c1, z_c2, giving
//   the two closest points x_o1, x_o2, their mean and the skew-ray error |x_o1 - x_o2|, also
//   normalised by the mean marker range as TRACK did.
// - Triangulate: the tracker's entry point. Validates input, weights each ray by its image
//   error (the distance of a ray at range r from the point is r times its image error, so on
//   distances a ray's weight is w / r^2), triangulates, checks the skew and, while more rays
//   than TriangulationOptions::min_rays_after_rejection remain, removes by leave-one-out a ray
//   a reflection corrupted (section 3.2: a reflection shifts the detected centroid). The
//   consistency test is TRACK's normalised skew (section 2.2.2) or, where the image noise is known,
//   a chi-square test of the reprojection residuals (docs/photogrammetry.md, "Noise gate").
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <string_view>
#include <vector>

#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry {

// One camera's view of one marker, already corrected and normalised (u' = ubar/d).
struct RayObservation {
  CameraPose pose;
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();
  // Inverse variance of each normalised image coordinate: relative (any common factor) for
  // the skew gate, e.g. WeightFromIntensity; absolute, 1 / sigma^2 with sigma in normalised
  // units, for the chi-square gate.
  double weight = 1.0;
  int camera_id = -1;  // caller's label, carried into the result
};

enum class RowMetric { kOrthonormal, kThesis };

enum class PointStatus {
  kOk,
  kOkRayRejected,     // rays were dropped (invalid, or by leave-one-out); the rest agree
  kSkewTooLarge,      // rays do not meet within the tolerance (two rays: cannot tell which is bad)
  kResidualTooLarge,  // chi-square gate: the reprojection residuals exceed the image noise
  kTooFewRays,        // fewer than two usable rays
  kInvalidInput,      // NaN/inf in a ray, non-positive weight, non-orthogonal M
  kDegenerate,        // rays (nearly) parallel: depth along them not determined
  kBehindCamera,      // the solution lies behind a camera that saw it
};
std::string_view ToString(PointStatus status);

struct TriangulatedPoint {
  Eigen::Vector3d x_o = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // The eq. 2.27 skew-ray error |x_o1 - x_o2| of the two rays used; with more, the largest
  // over pairs of used rays.
  double skew_m = std::numeric_limits<double>::quiet_NaN();
  // TRACK's normalised skew (2.2.2): the eq. 2.27 skew over the mean of the two ranges (to
  // the feet of the common perpendicular), ~radians, times d in SU; with more than two rays
  // the largest over pairs of used rays. The quantity the gate tests
  // (TriangulationOptions::max_skew_normalized). It does not depend on the weights.
  double skew_normalized = std::numeric_limits<double>::quiet_NaN();
  double mean_range_m = std::numeric_limits<double>::quiet_NaN();
  // First-order covariance of x_o per unit image variance: for rays whose normalised image
  // error has variance sigma^2 / weight, Cov(x_o) = sigma^2 times this. Ray i at range r_i
  // misses the point by its image error times r_i in both directions across it, so the
  // information is sum_i weight_i / r_i^2 (I - d_i d_i^T), d_i its unit direction
  // (docs/photogrammetry.md, "Point covariance"). NaN when the point is not determined.
  Eigen::Matrix3d covariance_per_image_variance =
      Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Chi-square gate only (NaN / 0 otherwise): sum_i weight_i |r_i|^2 of the normalised
  // reprojection residuals r_i at x_o, and its degrees of freedom 2 n - 3.
  double chi_square = std::numeric_limits<double>::quiet_NaN();
  int chi_square_dof = 0;
  std::vector<int> rays_used;      // indices into the input
  std::vector<int> rays_rejected;  // dropped by validation or leave-one-out
  PointStatus status = PointStatus::kTooFewRays;
  bool usable() const {
    return status == PointStatus::kOk || status == PointStatus::kOkRayRejected;
  }
  int n_rays() const { return static_cast<int>(rays_used.size()); }
};

struct TwoRayResult {
  Eigen::Vector3d x_o1 = Eigen::Vector3d::Zero();  // on ray 1, foot of the common perpendicular
  Eigen::Vector3d x_o2 = Eigen::Vector3d::Zero();  // on ray 2
  Eigen::Vector3d midpoint = Eigen::Vector3d::Zero();
  double z_c1 = 0.0;  // camera depths of eq. 2.27
  double z_c2 = 0.0;
  double skew_m = 0.0;
  double skew_over_mean_range = 0.0;  // skew_m / mean of the ranges |x_oi - x_oci| (TRACK)
  bool determined = false;            // false when the rays are (nearly) parallel or input bad
};

// Eqs 2.25-2.27.
TwoRayResult TriangulateTwoRay(const RayObservation& a, const RayObservation& b);

struct LinearResult {
  Eigen::Vector3d x_o = Eigen::Vector3d::Zero();
  bool determined = false;  // normal matrix well conditioned
  double condition = 0.0;   // smallest / largest eigenvalue of the normal matrix
};

// Eqs 2.20-2.24 over the given rays (all used, weighted).
LinearResult TriangulateLinear(const std::vector<RayObservation>& rays,
                               RowMetric metric = RowMetric::kOrthonormal);

enum class ConsistencyGate {
  kNormalizedSkew,  // TRACK's: the worst pair's skew over its mean range (max_skew_normalized)
  kChiSquare,       // the reprojection residuals against the rays' absolute weights
};

struct TriangulationOptions {
  ConsistencyGate gate = ConsistencyGate::kNormalizedSkew;
  // Accept when skew_normalized (the worst pair's skew over its mean range, ~radians) is at most
  // this. 1.5e-3 is ~11 SU at SELSPOT's d ~ 7600 SU, several times the 0.7-2.5 SU residuals of
  // section 4.2.1 after correction.
  double max_skew_normalized = 1.5e-3;
  // Rays whose directions are within this angle of parallel cannot fix depth.
  double min_ray_angle_rad = 1e-3;
  // kChiSquare: the probability that a point whose residuals are pure image noise (of the
  // variance the weights state) is refused.
  double false_alarm_probability = 1e-3;
  bool leave_one_out = true;
  // Leave-one-out drops no ray that would leave fewer rays than this (at least 2). With two
  // rays an error along the epipolar line cannot be seen, so by default a point keeps three.
  int min_rays_after_rejection = 3;
  RowMetric metric = RowMetric::kOrthonormal;
};

// The tracker's point estimate: the least squares of the rays' angular misses d_i / r_i (d_i
// the distance from the point to ray i, r_i its range), weighted by RayObservation::weight:
// for two rays the point on the common perpendicular where w_1 d_1 / r_1^2 = w_2 d_2 / r_2^2;
// for more, TriangulateLinear with weights w_i / r_i^2, the ranges from a first solve with
// weights w_i. The skew gate and its leave-one-out use the pairs' normalised skews. With the
// chi-square gate the point is then refined to the weighted least squares of the reprojection
// residuals (the maximum-likelihood point under Gaussian image noise; Gauss-Newton from the
// linear point), whose minimum is the chi-square tested.
TriangulatedPoint Triangulate(const std::vector<RayObservation>& rays,
                              const TriangulationOptions& options = {});

// Observed minus projected normalised coordinates of x_o in the ray's camera (eq. 2.5); NaN
// when x_o is not in front of it.
Eigen::Vector2d ReprojectionResidual(const RayObservation& ray, const Eigen::Vector3d& x_o);

// Section 3.1, figure 3.2: image noise grows as the detected intensity falls, roughly as its
// inverse. SELSPOT II reports intensity in 4 bits (0..15). sigma(I) = sigma_full_su *
// (15 / I)^exponent; weight = (sigma_full / sigma)^2, so a full-intensity ray has weight 1.
// Intensity 0 (no light) gives weight 0 and is rejected by Triangulate.
struct IntensityNoiseModel {
  double sigma_full_su = 0.5;
  double exponent = 1.0;
  int max_level = 15;
};
double WeightFromIntensity(int intensity_level, const IntensityNoiseModel& model = {});

}  // namespace lvt::photogrammetry
