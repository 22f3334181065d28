#include "calibration/dlt.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace lvt::calibration {
namespace {

// Similarity that maps the points to zero mean and unit isotropic spread. The spread is the
// population standard deviation of all coordinates together (about their common mean): this is
// the normalisation the published cube coefficients were computed with; any isotropic scale
// gives a well-conditioned system, but only this one reproduces those digits.
template <int D>
Eigen::Matrix<double, D + 1, D + 1> NormalisingTransform(
    const std::vector<Eigen::Matrix<double, D, 1>>& pts) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  double all_sum = 0.0;
  for (const auto& p : pts) {
    mean += p;
    all_sum += p.sum();
  }
  const double n = static_cast<double>(pts.size());
  mean /= n;
  const double all_mean = all_sum / (n * D);
  double var = 0.0;
  for (const auto& p : pts) {
    var += (p.array() - all_mean).square().sum();
  }
  const double scale = std::sqrt(var / (n * D));
  Eigen::Matrix<double, D + 1, D + 1> t = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  const double inv = scale > 0.0 ? 1.0 / scale : 1.0;
  t.template topLeftCorner<D, D>() *= inv;
  t.template topRightCorner<D, 1>() = -mean * inv;
  return t;
}

// Principal standard deviations s1 >= s2 >= s3 of the points about their centroid, from the
// SVD of the centred coordinates (singular values are accurate to eps * s1, where the
// eigenvalues of the scatter matrix would give s3 only to sqrt(eps) * s1).
void ControlFieldShape(const std::vector<Eigen::Vector3d>& points,
                       double* width_ratio,
                       double* depth_ratio) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& x : points) centroid += x;
  centroid /= static_cast<double>(points.size());
  Eigen::MatrixX3d centred(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) centred.row(i) = (points[i] - centroid).transpose();
  const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::MatrixX3d>(centred).singularValues();
  *width_ratio = s(0) > 0.0 ? s(1) / s(0) : 0.0;
  *depth_ratio = s(0) > 0.0 ? s(2) / s(0) : 0.0;
}

std::string FormatRatio(double ratio) {
  std::ostringstream text;
  text << std::setprecision(2) << ratio;  // as %.2g
  return text.str();
}

}  // namespace

Eigen::Matrix<double, 3, 4> DltMatrix(const DltCoefficients& L) {
  Eigen::Matrix<double, 3, 4> p;
  p << L(0), L(1), L(2), L(3), L(4), L(5), L(6), L(7), L(8), L(9), L(10), 1.0;
  return p;
}

bool DltProject(const DltCoefficients& L, const Eigen::Vector3d& point, Eigen::Vector2d* image) {
  const Eigen::Vector3d h = DltMatrix(L) * point.homogeneous();
  if (!std::isfinite(h.z()) || std::abs(h.z()) < 1e-300) {
    return false;
  }
  *image = h.head<2>() / h.z();
  return true;
}

DltResult CalibrateDlt(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector2d>& image,
                       const DltOptions& options) {
  DltResult result;
  result.num_points = static_cast<int>(points.size());
  if (points.size() != image.size()) {
    result.reason = "number of control points and image points differ";
    return result;
  }
  if (points.size() < 6) {
    result.reason = "DLT needs at least 6 control points (11 unknowns)";
    return result;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite() || !image[i].allFinite()) {
      result.reason = "non-finite coordinate in control point " + std::to_string(i);
      return result;
    }
  }
  // The control field's shape decides first whether the 11 coefficients can be determined
  // at all: on a plane they cannot (any homography of the plane fits, plus any multiple of
  // the plane's equation in each row), whatever rounding does to the SVD below.
  ControlFieldShape(points, &result.width_ratio, &result.depth_ratio);
  if (result.width_ratio < options.min_depth_ratio) {
    result.reason = "control points are (nearly) collinear (width " +
                    FormatRatio(result.width_ratio) +
                    " of their length): the 11 DLT parameters are not determined";
    return result;
  }
  if (result.depth_ratio < options.min_depth_ratio) {
    result.reason = "control points are (nearly) coplanar (depth " +
                    FormatRatio(result.depth_ratio) + " of their width, at least " +
                    FormatRatio(options.min_depth_ratio) +
                    " needed): the 11 DLT parameters are not determined";
    return result;
  }
  const Eigen::Matrix4d t_xyz = NormalisingTransform<3>(points);
  const Eigen::Matrix3d t_uv = NormalisingTransform<2>(image);

  const int n = static_cast<int>(points.size());
  Eigen::MatrixXd a(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x = (t_xyz * points[i].homogeneous()).head<3>();
    const Eigen::Vector2d uv = (t_uv * image[i].homogeneous()).head<2>();
    a.row(2 * i) << x.x(), x.y(), x.z(), 1, 0, 0, 0, 0, -uv.x() * x.x(), -uv.x() * x.y(),
        -uv.x() * x.z(), -uv.x();
    a.row(2 * i + 1) << 0, 0, 0, 0, x.x(), x.y(), x.z(), 1, -uv.y() * x.x(), -uv.y() * x.y(),
        -uv.y() * x.z(), -uv.y();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  // With 2n >= 12 rows there are 12 singular values; the null vector is the last.
  result.conditioning = s(10) > 0.0 ? s(11) / s(10) : 1.0;
  const Eigen::VectorXd h = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> p_norm;
  p_norm << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8), h(9), h(10), h(11);
  const Eigen::Matrix<double, 3, 4> p = t_uv.inverse() * p_norm * t_xyz;
  if (std::abs(p(2, 3)) < 1e-12 * p.norm()) {
    // L12 = 0: the global origin lies on the camera's vanishing plane; the L12 = 1 form of
    // eqs 4.3-4.4 cannot express this camera.
    result.reason = "L12 is zero: global origin on the camera's focal plane";
    return result;
  }
  const Eigen::Matrix<double, 3, 4> p1 = p / p(2, 3);
  result.L << p1(0, 0), p1(0, 1), p1(0, 2), p1(0, 3), p1(1, 0), p1(1, 1), p1(1, 2), p1(1, 3),
      p1(2, 0), p1(2, 1), p1(2, 2);

  double sum_sq = 0.0;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d uv;
    if (!DltProject(result.L, points[i], &uv)) {
      result.reason = "control point " + std::to_string(i) + " on the vanishing plane";
      return result;
    }
    sum_sq += (uv - image[i]).squaredNorm();
  }
  result.rms_residual = std::sqrt(sum_sq / n);
  // A field of proper shape can still leave the null vector undetermined (points on a
  // twisted cubic through the centre, for instance): two singular values both ~0.
  if (result.conditioning > 0.5 && s(11) < 1e-9 * s(0)) {
    result.reason =
        "the control points do not determine the 11 DLT parameters (two null directions)";
    return result;
  }
  result.ok = std::isfinite(result.rms_residual);
  if (!result.ok) {
    result.reason = "non-finite residual";
  }
  return result;
}

DltReconstruction ReconstructDlt(const std::vector<DltView>& views) {
  DltReconstruction out;
  if (views.size() < 2) {
    out.reason = "reconstruction needs at least 2 views";
    return out;
  }
  Eigen::MatrixXd a(2 * views.size(), 4);
  for (size_t i = 0; i < views.size(); ++i) {
    const DltCoefficients& L = views[i].L;
    const double u = views[i].image.x();
    const double v = views[i].image.y();
    a.row(2 * i) << L(0) - u * L(8), L(1) - u * L(9), L(2) - u * L(10), L(3) - u;
    a.row(2 * i + 1) << L(4) - v * L(8), L(5) - v * L(9), L(6) - v * L(10), L(7) - v;
  }
  if (!a.allFinite()) {
    out.reason = "non-finite coefficients or image coordinates";
    return out;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12 * h.norm()) {
    out.reason = "rays are parallel: point at infinity";
    return out;
  }
  out.point = h.head<3>() / h(3);
  double sum_sq = 0.0;
  for (const auto& view : views) {
    Eigen::Vector2d uv;
    if (!DltProject(view.L, out.point, &uv)) {
      out.reason = "reconstructed point on a camera's vanishing plane";
      return out;
    }
    sum_sq += (uv - view.image).squaredNorm();
  }
  out.rms_residual = std::sqrt(sum_sq / static_cast<double>(views.size()));
  out.ok = true;
  return out;
}

}  // namespace lvt::calibration
