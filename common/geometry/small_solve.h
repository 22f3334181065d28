// Solving the 6 x 6 symmetric systems of the pose solvers (a rigid motion's normal equations:
// the direct pose's Levenberg-Marquardt steps, the robust body fit's Gauss-Newton steps).
#pragma once

#include <Eigen/Core>

namespace lvt::geometry {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// x with a x = b for a symmetric a, by a Cholesky factorisation written out for 6 x 6 (Golub &
// Van Loan, alg. 4.2.1); when a pivot is not positive (a not positive definite: a degenerate
// configuration) by Eigen's LDLT with pivoting instead, which is what both solvers used before.
// Eigen's LDLT works on dynamic blocks even for a fixed 6 x 6 and took a quarter of the live
// tracker's CPU (issue 17); the two agree to rounding on positive definite systems.
Vector6d SolveSymmetric6(const Matrix6d& a, const Vector6d& b);

}  // namespace lvt::geometry
