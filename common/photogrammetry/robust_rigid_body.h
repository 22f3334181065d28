// A rigid body's pose that leaves out the markers its own model contradicts (docs/tracker.md,
// "Robust rigid bodies"). A reflection merged into a marker's image (thesis 3.2) moves the
// triangulated point by centimetres along the epipolar line, where two rays show no skew; the
// body's known geometry still sees it, because the point no longer sits where the other
// markers put it.
//
// Each marker i has a measured point p_i with covariance C_i (the triangulation's, plus what
// the caller adds for calibration error). Against a pose (R, r) its residual e_i = p_i -
// (R a_i + r) is judged by its squared Mahalanobis length m_i = e_i^T C_i^-1 e_i, chi-square
// with 3 degrees of freedom if the marker is good (ignoring the pose's own share of the noise,
// which only shrinks residuals: the gate errs on keeping). Then:
//  1. fit all markers: SolveKabsch, then Gauss-Newton on sum m_i (the covariance-weighted
//     pose: a two-ray point is known far worse along its rays' bisector than across it); if
//     every m_i is within the marker gate, done;
//  2. otherwise, with four or more markers, a consensus over minimal sets: every triplet's pose
//     (from the triangles' frames; up to max_triplets) counts the markers within an inflated
//     gate (a triplet's pose is noisier than the final one); the largest set wins, ties by its
//     sum of m_i;
//  3. refit on the winners, re-judge every marker against that pose with the marker gate, and
//     repeat until the kept set no longer changes (at most 4 times).
// The result is consistent when at least min_points markers are kept and sum m_i over them is
// within the chi-square quantile of 3n - 6 degrees of freedom (Wilson-Hilferty's cube-root
// normal approximation: 1.7 % above the exact quantile at 3 dof, 0.6 % at 10, 0.2 % at 30).
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <vector>

#include "photogrammetry/rigid_body.h"

namespace lvt::photogrammetry {

struct RobustFitOptions {
  // One marker's m_i above this is an outlier: 16.27 is the chi-square(3) quantile at tail
  // probability 0.001.
  double marker_gate_chi2 = 16.27;
  // Gate of the consensus step, as a multiple of marker_gate_chi2 (2x in distance).
  double consensus_inflation = 4.0;
  // One-sided standard-normal quantile of the whole fit's test: 3.09 is tail probability 0.001.
  double consistency_sigmas = 3.09;
  int min_points = 3;
  int max_triplets = 2000;
  RigidBodyOptions rigid = {};
};

struct RobustRigidBodyResult {
  RigidBodyResult fit;       // on the kept markers
  std::vector<bool> kept;    // per input marker
  std::vector<double> chi2;  // per input marker: m_i against the final pose (NaN: no pose)
  double total_chi2 = std::numeric_limits<double>::quiet_NaN();  // over the kept markers
  int dof = 0;                                                   // 3 n_kept - 6
  double chi2_limit = std::numeric_limits<double>::quiet_NaN();  // the quantile at dof
  bool consistent = false;
  bool consensus_used = false;
  int num_left_out = 0;
  // First-order covariance of the pose from the kept markers' covariances, rotation (a small
  // rotation vector in the global frame) then translation of the body origin, m and rad; NaN
  // without a pose. A fit can be consistent yet not determined: markers whose covariances are
  // large (corrected reflections, distant two-ray points) agree with any nearby pose.
  Eigen::Matrix<double, 6, 6> covariance =
      Eigen::Matrix<double, 6, 6>::Constant(std::numeric_limits<double>::quiet_NaN());
  double position_std_m() const;    // along the worst-known direction
  double rotation_std_rad() const;  // about the worst-known axis
};

// Chi-square quantile for `dof` degrees of freedom at the one-sided standard-normal quantile
// `sigmas` (Wilson-Hilferty).
double ChiSquareQuantile(int dof, double sigmas);

// `covariances[i]` must be symmetric positive definite (m^2).
RobustRigidBodyResult SolveRigidBodyRobust(const std::vector<Eigen::Vector3d>& body_points,
                                           const std::vector<Eigen::Vector3d>& global_points,
                                           const std::vector<Eigen::Matrix3d>& covariances,
                                           const RobustFitOptions& options = {});

}  // namespace lvt::photogrammetry
