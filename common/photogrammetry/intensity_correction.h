// The intensity bias of thesis 3.3.1: "if a marker is placed in a fixed location and observed
// over a range of intensity values ... the mean detected position will vary in a repeatable
// manner", by 1-2 SU near the centre of the field and 10 or more at the edges, in a direction
// that depends on where in the field the image is. The thesis measured it on the X-Y plotter
// through a circular variable-density filter and left it uncorrected.
//
// This table holds that movement: on a 17 x 17 grid of raw image positions, for each 4-bit
// intensity level 1..15, the shift of the mean raw image from where the same LED reads at the
// plotter run's own intensity. The 51 x 51 table of 4.2.1 was measured at that intensity, so
// it already holds the bias there; subtracting this shift first makes a reading at any level
// look as it would have at the plotter's, and the two corrections add without counting the
// bias twice. Bilinear between grid nodes, linear between levels; levels beyond the measured
// range keep the nearest measured level's shift (a filter can only dim: readings brighter than
// the plotter's, and saturated ones, are not covered).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace lvt::photogrammetry {

class IntensityCorrectionTable {
 public:
  static constexpr int kNodesPerAxis = 17;
  static constexpr int kLevels = 15;  // 4-bit intensity 1..15
  // Nodes span the plotter grid's coverage of the field (0.96 of it, as the 4.2.1 run): from
  // kFirstNodeSu to 4096 - kFirstNodeSu in 16 squares.
  static constexpr double kFirstNodeSu = 82.0;
  static constexpr double kSpacingSu = (4096.0 - 2.0 * kFirstNodeSu) / (kNodesPerAxis - 1);
  static constexpr int kValues = kNodesPerAxis * kNodesPerAxis * kLevels * 2;

  // No correction: every shift zero.
  IntensityCorrectionTable();
  // From the flat values of values() (kValues numbers); false if the count is wrong or a value
  // is not finite (the table is then left as it was).
  bool Assign(const std::vector<double>& values);

  static double NodePositionSu(int index) { return kFirstNodeSu + kSpacingSu * index; }
  // Node (iu, iv) at `level` (1..15). Preconditions: indices in range.
  void SetShift(int iu, int iv, int level, const Eigen::Vector2d& shift_su);
  Eigen::Vector2d NodeShift(int iu, int iv, int level) const;

  // The shift of a reading at raw_su with (mean) 4-bit intensity `level`: subtract it from the
  // raw image before the 4.2.1 correction. Positions beyond the outer nodes take the edge
  // square's bilinear form extended; levels are clamped to 1..15.
  Eigen::Vector2d Shift(const Eigen::Vector2d& raw_su, double level) const;

  // Every shift, node by node (iv rows of iu), level 1..15, (du, dv): the serialised form.
  const std::vector<double>& values() const { return values_; }
  bool empty() const;  // all zero: no correction

 private:
  static int Index(int iu, int iv, int level) {
    return ((iv * kNodesPerAxis + iu) * kLevels + (level - 1)) * 2;
  }
  Eigen::Vector2d ShiftAtLevel(const Eigen::Vector2d& raw_su, int level) const;
  std::vector<double> values_;
};

}  // namespace lvt::photogrammetry
