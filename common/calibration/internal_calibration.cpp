#include "calibration/internal_calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>

namespace lvt::calibration {
namespace {

// Plotter position that produces image point q at one distance: a weighted quadratic fit of
// the nearest samples. Returns false if q is too far from the samples to interpolate.
bool InterpolatePlotter(const std::vector<const PlotterSample*>& set,
                        const Eigen::Vector2d& q,
                        int neighbours,
                        double max_gap_su,
                        Eigen::Vector2d* target) {
  if (static_cast<int>(set.size()) < neighbours) return false;
  std::vector<std::pair<double, int>> d;
  d.reserve(set.size());
  for (size_t i = 0; i < set.size(); ++i)
    d.emplace_back((set[i]->raw_su - q).squaredNorm(), static_cast<int>(i));
  std::partial_sort(d.begin(), d.begin() + neighbours, d.end());
  if (std::sqrt(d[0].first) > max_gap_su) return false;
  // Local coordinates scaled by the neighbourhood size keep the 6x6 system well conditioned.
  const double h = std::max(1.0, std::sqrt(d[neighbours - 1].first));
  Eigen::MatrixXd a(neighbours, 6);
  Eigen::MatrixXd b(neighbours, 2);
  for (int k = 0; k < neighbours; ++k) {
    const PlotterSample& s = *set[d[k].second];
    const Eigen::Vector2d x = (s.raw_su - q) / h;
    a.row(k) << 1.0, x.x(), x.y(), x.x() * x.x(), x.x() * x.y(), x.y() * x.y();
    b.row(k) = s.target_m.transpose();
  }
  const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);
  if (!coef.allFinite()) return false;
  *target = coef.row(0).transpose();  // value at q (local origin)
  return true;
}

}  // namespace

InternalCalibrationResult CalibrateInternal(const std::vector<PlotterSample>& samples,
                                            const InternalCalibrationOptions& options) {
  InternalCalibrationResult out;
  out.principal_point_su = options.principal_point_su;
  std::map<int, std::vector<const PlotterSample*>> by_distance;
  std::map<int, double> distance_m;
  for (const auto& s : samples) {
    if (!s.raw_su.allFinite() || !s.target_m.allFinite() || !(s.distance_m > 0.0)) {
      out.reason = "non-finite plotter sample or non-positive distance";
      return out;
    }
    by_distance[s.distance_index].push_back(&s);
    distance_m[s.distance_index] = s.distance_m;
  }
  if (by_distance.size() < 2) {
    out.reason = "ray convergence needs the plotter at two or more distances (4.2.1)";
    return out;
  }
  // 1. Rays between distance pairs through the plotter positions of the same image point.
  const auto& [first_index, first_set] = *by_distance.begin();
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;
  for (const PlotterSample* s : first_set) {
    const Eigen::Vector3d p0(s->target_m.x(), s->target_m.y(), distance_m[first_index]);
    for (const auto& [index, set] : by_distance) {
      if (index == first_index) continue;
      Eigen::Vector2d t;
      if (!InterpolatePlotter(set, s->raw_su, options.neighbours, options.max_extrapolation_su, &t))
        continue;
      const Eigen::Vector3d p1(t.x(), t.y(), distance_m[index]);
      const Eigen::Vector3d dir = (p1 - p0).normalized();
      // Least-squares point nearest to all lines: sum (I - d d^T) (c - p) = 0.
      const Eigen::Matrix3d proj = Eigen::Matrix3d::Identity() - dir * dir.transpose();
      a += proj;
      b += proj * p0;
      rays.emplace_back(p0, dir);
    }
  }
  if (rays.size() < 10) {
    out.reason = "too few image points seen at two distances to intersect rays";
    return out;
  }
  const Eigen::Vector3d centre = a.ldlt().solve(b);
  out.centre_in_plotter_m = centre;
  out.rays = static_cast<int>(rays.size());
  double sq = 0.0;
  for (const auto& [p, dir] : rays) {
    const Eigen::Vector3d v = centre - p;
    sq += (v - v.dot(dir) * dir).squaredNorm();
  }
  out.ray_convergence_rms_m = std::sqrt(sq / rays.size());

  // 2. Principal distance minimising the corrections: ubar ~ d u'.
  const auto ideal = [&](const Eigen::Vector2d& target, double dist) {
    const Eigen::Vector3d v = Eigen::Vector3d(target.x(), target.y(), dist) - centre;
    return Eigen::Vector2d(v.x() / v.z(), v.y() / v.z());
  };
  double num = 0.0;
  double den = 0.0;
  for (const auto& s : samples) {
    const Eigen::Vector2d up = ideal(s.target_m, s.distance_m);
    const Eigen::Vector2d ubar = s.raw_su - options.principal_point_su;
    num += ubar.dot(up);
    den += up.squaredNorm();
  }
  if (!(den > 0.0)) {
    out.reason = "degenerate plotter geometry";
    return out;
  }
  const double d = num / den;
  out.principal_distance_su = d;

  // 3. Corrections at the nodes: du = d u'_ideal - ubar, mean over distances.
  using Table = photogrammetry::InternalCorrectionTable;
  for (int iv = 0; iv < Table::kNodesPerAxis; ++iv) {
    for (int iu = 0; iu < Table::kNodesPerAxis; ++iu) {
      const Eigen::Vector2d node(Table::NodePositionSu(iu), Table::NodePositionSu(iv));
      const bool outer = iu < Table::kInvalidOuterRings || iv < Table::kInvalidOuterRings ||
                         iu >= Table::kNodesPerAxis - Table::kInvalidOuterRings ||
                         iv >= Table::kNodesPerAxis - Table::kInvalidOuterRings;
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      int n = 0;
      for (const auto& [index, set] : by_distance) {
        Eigen::Vector2d t;
        if (!InterpolatePlotter(set, node, options.neighbours, options.max_extrapolation_su, &t))
          continue;
        sum += d * ideal(t, distance_m[index]) - (node - options.principal_point_su);
        ++n;
      }
      if (n == 0 || outer) {
        out.table.SetNode(
            iu, iv, n > 0 ? Eigen::Vector2d(sum / n) : Eigen::Vector2d::Zero(), false);
        continue;
      }
      out.table.SetNode(iu, iv, sum / n, true);
      ++out.valid_nodes;
    }
  }
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> raw;
  for (const auto& s : samples) {
    pts.emplace_back(s.target_m.x(), s.target_m.y(), s.distance_m);
    raw.push_back(s.raw_su);
  }
  out.ok = true;
  const InternalValidation v = ValidateInternal(out, pts, raw);
  out.residual_rms_su = v.rms_su;
  out.residual_max_su = v.max_su;
  if (out.valid_nodes == 0) {
    out.ok = false;
    out.reason = "no valid correction nodes";
  }
  return out;
}

InternalValidation ValidateInternal(const InternalCalibrationResult& calibration,
                                    const std::vector<Eigen::Vector3d>& plotter_points_m,
                                    const std::vector<Eigen::Vector2d>& raw_su,
                                    double min_edge_distance_su) {
  InternalValidation v;
  double sum = 0.0;
  double sum_sq = 0.0;
  const double lo = min_edge_distance_su;
  const double hi = photogrammetry::kSelspotMaxSu - min_edge_distance_su;
  for (size_t i = 0; i < plotter_points_m.size() && i < raw_su.size(); ++i) {
    if (min_edge_distance_su > 0.0 &&
        !(raw_su[i].x() >= lo && raw_su[i].x() <= hi && raw_su[i].y() >= lo && raw_su[i].y() <= hi))
      continue;
    const photogrammetry::CorrectionResult c = calibration.table.Correct(raw_su[i]);
    if (!c.usable()) continue;
    const Eigen::Vector3d p = plotter_points_m[i] - calibration.centre_in_plotter_m;
    const Eigen::Vector2d predicted = calibration.principal_distance_su * p.head<2>() / p.z();
    const Eigen::Vector2d corrected = raw_su[i] - calibration.principal_point_su + c.correction_su;
    const double e = (corrected - predicted).norm();
    ++v.used;
    sum += e;
    sum_sq += e * e;
    v.max_su = std::max(v.max_su, e);
  }
  if (v.used > 0) {
    v.rms_su = std::sqrt(sum_sq / v.used);
    const double mean = sum / v.used;
    v.mean_su = mean;
    v.std_su = std::sqrt(std::max(0.0, sum_sq / v.used - mean * mean));
  }
  return v;
}

}  // namespace lvt::calibration
