// Stage 2 of the LVT calibration (lvt_calibration.h): the joint bundle adjustment. The only
// Ceres translation unit of the LVT code (auto-diff is costly to compile).
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <tuple>
#include <utility>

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
//   theta = encoder model (mirror_model.h) + the error of this encoder reading,
//   x_c = M_cm^-1 M_Theta^-1 R M_Theta M_om (x_o - x_om) + x_cm,  x_o = R_p x_s + t_p,
//   x_s = c + Rot(a, table angle) (m - c)  (marker m about the table axis a through c).
// Rotations are left perturbations of the start so that they stay well away from the
// rotation-vector singularity at pi (M_cm is a rotation by ~pi, 6.2.1). The table axis block
// is (tilt about x_s, tilt about z_s, c_x, c_z): a tilted y axis through a point of the
// y = 0 plane, which is every axis the table can have that is not horizontal.
struct LvtResidual {
  LvtResidual(const Eigen::Matrix3d& r_p0_in,
              double table_angle_in,
              const Eigen::Matrix3d& m_cm0_in,
              const Eigen::Matrix3d& m_om0_in,
              double encoder_in,
              int cycles_in,
              const Eigen::Vector2d& uv_in,
              double d_su_in)
      : r_p0(r_p0_in),
        table_angle(table_angle_in),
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
                  const T* reading_error,
                  const T* w_p,
                  const T* t_p,
                  const T* marker,
                  const T* axis,
                  T* residual) const {
    // Marker about the table axis, in the structure frame at table step 0.
    const T tilt[3] = {axis[0], T(0.0), axis[1]};
    const T y[3] = {T(0.0), T(1.0), T(0.0)};
    T a[3];
    ceres::AngleAxisRotatePoint(tilt, y, a);
    const T c[3] = {axis[2], T(0.0), axis[3]};
    const T turn[3] = {T(table_angle) * a[0], T(table_angle) * a[1], T(table_angle) * a[2]};
    const T rel[3] = {marker[0] - c[0], marker[1] - c[1], marker[2] - c[2]};
    T xs[3];
    ceres::AngleAxisRotatePoint(turn, rel, xs);
    for (int i = 0; i < 3; ++i) xs[i] += c[i];
    T rxs[3];
    MulConst(r_p0, xs, rxs);
    T xg[3];
    ceres::AngleAxisRotatePoint(w_p, rxs, xg);
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = xg[i] + t_p[i] - x_om[i];
    T m0d[3];
    MulConst(m_om0, d, m0d);
    T xm[3];
    ceres::AngleAxisRotatePoint(w_om, m0d, xm);  // reference mirror coordinates
    const double k_enc = cycles * encoder;
    // The encoder model (mirror_model.h) plus this reading's own error (zero and held constant
    // for a unit whose readings are taken as exact).
    const T theta = T(encoder) + harmonic[0] * std::cos(k_enc) + harmonic[1] * std::sin(k_enc) +
                    reading_error[0];
    const T cg = cos(gamma[0]);
    const T sg = sin(gamma[0]);
    const T ct = cos(theta);
    const T st = sin(theta);
    // M_Theta = M_gamma M_theta M_gamma^T, then R, then M_Theta^T = M_gamma M_theta^T M_gamma^T.
    T p[3], q[3], r[3];
    ApplyTilt(cg, sg, true, xm, p);
    ApplyTurn(ct, st, false, p, q);
    ApplyTilt(cg, sg, false, q, r);
    r[2] = -r[2];
    ApplyTilt(cg, sg, true, r, p);
    ApplyTurn(ct, st, true, p, q);
    ApplyTilt(cg, sg, false, q, r);
    // M_cm^-1 = M_cm0^T Rot(-w_cm).
    const T minus_w[3] = {-w_cm[0], -w_cm[1], -w_cm[2]};
    T rc[3];
    ceres::AngleAxisRotatePoint(minus_w, r, rc);
    T xc[3];
    MulConstTransposed(m_cm0, rc, xc);
    for (int i = 0; i < 3; ++i) xc[i] += x_cm[i];
    residual[0] = T(d_su) * (xc[0] / xc[2] - T(uv.x()));
    residual[1] = T(d_su) * (xc[1] / xc[2] - T(uv.y()));
    return true;
  }

  Eigen::Matrix3d r_p0;
  double table_angle;
  Eigen::Matrix3d m_cm0;
  Eigen::Matrix3d m_om0;
  double encoder;
  int cycles;
  Eigen::Vector2d uv;
  double d_su;
};

// The gauge of the refined structure (lvt_calibration.h): w C^T (m - m_nominal) = 0 with C
// the 7 similarity motions of the nominal markers. The camera data are exactly invariant
// under those motions (a similarity of the whole world leaves every image unchanged), so the
// minimum satisfies the constraint exactly whatever the weight; the weight only has to be
// large enough that the constraint's share of the covariance, ~1/w^2 along the gauge, is
// negligible, and small enough that the data's information on the markers stays visible to
// the rank check (w = 1e5 per metre: 1 SU per 10 micrometres).
class StructureGaugeCost : public ceres::CostFunction {
 public:
  StructureGaugeCost(const Eigen::MatrixXd& c,
                     const std::vector<Eigen::Vector3d>& nominal,
                     double w)
      : c_(c), nominal_(nominal), w_(w) {
    set_num_residuals(static_cast<int>(c.cols()));
    for (size_t i = 0; i < nominal.size(); ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const int k = static_cast<int>(c_.cols());
    Eigen::Map<Eigen::VectorXd> r(residuals, k);
    r.setZero();
    for (size_t i = 0; i < nominal_.size(); ++i) {
      const Eigen::Vector3d dm = Eigen::Map<const Eigen::Vector3d>(parameters[i]) - nominal_[i];
      r += w_ * c_.middleRows<3>(3 * static_cast<int>(i)).transpose() * dm;
      if (jacobians != nullptr && jacobians[i] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> j(jacobians[i], k, 3);
        j = w_ * c_.middleRows<3>(3 * static_cast<int>(i)).transpose();
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd c_;
  std::vector<Eigen::Vector3d> nominal_;
  double w_;
};

// The scale from measured distances: w (sum of |m_a - m_b| - sum of the measured distances),
// with the exact distances of the current markers. (A constraint linearised once at the
// nominal geometry misses by the second-order term, change^2 / distance per distance: with the
// 3 mm of an as-built structure, 0.1-0.2 mm in the sum.) The camera data are invariant under
// a scaling of the whole world about the markers' centroid, which also keeps the six rigid
// gauge rows satisfied, so the minimum meets this row exactly whatever w; only the
// covariance weighs it, by the measurements' error.
class DistanceSumCost : public ceres::CostFunction {
 public:
  // `pairs` index the parameter blocks (distinct markers), one block per marker.
  DistanceSumCost(std::vector<std::pair<int, int>> pairs, int num_blocks, double target_m, double w)
      : pairs_(std::move(pairs)), num_blocks_(num_blocks), target_m_(target_m), w_(w) {
    set_num_residuals(1);
    for (int i = 0; i < num_blocks; ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    if (jacobians != nullptr) {
      for (int i = 0; i < num_blocks_; ++i) {
        if (jacobians[i] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[i]).setZero();
      }
    }
    double sum = 0.0;
    for (const auto& [a, b] : pairs_) {
      const Eigen::Vector3d ab = Eigen::Map<const Eigen::Vector3d>(parameters[b]) -
                                 Eigen::Map<const Eigen::Vector3d>(parameters[a]);
      const double d = ab.norm();
      sum += d;
      if (jacobians == nullptr || !(d > 0.0)) continue;
      const Eigen::RowVector3d u = ab.transpose() / d;
      if (jacobians[b] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[b]) += w_ * u;
      if (jacobians[a] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[a]) -= w_ * u;
    }
    residuals[0] = w_ * (sum - target_m_);
    return true;
  }

 private:
  std::vector<std::pair<int, int>> pairs_;
  int num_blocks_;
  double target_m_;
  double w_;
};

// The error of one encoder reading as an observation of zero with the reading's standard
// deviation, weighted against the image residuals: w = sigma_image / sigma_reading (SU per rad).
class ReadingErrorPrior : public ceres::SizedCostFunction<1, 1> {
 public:
  explicit ReadingErrorPrior(double w) : w_(w) {}
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    residuals[0] = w_ * parameters[0][0];
    if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = w_;
    return true;
  }

 private:
  double w_;
};

// Similarity motions (translation, rotation and, with `scale`, scaling) of a marker set,
// 3n x 7 (or 6), orthonormal columns.
Eigen::MatrixXd SimilarityMotions(const std::vector<Eigen::Vector3d>& markers, bool scale) {
  const int n = static_cast<int>(markers.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : markers) centroid += p;
  centroid /= std::max(1, n);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(3 * n, 7);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d r = markers[i] - centroid;
    c.block<3, 3>(3 * i, 0) = Eigen::Matrix3d::Identity();
    for (int k = 0; k < 3; ++k) c.block<3, 1>(3 * i, 3 + k) = Eigen::Vector3d::Unit(k).cross(r);
    c.block<3, 1>(3 * i, 6) = r;
  }
  // Orthonormal columns: the constraint rows then weigh the seven motions alike.
  const int cols = scale ? 7 : 6;
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(c.leftCols(cols));
  return qr.householderQ() * Eigen::MatrixXd::Identity(3 * n, cols);
}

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
struct MarkerBlock {
  double m[3] = {0, 0, 0};
};

}  // namespace

BundleOutcome RunLvtBundle(const LvtProblem& problem,
                           const LvtOptions& options,
                           const LvtClosedFormResult& start,
                           LvtCalibrationResult* result) {
  BundleOutcome outcome;
  const int num_units = static_cast<int>(problem.units.size());
  const int num_placements = problem.num_placements;
  const int num_obs = static_cast<int>(problem.observations.size());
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
  const int num_markers = static_cast<int>(problem.structure_markers.size());
  std::vector<MarkerBlock> mb(num_markers);
  for (int k = 0; k < num_markers; ++k) {
    Eigen::Map<Eigen::Vector3d>(mb[k].m) = problem.structure_markers[k];
  }
  double axis[4] = {0, 0, 0, 0};
  std::vector<int> marker_seen(num_markers, 0);
  std::vector<double> table_angles;
  for (const LvtObservation& o : problem.observations) {
    ++marker_seen[o.marker];
    if (std::find(table_angles.begin(), table_angles.end(), o.table_angle_rad) ==
        table_angles.end()) {
      table_angles.push_back(o.table_angle_rad);
    }
  }
  std::vector<int> refined_markers;
  for (int k = 0; k < num_markers; ++k) {
    if (marker_seen[k] > 0) refined_markers.push_back(k);
  }
  // The seven gauge constraints need three markers off one line; with fewer the geometry is
  // held at its given values.
  const bool refine = options.refine_structure && refined_markers.size() >= 3;
  // The axis only acts through different table angles.
  const bool refine_axis = refine && table_angles.size() >= 2;

  // Encoder readings with an error (LvtUnitSetup::encoder_sigma_rad > 0): one unknown per
  // reading, shared by the observations of one unit at one placement, table angle and encoder
  // angle, with its standard deviation as a prior. The image residuals of one reading are
  // correlated through it: at 7600 SU a 2 arcsec reading error moves all 16 markers by about
  // 0.1 SU together, which at 0.1 SU of image noise doubles the parameters' errors. Units whose
  // readings are exact share one zero, held constant.
  std::map<std::tuple<int, int, double, double>, int> reading_index;
  std::vector<int> reading_of(num_obs, -1);
  std::vector<int> reading_unit;
  for (int i = 0; i < num_obs; ++i) {
    const LvtObservation& o = problem.observations[i];
    if (!(problem.units[o.unit].encoder_sigma_rad > 0.0)) continue;
    const auto key = std::make_tuple(o.unit, o.placement, o.table_angle_rad, o.encoder_angle_rad);
    const auto [it, added] = reading_index.emplace(key, static_cast<int>(reading_unit.size()));
    if (added) reading_unit.push_back(o.unit);
    reading_of[i] = it->second;
  }
  const int num_readings = static_cast<int>(reading_unit.size());
  std::vector<double> reading_error(num_readings, 0.0);  // not resized below: Ceres keeps pointers
  std::vector<double> exact_reading(num_units, 0.0);

  // One loss object serves every residual: the problem must not delete it once per block.
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem cp(po);
  std::unique_ptr<ceres::LossFunction> loss_holder(new ceres::CauchyLoss(options.robust_scale_su));
  ceres::LossFunction* loss = loss_holder.get();
  const int cycles = options.harmonic_cycles_per_rev;
  // Residual blocks in the order of the covariance's rows: images, reading priors, gauge,
  // distances.
  std::vector<ceres::ResidualBlockId> image_blocks;
  for (int i = 0; i < num_obs; ++i) {
    const LvtObservation& o = problem.observations[i];
    auto* cost = new ceres::AutoDiffCostFunction<LvtResidual, 2, 3, 3, 3, 3, 1, 2, 1, 3, 3, 3, 4>(
        new LvtResidual(start.global_from_placement[o.placement].rotation,
                        o.table_angle_rad,
                        start.units[o.unit].M_cm,
                        start.units[o.unit].M_om,
                        o.encoder_angle_rad,
                        cycles,
                        o.normalized,
                        problem.units[o.unit].principal_distance_su));
    UnitBlocks& b = ub[o.unit];
    PlacementBlocks& q = pb[o.placement];
    double* reading = reading_of[i] >= 0 ? &reading_error[reading_of[i]] : &exact_reading[o.unit];
    image_blocks.push_back(cp.AddResidualBlock(cost,
                                               loss,
                                               b.w_cm,
                                               b.x_cm,
                                               b.w_om,
                                               b.x_om,
                                               b.gamma,
                                               b.harmonic,
                                               reading,
                                               q.w,
                                               q.t,
                                               mb[o.marker].m,
                                               axis));
  }
  for (int u = 0; u < num_units; ++u) {
    if (cp.HasParameterBlock(&exact_reading[u])) cp.SetParameterBlockConstant(&exact_reading[u]);
  }
  std::vector<ceres::ResidualBlockId> constraint_blocks;
  ceres::ResidualBlockId distance_block = nullptr;
  // Standard deviation of the sum of the measured distances (the scale's measurement).
  double distance_sum_sigma_m = 0.0;
  constexpr double kConstraintWeight = 1e5;  // SU per metre: 1 SU per 10 micrometres
  if (refine) {
    std::vector<Eigen::Vector3d> nominal;
    std::vector<double*> blocks;
    for (int k : refined_markers) {
      nominal.push_back(problem.structure_markers[k]);
      blocks.push_back(mb[k].m);
    }
    // Measured distances, when given, replace the nominal size as the scale: the refined
    // markers' distances must sum to the sum measured (DistanceSumCost). Distances are
    // invariant under rigid motions, so that row is independent of the six rigid ones.
    bool use_distances = !problem.structure_distances.empty();
    for (const StructureDistance& d : problem.structure_distances) {
      if (marker_seen[d.marker_a] == 0 || marker_seen[d.marker_b] == 0) {
        // A marker never seen is not refined and cannot carry the scale: say so, and keep the
        // nominal size.
        use_distances = false;
        result->warnings.push_back(
            "a measured structure distance names a marker no unit saw: the scale is the "
            "nominal size");
        break;
      }
    }
    const Eigen::MatrixXd c = SimilarityMotions(nominal, !use_distances);
    constraint_blocks.push_back(cp.AddResidualBlock(
        new StructureGaugeCost(c, nominal, kConstraintWeight), nullptr, blocks));
    if (use_distances) {
      std::map<int, int> block_of;  // marker -> index into the cost's blocks
      std::vector<double*> distance_blocks;
      std::vector<std::pair<int, int>> pairs;
      double target = 0.0;
      double variance = 0.0;
      const auto block = [&](int marker) {
        const auto [it, added] = block_of.emplace(marker, static_cast<int>(distance_blocks.size()));
        if (added) distance_blocks.push_back(mb[marker].m);
        return it->second;
      };
      for (const StructureDistance& d : problem.structure_distances) {
        const int a = block(d.marker_a);
        const int b = block(d.marker_b);
        pairs.emplace_back(a, b);
        target += d.distance_m;
        variance += d.std_m * d.std_m;
      }
      distance_sum_sigma_m = std::sqrt(variance);
      distance_block = cp.AddResidualBlock(
          new DistanceSumCost(
              pairs, static_cast<int>(distance_blocks.size()), target, kConstraintWeight),
          nullptr,
          distance_blocks);
      result->structure.scale_from_distances = true;
    }
  } else {
    for (int k : refined_markers) cp.SetParameterBlockConstant(mb[k].m);
  }
  if (!refine_axis) cp.SetParameterBlockConstant(axis);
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

  if (refine) {
    for (int k : refined_markers) {
      variable_blocks.push_back(mb[k].m);
      block_sizes.push_back(3);
      block_unit.push_back(-2);
      block_param.push_back(k);
    }
  }
  if (refine_axis) {
    variable_blocks.push_back(axis);
    block_sizes.push_back(4);
    block_unit.push_back(-3);
    block_param.push_back(0);
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.num_threads = std::max(1, options.num_threads);
  const auto solve = [&]() {
    ceres::Solver::Summary summary;
    ceres::Solve(so, &cp, &summary);
    outcome.iterations += static_cast<int>(summary.iterations.size());
    // Only a converged solve is a minimum: NO_CONVERGENCE (the iteration limit) is "usable"
    // to Ceres, but its parameters can be millimetres from the minimum and the covariance
    // below would be computed away from it.
    outcome.solved =
        summary.termination_type == ceres::CONVERGENCE && std::isfinite(summary.final_cost);
    if (!outcome.solved) {
      std::ostringstream why;
      why << ceres::TerminationTypeToString(summary.termination_type) << ": " << summary.message;
      outcome.solver_report = why.str();
    }
    return summary;
  };
  // The image noise that weighs the reading priors: given, or from a first solve with the
  // readings held exact.
  double sigma_weight = options.image_sigma_su;
  if (num_readings > 0 && !(sigma_weight > 0.0)) {
    for (double& e : reading_error) cp.SetParameterBlockConstant(&e);
    const ceres::Solver::Summary first = solve();
    if (!outcome.solved) return outcome;
    const int dof = first.num_residuals_reduced - first.num_effective_parameters_reduced;
    sigma_weight = std::sqrt(2.0 * first.final_cost / std::max(1, dof));
    for (double& e : reading_error) cp.SetParameterBlockVariable(&e);
  }
  std::vector<ceres::ResidualBlockId> prior_blocks;
  if (num_readings > 0) {
    sigma_weight = std::max(sigma_weight, 1e-6);  // perfect images: keep the priors
    for (int r = 0; r < num_readings; ++r) {
      const double w = sigma_weight / problem.units[reading_unit[r]].encoder_sigma_rad;
      prior_blocks.push_back(
          cp.AddResidualBlock(new ReadingErrorPrior(w), nullptr, &reading_error[r]));
    }
    // The reading errors touch disjoint residuals: eliminate them first (Schur complement).
    so.linear_solver_type = ceres::DENSE_SCHUR;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::vector<double*> all;
    cp.GetParameterBlocks(&all);
    for (double* block : all) ordering->AddElementToGroup(block, 1);
    for (double& e : reading_error) ordering->AddElementToGroup(&e, 0);
    so.linear_solver_ordering = ordering;
  }
  solve();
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
  StructureRefinement& st = result->structure;
  st.refined = refine;
  st.markers_m.resize(num_markers);
  st.marker_sigma_m.assign(num_markers, 0.0);
  st.max_change_m = 0.0;
  double change_sq = 0.0;
  for (int k = 0; k < num_markers; ++k) {
    st.markers_m[k] = Eigen::Map<const Eigen::Vector3d>(mb[k].m);
    const double change = (st.markers_m[k] - problem.structure_markers[k]).norm();
    st.max_change_m = std::max(st.max_change_m, change);
    change_sq += change * change;
  }
  st.rms_change_m = num_markers > 0 ? std::sqrt(change_sq / num_markers) : 0.0;
  {
    const double tilt[3] = {axis[0], 0.0, axis[1]};
    st.table_axis.direction = RotationOf(tilt) * Eigen::Vector3d::UnitY();
    st.table_axis.point_m = Eigen::Vector3d(axis[2], 0.0, axis[3]);
  }

  // Residuals with the library's own model (a check of the functor as well), in SU: of the
  // fit, so with each reading's estimated error.
  const double outlier_su = 5.0 * options.robust_scale_su;
  double inlier_sq = 0.0;
  int inliers = 0;
  double start_sq = 0.0;
  std::vector<double> unit_sq(num_units, 0.0);
  std::vector<int> unit_n(num_units, 0);
  result->num_outliers = 0;
  for (auto& ur : result->units) ur.num_outliers = 0;
  for (int i = 0; i < num_obs; ++i) {
    const LvtObservation& o = problem.observations[i];
    const Eigen::Vector3d xs0 =
        StructurePointAtTableAngle(problem.structure_markers[o.marker], o.table_angle_rad);
    const Eigen::Vector3d xs =
        StructurePointAtTableAngle(st.markers_m[o.marker], o.table_angle_rad, st.table_axis);
    const double d = problem.units[o.unit].principal_distance_su;
    const auto residual_su = [&](const UnitModel& m,
                                 const geometry::RigidTransform& gp,
                                 const Eigen::Vector3d& x,
                                 double reading_error_rad) {
      const photogrammetry::CameraPose virt = VirtualCameraAtAngle(
          m, MirrorAngleFromEncoder(m, o.encoder_angle_rad) + reading_error_rad);
      return d * (photogrammetry::ProjectNormalized(virt, gp.Apply(x)) - o.normalized).norm();
    };
    const double r = residual_su(result->units[o.unit].model,
                                 result->global_from_placement[o.placement],
                                 xs,
                                 reading_of[i] >= 0 ? reading_error[reading_of[i]] : 0.0);
    const double r0 =
        residual_su(start.units[o.unit], start.global_from_placement[o.placement], xs0, 0.0);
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

  // Covariance and rank from the Jacobian of the robustified residuals at the solution, in the
  // order images, reading priors, gauge rows, distance row.
  std::vector<double*> eval_blocks = variable_blocks;
  for (double& e : reading_error) eval_blocks.push_back(&e);
  std::vector<ceres::ResidualBlockId> rows = image_blocks;
  rows.insert(rows.end(), prior_blocks.begin(), prior_blocks.end());
  rows.insert(rows.end(), constraint_blocks.begin(), constraint_blocks.end());
  if (distance_block != nullptr) rows.push_back(distance_block);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = eval_blocks;
  eo.residual_blocks = rows;
  eo.apply_loss_function = true;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  if (!cp.Evaluate(eo, &cost, nullptr, nullptr, &crs)) {
    outcome.solved = false;
    outcome.solver_report = "the Jacobian could not be evaluated at the solution";
    return outcome;
  }
  const int n_params = crs.num_cols - num_readings;
  // Normal matrix J^T S^2 J over the unit, placement and structure columns, with S a weight per
  // row. The reading columns are eliminated exactly (Schur complement): each reading has its
  // own rows, so their block is diagonal.
  const auto normal_matrix = [&](const std::vector<double>& row_weight) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(crs.values.size());
    for (int r = 0; r < crs.num_rows; ++r) {
      for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k)
        trip.emplace_back(r, crs.cols[k], row_weight[r] * crs.values[k]);
    }
    Eigen::SparseMatrix<double> jac(crs.num_rows, crs.num_cols);
    jac.setFromTriplets(trip.begin(), trip.end());
    const Eigen::MatrixXd full = Eigen::MatrixXd(jac.transpose() * jac);
    if (num_readings == 0) return full;
    const Eigen::MatrixXd h_xr = full.topRightCorner(n_params, num_readings);
    const Eigen::VectorXd h_rr = full.diagonal().tail(num_readings);
    return Eigen::MatrixXd(full.topLeftCorner(n_params, n_params) -
                           h_xr * h_rr.cwiseInverse().asDiagonal() * h_xr.transpose());
  };
  // Column scaling: the eigenvalues then compare parameters of different units.
  const auto scaled = [&](const Eigen::MatrixXd& h, Eigen::VectorXd* scale) {
    *scale = h.diagonal().cwiseSqrt();
    for (int i = 0; i < n_params; ++i) {
      if (!((*scale)(i) > 0.0)) (*scale)(i) = 1.0;
    }
    return Eigen::MatrixXd(scale->cwiseInverse().asDiagonal() * h *
                           scale->cwiseInverse().asDiagonal());
  };

  // Rank, on the residuals as solved (the constraints at their solve weights, so that the
  // check does not depend on the noise level).
  Eigen::VectorXd rank_scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(
      scaled(normal_matrix(std::vector<double>(crs.num_rows, 1.0)), &rank_scale));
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
      } else if (block_unit[b] == -2) {
        name << "structure marker " << block_param[b] << " "
             << "xyz"[k];
      } else if (block_unit[b] == -3) {
        static const char* kAxis[4] = {"tilt_x", "tilt_z", "point_x", "point_z"};
        name << "table axis " << kAxis[k];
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

  // Covariance: each row weighted by its own measurement error. Images by the image noise
  // (given, or from the residuals); the reading priors back to (error / sigma_reading); the
  // gauge rows like images (their share, (sigma / w)^2 along the gauge, is ~1 micrometre at
  // 0.1 SU); the distance row by the error of the measured sum, sqrt(sum std_m^2), or, when
  // the distances are given as exact, like the gauge.
  const int dof = crs.num_rows - crs.num_cols;
  double sigma2 = options.image_sigma_su * options.image_sigma_su;
  if (!(options.image_sigma_su > 0.0)) {
    sigma2 = dof > 0 ? 2.0 * cost / dof : 0.0;
  }
  result->sigma_su = std::sqrt(sigma2);
  if (!(sigma2 > 0.0)) return outcome;  // perfect data: no covariance to report
  std::vector<double> row_weight(crs.num_rows, 1.0 / result->sigma_su);
  for (int r = 0; r < num_readings; ++r) row_weight[2 * num_obs + r] = 1.0 / sigma_weight;
  if (distance_block != nullptr && distance_sum_sigma_m > 0.0) {
    row_weight.back() = 1.0 / (kConstraintWeight * distance_sum_sigma_m);
  }
  Eigen::VectorXd scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> information(
      scaled(normal_matrix(row_weight), &scale));
  const Eigen::MatrixXd scaled_inv = information.eigenvectors() *
                                     information.eigenvalues().cwiseInverse().asDiagonal() *
                                     information.eigenvectors().transpose();
  const Eigen::MatrixXd cov =
      scale.cwiseInverse().asDiagonal() * scaled_inv * scale.cwiseInverse().asDiagonal();
  for (size_t b = 0, c = 0; b < variable_blocks.size(); c += block_sizes[b], ++b) {
    if (block_unit[b] != -2) continue;
    const int i = static_cast<int>(c);
    st.marker_sigma_m[block_param[b]] = std::sqrt(std::max(0.0, cov.block<3, 3>(i, i).trace()));
  }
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
