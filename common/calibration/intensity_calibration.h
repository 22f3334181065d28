// The intensity run of thesis 3.3.1 solved into a photogrammetry::IntensityCorrectionTable.
//
// The run: the plotter LED at a grid of positions over the field, each read through a
// variable-density filter at several transmissions, 1 (no filter) among them. At one position
// every reading is the same LED at the same place, so whatever moves between readings is the
// intensity bias; the unfiltered reading is the reference, the intensity the 4.2.1 plotter
// run saw there.
//
//  1. Per position: the shift s_k = raw_k - raw_ref of each filtered reading at its mean 4-bit
//     level l_k, with (l_ref, 0) for the reference; resampled onto the integer levels 1..15,
//     linear between measured levels. Below the dimmest level measured the dimmest shift is
//     kept; above the reference, the slope of the top segment is extended (by at most
//     kMaxExtrapolationLevels levels: a filter only dims, so brighter readings are not
//     measured and a local linear trend is the honest guess; beyond, the shift is held).
//  2. Per table node and level: a weighted local linear fit s(u) = a + B (u - node) over the
//     positions whose reference image lies within 1.6 grid spacings (Gaussian weights of 0.8
//     spacings), evaluated at the node: the positions' images do not fall on the nodes (lens
//     distortion, the plotter's misalignment), and the fit carries the field's gradient
//     across that offset. Fewer than three positions: their weighted mean; none: zero.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "photogrammetry/intensity_correction.h"

namespace lvt::calibration {

struct IntensityRunReading {
  int position = 0;  // one id per plotter position (readings of one position share it)
  double transmission = 1.0;
  Eigen::Vector2d raw_su = Eigen::Vector2d::Zero();  // mean raw image
  double level = 0.0;                                // mean 4-bit intensity
};

struct IntensityCalibrationResult {
  photogrammetry::IntensityCorrectionTable table;
  int positions = 0;  // with an unfiltered reading and at least one filtered
  int readings = 0;   // filtered readings used
  // Over the filtered readings: the measured shift from the reference (what the table should
  // remove), and what is left once the table's prediction is removed (SU, 2D norm).
  double shift_rms_su = 0.0;
  double shift_max_su = 0.0;
  double residual_rms_su = 0.0;
  double residual_max_su = 0.0;
  bool ok = false;
  std::string reason;
};

inline constexpr int kMaxExtrapolationLevels = 4;

// IntensityRunReading::position of grid node (node_i, node_j) of the run (at most 51 x 51).
inline int IntensityRunPosition(int node_i, int node_j) { return node_j * 1000 + node_i; }

IntensityCalibrationResult CalibrateIntensityBias(const std::vector<IntensityRunReading>& readings);

}  // namespace lvt::calibration
