#include "calibration/floor_plane.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace lvt::calibration {

FloorPlaneFit FitFloorFromPlacements(
    const std::vector<geometry::RigidTransform>& global_from_placement,
    const std::vector<bool>& placement_observed,
    const Eigen::Vector3d& table_axis_in_structure) {
  FloorPlaneFit out;
  std::vector<Eigen::Vector3d> tops;
  Eigen::Vector3d mean_axis = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < global_from_placement.size(); ++k) {
    if (k < placement_observed.size() && !placement_observed[k]) continue;
    tops.push_back(global_from_placement[k].translation);
    mean_axis += global_from_placement[k].rotation * table_axis_in_structure;
  }
  out.placements = static_cast<int>(tops.size());
  if (tops.size() < 3) {
    out.reason = "needs 3 placements, has " + std::to_string(tops.size());
    return out;
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& t : tops) centre += t;
  centre /= static_cast<double>(tops.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& t : tops) scatter += (t - centre) * (t - centre).transpose();
  // Eigenvalues ascending: the normal is the direction of least spread; the middle one says
  // how far the placements reach across their best line.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  const double across_m = std::sqrt(eigen.eigenvalues()(1) / static_cast<double>(tops.size()));
  if (!(across_m >= 0.25)) {
    out.reason = "the placements lie on one line (" + std::to_string(across_m) +
                 " m rms across it): they do not fix the floor's tilt about it";
    return out;
  }
  Eigen::Vector3d normal = eigen.eigenvectors().col(0).normalized();
  if (normal.dot(mean_axis) < 0.0) normal = -normal;
  double sq = 0.0;
  for (const Eigen::Vector3d& t : tops) sq += std::pow(normal.dot(t - centre), 2);
  out.ok = true;
  out.up_in_global = normal;
  out.origin_above_plane_m = normal.dot(-centre);
  out.rms_m = std::sqrt(sq / static_cast<double>(tops.size()));
  return out;
}

}  // namespace lvt::calibration
