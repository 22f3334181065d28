#include "calibration/lvt_bundle_covariance.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace lvt::calibration::internal {
namespace {

int NumParameters(const BundleJacobian& jacobian) {
  return jacobian.num_cols - jacobian.num_readings;
}

// Normal matrix J^T S^2 J over the unit, placement and structure columns, with S a weight per
// row. The reading columns are eliminated exactly (Schur complement): each reading has its own
// rows, so their block is diagonal.
Eigen::MatrixXd NormalMatrix(const BundleJacobian& jacobian,
                             const std::vector<double>& row_weight) {
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(jacobian.values.size());
  for (int r = 0; r < jacobian.num_rows; ++r) {
    for (int k = jacobian.rows[r]; k < jacobian.rows[r + 1]; ++k)
      trip.emplace_back(r, jacobian.cols[k], row_weight[r] * jacobian.values[k]);
  }
  Eigen::SparseMatrix<double> jac(jacobian.num_rows, jacobian.num_cols);
  jac.setFromTriplets(trip.begin(), trip.end());
  const Eigen::MatrixXd full = Eigen::MatrixXd(jac.transpose() * jac);
  const int n_readings = jacobian.num_readings;
  if (n_readings == 0) return full;
  const int n_params = NumParameters(jacobian);
  const Eigen::MatrixXd h_xr = full.topRightCorner(n_params, n_readings);
  const Eigen::VectorXd h_rr = full.diagonal().tail(n_readings);
  return Eigen::MatrixXd(full.topLeftCorner(n_params, n_params) -
                         h_xr * h_rr.cwiseInverse().asDiagonal() * h_xr.transpose());
}

// Column scaling: the eigenvalues then compare parameters of different units.
Eigen::MatrixXd Scaled(const Eigen::MatrixXd& h, Eigen::VectorXd* scale) {
  *scale = h.diagonal().cwiseSqrt();
  for (Eigen::Index i = 0; i < scale->size(); ++i) {
    if (!((*scale)(i) > 0.0)) (*scale)(i) = 1.0;
  }
  return Eigen::MatrixXd(scale->cwiseInverse().asDiagonal() * h *
                         scale->cwiseInverse().asDiagonal());
}

std::vector<std::string> ColumnNames(const BundleJacobian& jacobian, const LvtProblem& problem) {
  static const char* kAxis[4] = {"tilt_x", "tilt_z", "point_x", "point_z"};
  std::vector<std::string> names;
  for (const BundleColumnBlock& block : jacobian.blocks) {
    for (int k = 0; k < block.size; ++k) {
      std::ostringstream name;
      switch (block.kind) {
        case BundleColumnBlock::Kind::kUnit:
          name << "unit " << problem.units[block.unit].unit_id << " "
               << UnitParameterName(block.index + k);
          break;
        case BundleColumnBlock::Kind::kMarker:
          name << "structure marker " << block.index << " "
               << "xyz"[k];
          break;
        case BundleColumnBlock::Kind::kTableAxis:
          name << "table axis " << kAxis[k];
          break;
        case BundleColumnBlock::Kind::kPlacementRotation:
          name << "placement " << block.index << " w"
               << "xyz"[k];
          break;
        case BundleColumnBlock::Kind::kPlacementTranslation:
          name << "placement " << block.index << " t"
               << "xyz"[k];
          break;
      }
      names.push_back(name.str());
    }
  }
  return names;
}

}  // namespace

std::string BundleRankDeficiency(const BundleJacobian& jacobian,
                                 const LvtProblem& problem,
                                 double rank_tolerance) {
  // On the residuals as solved (the constraints at their solve weights), so that the check does
  // not depend on the noise level.
  const int n_params = NumParameters(jacobian);
  Eigen::VectorXd scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(
      Scaled(NormalMatrix(jacobian, std::vector<double>(jacobian.num_rows, 1.0)), &scale));
  const Eigen::VectorXd lambda = eig.eigenvalues();
  const double lambda_max = lambda.maxCoeff();
  const std::vector<std::string> column_name = ColumnNames(jacobian, problem);
  std::ostringstream report;
  int null_dims = 0;
  for (int i = 0; i < n_params; ++i) {
    if (lambda(i) > rank_tolerance * lambda_max) continue;
    ++null_dims;
    const Eigen::VectorXd v = eig.eigenvectors().col(i);
    std::vector<int> order(n_params);
    std::iota(order.begin(), order.end(), 0);
    std::sort(
        order.begin(), order.end(), [&](int a, int b) { return std::abs(v(a)) > std::abs(v(b)); });
    report << "[null direction " << null_dims << ": ";
    for (int k = 0; k < std::min(4, n_params); ++k) {
      report << column_name[order[k]] << (k + 1 < std::min(4, n_params) ? ", " : "");
    }
    report << "] ";
  }
  if (null_dims == 0) return {};
  std::ostringstream head;
  head << null_dims << " parameter combination(s) undetermined " << report.str();
  return head.str();
}

void FillBundleCovariance(const BundleJacobian& jacobian,
                          const BundleRowErrors& errors,
                          double image_sigma_su,
                          LvtCalibrationResult* result) {
  // Each row weighted by its own measurement error. Images by the image noise (given, or from
  // the residuals); the reading priors back to (error / sigma_reading); the gauge rows like
  // images (their share, (sigma / w)^2 along the gauge, is ~1 micrometre at 0.1 SU); the
  // distance row by the error of the measured sum, sqrt(sum std_m^2), or, when the distances
  // are given as exact, like the gauge.
  const int dof = jacobian.num_rows - jacobian.num_cols;
  double sigma2 = image_sigma_su * image_sigma_su;
  if (!(image_sigma_su > 0.0)) sigma2 = dof > 0 ? 2.0 * jacobian.cost / dof : 0.0;
  result->sigma_su = std::sqrt(sigma2);
  if (!(sigma2 > 0.0)) return;  // perfect data: no covariance to report
  std::vector<double> row_weight(jacobian.num_rows, 1.0 / result->sigma_su);
  for (int r = 0; r < jacobian.num_readings; ++r) {
    row_weight[jacobian.num_image_rows + r] = 1.0 / errors.reading_prior_sigma_su;
  }
  if (jacobian.has_distance_row && errors.distance_sum_sigma_m > 0.0) {
    row_weight.back() = 1.0 / (errors.constraint_weight * errors.distance_sum_sigma_m);
  }
  Eigen::VectorXd scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> information(
      Scaled(NormalMatrix(jacobian, row_weight), &scale));
  const Eigen::MatrixXd scaled_inv = information.eigenvectors() *
                                     information.eigenvalues().cwiseInverse().asDiagonal() *
                                     information.eigenvectors().transpose();
  const Eigen::MatrixXd cov =
      scale.cwiseInverse().asDiagonal() * scaled_inv * scale.cwiseInverse().asDiagonal();

  const std::vector<BundleColumnBlock>& blocks = jacobian.blocks;
  std::vector<int> col_start(blocks.size());
  for (size_t b = 0, c = 0; b < blocks.size(); c += blocks[b].size, ++b) {
    col_start[b] = static_cast<int>(c);
  }
  for (size_t b = 0; b < blocks.size(); ++b) {
    if (blocks[b].kind != BundleColumnBlock::Kind::kMarker) continue;
    const int i = col_start[b];
    result->structure.marker_sigma_m[blocks[b].index] =
        std::sqrt(std::max(0.0, cov.block<3, 3>(i, i).trace()));
  }
  // Scatter the unit blocks into each unit's 15 x 15 covariance.
  for (size_t a = 0; a < blocks.size(); ++a) {
    if (blocks[a].kind != BundleColumnBlock::Kind::kUnit) continue;
    for (size_t b = 0; b < blocks.size(); ++b) {
      if (blocks[b].kind != BundleColumnBlock::Kind::kUnit || blocks[b].unit != blocks[a].unit)
        continue;
      auto& target = result->units[blocks[a].unit].covariance;
      for (int i = 0; i < blocks[a].size; ++i) {
        for (int j = 0; j < blocks[b].size; ++j) {
          target(blocks[a].index + i, blocks[b].index + j) =
              cov(col_start[a] + i, col_start[b] + j);
        }
      }
    }
  }
}

}  // namespace lvt::calibration::internal
