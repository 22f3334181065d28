#include "calibration/resection.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <optional>

#include "geometry/polar_decomposition.h"
#include "geometry/rotation.h"

namespace lvt::calibration {
namespace {

struct LinearStart {
  Eigen::Matrix3d a;  // estimate of M (not orthogonal)
  Eigen::Vector3d t;  // estimate of x_co = -M q_oc: the (normalised) origin in camera coords
  std::string reason;
  bool ok = false;
};

// Eq. 4.9 with the unknown vector (m11 m12 m13 x_co m21 m22 m23 y_co m31 m32 m33) / z_co.
LinearStart LinearNonPlanar(const std::vector<Eigen::Vector3d>& q,
                            const std::vector<Eigen::Vector2d>& uv) {
  LinearStart out;
  const int n = static_cast<int>(q.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * n, 11);
  Eigen::VectorXd b(2 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& x = q[i];
    const double u = uv[i].x();
    const double v = uv[i].y();
    a.block<1, 3>(2 * i, 0) = x.transpose();
    a(2 * i, 3) = 1.0;
    a.block<1, 3>(2 * i, 8) = -u * x.transpose();
    a.block<1, 3>(2 * i + 1, 4) = x.transpose();
    a(2 * i + 1, 7) = 1.0;
    a.block<1, 3>(2 * i + 1, 8) = -v * x.transpose();
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < 11) {
    out.reason = "eq. 4.9 system is rank-deficient (control points degenerate)";
    return out;
  }
  const Eigen::VectorXd p = qr.solve(b);
  Eigen::Matrix3d m_bar;
  m_bar << p(0), p(1), p(2), p(4), p(5), p(6), p(8), p(9), p(10);
  const Eigen::Vector3d t_bar(p(3), p(7), 1.0);
  const double det = m_bar.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-300) {
    out.reason = "linear estimate of M is singular";
    return out;
  }
  // |det M| = 1 and M = z_co Mbar give z_co = |det Mbar|^(-1/3); z_co > 0 because the origin
  // of the normalised frame is the centroid of the control points, which the camera sees.
  const double z_co = 1.0 / std::cbrt(std::abs(det));
  out.a = z_co * m_bar;
  out.t = z_co * t_bar;
  out.ok = true;
  return out;
}

// Planar start: homography from plane coordinates (X, Y) to (u', v'), normalised DLT.
LinearStart LinearPlanar(const std::vector<Eigen::Vector3d>& q,
                         const std::vector<Eigen::Vector2d>& uv,
                         const Eigen::Matrix3d& plane_basis,  // columns e1, e2, n (proper)
                         double det_sign) {
  LinearStart out;
  const int n = static_cast<int>(q.size());
  // Normalise the image side too: u' spans only ~0.5 for a 30 degree field.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : uv) mean += p;
  mean /= n;
  double spread = 0.0;
  for (const auto& p : uv) spread += (p - mean).squaredNorm();
  spread = std::sqrt(spread / n);
  if (!(spread > 0.0)) {
    out.reason = "all image points coincide";
    return out;
  }
  Eigen::Matrix3d t_uv = Eigen::Matrix3d::Identity();
  t_uv.topLeftCorner<2, 2>() /= spread;
  t_uv.topRightCorner<2, 1>() = -mean / spread;

  Eigen::MatrixXd a(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const double x = plane_basis.col(0).dot(q[i]);
    const double y = plane_basis.col(1).dot(q[i]);
    const Eigen::Vector2d w = (t_uv * uv[i].homogeneous()).head<2>();
    a.row(2 * i) << x, y, 1, 0, 0, 0, -w.x() * x, -w.x() * y, -w.x();
    a.row(2 * i + 1) << 0, 0, 0, x, y, 1, -w.y() * x, -w.y() * y, -w.y();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d hn;
  hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  const Eigen::Matrix3d hm = t_uv.inverse() * hn;
  // x_c = X r1 + Y r2 + t (r_i columns of M P): H ~ [r1 r2 t] up to scale lambda.
  double lambda = 2.0 / (hm.col(0).norm() + hm.col(1).norm());
  if (lambda * hm(2, 2) < 0.0) lambda = -lambda;  // the centroid is in front (z > 0)
  const Eigen::Vector3d r1 = lambda * hm.col(0);
  const Eigen::Vector3d r2 = lambda * hm.col(1);
  // For orthogonal R, r1 x r2 = det(R) r3: the plane alone cannot say which (the third column
  // multiplies Z = 0), so the caller's handedness decides.
  const Eigen::Vector3d r3 = det_sign * r1.cross(r2);
  Eigen::Matrix3d r_plane;
  r_plane << r1, r2, r3;
  if (!r_plane.allFinite()) {
    out.reason = "plane homography is degenerate";
    return out;
  }
  out.a = r_plane * plane_basis.transpose();
  out.t = lambda * hm.col(2);
  out.ok = true;
  return out;
}

double RmsOf(const Eigen::Matrix3d& m,
             const Eigen::Vector3d& t,
             const std::vector<Eigen::Vector3d>& q,
             const std::vector<Eigen::Vector2d>& uv) {
  double sum = 0.0;
  for (size_t i = 0; i < q.size(); ++i) {
    const Eigen::Vector3d x = m * q[i] + t;
    if (!(x.z() > 0.0)) return std::numeric_limits<double>::infinity();
    sum += (x.head<2>() / x.z() - uv[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(q.size()));
}

// Step 1: the linear estimate (a plane homography for planar control points, else eq. 4.9), or
// nothing with the reason in result->reason.
std::optional<LinearStart> LinearEstimate(const std::vector<Eigen::Vector3d>& q,
                                          const std::vector<Eigen::Vector2d>& normalized,
                                          const Eigen::JacobiSVD<Eigen::MatrixXd>& shape,
                                          const ResectionOptions& options,
                                          ResectionResult* result) {
  const int n = static_cast<int>(q.size());
  if (result->planar) {
    Eigen::Matrix3d basis = shape.matrixV();
    basis.col(2) = basis.col(0).cross(basis.col(1));
    const double det_sign = options.handedness == Handedness::kImproper ? -1.0 : 1.0;
    return LinearPlanar(q, normalized, basis, det_sign);
  }
  if (n < 6) {
    result->reason = "non-planar resection needs at least 6 control points (eq. 4.9)";
    return std::nullopt;
  }
  LinearStart start = LinearNonPlanar(q, normalized);
  if (start.ok && options.handedness != Handedness::kAuto) {
    const bool improper = start.a.determinant() < 0.0;
    if (improper != (options.handedness == Handedness::kImproper)) {
      result->reason = std::string("the data give a ") + (improper ? "improper" : "proper") +
                       " M but a " + (improper ? "proper" : "improper") + " one was required";
      return std::nullopt;
    }
  }
  return start;
}

// Step 3 of the resection: small-angle adjustment of (M, t) in the normalised frame,
// x = B x_a + b with B from eq. 4.15 (B = I - [w]x).
void AdjustSmallAngles(const std::vector<Eigen::Vector3d>& q,
                       const std::vector<Eigen::Vector2d>& normalized,
                       const ResectionOptions& options,
                       Eigen::Matrix3d& m,
                       Eigen::Vector3d& t,
                       ResectionResult* result) {
  const int n = static_cast<int>(q.size());
  for (int iter = 1; iter <= options.max_small_angle_iterations; ++iter) {
    Eigen::MatrixXd a(2 * n, 6);
    Eigen::VectorXd rhs(2 * n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d xa = m * q[i] + t;
      const double u = normalized[i].x();
      const double v = normalized[i].y();
      // Rows of eq. 4.17 (x_x - u' x_z = 0, x_y - v' x_z = 0 linearised in (w, b)), divided
      // by the depth so that they measure image residuals.
      const double wz = xa.z() > 1e-9 ? 1.0 / xa.z() : 1.0;
      a.row(2 * i) << u * xa.y(), -xa.z() - u * xa.x(), xa.y(), 1.0, 0.0, -u;
      a.row(2 * i + 1) << xa.z() + v * xa.y(), -v * xa.x(), -xa.x(), 0.0, 1.0, -v;
      rhs(2 * i) = -(xa.x() - u * xa.z());
      rhs(2 * i + 1) = -(xa.y() - v * xa.z());
      a.row(2 * i) *= wz;
      a.row(2 * i + 1) *= wz;
      rhs(2 * i) *= wz;
      rhs(2 * i + 1) *= wz;
    }
    const Eigen::Matrix<double, 6, 1> step = a.colPivHouseholderQr().solve(rhs);
    if (!step.allFinite()) break;
    const Eigen::Matrix3d b_matrix = geometry::SmallAngleMatrix(step.head<3>());
    // B is only first-order orthogonal; its orthogonal factor is what may be multiplied into
    // the solution (4.2.2: "polar decomposition of B must be performed").
    const geometry::PolarDecomposition b_polar = geometry::PolarDecomposeIterative(b_matrix);
    if (!b_polar.usable()) break;
    m = b_polar.orthogonal * m;                   // eq. 4.13
    t = b_polar.orthogonal * t + step.tail<3>();  // eq. 4.14
    result->small_angle_iterations = iter;
    if (step.head<3>().norm() < options.small_angle_tolerance &&
        step.tail<3>().norm() < options.small_angle_tolerance * (1.0 + t.norm())) {
      result->small_angle_converged = true;
      break;
    }
  }
}

}  // namespace

double ReprojectionRms(const photogrammetry::CameraPose& pose,
                       const std::vector<Eigen::Vector3d>& points_global,
                       const std::vector<Eigen::Vector2d>& normalized) {
  if (points_global.empty() || points_global.size() != normalized.size()) {
    return std::numeric_limits<double>::infinity();
  }
  return RmsOf(pose.M, -pose.M * pose.x_oc, points_global, normalized);
}

ResectionResult Resect(const std::vector<Eigen::Vector3d>& points_global,
                       const std::vector<Eigen::Vector2d>& normalized,
                       const ResectionOptions& options) {
  ResectionResult result;
  const int n = static_cast<int>(points_global.size());
  result.num_points = n;
  if (points_global.size() != normalized.size()) {
    result.reason = "number of control points and image points differ";
    return result;
  }
  for (int i = 0; i < n; ++i) {
    if (!points_global[i].allFinite() || !normalized[i].allFinite()) {
      result.reason = "non-finite coordinate in control point " + std::to_string(i);
      return result;
    }
  }
  if (n < 4) {
    result.reason = "resection needs at least 4 (planar) or 6 (general) control points";
    return result;
  }

  // Work in a frame centred on the control points and scaled to unit spread: the linear
  // systems are then well conditioned and the origin is certainly in front of the camera.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points_global) centroid += p;
  centroid /= n;
  Eigen::MatrixXd centred(n, 3);
  for (int i = 0; i < n; ++i) centred.row(i) = (points_global[i] - centroid).transpose();
  const double scale = std::sqrt(centred.squaredNorm() / n);
  if (!(scale > 0.0)) {
    result.reason = "all control points coincide";
    return result;
  }
  std::vector<Eigen::Vector3d> q(n);
  for (int i = 0; i < n; ++i) q[i] = centred.row(i).transpose() / scale;
  const Eigen::JacobiSVD<Eigen::MatrixXd> shape(centred, Eigen::ComputeFullV);
  const Eigen::Vector3d spread = shape.singularValues();
  result.planar = spread(2) < options.planarity_threshold * spread(0);
  if (spread(1) < options.planarity_threshold * spread(0)) {
    result.reason = "control points are collinear";
    return result;
  }

  const std::optional<LinearStart> linear = LinearEstimate(q, normalized, shape, options, &result);
  if (!linear) return result;
  if (!linear->ok) {
    result.reason = linear->reason;
    return result;
  }
  const LinearStart& start = *linear;

  // Step 2: polar decomposition (appendix A).
  const geometry::PolarDecomposition polar = geometry::PolarDecomposeIterative(start.a);
  if (!polar.usable()) {
    result.reason = "polar decomposition of the linear estimate failed (singular estimate)";
    return result;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> stretch(polar.symmetric);
  result.linear_stretch = (stretch.eigenvalues().array() - 1.0).abs().maxCoeff();
  Eigen::Matrix3d m = polar.orthogonal;
  Eigen::Vector3d t = start.t;

  AdjustSmallAngles(q, normalized, options, m, t, &result);
  result.linear_rms_residual = RmsOf(m, t, q, normalized);

  // Back to the caller's frame: with x = centroid + scale q, x_c = scale M (q - q_oc), and the
  // image is scale-free, so x_oc = centroid + scale q_oc with q_oc = -M^T t.
  photogrammetry::CameraPose pose_q;
  pose_q.M = m;
  pose_q.x_oc = -m.transpose() * t;
  std::string refine_failure;
  if (options.refine) {
    Eigen::Matrix<double, 6, 6> cov_q;
    const double sigma = options.image_sigma;
    if (internal::RefineResection(q,
                                  normalized,
                                  sigma,
                                  options.max_refine_iterations,
                                  &pose_q,
                                  &cov_q,
                                  &refine_failure)) {
      result.refined = true;
      result.covariance = cov_q;
      result.covariance.block<3, 3>(0, 3) *= scale;
      result.covariance.block<3, 3>(3, 0) *= scale;
      result.covariance.block<3, 3>(3, 3) *= scale * scale;
    }
  }
  result.pose.M = pose_q.M;
  result.pose.x_oc = centroid + scale * pose_q.x_oc;
  result.rms_residual = ReprojectionRms(result.pose, points_global, normalized);
  if (!std::isfinite(result.rms_residual)) {
    result.reason = "a control point is behind the solved camera";
    return result;
  }
  if (options.refine && !result.refined) {
    result.reason = "image-residual refinement did not converge (" + refine_failure + ")";
    return result;
  }
  result.ok = true;
  return result;
}

OutlierResistantResection ResectLeavingOutOutliers(
    const std::vector<Eigen::Vector3d>& points_global,
    const std::vector<Eigen::Vector2d>& normalized,
    double gate,
    int min_points,
    const ResectionOptions& options) {
  OutlierResistantResection out;
  out.kept.assign(points_global.size(), true);
  std::vector<Eigen::Vector3d> points = points_global;
  std::vector<Eigen::Vector2d> image = normalized;
  std::vector<std::size_t> index(points.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = i;
  for (;;) {
    out.resection = Resect(points, image, options);
    if (!out.resection.usable() || static_cast<int>(points.size()) <= min_points) return out;
    std::size_t worst = 0;
    double worst_residual = -1.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double r =
          (photogrammetry::ProjectNormalized(out.resection.pose, points[i]) - image[i]).norm();
      if (r > worst_residual) {
        worst_residual = r;
        worst = i;
      }
    }
    if (!(worst_residual > gate)) return out;
    out.kept[index[worst]] = false;
    ++out.num_left_out;
    points.erase(points.begin() + static_cast<std::ptrdiff_t>(worst));
    image.erase(image.begin() + static_cast<std::ptrdiff_t>(worst));
    index.erase(index.begin() + static_cast<std::ptrdiff_t>(worst));
  }
}

}  // namespace lvt::calibration
