// Polar decomposition A = Q S (Q orthogonal, S symmetric), thesis appendix A.
//
// The thesis uses it to turn a least-squares estimate of a rotation (chapter 4 step 2,
// appendix B step 2) into the nearest orthogonal matrix. Both methods below keep the sign of
// det A: a near-improper matrix (a virtual camera seen through a mirror, chapter 5) gives an
// improper Q with det Q = -1, which is what the mirror model needs. Use ProperRotationNearest
// from the rigid-body code when a proper rotation is required whatever A is.
#pragma once

#include <Eigen/Dense>

namespace lvt::geometry {

struct PolarDecomposition {
  Eigen::Matrix3d orthogonal = Eigen::Matrix3d::Identity();  // Q, det Q = sign(det A)
  Eigen::Matrix3d symmetric = Eigen::Matrix3d::Identity();   // S = Q^T A (symmetrised)
  int iterations = 0;      // appendix A steps taken (1 for the SVD form)
  bool converged = false;  // false for singular or non-finite A: Q is then not meaningful
  bool usable() const { return converged; }
};

// Appendix A iteration: with L = (A_k^T A_k - I)/2 (eqs A.2, A.6) and S_k = I + L (A.3),
// A_{k+1} = A_k S_k^-1. In terms of the SVD A_k = U diag(s) V^T this maps each singular
// value s -> 2s/(1+s^2) and keeps U, V, so it converges (quadratically near s = 1) to U V^T,
// the same Q as the SVD. Stops when |A_k^T A_k - I|_max < tolerance (stricter than the
// thesis' ||det Q| - 1| < 1e-6, which a non-orthogonal matrix can also meet).
PolarDecomposition PolarDecomposeIterative(const Eigen::Matrix3d& a,
                                           double tolerance = 1e-13,
                                           int max_iterations = 100);

// Q = U V^T, S = V diag(s) V^T from the SVD A = U diag(s) V^T. Reference for the iteration.
PolarDecomposition PolarDecomposeSvd(const Eigen::Matrix3d& a);

}  // namespace lvt::geometry
