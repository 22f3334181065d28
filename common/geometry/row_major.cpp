#include "geometry/row_major.h"

namespace lvt::geometry {

void ToRowMajor(const Eigen::Matrix3d& m, double (&out)[9]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = m(r, c);
}

Eigen::Matrix3d FromRowMajor(const double (&in)[9]) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = in[3 * r + c];
  return m;
}

void ToArray(const Eigen::Vector3d& v, double (&out)[3]) {
  for (int i = 0; i < 3; ++i) out[i] = v[i];
}

Eigen::Vector3d FromArray(const double (&in)[3]) { return {in[0], in[1], in[2]}; }

}  // namespace lvt::geometry
