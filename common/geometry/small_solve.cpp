#include "geometry/small_solve.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace lvt::geometry {

Vector6d SolveSymmetric6(const Matrix6d& a, const Vector6d& b) {
  double l[6][6];
  for (int j = 0; j < 6; ++j) {
    double d = a(j, j);
    for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
    if (!(d > 0.0)) return a.ldlt().solve(b);
    l[j][j] = std::sqrt(d);
    const double inv = 1.0 / l[j][j];
    for (int i = j + 1; i < 6; ++i) {
      double v = a(i, j);
      for (int k = 0; k < j; ++k) v -= l[i][k] * l[j][k];
      l[i][j] = v * inv;
    }
  }
  Vector6d y;  // L y = b
  for (int i = 0; i < 6; ++i) {
    double v = b(i);
    for (int k = 0; k < i; ++k) v -= l[i][k] * y(k);
    y(i) = v / l[i][i];
  }
  Vector6d x;  // L^T x = y
  for (int i = 5; i >= 0; --i) {
    double v = y(i);
    for (int k = i + 1; k < 6; ++k) v -= l[k][i] * x(k);
    x(i) = v / l[i][i];
  }
  return x;
}

}  // namespace lvt::geometry
