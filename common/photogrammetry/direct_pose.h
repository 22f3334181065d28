// Direct six-degree-of-freedom body pose from image data (thesis appendix B, "D6DOF"): the
// body pose global_from_body = (R, r), p_i = R a_i + r (eq. B.1), is estimated from the
// normalised image coordinates of its markers in calibrated cameras, without triangulating
// any marker first. A marker seen by one camera only still contributes.
//
// Steps (appendix B.1), each optional and checked:
//  1. Linear: substituting p_i into the plane equations 2.10/2.11 of camera j gives two
//     equations (B.3, B.4) linear in the 12 elements of R and r; >= 6 camera/marker pairs.
//     Fails for coplanar markers (the thesis notes it: the z_i column vanishes in a body
//     frame whose x-y plane holds the markers; in general the 12 x 12 system is rank 9).
//  2. Polar decomposition of R (appendix A), forced proper.
//  3. Small-angle iterations (B.5, B.6): with B of eq. 4.15, p_i <- B p_i + b, linear in
//     (alpha, beta, gamma, b).
// then a Levenberg-Marquardt solve on the true image residuals u'_obs - u'(R, r), which the
// thesis used as its check ("minimum gradient search ... agreed in fine detail"). Starts are
// tried in order - the caller's warm start (previous frame, as TRACK did), the three-step
// estimate, Kabsch on triangulated shared markers (three or more), the identity when none of
// those exists (as the thesis did for the first frame), then the 24 rotations of the cube
// group - and the search stops at the first fit whose residual is consistent with the
// stated image noise.
//
// Marker geometry: a body whose observed markers are (nearly) colinear cannot turn about
// their line in any camera's view, whatever the data; it is refused as kIllConditioned
// (rigid_body.h, MarkerConditioning) before any solve.
//
// Determination: the pose is reported `kNotDetermined` when the predicted standard
// deviation sigma^2 (J^T W J)^-1 of the rotation or of the body origin, for the stated image
// noise, exceeds the options' limits. This is what happens in appendix B's case 2: with no
// marker seen by both cameras and small facets far away, each camera's rays are nearly
// parallel and the body can "rotate and slide along the rays" (thesis B.3).
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include "geometry/rigid_transform.h"
#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry {

struct PoseObservation {
  int camera = -1;  // index into the cameras
  int marker = -1;  // index into the body markers
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();
  double weight = 1.0;
};

struct DirectPoseOptions {
  int max_iterations = 50;
  int small_angle_iterations = 5;
  bool use_linear_start = true;
  int min_observations = 4;
  // A priori image noise (normalised units) used for the determination test; 1 SU at
  // d = 7600 SU.
  double image_noise_normalized = 1.3e-4;
  // Appendix B case 2 gives 0.018-0.054 rad with no marker shared and 0.004 rad with one:
  // the limit sits between, a factor ~2 from each.
  double max_rotation_std_rad = 0.01;    // ~0.57 degrees
  double max_translation_std_m = 0.005;  // 5 mm at the body origin
  // The distinct markers observed are refused below this conditioning (rigid_body.h; the same
  // default as RigidBodyOptions::min_conditioning). Two markers are always colinear.
  double min_marker_conditioning = 1e-2;
  // A fit whose RMS image residual exceeds this many times the stated noise is a wrong
  // minimum or bad data (a reflection, a mislabelled marker), not a pose.
  double max_residual_factor = 5.0;
  // When every start above ends with too large a residual, retry from the 24 rotations of
  // the cube group (a coarse global search, like the thesis' minimum gradient search).
  bool global_search_fallback = true;
  // The global search gives every start this many iterations, then runs only the
  // `global_search_keep` lowest-cost starts still going to max_iterations.
  int global_search_probe_iterations = 5;
  int global_search_keep = 3;
};

enum class DirectPoseStatus {
  kOk,
  kNotDetermined,       // solved, but the data do not fix the pose (see header)
  kTooFewObservations,  // fewer than options.min_observations usable pairs
  kInvalidInput,        // no usable observation, or bad cameras/markers
  kNotConverged,        // LM did not reach a minimum (or every start failed)
  kResidualTooLarge,    // best fit leaves residuals far above the stated image noise
  kIllConditioned,      // the observed markers are (nearly) colinear: see min_marker_conditioning
};
std::string_view ToString(DirectPoseStatus status);

struct DirectPoseResult {
  geometry::RigidTransform global_from_body;
  double rms_residual_normalized = std::numeric_limits<double>::quiet_NaN();
  double rotation_std_rad = std::numeric_limits<double>::infinity();
  double translation_std_m = std::numeric_limits<double>::infinity();
  // Predicted covariance sigma^2 (J^T W J)^-1 of (w, t) for the stated image noise, where
  // R_estimated = Exp([w]x) R and r_estimated = r + t (global frame, rotation about the body
  // origin); the two std's above are the square roots of its blocks' largest eigenvalues.
  // NaN unless the solve reached the determination test.
  Eigen::Matrix<double, 6, 6> covariance =
      Eigen::Matrix<double, 6, 6>::Constant(std::numeric_limits<double>::quiet_NaN());
  double marker_conditioning = 0.0;  // of the distinct markers observed (rigid_body.h)
  int n_observations = 0;            // used
  int n_rejected = 0;                // dropped: bad index, non-finite, behind camera, weight <= 0
  int n_shared_markers = 0;          // markers seen by two or more cameras
  int iterations = 0;
  bool linear_start_used = false;
  DirectPoseStatus status = DirectPoseStatus::kInvalidInput;
  bool usable() const { return status == DirectPoseStatus::kOk; }
};

DirectPoseResult SolveDirectPose(
    const std::vector<CameraPose>& cameras,
    const std::vector<Eigen::Vector3d>& body_markers,
    const std::vector<PoseObservation>& observations,
    const std::optional<geometry::RigidTransform>& warm_start = std::nullopt,
    const DirectPoseOptions& options = {});

// Steps 1-3 alone (no LM), for tests and comparison. Empty when step 1 is impossible.
std::optional<geometry::RigidTransform> DirectPoseThreeStep(
    const std::vector<CameraPose>& cameras,
    const std::vector<Eigen::Vector3d>& body_markers,
    const std::vector<PoseObservation>& observations,
    int small_angle_iterations = 5);

}  // namespace lvt::photogrammetry
