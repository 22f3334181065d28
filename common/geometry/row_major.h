// Eigen <-> the fixed arrays of the topic types (idl/lvt/*.idl): a 3x3 matrix travels as
// double[9], row after row, a 3-vector as double[3]. Every sample conversion (common/wire,
// the tracker's wire code, the virtual lab's ground truth) goes through these four.
//
// They live in geometry rather than in common/wire because the virtual lab publishes poses
// too and must not link the wire layer (which brings the calibration library and Ceres); they
// need nothing but Eigen.
#pragma once

#include <Eigen/Core>

namespace lvt::geometry {

void ToRowMajor(const Eigen::Matrix3d& m, double (&out)[9]);
Eigen::Matrix3d FromRowMajor(const double (&in)[9]);
void ToArray(const Eigen::Vector3d& v, double (&out)[3]);
Eigen::Vector3d FromArray(const double (&in)[3]);

}  // namespace lvt::geometry
