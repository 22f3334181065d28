#include "photogrammetry/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "geometry/rotation.h"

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

double PerpendicularDistance(const RayObservation& r, const Eigen::Vector3d& x) {
  const Eigen::Vector3d d = DepthDirection(r).normalized();
  const Eigen::Vector3d e = x - r.pose.x_oc;
  return (e - d * d.dot(e)).norm();
}

struct Fit {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  double max_normalized = 0.0;  // largest 2 * perpendicular distance / range over rays
  double max_distance_m = 0.0;
  double mean_range_m = 0.0;
  bool determined = false;
  bool in_front = true;
};

Fit FitSubset(const std::vector<RayObservation>& rays,
              const std::vector<int>& subset,
              const TriangulationOptions& options) {
  std::vector<RayObservation> chosen;
  chosen.reserve(subset.size());
  for (int i : subset) chosen.push_back(rays[i]);
  Fit fit;
  if (chosen.size() == 2) {
    // The two-ray form gives the skew of eq. 2.27 directly.
    const TwoRayResult t = TriangulateTwoRay(chosen[0], chosen[1]);
    fit.determined = t.determined;
    fit.x = t.midpoint;
    if (!t.determined) return fit;
    fit.in_front = t.z_c1 > 0.0 && t.z_c2 > 0.0;
  } else {
    const LinearResult l = TriangulateLinear(chosen, options.metric);
    fit.determined = l.determined;
    fit.x = l.x_o;
    if (!l.determined) return fit;
  }
  double range_sum = 0.0;
  for (const RayObservation& r : chosen) {
    const double z_c = (r.pose.M * (fit.x - r.pose.x_oc)).z();
    if (!(z_c > 0.0)) fit.in_front = false;
    const double range = (fit.x - r.pose.x_oc).norm();
    range_sum += range;
    const double dist = PerpendicularDistance(r, fit.x);
    fit.max_distance_m = std::max(fit.max_distance_m, dist);
    // Twice the distance: for two rays that is the skew of eq. 2.27 over the range.
    if (range > 0.0) fit.max_normalized = std::max(fit.max_normalized, 2.0 * dist / range);
  }
  fit.mean_range_m = range_sum / static_cast<double>(chosen.size());
  return fit;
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
  out.skew_normalized = mean_range > 0.0 ? out.skew_m / mean_range : 0.0;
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
  Fit fit = FitSubset(rays, subset, options);
  bool dropped = false;
  // Leave-one-out (section 3.2): a reflection moves one ray off the others. Drop the ray
  // whose removal leaves the most consistent set, while three or more remain.
  while (options.leave_one_out && fit.determined &&
         fit.max_normalized > options.max_skew_normalized && subset.size() >= 3) {
    Fit best_fit;
    int best_k = -1;
    for (size_t k = 0; k < subset.size(); ++k) {
      std::vector<int> trial = subset;
      trial.erase(trial.begin() + static_cast<long>(k));
      if (LargestPairAngle(rays, trial) < options.min_ray_angle_rad) continue;
      const Fit f = FitSubset(rays, trial, options);
      if (!f.determined) continue;
      if (best_k < 0 || f.max_normalized < best_fit.max_normalized) {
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
  // For two rays 2 * (distance of the midpoint to either ray) is the eq. 2.27 skew.
  out.skew_m = 2.0 * fit.max_distance_m;
  out.skew_normalized = fit.mean_range_m > 0.0 ? out.skew_m / fit.mean_range_m : 0.0;
  if (!fit.in_front) {
    out.status = PointStatus::kBehindCamera;
  } else if (fit.max_normalized > options.max_skew_normalized) {
    out.status = PointStatus::kSkewTooLarge;
  } else {
    out.status = (dropped || any_invalid) ? PointStatus::kOkRayRejected : PointStatus::kOk;
  }
  return out;
}

double WeightFromIntensity(int intensity_level, const IntensityNoiseModel& model) {
  if (intensity_level <= 0 || model.max_level <= 0) return 0.0;
  const int level = std::min(intensity_level, model.max_level);
  // weight = (sigma_full / sigma)^2 = (I / I_max)^(2 exponent)
  return std::pow(static_cast<double>(level) / model.max_level, 2.0 * model.exponent);
}

}  // namespace lvt::photogrammetry
