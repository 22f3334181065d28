#include "photogrammetry/rigid_body.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "geometry/polar_decomposition.h"
#include "geometry/rotation.h"

namespace lvt::photogrammetry {
namespace {

struct Centred {
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> a;                     // a_i - a
  std::vector<Eigen::Vector3d> p;                     // p_i - p
  double spread_m = 0.0;                              // RMS distance of the a_i from their mean
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();  // n * A of eq. 2.38
};

Eigen::Matrix3d CentredScatter(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& a : points) mean += a;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& a : points) scatter += (a - mean) * (a - mean).transpose();
  return scatter;
}

// From the eigenvalues l1 <= l2 <= l3 of the centred scatter S (see rigid_body.h).
MarkerConditioning ConditioningOfScatter(const Eigen::Matrix3d& scatter) {
  MarkerConditioning out;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d l = eig.eigenvalues().cwiseMax(0.0);
  // tr(S) I - S has the eigenvectors of S and eigenvalues l2 + l3 >= l1 + l3 >= l1 + l2.
  const double weakest = l(0) + l(1);
  const double strongest = l(1) + l(2);
  if (!(strongest > 0.0)) return out;
  out.conditioning = std::sqrt(weakest / strongest);
  if (weakest > 0.0) {
    const Eigen::Vector3d inverse(1.0 / (l(1) + l(2)), 1.0 / (l(0) + l(2)), 1.0 / weakest);
    out.rotation_covariance_per_m2 =
        eig.eigenvectors() * inverse.asDiagonal() * eig.eigenvectors().transpose();
  }
  return out;
}

// Shared validation: the three solvers must refuse the same inputs the same way.
RigidBodyStatus Prepare(const std::vector<Eigen::Vector3d>& body,
                        const std::vector<Eigen::Vector3d>& global,
                        const RigidBodyOptions& options,
                        Centred* c,
                        RigidBodyResult* out) {
  if (body.size() != global.size()) return RigidBodyStatus::kInvalidInput;
  for (size_t i = 0; i < body.size(); ++i) {
    if (!body[i].allFinite() || !global[i].allFinite()) return RigidBodyStatus::kInvalidInput;
  }
  if (!(options.min_conditioning >= 0.0)) return RigidBodyStatus::kInvalidInput;
  if (body.size() < 3) return RigidBodyStatus::kTooFewPoints;
  const double n = static_cast<double>(body.size());
  for (size_t i = 0; i < body.size(); ++i) {
    c->a_mean += body[i] / n;
    c->p_mean += global[i] / n;
  }
  Eigen::Matrix3d& scatter = c->scatter;
  for (size_t i = 0; i < body.size(); ++i) {
    c->a.push_back(body[i] - c->a_mean);
    c->p.push_back(global[i] - c->p_mean);
    scatter += c->a.back() * c->a.back().transpose();
  }
  c->spread_m = std::sqrt(scatter.trace() / n);
  out->markers = ConditioningOfScatter(scatter);
  // Colinear to rounding (which leaves a conditioning of ~1e-8) or coincident markers: no
  // rotation about their line at all. Nearly colinear ones: only as well as their width allows.
  if (!(c->spread_m > 0.0) || out->markers.conditioning <= 1e-7) {
    return RigidBodyStatus::kDegenerate;
  }
  if (out->markers.conditioning < options.min_conditioning) return RigidBodyStatus::kIllConditioned;
  return RigidBodyStatus::kOk;
}

void Finish(const Centred& c, const Eigen::Matrix3d& rotation, RigidBodyResult* out) {
  out->global_from_body.rotation = rotation;
  out->global_from_body.translation = c.p_mean - rotation * c.a_mean;  // eq. 2.31
  double sum = 0.0;
  for (size_t i = 0; i < c.a.size(); ++i) sum += (c.p[i] - rotation * c.a[i]).squaredNorm();
  out->n_points = static_cast<int>(c.a.size());
  out->rms_residual_m = std::sqrt(sum / static_cast<double>(c.a.size()));
  out->status = rotation.allFinite() ? RigidBodyStatus::kOk : RigidBodyStatus::kDegenerate;
}

Eigen::Matrix3d CrossCovariance(const Centred& c) {  // n * G of eq. 2.36
  Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < c.a.size(); ++i) g += c.p[i] * c.a[i].transpose();
  return g;
}

// Schut's linear system with parameter `fixed` (0..3 of (a, b, c, d)) set to 1.
// Returns the quaternion (d; a, b, c), or NaN when the reduced system is singular.
Eigen::Vector4d SchutSolve(const Centred& c, int fixed) {
  const int n = static_cast<int>(c.a.size());
  Eigen::MatrixXd full(3 * n, 4);
  for (int i = 0; i < n; ++i) {
    // [s]x k + d t = 0 with s = q + a', t = q - a' (eq. 2.41 expanded)
    const Eigen::Vector3d s = c.p[i] + c.a[i];
    const Eigen::Vector3d t = c.p[i] - c.a[i];
    full.block<3, 3>(3 * i, 0) = geometry::Skew(s);
    full.block<3, 1>(3 * i, 3) = t;
  }
  Eigen::MatrixXd reduced(3 * n, 3);
  int col = 0;
  for (int j = 0; j < 4; ++j) {
    if (j != fixed) reduced.col(col++) = full.col(j);
  }
  const Eigen::VectorXd rhs = -full.col(fixed);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(reduced);
  qr.setThreshold(1e-10);
  Eigen::Vector4d abcd = Eigen::Vector4d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (qr.rank() < 3) return abcd;
  const Eigen::Vector3d x = qr.solve(rhs);
  col = 0;
  for (int j = 0; j < 4; ++j) abcd(j) = (j == fixed) ? 1.0 : x(col++);
  return abcd;
}

}  // namespace

std::string_view ToString(RigidBodyStatus status) {
  switch (status) {
    case RigidBodyStatus::kOk:
      return "ok";
    case RigidBodyStatus::kTooFewPoints:
      return "fewer than three markers";
    case RigidBodyStatus::kInvalidInput:
      return "invalid input";
    case RigidBodyStatus::kDegenerate:
      return "degenerate marker geometry";
    case RigidBodyStatus::kNotConverged:
      return "not converged";
    case RigidBodyStatus::kIllConditioned:
      return "markers nearly colinear";
  }
  return "unknown";
}

MarkerConditioning AnalyseMarkers(const std::vector<Eigen::Vector3d>& body_points) {
  for (const Eigen::Vector3d& a : body_points) {
    if (!a.allFinite()) return {};
  }
  if (body_points.size() < 2) return {};
  return ConditioningOfScatter(CentredScatter(body_points));
}

Eigen::Matrix3d ProperRotationNearest(const Eigen::Matrix3d& a) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

RigidBodyResult SolveSchut(const std::vector<Eigen::Vector3d>& body_points,
                           const std::vector<Eigen::Vector3d>& global_points,
                           const RigidBodyOptions& options) {
  RigidBodyResult out;
  Centred c;
  out.status = Prepare(body_points, global_points, options, &c, &out);
  if (out.status != RigidBodyStatus::kOk) return out;
  // First with d fixed. |k| = tan(angle/2) > 1 means beyond 90 degrees: then fix the
  // largest of a, b, c, whose size stays >= 1/sqrt(3) of the quaternion near 180 degrees.
  int fixed = 3;
  Eigen::Vector4d abcd = SchutSolve(c, fixed);
  if (!abcd.allFinite() || abcd.head<3>().norm() > 1.0) {
    Eigen::Index largest = 0;
    if (abcd.allFinite()) {
      abcd.head<3>().cwiseAbs().maxCoeff(&largest);
    } else {
      // d = 1 was singular (exactly 180 degrees): fix the first of a, b, c that is solvable.
      largest = 0;
      for (int j = 0; j < 3; ++j) {
        if (SchutSolve(c, j).allFinite()) {
          largest = j;
          break;
        }
      }
    }
    fixed = static_cast<int>(largest);
    abcd = SchutSolve(c, fixed);
  }
  if (!abcd.allFinite()) {
    out.status = RigidBodyStatus::kDegenerate;
    return out;
  }
  out.schut_fixed_parameter = fixed;
  // Eq. 2.39 R = (dI - S)^-1 (dI + S) is the rotation of the quaternion (d; a, b, c).
  const Eigen::Quaterniond q(abcd(3), abcd(0), abcd(1), abcd(2));
  Finish(c, geometry::RotationFromQuaternion(q), &out);
  return out;
}

RigidBodyResult SolveVeldpaus(const std::vector<Eigen::Vector3d>& body_points,
                              const std::vector<Eigen::Vector3d>& global_points,
                              const RigidBodyOptions& options) {
  RigidBodyResult out;
  Centred c;
  out.status = Prepare(body_points, global_points, options, &c, &out);
  if (out.status != RigidBodyStatus::kOk) return out;
  const double n = static_cast<double>(c.a.size());
  Eigen::Matrix3d g = CrossCovariance(c) / n;  // eq. 2.36
  // A planar body has rank G = 2 and its polar factor is not unique. With e1, e2 spanning
  // the body plane and n_a = e1 x e2, a proper R maps n_a to (G e1) x (G e2) / |..| = n_p,
  // so G + s n_p n_a^T (any s > 0) has R as its unique orthogonal factor.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_a(c.scatter / n);  // A of eq. 2.38
  const Eigen::Vector3d ev = eig_a.eigenvalues();
  if (ev(0) < 1e-6 * ev(2)) {
    const Eigen::Vector3d e1 = eig_a.eigenvectors().col(2);
    const Eigen::Vector3d e2 = eig_a.eigenvectors().col(1);
    const Eigen::Vector3d n_a = e1.cross(e2);
    const Eigen::Vector3d n_p = (g * e1).cross(g * e2).normalized();
    g += std::sqrt(ev(1) * ev(2)) * n_p * n_a.transpose();
  }
  if (!(g.determinant() > 0.0)) {
    // Noise large enough to mirror the body (det G < 0): the polar factor would be a
    // reflection. The nearest proper rotation is the only sensible answer.
    Finish(c, ProperRotationNearest(g), &out);
    return out;
  }
  const geometry::PolarDecomposition pd = geometry::PolarDecomposeIterative(g);
  if (!pd.converged) {
    out.status = RigidBodyStatus::kNotConverged;
    return out;
  }
  Finish(c, pd.orthogonal, &out);
  return out;
}

RigidBodyResult SolveKabsch(const std::vector<Eigen::Vector3d>& body_points,
                            const std::vector<Eigen::Vector3d>& global_points,
                            const RigidBodyOptions& options) {
  RigidBodyResult out;
  Centred c;
  out.status = Prepare(body_points, global_points, options, &c, &out);
  if (out.status != RigidBodyStatus::kOk) return out;
  Finish(c, ProperRotationNearest(CrossCovariance(c)), &out);
  return out;
}

}  // namespace lvt::photogrammetry
