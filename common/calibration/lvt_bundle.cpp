// Stage 2 of the LVT calibration (lvt_calibration.h): the joint bundle adjustment. The only
// Ceres translation unit of the LVT code (auto-diff is costly to compile); the cost functions
// are in lvt_bundle_costs.h, the rank check and covariance in lvt_bundle_covariance.cpp.
#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <tuple>
#include <utility>

#include "calibration/lvt_bundle_costs.h"
#include "calibration/lvt_bundle_covariance.h"
#include "calibration/lvt_calibration.h"

namespace lvt::calibration::internal {
namespace {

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

// Stage 2 as one object, in the order it runs (the design of COLMAP's bundle adjuster: set-up,
// residuals, gauges, solve, extraction, covariance):
//   SetUpBlocks       parameter blocks at the closed-form start, what is refined;
//   IndexReadings     one unknown per encoder reading that has an error;
//   AddImageResiduals eq. 5.20 per observation;
//   AddGauges         the structure's similarity gauge, the scale from measured distances, the
//                     reference placement; the variable blocks in covariance order;
//   Solve             Ceres, with the reading priors weighted by the image noise;
//   Extract           models, placements, structure, residual statistics;
//   Covariance        rank check and covariance (lvt_bundle_covariance.cpp).
class LvtBundle {
 public:
  LvtBundle(const LvtProblem& problem,
            const LvtOptions& options,
            const LvtClosedFormResult& start,
            LvtCalibrationResult* result)
      : problem_(problem),
        options_(options),
        start_(start),
        result_(result),
        num_units_(static_cast<int>(problem.units.size())),
        num_placements_(problem.num_placements),
        num_obs_(static_cast<int>(problem.observations.size())),
        num_markers_(static_cast<int>(problem.structure_markers.size())),
        problem_options_(ProblemOptions()),
        cp_(problem_options_),
        loss_(new ceres::CauchyLoss(options.robust_scale_su)) {}

  BundleOutcome Run() {
    SetUpBlocks();
    IndexReadings();
    AddImageResiduals();
    AddGauges();
    if (!Solve()) return outcome_;
    Extract();
    Covariance();
    return outcome_;
  }

 private:
  // Weight of the gauge and distance rows, SU per metre: 1 SU per 10 micrometres.
  static constexpr double kConstraintWeight = 1e5;

  static ceres::Problem::Options ProblemOptions() {
    // One loss object serves every residual: the problem must not delete it once per block.
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return po;
  }

  void SetUpBlocks();
  void IndexReadings();
  void AddImageResiduals();
  void AddGauges();
  void AddStructureGauge();
  void CollectVariableBlocks();
  bool Solve();
  bool SolveOnce(ceres::Solver::Summary* summary);
  void AddReadingPriors();
  void Extract();
  void ComputeResiduals();
  void Covariance();

  void AddVariable(double* block, BundleColumnBlock column) {
    variable_blocks_.push_back(block);
    columns_.push_back(column);
  }

  const LvtProblem& problem_;
  const LvtOptions& options_;
  const LvtClosedFormResult& start_;
  LvtCalibrationResult* result_;
  const int num_units_;
  const int num_placements_;
  const int num_obs_;
  const int num_markers_;
  BundleOutcome outcome_;

  // Parameter blocks. Ceres keeps pointers into these: they are sized once, in SetUpBlocks
  // and IndexReadings, and never resized.
  std::vector<UnitBlocks> ub_;
  std::vector<PlacementBlocks> pb_;
  std::vector<MarkerBlock> mb_;
  double axis_[4] = {0, 0, 0, 0};
  std::vector<double> reading_error_;
  std::vector<double> exact_reading_;  // one held-constant zero per unit

  std::vector<int> marker_seen_;
  std::vector<int> refined_markers_;
  bool refine_ = false;
  bool refine_axis_ = false;
  std::vector<int> reading_of_;  // per observation: its reading, -1 when exact
  std::vector<int> reading_unit_;
  int num_readings_ = 0;

  ceres::Problem::Options problem_options_;
  ceres::Problem cp_;
  std::unique_ptr<ceres::LossFunction> loss_;
  ceres::Solver::Options solver_options_;
  // Residual blocks in the order of the covariance's rows: images, reading priors, gauge,
  // distances.
  std::vector<ceres::ResidualBlockId> image_blocks_;
  std::vector<ceres::ResidualBlockId> prior_blocks_;
  std::vector<ceres::ResidualBlockId> constraint_blocks_;
  ceres::ResidualBlockId distance_block_ = nullptr;
  double distance_sum_sigma_m_ = 0.0;  // standard deviation of the sum of measured distances
  double sigma_weight_ = 0.0;          // image noise that weighs the reading priors
  std::vector<double*> variable_blocks_;
  std::vector<BundleColumnBlock> columns_;
};

void LvtBundle::SetUpBlocks() {
  ub_.resize(num_units_);
  pb_.resize(num_placements_);
  for (int u = 0; u < num_units_; ++u) {
    const UnitModel& m = start_.units[u];
    Eigen::Map<Eigen::Vector3d>(ub_[u].x_cm) = m.x_cm;
    Eigen::Map<Eigen::Vector3d>(ub_[u].x_om) = m.x_om;
    ub_[u].gamma[0] = m.gamma_rad;
  }
  for (int p = 0; p < num_placements_; ++p) {
    Eigen::Map<Eigen::Vector3d>(pb_[p].t) = start_.global_from_placement[p].translation;
  }
  mb_.resize(num_markers_);
  for (int k = 0; k < num_markers_; ++k) {
    Eigen::Map<Eigen::Vector3d>(mb_[k].m) = problem_.structure_markers[k];
  }
  marker_seen_.assign(num_markers_, 0);
  std::vector<double> table_angles;
  for (const LvtObservation& o : problem_.observations) {
    ++marker_seen_[o.marker];
    if (std::find(table_angles.begin(), table_angles.end(), o.table_angle_rad) ==
        table_angles.end()) {
      table_angles.push_back(o.table_angle_rad);
    }
  }
  for (int k = 0; k < num_markers_; ++k) {
    if (marker_seen_[k] > 0) refined_markers_.push_back(k);
  }
  // The seven gauge constraints need three markers off one line; with fewer the geometry is
  // held at its given values.
  refine_ = options_.refine_structure && refined_markers_.size() >= 3;
  // The axis only acts through different table angles.
  refine_axis_ = refine_ && table_angles.size() >= 2;
}

// Encoder readings with an error (LvtUnitSetup::encoder_sigma_rad > 0): one unknown per
// reading, shared by the observations of one unit at one placement, table angle and encoder
// angle, with its standard deviation as a prior. The image residuals of one reading are
// correlated through it: at 7600 SU a 2 arcsec reading error moves all 16 markers by about
// 0.1 SU together, which at 0.1 SU of image noise doubles the parameters' errors. Units whose
// readings are exact share one zero, held constant.
void LvtBundle::IndexReadings() {
  std::map<std::tuple<int, int, double, double>, int> reading_index;
  reading_of_.assign(num_obs_, -1);
  for (int i = 0; i < num_obs_; ++i) {
    const LvtObservation& o = problem_.observations[i];
    if (!(problem_.units[o.unit].encoder_sigma_rad > 0.0)) continue;
    const auto key = std::make_tuple(o.unit, o.placement, o.table_angle_rad, o.encoder_angle_rad);
    const auto [it, added] = reading_index.emplace(key, static_cast<int>(reading_unit_.size()));
    if (added) reading_unit_.push_back(o.unit);
    reading_of_[i] = it->second;
  }
  num_readings_ = static_cast<int>(reading_unit_.size());
  reading_error_.assign(num_readings_, 0.0);
  exact_reading_.assign(num_units_, 0.0);
}

void LvtBundle::AddImageResiduals() {
  const int cycles = options_.harmonic_cycles_per_rev;
  for (int i = 0; i < num_obs_; ++i) {
    const LvtObservation& o = problem_.observations[i];
    auto* cost =
        new ceres::AutoDiffCostFunction<bundle::LvtResidual, 2, 3, 3, 3, 3, 1, 2, 1, 3, 3, 3, 4>(
            new bundle::LvtResidual(start_.global_from_placement[o.placement].rotation,
                                    o.table_angle_rad,
                                    start_.units[o.unit].M_cm,
                                    start_.units[o.unit].M_om,
                                    o.encoder_angle_rad,
                                    cycles,
                                    o.normalized,
                                    problem_.units[o.unit].principal_distance_su));
    UnitBlocks& b = ub_[o.unit];
    PlacementBlocks& q = pb_[o.placement];
    double* reading =
        reading_of_[i] >= 0 ? &reading_error_[reading_of_[i]] : &exact_reading_[o.unit];
    image_blocks_.push_back(cp_.AddResidualBlock(cost,
                                                 loss_.get(),
                                                 b.w_cm,
                                                 b.x_cm,
                                                 b.w_om,
                                                 b.x_om,
                                                 b.gamma,
                                                 b.harmonic,
                                                 reading,
                                                 q.w,
                                                 q.t,
                                                 mb_[o.marker].m,
                                                 axis_));
  }
  for (int u = 0; u < num_units_; ++u) {
    if (cp_.HasParameterBlock(&exact_reading_[u]))
      cp_.SetParameterBlockConstant(&exact_reading_[u]);
  }
}

void LvtBundle::AddGauges() {
  if (refine_) {
    AddStructureGauge();
  } else {
    for (int k : refined_markers_) cp_.SetParameterBlockConstant(mb_[k].m);
  }
  if (!refine_axis_) cp_.SetParameterBlockConstant(axis_);
  CollectVariableBlocks();
}

void LvtBundle::AddStructureGauge() {
  std::vector<Eigen::Vector3d> nominal;
  std::vector<double*> blocks;
  for (int k : refined_markers_) {
    nominal.push_back(problem_.structure_markers[k]);
    blocks.push_back(mb_[k].m);
  }
  // Measured distances, when given, replace the nominal size as the scale: the refined
  // markers' distances must sum to the sum measured (DistanceSumCost). Distances are
  // invariant under rigid motions, so that row is independent of the six rigid ones.
  bool use_distances = !problem_.structure_distances.empty();
  for (const StructureDistance& d : problem_.structure_distances) {
    if (marker_seen_[d.marker_a] == 0 || marker_seen_[d.marker_b] == 0) {
      // A marker never seen is not refined and cannot carry the scale: say so, and keep the
      // nominal size.
      use_distances = false;
      result_->warnings.push_back(
          "a measured structure distance names a marker no unit saw: the scale is the "
          "nominal size");
      break;
    }
  }
  const Eigen::MatrixXd c = SimilarityMotions(nominal, !use_distances);
  constraint_blocks_.push_back(cp_.AddResidualBlock(
      new bundle::StructureGaugeCost(c, nominal, kConstraintWeight), nullptr, blocks));
  if (!use_distances) return;
  std::map<int, int> block_of;  // marker -> index into the cost's blocks
  std::vector<double*> distance_blocks;
  std::vector<std::pair<int, int>> pairs;
  double target = 0.0;
  double variance = 0.0;
  const auto block = [&](int marker) {
    const auto [it, added] = block_of.emplace(marker, static_cast<int>(distance_blocks.size()));
    if (added) distance_blocks.push_back(mb_[marker].m);
    return it->second;
  };
  for (const StructureDistance& d : problem_.structure_distances) {
    const int a = block(d.marker_a);
    const int b = block(d.marker_b);
    pairs.emplace_back(a, b);
    target += d.distance_m;
    variance += d.std_m * d.std_m;
  }
  distance_sum_sigma_m_ = std::sqrt(variance);
  distance_block_ = cp_.AddResidualBlock(
      new bundle::DistanceSumCost(
          pairs, static_cast<int>(distance_blocks.size()), target, kConstraintWeight),
      nullptr,
      distance_blocks);
  result_->structure.scale_from_distances = true;
}

// The variable blocks in the order of the covariance's columns: units, placements (the
// reference placement held: it defines the global frame), structure markers, table axis.
void LvtBundle::CollectVariableBlocks() {
  using Kind = BundleColumnBlock::Kind;
  for (int u = 0; u < num_units_; ++u) {
    UnitBlocks& b = ub_[u];
    if (!cp_.HasParameterBlock(b.w_cm)) continue;
    const LvtUnitResult& ur = result_->units[u];
    if (!ur.gamma_estimated) cp_.SetParameterBlockConstant(b.gamma);
    if (!ur.harmonic_estimated) cp_.SetParameterBlockConstant(b.harmonic);
    double* blocks[6] = {b.w_cm, b.x_cm, b.w_om, b.x_om, b.gamma, b.harmonic};
    const int sizes[6] = {3, 3, 3, 3, 1, 2};
    const int first[6] = {0, 3, 6, 9, 12, 13};  // UnitParameterName indices
    for (int k = 0; k < 6; ++k) {
      if ((k == 4 && !ur.gamma_estimated) || (k == 5 && !ur.harmonic_estimated)) continue;
      AddVariable(blocks[k], {Kind::kUnit, sizes[k], u, first[k]});
    }
  }
  for (int p = 0; p < num_placements_; ++p) {
    if (!cp_.HasParameterBlock(pb_[p].w)) continue;
    if (p == problem_.reference_placement) {
      cp_.SetParameterBlockConstant(pb_[p].w);
      cp_.SetParameterBlockConstant(pb_[p].t);
      continue;
    }
    AddVariable(pb_[p].w, {Kind::kPlacementRotation, 3, -1, p});
    AddVariable(pb_[p].t, {Kind::kPlacementTranslation, 3, -1, p});
  }
  if (refine_) {
    for (int k : refined_markers_) AddVariable(mb_[k].m, {Kind::kMarker, 3, -1, k});
  }
  if (refine_axis_) AddVariable(axis_, {Kind::kTableAxis, 4, -1, 0});
}

bool LvtBundle::SolveOnce(ceres::Solver::Summary* summary) {
  ceres::Solve(solver_options_, &cp_, summary);
  outcome_.iterations += static_cast<int>(summary->iterations.size());
  // Only a converged solve is a minimum: NO_CONVERGENCE (the iteration limit) is "usable" to
  // Ceres, but its parameters can be millimetres from the minimum and the covariance would be
  // computed away from it.
  outcome_.solved =
      summary->termination_type == ceres::CONVERGENCE && std::isfinite(summary->final_cost);
  if (!outcome_.solved) {
    std::ostringstream why;
    why << ceres::TerminationTypeToString(summary->termination_type) << ": " << summary->message;
    outcome_.solver_report = why.str();
  }
  return outcome_.solved;
}

bool LvtBundle::Solve() {
  ceres::Solver::Options& so = solver_options_;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options_.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.num_threads = std::max(1, options_.num_threads);
  // The image noise that weighs the reading priors: given, or from a first solve with the
  // readings held exact.
  sigma_weight_ = options_.image_sigma_su;
  if (num_readings_ > 0 && !(sigma_weight_ > 0.0)) {
    for (double& e : reading_error_) cp_.SetParameterBlockConstant(&e);
    ceres::Solver::Summary first;
    if (!SolveOnce(&first)) return false;
    const int dof = first.num_residuals_reduced - first.num_effective_parameters_reduced;
    sigma_weight_ = std::sqrt(2.0 * first.final_cost / std::max(1, dof));
    for (double& e : reading_error_) cp_.SetParameterBlockVariable(&e);
  }
  if (num_readings_ > 0) AddReadingPriors();
  ceres::Solver::Summary summary;
  return SolveOnce(&summary);
}

void LvtBundle::AddReadingPriors() {
  sigma_weight_ = std::max(sigma_weight_, 1e-6);  // perfect images: keep the priors
  for (int r = 0; r < num_readings_; ++r) {
    const double w = sigma_weight_ / problem_.units[reading_unit_[r]].encoder_sigma_rad;
    prior_blocks_.push_back(
        cp_.AddResidualBlock(new bundle::ReadingErrorPrior(w), nullptr, &reading_error_[r]));
  }
  // The reading errors touch disjoint residuals: eliminate them first (Schur complement).
  solver_options_.linear_solver_type = ceres::DENSE_SCHUR;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  std::vector<double*> all;
  cp_.GetParameterBlocks(&all);
  for (double* block : all) ordering->AddElementToGroup(block, 1);
  for (double& e : reading_error_) ordering->AddElementToGroup(&e, 0);
  solver_options_.linear_solver_ordering = ordering;
}

void LvtBundle::Extract() {
  for (int u = 0; u < num_units_; ++u) {
    UnitModel m = start_.units[u];
    m.M_cm = RotationOf(ub_[u].w_cm) * start_.units[u].M_cm;
    m.M_om = RotationOf(ub_[u].w_om) * start_.units[u].M_om;
    m.x_cm = Eigen::Map<const Eigen::Vector3d>(ub_[u].x_cm);
    m.x_om = Eigen::Map<const Eigen::Vector3d>(ub_[u].x_om);
    m.gamma_rad = ub_[u].gamma[0];
    m.encoder_zero_rad = 0.0;
    m.encoder_harmonic_cycles = options_.harmonic_cycles_per_rev;
    m.encoder_harmonic_cos_rad = ub_[u].harmonic[0];
    m.encoder_harmonic_sin_rad = ub_[u].harmonic[1];
    result_->units[u].model = m;
  }
  result_->global_from_placement.resize(num_placements_);
  for (int p = 0; p < num_placements_; ++p) {
    geometry::RigidTransform gp;
    gp.rotation = RotationOf(pb_[p].w) * start_.global_from_placement[p].rotation;
    gp.translation = Eigen::Map<const Eigen::Vector3d>(pb_[p].t);
    result_->global_from_placement[p] = gp;
  }
  StructureRefinement& st = result_->structure;
  st.refined = refine_;
  st.markers_m.resize(num_markers_);
  st.marker_sigma_m.assign(num_markers_, 0.0);
  st.max_change_m = 0.0;
  double change_sq = 0.0;
  for (int k = 0; k < num_markers_; ++k) {
    st.markers_m[k] = Eigen::Map<const Eigen::Vector3d>(mb_[k].m);
    const double change = (st.markers_m[k] - problem_.structure_markers[k]).norm();
    st.max_change_m = std::max(st.max_change_m, change);
    change_sq += change * change;
  }
  st.rms_change_m = num_markers_ > 0 ? std::sqrt(change_sq / num_markers_) : 0.0;
  const double tilt[3] = {axis_[0], 0.0, axis_[1]};
  st.table_axis.direction = RotationOf(tilt) * Eigen::Vector3d::UnitY();
  st.table_axis.point_m = Eigen::Vector3d(axis_[2], 0.0, axis_[3]);
  ComputeResiduals();
}

// Residuals with the library's own model (a check of the functor as well), in SU: of the fit,
// so with each reading's estimated error.
void LvtBundle::ComputeResiduals() {
  const StructureRefinement& st = result_->structure;
  const double outlier_su = options_.outlier_scales * options_.robust_scale_su;
  double inlier_sq = 0.0;
  int inliers = 0;
  double start_sq = 0.0;
  std::vector<double> unit_sq(num_units_, 0.0);
  std::vector<int> unit_n(num_units_, 0);
  result_->num_outliers = 0;
  for (auto& ur : result_->units) ur.num_outliers = 0;
  for (int i = 0; i < num_obs_; ++i) {
    const LvtObservation& o = problem_.observations[i];
    const Eigen::Vector3d xs0 =
        StructurePointAtTableAngle(problem_.structure_markers[o.marker], o.table_angle_rad);
    const Eigen::Vector3d xs =
        StructurePointAtTableAngle(st.markers_m[o.marker], o.table_angle_rad, st.table_axis);
    const double d = problem_.units[o.unit].principal_distance_su;
    const auto residual_su = [&](const UnitModel& m,
                                 const geometry::RigidTransform& gp,
                                 const Eigen::Vector3d& x,
                                 double reading_error_rad) {
      const photogrammetry::CameraPose virt = VirtualCameraAtAngle(
          m, MirrorAngleFromEncoder(m, o.encoder_angle_rad) + reading_error_rad);
      return d * (photogrammetry::ProjectNormalized(virt, gp.Apply(x)) - o.normalized).norm();
    };
    const double r = residual_su(result_->units[o.unit].model,
                                 result_->global_from_placement[o.placement],
                                 xs,
                                 reading_of_[i] >= 0 ? reading_error_[reading_of_[i]] : 0.0);
    const double r0 =
        residual_su(start_.units[o.unit], start_.global_from_placement[o.placement], xs0, 0.0);
    start_sq += std::isfinite(r0) ? r0 * r0 : 0.0;
    if (r > outlier_su || !std::isfinite(r)) {
      ++result_->num_outliers;
      ++result_->units[o.unit].num_outliers;
      continue;
    }
    inlier_sq += r * r;
    ++inliers;
    unit_sq[o.unit] += r * r;
    ++unit_n[o.unit];
  }
  result_->closed_form_rms_su = num_obs_ > 0 ? std::sqrt(start_sq / (2.0 * num_obs_)) : 0.0;
  // Per-axis RMS (divide by 2 per observation), the convention of the SU noise figures.
  result_->rms_su = inliers > 0 ? std::sqrt(inlier_sq / (2.0 * inliers)) : 0.0;
  for (int u = 0; u < num_units_; ++u) {
    result_->units[u].rms_su = unit_n[u] > 0 ? std::sqrt(unit_sq[u] / (2.0 * unit_n[u])) : 0.0;
  }
}

// Covariance and rank from the Jacobian of the robustified residuals at the solution, in the
// row order images, reading priors, gauge rows, distance row.
void LvtBundle::Covariance() {
  std::vector<double*> eval_blocks = variable_blocks_;
  for (double& e : reading_error_) eval_blocks.push_back(&e);
  std::vector<ceres::ResidualBlockId> rows = image_blocks_;
  rows.insert(rows.end(), prior_blocks_.begin(), prior_blocks_.end());
  rows.insert(rows.end(), constraint_blocks_.begin(), constraint_blocks_.end());
  if (distance_block_ != nullptr) rows.push_back(distance_block_);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = eval_blocks;
  eo.residual_blocks = rows;
  eo.apply_loss_function = true;
  ceres::CRSMatrix crs;
  BundleJacobian jacobian;
  if (!cp_.Evaluate(eo, &jacobian.cost, nullptr, nullptr, &crs)) {
    outcome_.solved = false;
    outcome_.solver_report = "the Jacobian could not be evaluated at the solution";
    return;
  }
  jacobian.num_rows = crs.num_rows;
  jacobian.num_cols = crs.num_cols;
  jacobian.rows = std::move(crs.rows);
  jacobian.cols = std::move(crs.cols);
  jacobian.values = std::move(crs.values);
  jacobian.num_readings = num_readings_;
  jacobian.num_image_rows = 2 * num_obs_;
  jacobian.has_distance_row = distance_block_ != nullptr;
  jacobian.blocks = columns_;

  outcome_.rank_report = BundleRankDeficiency(jacobian, problem_, options_.rank_tolerance);
  if (!outcome_.rank_report.empty()) {
    outcome_.full_rank = false;
    return;
  }
  BundleRowErrors errors;
  errors.reading_prior_sigma_su = sigma_weight_;
  errors.distance_sum_sigma_m = distance_sum_sigma_m_;
  errors.constraint_weight = kConstraintWeight;
  FillBundleCovariance(jacobian, errors, options_.image_sigma_su, result_);
}

}  // namespace

BundleOutcome RunLvtBundle(const LvtProblem& problem,
                           const LvtOptions& options,
                           const LvtClosedFormResult& start,
                           LvtCalibrationResult* result) {
  return LvtBundle(problem, options, start, result).Run();
}

}  // namespace lvt::calibration::internal
