// Stage 2 of the LVT calibration (lvt_calibration.h): the joint bundle adjustment. The only
// Ceres translation unit of the LVT code (auto-diff is costly to compile).
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "calibration/lvt_calibration.h"

namespace lvt::calibration::internal {
namespace {

template <typename T>
void MulConst(const Eigen::Matrix3d& m, const T* v, T* out) {
  for (int r = 0; r < 3; ++r) out[r] = T(m(r, 0)) * v[0] + T(m(r, 1)) * v[1] + T(m(r, 2)) * v[2];
}
template <typename T>
void MulConstTransposed(const Eigen::Matrix3d& m, const T* v, T* out) {
  for (int r = 0; r < 3; ++r) out[r] = T(m(0, r)) * v[0] + T(m(1, r)) * v[1] + T(m(2, r)) * v[2];
}

// Basis rotations of 5.17 and 5.18 and their transposes applied to a vector.
template <typename T>
void ApplyTilt(const T& c, const T& s, bool transposed, const T* v, T* out) {
  const T sg = transposed ? -s : s;
  out[0] = v[0];
  out[1] = c * v[1] + sg * v[2];
  out[2] = -sg * v[1] + c * v[2];
}
template <typename T>
void ApplyTurn(const T& c, const T& s, bool transposed, const T* v, T* out) {
  const T st = transposed ? -s : s;
  out[0] = c * v[0] - st * v[2];
  out[1] = v[1];
  out[2] = st * v[0] + c * v[2];
}

// Image residual (SU) of one marker observation, eq. 5.20 with the unit's parameters:
//   x_c = M_cm^-1 M_Theta^-1 R M_Theta M_om (x_o - x_om) + x_cm,  x_o = R_p x_s + t_p.
// Rotations are left perturbations of the start so that they stay well away from the
// rotation-vector singularity at pi (M_cm is a rotation by ~pi, 6.2.1).
struct LvtResidual {
  LvtResidual(const Eigen::Vector3d& rp0_xs_in,
              const Eigen::Matrix3d& m_cm0_in,
              const Eigen::Matrix3d& m_om0_in,
              double encoder_in,
              int cycles_in,
              const Eigen::Vector2d& uv_in,
              double d_su_in)
      : rp0_xs(rp0_xs_in),
        m_cm0(m_cm0_in),
        m_om0(m_om0_in),
        encoder(encoder_in),
        cycles(cycles_in),
        uv(uv_in),
        d_su(d_su_in) {}

  template <typename T>
  bool operator()(const T* w_cm,
                  const T* x_cm,
                  const T* w_om,
                  const T* x_om,
                  const T* gamma,
                  const T* harmonic,
                  const T* w_p,
                  const T* t_p,
                  T* residual) const {
    T xs[3] = {T(rp0_xs.x()), T(rp0_xs.y()), T(rp0_xs.z())};
    T xg[3];
    ceres::AngleAxisRotatePoint(w_p, xs, xg);
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = xg[i] + t_p[i] - x_om[i];
    T m0d[3];
    MulConst(m_om0, d, m0d);
    T xm[3];
    ceres::AngleAxisRotatePoint(w_om, m0d, xm);  // reference mirror coordinates
    const double k_enc = cycles * encoder;
    const T theta = T(encoder) + harmonic[0] * std::cos(k_enc) + harmonic[1] * std::sin(k_enc);
    const T cg = cos(gamma[0]);
    const T sg = sin(gamma[0]);
    const T ct = cos(theta);
    const T st = sin(theta);
    // M_Theta = M_gamma M_theta M_gamma^T, then R, then M_Theta^T = M_gamma M_theta^T M_gamma^T.
    T a[3], b[3], c[3];
    ApplyTilt(cg, sg, true, xm, a);
    ApplyTurn(ct, st, false, a, b);
    ApplyTilt(cg, sg, false, b, c);
    c[2] = -c[2];
    ApplyTilt(cg, sg, true, c, a);
    ApplyTurn(ct, st, true, a, b);
    ApplyTilt(cg, sg, false, b, c);
    // M_cm^-1 = M_cm0^T Rot(-w_cm).
    const T minus_w[3] = {-w_cm[0], -w_cm[1], -w_cm[2]};
    T rc[3];
    ceres::AngleAxisRotatePoint(minus_w, c, rc);
    T xc[3];
    MulConstTransposed(m_cm0, rc, xc);
    for (int i = 0; i < 3; ++i) xc[i] += x_cm[i];
    residual[0] = T(d_su) * (xc[0] / xc[2] - T(uv.x()));
    residual[1] = T(d_su) * (xc[1] / xc[2] - T(uv.y()));
    return true;
  }

  Eigen::Vector3d rp0_xs;
  Eigen::Matrix3d m_cm0;
  Eigen::Matrix3d m_om0;
  double encoder;
  int cycles;
  Eigen::Vector2d uv;
  double d_su;
};

Eigen::Matrix3d RotationOf(const double* w) {
  const Eigen::Map<const Eigen::Vector3d> v(w);
  const double angle = v.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

struct UnitBlocks {
  double w_cm[3] = {0, 0, 0};
  double x_cm[3] = {0, 0, 0};
  double w_om[3] = {0, 0, 0};
  double x_om[3] = {0, 0, 0};
  double gamma[1] = {0};
  double harmonic[2] = {0, 0};
};
struct PlacementBlocks {
  double w[3] = {0, 0, 0};
  double t[3] = {0, 0, 0};
};

}  // namespace

BundleOutcome RunLvtBundle(const LvtProblem& problem,
                           const LvtOptions& options,
                           const LvtClosedFormResult& start,
                           LvtCalibrationResult* result) {
  BundleOutcome outcome;
  const int num_units = static_cast<int>(problem.units.size());
  const int num_placements = problem.num_placements;
  std::vector<UnitBlocks> ub(num_units);
  std::vector<PlacementBlocks> pb(num_placements);
  for (int u = 0; u < num_units; ++u) {
    const UnitModel& m = start.units[u];
    Eigen::Map<Eigen::Vector3d>(ub[u].x_cm) = m.x_cm;
    Eigen::Map<Eigen::Vector3d>(ub[u].x_om) = m.x_om;
    ub[u].gamma[0] = m.gamma_rad;
  }
  for (int p = 0; p < num_placements; ++p) {
    Eigen::Map<Eigen::Vector3d>(pb[p].t) = start.global_from_placement[p].translation;
  }

  // One loss object serves every residual: the problem must not delete it once per block.
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem cp(po);
  std::unique_ptr<ceres::LossFunction> loss_holder(new ceres::CauchyLoss(options.robust_scale_su));
  ceres::LossFunction* loss = loss_holder.get();
  const int cycles = options.harmonic_cycles_per_rev;
  for (const LvtObservation& o : problem.observations) {
    const Eigen::Vector3d xs =
        StructurePointAtTableAngle(problem.structure_markers[o.marker], o.table_angle_rad);
    auto* cost = new ceres::AutoDiffCostFunction<LvtResidual, 2, 3, 3, 3, 3, 1, 2, 3, 3>(
        new LvtResidual(start.global_from_placement[o.placement].rotation * xs,
                        start.units[o.unit].M_cm,
                        start.units[o.unit].M_om,
                        o.encoder_angle_rad,
                        cycles,
                        o.normalized,
                        problem.units[o.unit].principal_distance_su));
    UnitBlocks& b = ub[o.unit];
    PlacementBlocks& q = pb[o.placement];
    cp.AddResidualBlock(cost, loss, b.w_cm, b.x_cm, b.w_om, b.x_om, b.gamma, b.harmonic, q.w, q.t);
  }
  // Gauge: the reference placement defines the global frame.
  std::vector<double*> variable_blocks;
  std::vector<int> block_sizes;
  std::vector<int> block_unit;   // unit of the block, -1 for placements
  std::vector<int> block_param;  // first unit-parameter index of the block
  for (int u = 0; u < num_units; ++u) {
    UnitBlocks& b = ub[u];
    if (!cp.HasParameterBlock(b.w_cm)) continue;
    const LvtUnitResult& ur = result->units[u];
    if (!ur.gamma_estimated) cp.SetParameterBlockConstant(b.gamma);
    if (!ur.harmonic_estimated) cp.SetParameterBlockConstant(b.harmonic);
    double* blocks[6] = {b.w_cm, b.x_cm, b.w_om, b.x_om, b.gamma, b.harmonic};
    const int sizes[6] = {3, 3, 3, 3, 1, 2};
    const int first[6] = {0, 3, 6, 9, 12, 13};
    for (int k = 0; k < 6; ++k) {
      if ((k == 4 && !ur.gamma_estimated) || (k == 5 && !ur.harmonic_estimated)) continue;
      variable_blocks.push_back(blocks[k]);
      block_sizes.push_back(sizes[k]);
      block_unit.push_back(u);
      block_param.push_back(first[k]);
    }
  }
  for (int p = 0; p < num_placements; ++p) {
    if (!cp.HasParameterBlock(pb[p].w)) continue;
    if (p == problem.reference_placement) {
      cp.SetParameterBlockConstant(pb[p].w);
      cp.SetParameterBlockConstant(pb[p].t);
      continue;
    }
    variable_blocks.push_back(pb[p].w);
    variable_blocks.push_back(pb[p].t);
    block_sizes.push_back(3);
    block_sizes.push_back(3);
    block_unit.push_back(-1);
    block_unit.push_back(-1);
    block_param.push_back(p);
    block_param.push_back(p);
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.num_threads = std::max(1, options.num_threads);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &cp, &summary);
  outcome.iterations = static_cast<int>(summary.iterations.size());
  outcome.solved = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  if (!outcome.solved) return outcome;

  // The solved models.
  for (int u = 0; u < num_units; ++u) {
    UnitModel m = start.units[u];
    m.M_cm = RotationOf(ub[u].w_cm) * start.units[u].M_cm;
    m.M_om = RotationOf(ub[u].w_om) * start.units[u].M_om;
    m.x_cm = Eigen::Map<const Eigen::Vector3d>(ub[u].x_cm);
    m.x_om = Eigen::Map<const Eigen::Vector3d>(ub[u].x_om);
    m.gamma_rad = ub[u].gamma[0];
    m.encoder_zero_rad = 0.0;
    m.encoder_harmonic_cycles = cycles;
    m.encoder_harmonic_cos_rad = ub[u].harmonic[0];
    m.encoder_harmonic_sin_rad = ub[u].harmonic[1];
    result->units[u].model = m;
  }
  result->global_from_placement.resize(num_placements);
  for (int p = 0; p < num_placements; ++p) {
    geometry::RigidTransform gp;
    gp.rotation = RotationOf(pb[p].w) * start.global_from_placement[p].rotation;
    gp.translation = Eigen::Map<const Eigen::Vector3d>(pb[p].t);
    result->global_from_placement[p] = gp;
  }

  // Residuals with the library's own model (a check of the functor as well), in SU.
  const double outlier_su = 5.0 * options.robust_scale_su;
  double inlier_sq = 0.0;
  int inliers = 0;
  double start_sq = 0.0;
  std::vector<double> unit_sq(num_units, 0.0);
  std::vector<int> unit_n(num_units, 0);
  result->num_outliers = 0;
  for (auto& ur : result->units) ur.num_outliers = 0;
  for (const LvtObservation& o : problem.observations) {
    const Eigen::Vector3d xs =
        StructurePointAtTableAngle(problem.structure_markers[o.marker], o.table_angle_rad);
    const double d = problem.units[o.unit].principal_distance_su;
    const auto residual_su = [&](const UnitModel& m, const geometry::RigidTransform& gp) {
      const photogrammetry::CameraPose virt = VirtualCamera(m, o.encoder_angle_rad);
      return d * (photogrammetry::ProjectNormalized(virt, gp.Apply(xs)) - o.normalized).norm();
    };
    const double r =
        residual_su(result->units[o.unit].model, result->global_from_placement[o.placement]);
    const double r0 = residual_su(start.units[o.unit], start.global_from_placement[o.placement]);
    start_sq += std::isfinite(r0) ? r0 * r0 : 0.0;
    if (r > outlier_su || !std::isfinite(r)) {
      ++result->num_outliers;
      ++result->units[o.unit].num_outliers;
      continue;
    }
    inlier_sq += r * r;
    ++inliers;
    unit_sq[o.unit] += r * r;
    ++unit_n[o.unit];
  }
  const int n_obs = static_cast<int>(problem.observations.size());
  result->closed_form_rms_su = n_obs > 0 ? std::sqrt(start_sq / (2.0 * n_obs)) : 0.0;
  // Per-axis RMS (divide by 2 per observation), the convention of the SU noise figures.
  result->rms_su = inliers > 0 ? std::sqrt(inlier_sq / (2.0 * inliers)) : 0.0;
  for (int u = 0; u < num_units; ++u) {
    result->units[u].rms_su = unit_n[u] > 0 ? std::sqrt(unit_sq[u] / (2.0 * unit_n[u])) : 0.0;
  }

  // Covariance and rank from the Jacobian of the robustified residuals at the solution.
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = variable_blocks;
  eo.apply_loss_function = true;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  if (!cp.Evaluate(eo, &cost, nullptr, nullptr, &crs)) {
    outcome.solved = false;
    return outcome;
  }
  const int n_params = crs.num_cols;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(crs.values.size());
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k)
      trip.emplace_back(r, crs.cols[k], crs.values[k]);
  }
  Eigen::SparseMatrix<double> jac(crs.num_rows, n_params);
  jac.setFromTriplets(trip.begin(), trip.end());
  const Eigen::MatrixXd jtj = Eigen::MatrixXd(jac.transpose() * jac);
  Eigen::VectorXd scale = jtj.diagonal().cwiseSqrt();
  for (int i = 0; i < n_params; ++i) {
    if (!(scale(i) > 0.0)) scale(i) = 1.0;
  }
  const Eigen::MatrixXd scaled =
      scale.cwiseInverse().asDiagonal() * jtj * scale.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  const Eigen::VectorXd lambda = eig.eigenvalues();
  const double lambda_max = lambda.maxCoeff();

  // Names of the columns, for a rank report a person can act on.
  std::vector<std::string> column_name;
  for (size_t b = 0; b < variable_blocks.size(); ++b) {
    for (int k = 0; k < block_sizes[b]; ++k) {
      std::ostringstream name;
      if (block_unit[b] >= 0) {
        name << "unit " << problem.units[block_unit[b]].unit_id << " "
             << UnitParameterName(block_param[b] + k);
      } else {
        name << "placement " << block_param[b] << " "
             << (variable_blocks[b] == pb[block_param[b]].w ? "w" : "t") << "xyz"[k];
      }
      column_name.push_back(name.str());
    }
  }
  std::ostringstream report;
  int null_dims = 0;
  for (int i = 0; i < n_params; ++i) {
    if (lambda(i) > options.rank_tolerance * lambda_max) continue;
    ++null_dims;
    const Eigen::VectorXd v = eig.eigenvectors().col(i);
    std::vector<int> order(n_params);
    for (int k = 0; k < n_params; ++k) order[k] = k;
    std::sort(
        order.begin(), order.end(), [&](int a, int b) { return std::abs(v(a)) > std::abs(v(b)); });
    report << "[null direction " << null_dims << ": ";
    for (int k = 0; k < std::min(4, n_params); ++k) {
      report << column_name[order[k]] << (k + 1 < std::min(4, n_params) ? ", " : "");
    }
    report << "] ";
  }
  if (null_dims > 0) {
    outcome.full_rank = false;
    std::ostringstream head;
    head << null_dims << " parameter combination(s) undetermined " << report.str();
    outcome.rank_report = head.str();
    return outcome;
  }
  const int dof = crs.num_rows - n_params;
  double sigma2 = options.image_sigma_su * options.image_sigma_su;
  if (!(options.image_sigma_su > 0.0)) {
    sigma2 = dof > 0 ? 2.0 * cost / dof : 0.0;
  }
  result->sigma_su = std::sqrt(sigma2);
  const Eigen::MatrixXd scaled_inv =
      eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  const Eigen::MatrixXd cov =
      sigma2 * scale.cwiseInverse().asDiagonal() * scaled_inv * scale.cwiseInverse().asDiagonal();
  // Scatter the unit blocks into each unit's 15 x 15 covariance.
  std::vector<int> col_start(variable_blocks.size());
  for (size_t b = 0, c = 0; b < variable_blocks.size(); c += block_sizes[b], ++b) {
    col_start[b] = static_cast<int>(c);
  }
  for (size_t a = 0; a < variable_blocks.size(); ++a) {
    if (block_unit[a] < 0) continue;
    for (size_t b = 0; b < variable_blocks.size(); ++b) {
      if (block_unit[b] != block_unit[a]) continue;
      auto& target = result->units[block_unit[a]].covariance;
      for (int i = 0; i < block_sizes[a]; ++i) {
        for (int j = 0; j < block_sizes[b]; ++j) {
          target(block_param[a] + i, block_param[b] + j) = cov(col_start[a] + i, col_start[b] + j);
        }
      }
    }
  }
  return outcome;
}

}  // namespace lvt::calibration::internal
