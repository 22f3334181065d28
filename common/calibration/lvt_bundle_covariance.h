// Rank check and covariance of the LVT bundle adjustment (lvt_bundle.cpp), from the Jacobian
// at the solution. Free of Ceres: the bundle hands over the Jacobian in compressed-row form.
#pragma once

#include <string>
#include <vector>

#include "calibration/lvt_calibration.h"

namespace lvt::calibration::internal {

// What one variable parameter block of the bundle is, for the covariance's layout and for a
// rank report a person can act on.
struct BundleColumnBlock {
  enum class Kind { kUnit, kPlacementRotation, kPlacementTranslation, kMarker, kTableAxis };
  Kind kind = Kind::kUnit;
  int size = 0;
  int unit = -1;  // kUnit: index into LvtProblem::units
  int index = 0;  // kUnit: first unit-parameter index (UnitParameterName); placement; marker
};

// The Jacobian of the robustified residuals at the solution. Rows in the order images (two
// per observation), encoder-reading priors (one per reading), gauge rows, distance-sum row;
// columns: the variable blocks in `blocks` order, then one per encoder reading.
struct BundleJacobian {
  int num_rows = 0;
  int num_cols = 0;
  std::vector<int> rows;  // compressed rows: row r spans [rows[r], rows[r + 1])
  std::vector<int> cols;
  std::vector<double> values;
  double cost = 0.0;  // half the sum of squared robustified residuals
  int num_readings = 0;
  int num_image_rows = 0;
  bool has_distance_row = false;
  std::vector<BundleColumnBlock> blocks;
};

// How the rows are weighted for the covariance (each by its own measurement error).
struct BundleRowErrors {
  double reading_prior_sigma_su = 1.0;  // the image noise the reading priors were weighted with
  double distance_sum_sigma_m = 0.0;    // error of the sum of measured distances; 0 = exact
  double constraint_weight = 1.0;       // SU per metre of the gauge and distance rows
};

// Empty when the parameters are determined; else how many combinations are not and which
// parameters span them ("[null direction 1: unit 1 x_om x, ...]").
std::string BundleRankDeficiency(const BundleJacobian& jacobian,
                                 const LvtProblem& problem,
                                 double rank_tolerance);

// Sets result->sigma_su and, unless the data are perfect, the units' covariances and the
// structure markers' standard deviations.
void FillBundleCovariance(const BundleJacobian& jacobian,
                          const BundleRowErrors& errors,
                          double image_sigma_su,
                          LvtCalibrationResult* result);

}  // namespace lvt::calibration::internal
