#include "photogrammetry/lut_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lvt::photogrammetry {
namespace {

using Table = InternalCorrectionTable;

// A smooth, anti-symmetric distortion field of a few tens of SU like figures 4.2-4.7.
Eigen::Vector2d Field(double u, double v) {
  const double x = (u - 2048.0) / 2048.0;
  const double y = (v - 2048.0) / 2048.0;
  return {12.0 * x * (x * x + y * y) + 3.0 * std::sin(2.0 * y),
          -9.0 * y * (x * x + y * y) + 2.0 * x * y};
}

Table TableFromField() {
  Table t;
  for (int iv = 0; iv < Table::kNodesPerAxis; ++iv) {
    for (int iu = 0; iu < Table::kNodesPerAxis; ++iu) {
      t.SetNode(
          iu, iv, Field(Table::NodePositionSu(iu), Table::NodePositionSu(iv)), t.NodeValid(iu, iv));
    }
  }
  return t;
}

TEST(LutCorrection, GridGeometryOfSection421) {
  EXPECT_DOUBLE_EQ(Table::NodePositionSu(0), 23.0);
  EXPECT_DOUBLE_EQ(Table::NodePositionSu(50), 23.0 + 50 * 81.0);  // 4073: 22 SU left to 4095
  const Table t;
  int invalid = 0;
  for (int iv = 0; iv < 51; ++iv)
    for (int iu = 0; iu < 51; ++iu) invalid += t.NodeValid(iu, iv) ? 0 : 1;
  EXPECT_EQ(invalid, 51 * 51 - 47 * 47);  // the two outer rings
}

TEST(LutCorrection, NodesAreReproducedExactly) {
  const Table t = TableFromField();
  for (int iv = 2; iv <= 48; ++iv) {
    for (int iu = 2; iu <= 48; ++iu) {
      const CorrectionResult r = t.Correct({Table::NodePositionSu(iu), Table::NodePositionSu(iv)});
      ASSERT_TRUE(r.usable());
      ASSERT_LT((r.correction_su - t.NodeCorrection(iu, iv)).norm(), 1e-12);
    }
  }
}

TEST(LutCorrection, BilinearShapeFunctionsInterpolate) {
  // A field bilinear in each square must be reproduced exactly anywhere inside it, and a
  // smooth one to the interpolation error of 81 SU squares.
  Table bilinear;
  for (int iv = 0; iv < 51; ++iv)
    for (int iu = 0; iu < 51; ++iu) {
      const double u = Table::NodePositionSu(iu);
      const double v = Table::NodePositionSu(iv);
      bilinear.SetNode(iu, iv, {1e-3 * u + 2e-6 * u * v, -2e-3 * v}, bilinear.NodeValid(iu, iv));
    }
  const Table smooth = TableFromField();
  std::mt19937_64 rng(421);
  std::uniform_real_distribution<double> in(185.0, 3911.0);  // valid squares
  double worst = 0.0;
  for (int t = 0; t < 20000; ++t) {
    const double u = in(rng);
    const double v = in(rng);
    const CorrectionResult b = bilinear.Correct({u, v});
    ASSERT_TRUE(b.usable());
    ASSERT_NEAR(b.correction_su.x(), 1e-3 * u + 2e-6 * u * v, 1e-10);
    ASSERT_NEAR(b.correction_su.y(), -2e-3 * v, 1e-10);
    const CorrectionResult s = smooth.Correct({u, v});
    ASSERT_TRUE(s.usable());
    worst = std::max(worst, (s.correction_su - Field(u, v)).norm());
  }
  EXPECT_LT(worst, 0.05);  // SU; well under the 0.7 SU scatter of section 4.2.1
}

TEST(LutCorrection, OuterRingsAndBorderAreRejected) {
  const Table t = TableFromField();
  EXPECT_EQ(t.Correct({10.0, 2000.0}).status, CorrectionStatus::kOutsideGrid);  // border
  EXPECT_EQ(t.Correct({4080.0, 2000.0}).status, CorrectionStatus::kOutsideGrid);
  EXPECT_EQ(t.Correct({100.0, 2000.0}).status, CorrectionStatus::kInvalidRegion);  // ring 0/1
  EXPECT_EQ(t.Correct({2000.0, 3950.0}).status, CorrectionStatus::kInvalidRegion);
  EXPECT_EQ(t.Correct({-1.0, 2000.0}).status, CorrectionStatus::kOutsideSensor);
  EXPECT_EQ(t.Correct({2000.0, 4096.0}).status, CorrectionStatus::kOutsideSensor);
  EXPECT_EQ(t.Correct({std::nan(""), 2000.0}).status, CorrectionStatus::kNotFinite);
  EXPECT_TRUE(t.Correct({185.0, 3911.0}).usable());  // the usable field's corners
  EXPECT_FALSE(t.Correct({184.9, 2000.0}).usable());
  // A node marked bad by calibration invalidates its four squares only.
  Table bad = t;
  bad.SetNode(25, 25, {0.0, 0.0}, false);
  const double c = Table::NodePositionSu(25);
  EXPECT_EQ(bad.Correct({c - 40, c + 40}).status, CorrectionStatus::kInvalidRegion);
  EXPECT_TRUE(bad.Correct({c - 90, c}).usable());
  Table nan_node = t;
  nan_node.SetNode(10, 10, {std::nan(""), 0.0}, true);
  EXPECT_FALSE(nan_node.NodeValid(10, 10));
}

// An invalid node's stored value must never reach a correction, even with weight zero on
// the edge of the usable field (0 x NaN is NaN): fill every invalid node with garbage and the
// corrections must equal those of the same table with the garbage never written.
TEST(LutCorrection, InvalidNodeValuesNeverReachAResult) {
  const Table clean = TableFromField();
  const double garbage[] = {std::nan(""), std::numeric_limits<double>::infinity(), 1e308};
  for (const double g : garbage) {
    Table dirty = clean;
    for (int iv = 0; iv < 51; ++iv)
      for (int iu = 0; iu < 51; ++iu)
        if (!clean.NodeValid(iu, iv)) dirty.SetNode(iu, iv, {g, -g}, false);
    dirty.SetNode(25, 25, {g, g}, false);  // an interior node a calibration refused
    Table reference = clean;
    reference.SetNode(25, 25, clean.NodeCorrection(25, 25), false);
    const DenseCorrectionTable dense(dirty);
    // Every node line and square centre, so the edges of the usable field are hit exactly.
    for (int j = 0; j <= 100; ++j) {
      for (int i = 0; i <= 100; ++i) {
        const Eigen::Vector2d raw(23.0 + 40.5 * i, 23.0 + 40.5 * j);
        const CorrectionResult want = reference.Correct(raw);
        for (const CorrectionResult& got : {dirty.Correct(raw), dense.Correct(raw)}) {
          ASSERT_EQ(got.status, want.status) << raw.transpose() << " garbage " << g;
          if (!got.usable()) continue;
          ASSERT_TRUE(got.correction_su.allFinite()) << raw.transpose() << " garbage " << g;
          ASSERT_LT((got.correction_su - want.correction_su).norm(), 1e-9) << raw.transpose();
        }
      }
    }
    // The point the review found: on the last valid node line, next to the outer rings.
    const CorrectionResult edge = dirty.Correct({3911.0, 2000.0});
    ASSERT_TRUE(edge.usable());
    EXPECT_TRUE(edge.correction_su.allFinite()) << edge.correction_su.transpose();
    EXPECT_EQ(dirty.NodeCorrection(49, 30), Eigen::Vector2d::Zero());  // nothing kept
  }
}

TEST(LutCorrection, DenseFormAgreesEverywhere) {
  const Table t = TableFromField();
  const DenseCorrectionTable dense(t);
  std::mt19937_64 rng(51);
  std::uniform_real_distribution<double> any(-10.0, 4105.0);
  for (int k = 0; k < 50000; ++k) {
    const Eigen::Vector2d raw(any(rng), any(rng));
    const CorrectionResult a = t.Correct(raw);
    const CorrectionResult b = dense.Correct(raw);
    ASSERT_EQ(a.status, b.status) << raw.transpose();
    if (a.usable()) {
      ASSERT_LT((a.correction_su - b.correction_su).norm(), 1e-9);
    }
  }
}

TEST(LutCorrection, RawFromCorrectedInvertsTheTable) {
  const Table t = TableFromField();
  CameraIntrinsics in;
  in.principal_distance_su = 7643.0;
  in.principal_point_su = {2048.0, 2048.0};
  std::mt19937_64 rng(52);
  std::uniform_real_distribution<double> in_field(300.0, 3800.0);
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector2d raw(in_field(rng), in_field(rng));
    const NormalizedResult n = NormalizedFromRaw(in, t, raw);
    ASSERT_TRUE(n.usable());
    const RawResult back = RawFromCorrected(in, t, CorrectedFromNormalized(in, n.normalized));
    ASSERT_TRUE(back.usable());
    ASSERT_LT((back.raw_su - raw).norm(), 1e-6);
  }
  EXPECT_FALSE(RawFromCorrected(in, t, {-2040.0, 0.0}).usable());  // would be in the border
  EXPECT_FALSE(RawFromCorrected(in, t, {std::nan(""), 0.0}).usable());
}

}  // namespace
}  // namespace lvt::photogrammetry
