#include "geometry/rotation.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace lvt::geometry {

Eigen::Matrix3d RotationX(double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}

Eigen::Matrix3d RotationY(double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Eigen::Matrix3d RotationZ(double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d k;
  k << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return k;
}

Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& rotation_vector_rad) {
  const double theta2 = rotation_vector_rad.squaredNorm();
  const Eigen::Matrix3d k = Skew(rotation_vector_rad);
  double a;  // sin(t)/t
  double b;  // (1-cos(t))/t^2
  if (theta2 < 1e-8) {
    // Taylor terms to O(t^4): the closed forms lose all digits to cancellation here.
    a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0;
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
  } else {
    const double theta = std::sqrt(theta2);
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  return Eigen::Matrix3d::Identity() + a * k + b * k * k;
}

Eigen::Vector3d VectorFromRotation(const Eigen::Matrix3d& rotation) {
  // Through the quaternion: stable at every angle, unlike acos((tr-1)/2) near 0 and pi.
  Eigen::Quaterniond q = QuaternionFromRotation(rotation);
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) {
    // angle ~ 2*s/w; first order is exact enough at this size.
    return 2.0 * v / q.w();
  }
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

Eigen::Matrix3d SmallAngleMatrix(const Eigen::Vector3d& small_angles_rad) {
  const double alpha = small_angles_rad.x();
  const double beta = small_angles_rad.y();
  const double gamma = small_angles_rad.z();
  Eigen::Matrix3d b;
  b << 1, gamma, -beta, -gamma, 1, alpha, beta, -alpha, 1;
  return b;
}

Eigen::Quaterniond QuaternionFromRotation(const Eigen::Matrix3d& rotation) {
  // Shepperd's choice of the largest diagonal term keeps the division well conditioned.
  const Eigen::Matrix3d& m = rotation;
  const double tr = m.trace();
  double w, x, y, z;
  if (tr >= m(0, 0) && tr >= m(1, 1) && tr >= m(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 + tr));
    w = 0.25 * s;
    x = (m(2, 1) - m(1, 2)) / s;
    y = (m(0, 2) - m(2, 0)) / s;
    z = (m(1, 0) - m(0, 1)) / s;
  } else if (m(0, 0) >= m(1, 1) && m(0, 0) >= m(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 + m(0, 0) - m(1, 1) - m(2, 2)));
    w = (m(2, 1) - m(1, 2)) / s;
    x = 0.25 * s;
    y = (m(0, 1) + m(1, 0)) / s;
    z = (m(0, 2) + m(2, 0)) / s;
  } else if (m(1, 1) >= m(2, 2)) {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 - m(0, 0) + m(1, 1) - m(2, 2)));
    w = (m(0, 2) - m(2, 0)) / s;
    x = (m(0, 1) + m(1, 0)) / s;
    y = 0.25 * s;
    z = (m(1, 2) + m(2, 1)) / s;
  } else {
    const double s = 2.0 * std::sqrt(std::max(0.0, 1.0 - m(0, 0) - m(1, 1) + m(2, 2)));
    w = (m(1, 0) - m(0, 1)) / s;
    x = (m(0, 2) + m(2, 0)) / s;
    y = (m(1, 2) + m(2, 1)) / s;
    z = 0.25 * s;
  }
  Eigen::Quaterniond q(w, x, y, z);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Matrix3d RotationFromQuaternion(const Eigen::Quaterniond& q) {
  assert(q.norm() > 0.0);
  return q.normalized().toRotationMatrix();
}

double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return VectorFromRotation(a.transpose() * b).norm();
}

bool IsOrthogonal(const Eigen::Matrix3d& r, double tol) {
  if (!r.allFinite()) return false;
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tol;
}

bool IsRotation(const Eigen::Matrix3d& r, double tol) {
  return IsOrthogonal(r, tol) && r.determinant() > 0.0;
}

}  // namespace lvt::geometry
