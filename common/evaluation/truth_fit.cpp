#include "evaluation/truth_fit.h"

#include <numbers>

#include "geometry/rotation.h"
#include "photogrammetry/rigid_body.h"

namespace lvt::evaluation {

std::optional<geometry::RigidTransform> FitModelToTruth(
    const std::map<int, Eigen::Vector3d>& model_m, const std::map<int, Eigen::Vector3d>& true_m) {
  std::vector<Eigen::Vector3d> model, measured;
  for (const auto& [id, position] : model_m) {
    const auto it = true_m.find(id);
    if (it == true_m.end()) continue;
    model.push_back(position);
    measured.push_back(it->second);
  }
  if (model.size() < 3) return std::nullopt;
  const photogrammetry::RigidBodyResult fit = photogrammetry::SolveKabsch(model, measured);
  if (!fit.usable()) return std::nullopt;
  return fit.global_from_body;
}

std::optional<geometry::RigidTransform> ScoringDatum(
    const std::map<int, Eigen::Vector3d>& structure_nominal_m,
    const std::vector<Eigen::Vector3d>& structure_true_m,
    int first_marker_id,
    const geometry::RigidTransform& sim_from_structure) {
  std::map<int, Eigen::Vector3d> true_m;
  for (std::size_t i = 0; i < structure_true_m.size(); ++i) {
    true_m[first_marker_id + static_cast<int>(i)] = sim_from_structure.Apply(structure_true_m[i]);
  }
  return FitModelToTruth(structure_nominal_m, true_m);
}

double DistanceMm(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return (a - b).norm() * 1e3;
}

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return geometry::RotationAngleBetween(a, b) * (180.0 / std::numbers::pi);
}

}  // namespace lvt::evaluation
