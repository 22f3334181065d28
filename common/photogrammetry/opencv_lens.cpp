#include "photogrammetry/opencv_lens.h"

#include <Eigen/Dense>
#include <cmath>

#include "geometry/rotation.h"

namespace lvt::photogrammetry {

double OpenCvLens::PixelsPerNormalized() const { return std::sqrt(fx * fy); }

namespace {

// The distortion of the header on normalised coordinates (x', y') -> (x'', y''), and its
// Jacobian: d radial / dx = 2 x (k1 + 2 k2 r^2 + 3 k3 r^4), likewise for y.
Eigen::Vector2d DistortNormalized(const OpenCvLens& l, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (l.k1 + r2 * (l.k2 + r2 * l.k3));
  return {x * radial + 2.0 * l.p1 * x * y + l.p2 * (r2 + 2.0 * x * x),
          y * radial + l.p1 * (r2 + 2.0 * y * y) + 2.0 * l.p2 * x * y};
}

Eigen::Matrix2d DistortionJacobian(const OpenCvLens& l, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (l.k1 + r2 * (l.k2 + r2 * l.k3));
  const double dradial = 2.0 * (l.k1 + r2 * (2.0 * l.k2 + 3.0 * r2 * l.k3));  // times x or y
  Eigen::Matrix2d j;
  j(0, 0) = radial + x * x * dradial + 2.0 * l.p1 * y + 6.0 * l.p2 * x;
  j(0, 1) = x * y * dradial + 2.0 * l.p1 * x + 2.0 * l.p2 * y;
  j(1, 0) = x * y * dradial + 2.0 * l.p1 * x + 2.0 * l.p2 * y;
  j(1, 1) = radial + y * y * dradial + 6.0 * l.p1 * y + 2.0 * l.p2 * x;
  return j;
}

}  // namespace

Eigen::Matrix2d OpenCvLens::Jacobian(const Eigen::Vector2d& normalized) const {
  Eigen::Matrix2d k;
  k << fx, skew, 0.0, fy;
  return k * DistortionJacobian(*this, normalized);
}

double OpenCvLens::PixelsPerNormalizedAt(const Eigen::Vector2d& normalized) const {
  return std::sqrt(std::abs(Jacobian(normalized).determinant()));
}

std::optional<Eigen::Vector2d> OpenCvLens::Undistort(const Eigen::Vector2d& pixel) const {
  // The distorted normalised point (x'', y'') from the pixel (K is upper triangular), then
  // Newton on DistortNormalized(n) = target from n = target.
  const double yd = (pixel.y() - cy) / fy;
  const Eigen::Vector2d target((pixel.x() - cx - skew * yd) / fx, yd);
  Eigen::Vector2d n = target;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Vector2d error = DistortNormalized(*this, n) - target;
    if (error.norm() < 1e-14 * (1.0 + target.norm())) return n;
    const Eigen::Vector2d step = DistortionJacobian(*this, n).partialPivLu().solve(error);
    if (!step.allFinite()) return std::nullopt;
    n -= step;
  }
  return std::nullopt;
}

Eigen::Vector2d OpenCvLens::Distort(const Eigen::Vector2d& n) const {
  const Eigen::Vector2d d = DistortNormalized(*this, n);
  return {fx * d.x() + skew * d.y() + cx, fy * d.y() + cy};
}

CameraPose PoseFromOpenCv(const Eigen::Vector3d& rodrigues, const Eigen::Vector3d& t) {
  CameraPose pose;
  pose.M = geometry::RotationFromVector(rodrigues);
  pose.x_oc = -pose.M.transpose() * t;
  return pose;
}

}  // namespace lvt::photogrammetry
