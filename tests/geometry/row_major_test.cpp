// The topic types' array layout (geometry/row_major.h): row after row, so a transposed copy
// (the easy mistake) is caught by the layout check, not only by a round trip.
#include "geometry/row_major.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

namespace lvt::geometry {
namespace {

TEST(RowMajor, ElementOrderIsRowAfterRow) {
  Eigen::Matrix3d m;
  m << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  double a[9] = {};
  ToRowMajor(m, a);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(a[i], i + 1.0) << i;
  EXPECT_EQ(FromRowMajor(a), m);
}

TEST(RowMajor, VectorsRoundTrip) {
  const Eigen::Vector3d v(0.25, -1.5, 3e-9);
  double a[3] = {};
  ToArray(v, a);
  EXPECT_EQ(a[0], 0.25);
  EXPECT_EQ(a[2], 3e-9);
  EXPECT_EQ(FromArray(a), v);
}

}  // namespace
}  // namespace lvt::geometry
