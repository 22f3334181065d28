#include "geometry/polar_decomposition.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>

namespace lvt::geometry {
namespace {

// Below this ratio of smallest to largest singular value A is treated as singular: its
// orthogonal factor is then not unique and any answer would be a silent guess.
constexpr double kSingularRatio = 1e-12;

Eigen::Matrix3d Symmetrised(const Eigen::Matrix3d& m) { return 0.5 * (m + m.transpose()); }

}  // namespace

PolarDecomposition PolarDecomposeIterative(const Eigen::Matrix3d& a,
                                           double tolerance,
                                           int max_iterations) {
  PolarDecomposition out;
  if (!a.allFinite()) return out;
  const double scale = a.cwiseAbs().maxCoeff();
  if (scale == 0.0 || std::abs(a.determinant()) <= kSingularRatio * scale * scale * scale) {
    return out;
  }
  // The iteration converges for any scale but needs fewer steps when the singular values
  // start near 1; dividing by the cube root of |det A| costs nothing and leaves Q unchanged.
  Eigen::Matrix3d q = a / std::cbrt(std::abs(a.determinant()));
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  for (int k = 1; k <= max_iterations; ++k) {
    const Eigen::Matrix3d l = 0.5 * (q.transpose() * q - identity);  // eqs A.2, A.6
    const Eigen::Matrix3d s_k = identity + l;                        // eq. A.3
    // s_k is symmetric positive definite (eigenvalues (1+s^2)/2), so LDLT is safe.
    q = s_k.ldlt().solve(q.transpose()).transpose();  // q <- q s_k^-1
    out.iterations = k;
    if ((q.transpose() * q - identity).cwiseAbs().maxCoeff() < tolerance) {
      out.converged = q.allFinite();
      break;
    }
  }
  out.orthogonal = q;
  out.symmetric = Symmetrised(q.transpose() * a);
  return out;
}

PolarDecomposition PolarDecomposeSvd(const Eigen::Matrix3d& a) {
  PolarDecomposition out;
  out.iterations = 1;
  if (!a.allFinite()) return out;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  if (s(0) == 0.0 || s(2) <= kSingularRatio * s(0)) return out;
  out.orthogonal = svd.matrixU() * svd.matrixV().transpose();
  out.symmetric = Symmetrised(svd.matrixV() * s.asDiagonal() * svd.matrixV().transpose());
  out.converged = true;
  return out;
}

}  // namespace lvt::geometry
