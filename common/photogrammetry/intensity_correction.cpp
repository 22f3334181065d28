#include "photogrammetry/intensity_correction.h"

#include <algorithm>
#include <cmath>

namespace lvt::photogrammetry {

IntensityCorrectionTable::IntensityCorrectionTable() : values_(kValues, 0.0) {}

bool IntensityCorrectionTable::Assign(const std::vector<double>& values) {
  if (values.size() != static_cast<std::size_t>(kValues)) return false;
  for (double v : values)
    if (!std::isfinite(v)) return false;
  values_ = values;
  return true;
}

void IntensityCorrectionTable::SetShift(int iu, int iv, int level, const Eigen::Vector2d& shift) {
  const int i = Index(iu, iv, level);
  values_[static_cast<std::size_t>(i)] = shift.x();
  values_[static_cast<std::size_t>(i + 1)] = shift.y();
}

Eigen::Vector2d IntensityCorrectionTable::NodeShift(int iu, int iv, int level) const {
  const int i = Index(iu, iv, level);
  return {values_[static_cast<std::size_t>(i)], values_[static_cast<std::size_t>(i + 1)]};
}

Eigen::Vector2d IntensityCorrectionTable::ShiftAtLevel(const Eigen::Vector2d& raw_su,
                                                       int level) const {
  // The grid square holding the point (the edge squares extended beyond the outer nodes) and
  // the point's place in it, (r, s) in [0, 1] inside.
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  int cell[2];
  double t[2];
  for (int axis = 0; axis < 2; ++axis) {
    const double x = (raw_su(axis) - kFirstNodeSu) / kSpacingSu;
    cell[axis] = std::clamp(static_cast<int>(std::floor(x)), 0, kNodesPerAxis - 2);
    t[axis] = x - cell[axis];
  }
  for (int du = 0; du < 2; ++du) {
    for (int dv = 0; dv < 2; ++dv) {
      const double w = (du ? t[0] : 1.0 - t[0]) * (dv ? t[1] : 1.0 - t[1]);
      shift += w * NodeShift(cell[0] + du, cell[1] + dv, level);
    }
  }
  return shift;
}

Eigen::Vector2d IntensityCorrectionTable::Shift(const Eigen::Vector2d& raw_su, double level) const {
  if (!raw_su.allFinite() || !std::isfinite(level)) return Eigen::Vector2d::Zero();
  const double l = std::clamp(level, 1.0, static_cast<double>(kLevels));
  const int lower = std::min(static_cast<int>(std::floor(l)), kLevels - 1);
  const double f = l - lower;
  return (1.0 - f) * ShiftAtLevel(raw_su, lower) + f * ShiftAtLevel(raw_su, lower + 1);
}

bool IntensityCorrectionTable::empty() const {
  return std::all_of(values_.begin(), values_.end(), [](double v) { return v == 0.0; });
}

}  // namespace lvt::photogrammetry
