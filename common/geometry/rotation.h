// Rotations in the three forms the tracker needs: orthogonal matrix, unit quaternion and
// rotation vector (axis * angle), plus the linearised small-angle matrix of thesis eq. 4.15
// used by the iterative refinements of chapter 4 and appendix B.
//
// Convention: a matrix R maps vectors of frame A into frame B (`b_from_a`), acting on column
// vectors, x_b = R x_a. RotationX/Y/Z are the active right-handed rotations about the axes.
#pragma once

#include <Eigen/Dense>

namespace lvt::geometry {

Eigen::Matrix3d RotationX(double angle_rad);
Eigen::Matrix3d RotationY(double angle_rad);
Eigen::Matrix3d RotationZ(double angle_rad);

// Rodrigues' formula: the rotation by |v| radians about v/|v|. Exact near zero (series).
Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& rotation_vector_rad);

// Inverse of RotationFromVector with angle in [0, pi]. At exactly pi the axis sign is
// arbitrary (both are the same rotation). Precondition: `rotation` is proper orthogonal.
Eigen::Vector3d VectorFromRotation(const Eigen::Matrix3d& rotation);

// Eq. 4.15 with (alpha, beta, gamma) = small_angles_rad:
//   B = [ 1  g -b ; -g  1  a ; b -a  1 ] = I - [w]x,  w = (a, b, g).
// It is the first-order form of RotationFromVector(-w); it is not orthogonal, which is why
// the thesis passes it through polar decomposition when the angles are not tiny.
Eigen::Matrix3d SmallAngleMatrix(const Eigen::Vector3d& small_angles_rad);

// Cross-product (skew) matrix: Skew(a) * b == a.cross(b).
Eigen::Matrix3d Skew(const Eigen::Vector3d& a);

// Unit quaternion <-> matrix. QuaternionFromRotation returns w >= 0 so a round trip is
// unique. Precondition: `rotation` is proper orthogonal; the quaternion need not be unit
// for RotationFromQuaternion (it is normalised first) but must not be zero.
Eigen::Quaterniond QuaternionFromRotation(const Eigen::Matrix3d& rotation);
Eigen::Matrix3d RotationFromQuaternion(const Eigen::Quaterniond& q);

// Geodesic angle between two rotations, in [0, pi].
double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// True when |R^T R - I|_max <= tol. With `proper`, also det R > 0; without, either sign
// (matrices through a mirror have det -1).
bool IsOrthogonal(const Eigen::Matrix3d& r, double tol = 1e-9);
bool IsRotation(const Eigen::Matrix3d& r, double tol = 1e-9);

}  // namespace lvt::geometry
