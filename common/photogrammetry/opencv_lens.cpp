#include "photogrammetry/opencv_lens.h"

#include <Eigen/Dense>
#include <cmath>

#include "geometry/rotation.h"

namespace lvt::photogrammetry {

double OpenCvLens::PixelsPerNormalized() const { return std::sqrt(fx * fy); }

Eigen::Vector2d OpenCvLens::Distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return {fx * xd + skew * yd + cx, fy * yd + cy};
}

std::optional<Eigen::Vector2d> OpenCvLens::Undistort(const Eigen::Vector2d& pixel) const {
  // The distorted normalised point (x'', y'') from the pixel (K is upper triangular).
  const double yd = (pixel.y() - cy) / fy;
  const double xd = (pixel.x() - cx - skew * yd) / fx;
  const Eigen::Vector2d target(xd, yd);
  // Newton on D(x, y) = (x'', y''), D the distortion of the header, with its Jacobian:
  // dradial/dx = 2 x (k1 + 2 k2 r^2 + 3 k3 r^4), likewise for y.
  Eigen::Vector2d n = target;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = 2.0 * (k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3));  // times x or y
    const Eigen::Vector2d d(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
    Eigen::Matrix2d j;
    j(0, 0) = radial + x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
    j(0, 1) = x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
    j(1, 0) = x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
    j(1, 1) = radial + y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x;
    const Eigen::Vector2d error = d - target;
    if (error.norm() < 1e-14 * (1.0 + target.norm())) return n;
    const Eigen::Vector2d step = j.partialPivLu().solve(error);
    if (!step.allFinite()) return std::nullopt;
    n -= step;
  }
  const Eigen::Vector2d check = Distort(n);
  const Eigen::Vector2d back((check.x() - cx - skew * (check.y() - cy) / fy) / fx,
                             (check.y() - cy) / fy);
  if ((back - target).norm() < 1e-12 * (1.0 + target.norm())) return n;
  return std::nullopt;
}

CameraPose PoseFromOpenCv(const Eigen::Vector3d& rodrigues, const Eigen::Vector3d& t) {
  CameraPose pose;
  pose.M = geometry::RotationFromVector(rodrigues);
  pose.x_oc = -pose.M.transpose() * t;
  return pose;
}

}  // namespace lvt::photogrammetry
