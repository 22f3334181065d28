#include "calibration/intensity_calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>

namespace lvt::calibration {
namespace {

using photogrammetry::IntensityCorrectionTable;
constexpr int kLevels = IntensityCorrectionTable::kLevels;

struct Position {
  Eigen::Vector2d reference_su = Eigen::Vector2d::Zero();
  double reference_level = 0.0;
  std::vector<std::pair<double, Eigen::Vector2d>> curve;  // (level, shift), sorted by level
  std::vector<Eigen::Vector2d> at_level;                  // shift at level 1..15
};

// Step 1 of the header: the shift at each integer level from the measured curve.
void Resample(Position& p) {
  std::sort(p.curve.begin(), p.curve.end(), [](const auto& a, const auto& b) {
    return a.first < b.first;
  });
  const auto& c = p.curve;
  p.at_level.assign(kLevels, Eigen::Vector2d::Zero());
  for (int level = 1; level <= kLevels; ++level) {
    const double l = level;
    Eigen::Vector2d s;
    if (l <= c.front().first) {
      s = c.front().second;
    } else if (l >= c.back().first) {
      const auto& a = c[c.size() - 2];
      const auto& b = c.back();
      const double beyond = std::min(l - b.first, static_cast<double>(kMaxExtrapolationLevels));
      const double run = b.first - a.first;
      s = run > 0.05 ? Eigen::Vector2d(b.second + beyond * (b.second - a.second) / run) : b.second;
    } else {
      std::size_t k = 1;
      while (c[k].first < l) ++k;
      const double f = (l - c[k - 1].first) / (c[k].first - c[k - 1].first);
      s = (1.0 - f) * c[k - 1].second + f * c[k].second;
    }
    p.at_level[static_cast<std::size_t>(level - 1)] = s;
  }
}

// Step 2: the node's shift at `level` from the positions around it.
Eigen::Vector2d FitAtNode(const std::vector<Position>& positions,
                          const Eigen::Vector2d& node,
                          int level) {
  const double spacing = IntensityCorrectionTable::kSpacingSu;
  const double reach = 1.6 * spacing;
  const double sigma = 0.8 * spacing;
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 2> rhs = Eigen::Matrix<double, 3, 2>::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double weight_sum = 0.0;
  int n = 0;
  for (const Position& p : positions) {
    const Eigen::Vector2d d = p.reference_su - node;
    if (d.norm() > reach) continue;
    const double w = std::exp(-d.squaredNorm() / (2.0 * sigma * sigma));
    const Eigen::Vector3d x(1.0, d.x() / spacing, d.y() / spacing);
    const Eigen::Vector2d s = p.at_level[static_cast<std::size_t>(level - 1)];
    normal += w * x * x.transpose();
    rhs += w * x * s.transpose();
    mean += w * s;
    weight_sum += w;
    ++n;
  }
  if (n == 0) return Eigen::Vector2d::Zero();
  // A linear fit needs three positions not on a line; near the field's corners there may be
  // fewer, and a nearly singular fit would extrapolate wildly.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(normal);
  if (n >= 3 && eig.eigenvalues()(0) > 1e-3 * eig.eigenvalues()(2)) {
    const Eigen::Matrix<double, 3, 2> coefficients = normal.ldlt().solve(rhs);
    return coefficients.row(0).transpose();
  }
  return mean / weight_sum;
}

}  // namespace

IntensityCalibrationResult CalibrateIntensityBias(
    const std::vector<IntensityRunReading>& readings) {
  IntensityCalibrationResult out;
  std::map<int, std::vector<const IntensityRunReading*>> by_position;
  for (const IntensityRunReading& r : readings) {
    if (r.raw_su.allFinite() && std::isfinite(r.level) && r.transmission > 0.0)
      by_position[r.position].push_back(&r);
  }
  std::vector<Position> positions;
  for (const auto& [id, list] : by_position) {
    const auto reference = std::max_element(list.begin(), list.end(), [](auto* a, auto* b) {
      return a->transmission < b->transmission;
    });
    if ((*reference)->transmission < 1.0 - 1e-9 || list.size() < 2) continue;
    Position p;
    p.reference_su = (*reference)->raw_su;
    p.reference_level = (*reference)->level;
    for (const IntensityRunReading* r : list)
      p.curve.emplace_back(
          r->level,
          r == *reference ? Eigen::Vector2d::Zero() : Eigen::Vector2d(r->raw_su - p.reference_su));
    Resample(p);
    positions.push_back(std::move(p));
  }
  out.positions = static_cast<int>(positions.size());
  if (positions.size() < 4) {
    out.reason = "the intensity run has " + std::to_string(positions.size()) +
                 " usable positions (an unfiltered and at least one filtered reading each); "
                 "at least 4 are needed";
    return out;
  }
  const int nodes = IntensityCorrectionTable::kNodesPerAxis;
  for (int iv = 0; iv < nodes; ++iv) {
    for (int iu = 0; iu < nodes; ++iu) {
      const Eigen::Vector2d node(IntensityCorrectionTable::NodePositionSu(iu),
                                 IntensityCorrectionTable::NodePositionSu(iv));
      for (int level = 1; level <= kLevels; ++level)
        out.table.SetShift(iu, iv, level, FitAtNode(positions, node, level));
    }
  }
  // How well the table reproduces the measured shifts (the reference's own prediction is
  // removed too: the table corrects both readings).
  double shift_sq = 0.0, residual_sq = 0.0;
  for (const Position& p : positions) {
    const Eigen::Vector2d at_reference = out.table.Shift(p.reference_su, p.reference_level);
    for (const auto& [level, shift] : p.curve) {
      if (shift.isZero()) continue;
      const Eigen::Vector2d predicted =
          out.table.Shift(p.reference_su + shift, level) - at_reference;
      const double residual = (shift - predicted).norm();
      shift_sq += shift.squaredNorm();
      residual_sq += residual * residual;
      out.shift_max_su = std::max(out.shift_max_su, shift.norm());
      out.residual_max_su = std::max(out.residual_max_su, residual);
      ++out.readings;
    }
  }
  if (out.readings > 0) {
    out.shift_rms_su = std::sqrt(shift_sq / out.readings);
    out.residual_rms_su = std::sqrt(residual_sq / out.readings);
  }
  out.ok = true;
  return out;
}

}  // namespace lvt::calibration
