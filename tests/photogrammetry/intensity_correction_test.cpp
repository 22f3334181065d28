// photogrammetry/intensity_correction.h: the table reproduces exactly what its interpolation
// promises (bilinear in position, linear in level, clamped levels) and refuses bad values.
#include "photogrammetry/intensity_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lvt::photogrammetry {
namespace {

using Table = IntensityCorrectionTable;

// A field bilinear in (u, v) and linear in level: what the table's interpolation is exact for.
Eigen::Vector2d Field(const Eigen::Vector2d& su, double level) {
  const double u = su.x() / 1000.0, v = su.y() / 1000.0;
  return {0.3 + 1.2 * u - 0.7 * v + 0.4 * u * v + 0.25 * level,
          -1.0 + 0.2 * u + 0.9 * v - 0.3 * u * v - 0.1 * level};
}

Table FilledWithField() {
  Table t;
  for (int iv = 0; iv < Table::kNodesPerAxis; ++iv)
    for (int iu = 0; iu < Table::kNodesPerAxis; ++iu)
      for (int level = 1; level <= Table::kLevels; ++level)
        t.SetShift(
            iu, iv, level, Field({Table::NodePositionSu(iu), Table::NodePositionSu(iv)}, level));
  return t;
}

TEST(IntensityCorrection, InterpolationIsExactForBilinearFieldsLinearInLevel) {
  const Table t = FilledWithField();
  std::mt19937_64 rng(33);
  std::uniform_real_distribution<double> su(0.0, 4095.0), level(1.0, 15.0);
  double worst = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector2d p(su(rng), su(rng));
    const double l = level(rng);
    worst = std::max(worst, (t.Shift(p, l) - Field(p, l)).norm());
  }
  EXPECT_LT(worst, 1e-12);  // beyond the outer nodes too: the edge squares extend
}

TEST(IntensityCorrection, LevelsOutsideOneToFifteenAreClamped) {
  const Table t = FilledWithField();
  const Eigen::Vector2d p(1234.5, 3001.0);
  EXPECT_LT((t.Shift(p, 0.2) - Field(p, 1.0)).norm(), 1e-12);
  EXPECT_LT((t.Shift(p, 18.0) - Field(p, 15.0)).norm(), 1e-12);
  EXPECT_EQ(t.Shift(p, std::numeric_limits<double>::quiet_NaN()), Eigen::Vector2d::Zero());
}

TEST(IntensityCorrection, AssignRefusesWrongCountsAndNonFiniteValues) {
  Table t;
  EXPECT_TRUE(t.empty());
  std::vector<double> values(Table::kValues, 0.5);
  EXPECT_FALSE(t.Assign(std::vector<double>(Table::kValues - 1, 0.5)));
  values[17] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(t.Assign(values));
  EXPECT_TRUE(t.empty());  // left as it was
  values[17] = 0.5;
  ASSERT_TRUE(t.Assign(values));
  EXPECT_FALSE(t.empty());
  EXPECT_EQ(t.NodeShift(3, 4, 7), Eigen::Vector2d(0.5, 0.5));
}

}  // namespace
}  // namespace lvt::photogrammetry
