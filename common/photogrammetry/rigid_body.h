// Position and orientation of a rigid body from 3D marker positions, thesis section 2.3:
// find R, r with p_i = R a_i + r (eq. 2.28) from body-frame markers a_i and measured global
// points p_i. Three solvers, all returning global_from_body = (R, r) and the RMS residual:
//
// - SolveSchut (eqs 2.39-2.41, TRACK's method): with S = [k]x, k = (a, b, c), eq. 2.41
//   (dI - S) q_i = (dI + S) a'_i (q_i, a'_i centred) rearranges to [q_i + a'_i]x k +
//   d (q_i - a'_i) = 0: three homogeneous linear equations per point in (a, b, c, d).
//   Fixing one parameter to 1 gives linear least squares in the rest. Fixing d (the usual
//   choice) is singular at 180 degrees, where d = cos(angle/2) -> 0; we solve with d = 1
//   first and, when the rotation exceeds 90 degrees, solve again fixing the largest of
//   a, b, c instead (the "judicious selection" the thesis attributes to Antonsson).
// - SolveVeldpaus (eqs 2.32-2.38): G = 1/n sum (p_i - p)(a_i - a)^T = R B; R is the
//   orthogonal polar factor of G, by the appendix A iteration. A planar body has rank G = 2
//   (still determined, Veldpaus' condition rank >= 2): G is completed with the outer product
//   of the two planes' normals, signed so the factor is a proper rotation.
// - SolveKabsch: the SVD solution (Kabsch/Horn/Arun) with the det correction.
//
// Conditioning (MarkerConditioning): a small rotation w about the centroid moves marker i by
// w x a'_i, so for isotropic point noise sigma the least-squares rotation has covariance
// sigma^2 (tr(S) I - S)^-1, S = sum a'_i a'_i^T the centred scatter, with eigenvalues
// sigma^2 / (l_j + l_k) for the eigenvalues l1 <= l2 <= l3 of S. Colinear markers leave the
// rotation about their line undetermined (l1 = l2 = 0); nearly colinear ones determine it
// only as well as their width allows. All three solvers refuse a marker set whose
// conditioning is below RigidBodyOptions::min_conditioning, with status kIllConditioned.
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <string_view>
#include <vector>

#include "geometry/rigid_transform.h"

namespace lvt::photogrammetry {

enum class RigidBodyStatus {
  kOk,
  kTooFewPoints,    // fewer than three pairs
  kInvalidInput,    // NaN/inf or mismatched sizes
  kDegenerate,      // markers colinear (or coincident): rotation about their line undetermined
  kNotConverged,    // the iterative polar decomposition did not converge
  kIllConditioned,  // markers nearly colinear: conditioning below min_conditioning
};
std::string_view ToString(RigidBodyStatus status);

// How well a set of markers (body frame) fixes an orientation; see the header comment.
struct MarkerConditioning {
  // sqrt((l1 + l2) / (l2 + l3)) = sqrt(smallest / largest eigenvalue of tr(S) I - S): the RMS
  // distance of the markers from their long axis over their RMS distance from their short
  // axis, i.e. the best-determined rotation's standard deviation over the worst's. 0 for
  // colinear or coincident markers, 1/sqrt(2) for a regular polygon, 1 for a regular solid.
  double conditioning = 0.0;
  // (tr(S) I - S)^-1, body frame, rad^2 per m^2 of isotropic point variance: the rotation
  // error w (R_estimated = R Exp([w]x)) has covariance sigma^2 times this. NaN when singular.
  Eigen::Matrix3d rotation_covariance_per_m2 =
      Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
};
MarkerConditioning AnalyseMarkers(const std::vector<Eigen::Vector3d>& body_points);

struct RigidBodyOptions {
  // Markers whose conditioning is below this are refused (kIllConditioned). At 1e-2 the width
  // across the long axis is 1 % of the length: even at a marker precision of 5e-4 of the body
  // size (0.1 mm on 0.2 m, better than SELSPOT reaches) four markers then fix the rotation
  // about that axis to no better than 0.07 rad; below it, that rotation is noise.
  double min_conditioning = 1e-2;
};

struct RigidBodyResult {
  geometry::RigidTransform global_from_body;
  double rms_residual_m = std::numeric_limits<double>::quiet_NaN();
  int n_points = 0;
  RigidBodyStatus status = RigidBodyStatus::kTooFewPoints;
  int schut_fixed_parameter = -1;  // Schut only: 0..2 = a, b, c fixed; 3 = d fixed
  // Of the body points used (AnalyseMarkers), reported whenever there were three or more.
  MarkerConditioning markers;
  bool usable() const { return status == RigidBodyStatus::kOk; }
};

// `body_points` are the a_i (body frame), `global_points` the p_i, pair by index.
RigidBodyResult SolveSchut(const std::vector<Eigen::Vector3d>& body_points,
                           const std::vector<Eigen::Vector3d>& global_points,
                           const RigidBodyOptions& options = {});
RigidBodyResult SolveVeldpaus(const std::vector<Eigen::Vector3d>& body_points,
                              const std::vector<Eigen::Vector3d>& global_points,
                              const RigidBodyOptions& options = {});
RigidBodyResult SolveKabsch(const std::vector<Eigen::Vector3d>& body_points,
                            const std::vector<Eigen::Vector3d>& global_points,
                            const RigidBodyOptions& options = {});

// The proper rotation nearest (Frobenius) to `a`: U diag(1, 1, det(U V^T)) V^T.
Eigen::Matrix3d ProperRotationNearest(const Eigen::Matrix3d& a);

}  // namespace lvt::photogrammetry
