#include "photogrammetry/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "geometry/rotation.h"
#include "photogrammetry/chi_square.h"

namespace lvt::photogrammetry {
namespace {

// Tolerance on |M^T M - I|: calibrations carry ~1e-9 rounding, a corrupted M far more.
constexpr double kOrthogonalityTol = 1e-6;

bool RayInputValid(const RayObservation& r) {
  return r.normalized.allFinite() && r.pose.x_oc.allFinite() && std::isfinite(r.weight) &&
         r.weight > 0.0 && geometry::IsOrthogonal(r.pose.M, kOrthogonalityTol);
}

// M^-1 (u', v', 1)^T of eq. 2.26: the ray direction scaled so its camera z is 1.
Eigen::Vector3d DepthDirection(const RayObservation& r) {
  return r.pose.M.transpose() * Eigen::Vector3d(r.normalized.x(), r.normalized.y(), 1.0);
}

// Eq. 2.27 for every pair of the input's rays, computed once: leave-one-out re-tests subsets.
class PairTable {
 public:
  PairTable(const std::vector<RayObservation>& rays, const std::vector<int>& valid)
      : n_(static_cast<int>(rays.size())), pairs_(static_cast<size_t>(n_ * (n_ - 1) / 2)) {
    for (size_t a = 0; a < valid.size(); ++a) {
      for (size_t b = a + 1; b < valid.size(); ++b) {
        pairs_[Index(valid[a], valid[b])] = TriangulateTwoRay(rays[valid[a]], rays[valid[b]]);
      }
    }
  }
  const TwoRayResult& At(int i, int j) const { return pairs_[Index(i, j)]; }

 private:
  size_t Index(int i, int j) const {  // upper triangle, row by row
    const int a = std::min(i, j), b = std::max(i, j);
    return static_cast<size_t>(a * (2 * n_ - a - 1) / 2 + (b - a - 1));
  }
  int n_;
  std::vector<TwoRayResult> pairs_;
};

struct Fit {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  // The largest TRACK-normalised skew (eq. 2.27 skew over the pair's mean range) over pairs of
  // the subset: the gate, and what Triangulate reports as skew_normalized.
  double max_normalized = 0.0;
  double max_skew_m = 0.0;  // the largest eq. 2.27 skew over the same pairs
  double mean_range_m = 0.0;
  double chi_square = std::numeric_limits<double>::quiet_NaN();  // kChiSquare only
  bool determined = false;
  bool in_front = true;
};

double ChiSquareAt(const std::vector<RayObservation>& rays, const Eigen::Vector3d& x) {
  double sum = 0.0;
  for (const RayObservation& r : rays) sum += r.weight * ReprojectionResidual(r, x).squaredNorm();
  return sum;
}

// Gauss-Newton on sum_i w_i |m_i - p_i(x)|^2, p_i(x) = (x_c / z_c, y_c / z_c) with
// x_c = M (x - x_oc) (eq. 2.5), so dp/dx = [M_1 - u M_3; M_2 - v M_3] / z_c at the projection
// (u, v). From the linear point the residuals are already near their minimum, so a few steps
// reach it; a step that does not lower the sum is halved. Points behind a camera are left.
void RefineOnReprojection(const std::vector<RayObservation>& rays, Eigen::Vector3d& x) {
  double current = ChiSquareAt(rays, x);
  for (int iteration = 0; iteration < 20 && std::isfinite(current); ++iteration) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (const RayObservation& r : rays) {
      const Eigen::Vector3d x_c = r.pose.M * (x - r.pose.x_oc);
      if (!(x_c.z() > 0.0)) return;
      const Eigen::Vector2d projected = x_c.head<2>() / x_c.z();
      Eigen::Matrix<double, 2, 3> jacobian;
      jacobian.row(0) = (r.pose.M.row(0) - projected.x() * r.pose.M.row(2)) / x_c.z();
      jacobian.row(1) = (r.pose.M.row(1) - projected.y() * r.pose.M.row(2)) / x_c.z();
      normal += r.weight * jacobian.transpose() * jacobian;
      gradient += r.weight * jacobian.transpose() * (r.normalized - projected);
    }
    Eigen::Vector3d step = normal.ldlt().solve(gradient);
    if (!step.allFinite()) return;
    double next = ChiSquareAt(rays, x + step);
    for (int halving = 0; halving < 10 && !(next <= current); ++halving) {
      step *= 0.5;
      next = ChiSquareAt(rays, x + step);
    }
    if (!(next <= current)) return;
    x += step;
    const bool converged = current - next <= 1e-15 * current || step.norm() < 1e-13 * x.norm();
    current = next;
    if (converged) return;
  }
}

// The point: the least squares of squared *angles* d_i / r_i, weighted by w_i
// (docs/photogrammetry.md, "Weights"): an image error sigma_i moves ray i by sigma_i r_i at the
// point, so on distances ray i carries the weight w_i / r_i^2, w_i = 1 / sigma_i^2 up to a
// common factor. The consistency test: the worst pair, independent of the weights.
Fit FitSubset(const std::vector<RayObservation>& rays,
              const std::vector<int>& subset,
              const PairTable& pairs,
              const TriangulationOptions& options) {
  std::vector<RayObservation> chosen;
  chosen.reserve(subset.size());
  for (int i : subset) chosen.push_back(rays[i]);
  Fit fit;
  if (chosen.size() == 2) {
    // Two rays: the weighted least squares on distances lies on the common perpendicular of
    // eq. 2.27, between its feet x_o1, x_o2, where W_1 d_1 = W_2 d_2 and d_1 + d_2 = skew:
    // x = x_o1 + W_2 / (W_1 + W_2) (x_o2 - x_o1). The ranges are those of the feet (they
    // differ from the point's by (d/r)^2, below 1e-5 relative inside any skew gate).
    const TwoRayResult& t = pairs.At(subset[0], subset[1]);
    fit.determined = t.determined;
    if (!t.determined) return fit;
    const double r1 = (t.x_o1 - chosen[0].pose.x_oc).squaredNorm();
    const double r2 = (t.x_o2 - chosen[1].pose.x_oc).squaredNorm();
    fit.in_front = t.z_c1 > 0.0 && t.z_c2 > 0.0;
    if (!(r1 > 0.0 && r2 > 0.0)) {
      fit.x = t.midpoint;  // a foot at a projection centre: reported behind the camera
      fit.in_front = false;
    } else {
      const double w1 = chosen[0].weight / r1;
      const double w2 = chosen[1].weight / r2;
      fit.x = t.x_o1 + (w2 / (w1 + w2)) * (t.x_o2 - t.x_o1);
    }
  } else {
    // Iterate once on range: a first solve with weights w_i gives the ranges, the second uses
    // w_i / r_i^2. The first point is within ~skew of the second, so its ranges are right to
    // ~skew/range (1e-3 inside the gate): a further pass would change the weights by as much.
    const LinearResult first = TriangulateLinear(chosen, options.metric);
    fit.determined = first.determined;
    fit.x = first.x_o;
    if (!first.determined) return fit;
    bool ranges_ok = true;
    for (RayObservation& r : chosen) {
      const double range_sq = (first.x_o - r.pose.x_oc).squaredNorm();
      ranges_ok = ranges_ok && range_sq > 0.0;
      r.weight /= range_sq;
    }
    if (ranges_ok) {
      const LinearResult second = TriangulateLinear(chosen, options.metric);
      fit.determined = second.determined;
      fit.x = second.x_o;
      if (!second.determined) return fit;
    } else {
      fit.in_front = false;  // the point is at a projection centre
    }
  }
  const auto check_front_and_ranges = [&] {
    double range_sum = 0.0;
    for (const RayObservation& r : chosen) {
      const double z_c = (r.pose.M * (fit.x - r.pose.x_oc)).z();
      if (!(z_c > 0.0)) fit.in_front = false;
      range_sum += (fit.x - r.pose.x_oc).norm();
    }
    fit.mean_range_m = range_sum / static_cast<double>(chosen.size());
  };
  check_front_and_ranges();
  if (options.gate == ConsistencyGate::kChiSquare && fit.in_front) {
    // With the rays' own weights (those of `chosen` were divided by the squared ranges).
    for (std::size_t k = 0; k < subset.size(); ++k) chosen[k].weight = rays[subset[k]].weight;
    RefineOnReprojection(chosen, fit.x);
    check_front_and_ranges();  // of the refined point
    fit.chi_square = ChiSquareAt(chosen, fit.x);
  }
  // Pairs too near parallel for eq. 2.27 are skipped (the subset passed LargestPairAngle).
  for (size_t a = 0; a < subset.size(); ++a) {
    for (size_t b = a + 1; b < subset.size(); ++b) {
      const TwoRayResult& t = pairs.At(subset[a], subset[b]);
      if (!t.determined) continue;
      fit.max_normalized = std::max(fit.max_normalized, t.skew_over_mean_range);
      fit.max_skew_m = std::max(fit.max_skew_m, t.skew_m);
    }
  }
  return fit;
}

// Whether the fit passes the options' gate, and the figure leave-one-out minimises (lower is
// more consistent; with the chi-square gate every candidate of one pass has the same number
// of rays, hence of degrees of freedom, so the statistics compare directly).
// A subset whose point is behind a camera (no chi-square) is the least consistent of all.
double Inconsistency(const Fit& fit, const TriangulationOptions& options) {
  const double v =
      options.gate == ConsistencyGate::kChiSquare ? fit.chi_square : fit.max_normalized;
  return fit.in_front && std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
}
bool PassesGate(const Fit& fit, std::size_t n_rays, const TriangulationOptions& options) {
  if (options.gate == ConsistencyGate::kNormalizedSkew)
    return fit.max_normalized <= options.max_skew_normalized;
  const int dof = 2 * static_cast<int>(n_rays) - 3;
  return fit.chi_square <= ChiSquareQuantile(options.false_alarm_probability, dof);
}

// TriangulatedPoint::covariance_per_image_variance.
Eigen::Matrix3d PointCovariancePerImageVariance(const std::vector<RayObservation>& rays,
                                                const std::vector<int>& subset,
                                                const Eigen::Vector3d& x) {
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  for (int i : subset) {
    const Eigen::Vector3d to_point = x - rays[i].pose.x_oc;
    const double range_sq = to_point.squaredNorm();
    if (!(range_sq > 0.0)) continue;
    const Eigen::Vector3d d = to_point / std::sqrt(range_sq);
    information += rays[i].weight / range_sq * (Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(information);
  if (!lu.isInvertible())
    return Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  return lu.inverse();
}

// Smallest angle between any two ray directions of the subset, to spot parallel rays.
double LargestPairAngle(const std::vector<RayObservation>& rays, const std::vector<int>& subset) {
  double best = 0.0;
  for (size_t i = 0; i < subset.size(); ++i) {
    for (size_t j = i + 1; j < subset.size(); ++j) {
      const Eigen::Vector3d a = DepthDirection(rays[subset[i]]).normalized();
      const Eigen::Vector3d b = DepthDirection(rays[subset[j]]).normalized();
      best = std::max(best, std::atan2(a.cross(b).norm(), a.dot(b)));
    }
  }
  return best;
}

}  // namespace

std::string_view ToString(PointStatus status) {
  switch (status) {
    case PointStatus::kOk:
      return "ok";
    case PointStatus::kOkRayRejected:
      return "ok, ray rejected";
    case PointStatus::kSkewTooLarge:
      return "skew too large";
    case PointStatus::kResidualTooLarge:
      return "residuals beyond the noise gate";
    case PointStatus::kTooFewRays:
      return "fewer than two rays";
    case PointStatus::kInvalidInput:
      return "invalid input";
    case PointStatus::kDegenerate:
      return "degenerate geometry";
    case PointStatus::kBehindCamera:
      return "behind a camera";
  }
  return "unknown";
}

TwoRayResult TriangulateTwoRay(const RayObservation& a, const RayObservation& b) {
  TwoRayResult out;
  if (!RayInputValid(a) || !RayInputValid(b)) return out;
  const Eigen::Vector3d d1 = DepthDirection(a);
  const Eigen::Vector3d d2 = DepthDirection(b);
  // Eq. 2.27: [d1, -d2] (z1, z2)^T = x_oc2 - x_oc1, solved by its 2x2 normal equations.
  const Eigen::Vector3d baseline = b.pose.x_oc - a.pose.x_oc;
  const double a11 = d1.dot(d1);
  const double a12 = -d1.dot(d2);
  const double a22 = d2.dot(d2);
  const double det = a11 * a22 - a12 * a12;
  // det = |d1|^2 |d2|^2 sin^2(angle): relative test against the product.
  if (!(det > 1e-12 * a11 * a22)) return out;
  const double r1 = d1.dot(baseline);
  const double r2 = -d2.dot(baseline);
  out.z_c1 = (a22 * r1 - a12 * r2) / det;
  out.z_c2 = (a11 * r2 - a12 * r1) / det;
  out.x_o1 = a.pose.x_oc + out.z_c1 * d1;  // eq. 2.26
  out.x_o2 = b.pose.x_oc + out.z_c2 * d2;
  out.midpoint = 0.5 * (out.x_o1 + out.x_o2);
  out.skew_m = (out.x_o1 - out.x_o2).norm();
  const double mean_range =
      0.5 * ((out.x_o1 - a.pose.x_oc).norm() + (out.x_o2 - b.pose.x_oc).norm());
  out.skew_over_mean_range = mean_range > 0.0 ? out.skew_m / mean_range : 0.0;
  out.determined = out.midpoint.allFinite();
  return out;
}

LinearResult TriangulateLinear(const std::vector<RayObservation>& rays, RowMetric metric) {
  LinearResult out;
  if (rays.size() < 2) return out;
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();  // A^T W A of eq. 2.23
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();     // A^T W b
  for (const RayObservation& r : rays) {
    if (!RayInputValid(r)) return out;
    const Eigen::Matrix3d& m = r.pose.M;
    const double u = r.normalized.x();
    const double v = r.normalized.y();
    Eigen::Matrix<double, 2, 3> rows;  // eq. 2.21, this camera's two rows
    rows.row(0) = m.row(0) - u * m.row(2);
    rows.row(1) = m.row(1) - v * m.row(2);
    Eigen::Matrix<double, 2, 3> metric_rows = rows;
    if (metric == RowMetric::kOrthonormal) {
      // rows rows^T = [1+u^2, uv; uv, 1+v^2] for orthonormal M; whiten by its Cholesky factor.
      const Eigen::Matrix2d gram = rows * rows.transpose();
      metric_rows = gram.llt().matrixL().solve(rows);
    }
    const Eigen::Vector2d b = metric_rows * r.pose.x_oc;  // eqs 2.18, 2.19 (whitened)
    normal += r.weight * metric_rows.transpose() * metric_rows;
    rhs += r.weight * metric_rows.transpose() * b;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(normal);
  const Eigen::Vector3d ev = eig.eigenvalues();
  out.condition = ev(2) > 0.0 ? ev(0) / ev(2) : 0.0;
  // Two rays at angle t give a smallest eigenvalue ~ t^2/4 of the largest: 1e-10 is t ~ 2e-5.
  out.determined = out.condition > 1e-10;
  if (!out.determined) return out;
  out.x_o = normal.ldlt().solve(rhs);  // eq. 2.24
  out.determined = out.x_o.allFinite();
  return out;
}

TriangulatedPoint Triangulate(const std::vector<RayObservation>& rays,
                              const TriangulationOptions& options) {
  TriangulatedPoint out;
  std::vector<int> subset;
  bool any_invalid = false;
  for (int i = 0; i < static_cast<int>(rays.size()); ++i) {
    if (RayInputValid(rays[i])) {
      subset.push_back(i);
    } else {
      out.rays_rejected.push_back(i);
      any_invalid = true;
    }
  }
  if (subset.size() < 2) {
    out.status = any_invalid ? PointStatus::kInvalidInput : PointStatus::kTooFewRays;
    return out;
  }
  if (LargestPairAngle(rays, subset) < options.min_ray_angle_rad) {
    out.status = PointStatus::kDegenerate;
    out.rays_used = subset;
    return out;
  }
  const PairTable pairs(rays, subset);
  Fit fit = FitSubset(rays, subset, pairs, options);
  bool dropped = false;
  // Leave-one-out (section 3.2): a reflection moves one ray off the others. While more rays
  // than min_rays_after_rejection remain, drop the one whose removal leaves the most
  // consistent set.
  const std::size_t min_rays =
      static_cast<std::size_t>(std::max(2, options.min_rays_after_rejection));
  while (options.leave_one_out && fit.determined && !PassesGate(fit, subset.size(), options) &&
         subset.size() > min_rays) {
    Fit best_fit;
    int best_k = -1;
    for (size_t k = 0; k < subset.size(); ++k) {
      std::vector<int> trial = subset;
      trial.erase(trial.begin() + static_cast<long>(k));
      if (LargestPairAngle(rays, trial) < options.min_ray_angle_rad) continue;
      const Fit f = FitSubset(rays, trial, pairs, options);
      if (!f.determined) continue;
      if (best_k < 0 || Inconsistency(f, options) < Inconsistency(best_fit, options)) {
        best_fit = f;
        best_k = static_cast<int>(k);
      }
    }
    if (best_k < 0) break;
    out.rays_rejected.push_back(subset[best_k]);
    subset.erase(subset.begin() + best_k);
    fit = best_fit;
    dropped = true;
  }
  out.rays_used = subset;
  std::sort(out.rays_rejected.begin(), out.rays_rejected.end());
  if (!fit.determined) {
    out.status = PointStatus::kDegenerate;
    return out;
  }
  out.x_o = fit.x;
  out.mean_range_m = fit.mean_range_m;
  out.covariance_per_image_variance = PointCovariancePerImageVariance(rays, subset, fit.x);
  out.skew_m = fit.max_skew_m;
  // The gated quantity itself, so that a refused point never reports a value under the gate.
  out.skew_normalized = fit.max_normalized;
  if (options.gate == ConsistencyGate::kChiSquare) {
    out.chi_square = fit.chi_square;
    out.chi_square_dof = 2 * static_cast<int>(subset.size()) - 3;
  }
  if (!fit.in_front) {
    out.status = PointStatus::kBehindCamera;
  } else if (!PassesGate(fit, subset.size(), options)) {
    out.status = options.gate == ConsistencyGate::kChiSquare ? PointStatus::kResidualTooLarge
                                                             : PointStatus::kSkewTooLarge;
  } else {
    out.status = (dropped || any_invalid) ? PointStatus::kOkRayRejected : PointStatus::kOk;
  }
  return out;
}

Eigen::Vector2d ReprojectionResidual(const RayObservation& ray, const Eigen::Vector3d& x_o) {
  const Eigen::Vector3d x_c = ray.pose.M * (x_o - ray.pose.x_oc);
  if (!(x_c.z() > 0.0)) return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  return ray.normalized - x_c.head<2>() / x_c.z();
}

double WeightFromIntensity(int intensity_level, const IntensityNoiseModel& model) {
  if (intensity_level <= 0 || model.max_level <= 0) return 0.0;
  const int level = std::min(intensity_level, model.max_level);
  // weight = (sigma_full / sigma)^2 = (I / I_max)^(2 exponent)
  return std::pow(static_cast<double>(level) / model.max_level, 2.0 * model.exponent);
}

}  // namespace lvt::photogrammetry
