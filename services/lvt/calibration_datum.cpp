#include "calibration_datum.h"

#include <numbers>

#include "evaluation/truth_fit.h"
#include "plan.h"

namespace lvt::cli {

int ReferencePlacement(const std::filesystem::path& calibration_dir) {
  const calibrator::PlanResult plan = calibrator::LoadPlan(calibration_dir / "plan.toml");
  return plan.usable() && plan.plan.kind == "lvt" ? plan.plan.placements.front() : 0;
}

bool PlaceAsRig(sim::Lab& lab, int index) {
  const auto& placements = lab.spec().calibration.placements;
  const auto& positions = lab.spec().static_positions_m;
  if (index < 0) return false;
  if (static_cast<std::size_t>(index) < placements.size()) {
    lab.PlaceStructure(placements[index].position_m, placements[index].yaw_rad);
    return true;
  }
  const std::size_t k = static_cast<std::size_t>(index) - placements.size();
  if (k >= positions.size()) return false;
  lab.PlaceStructure(positions[k], -0.5 * std::numbers::pi);
  return true;
}

std::optional<geometry::RigidTransform> DatumOfCalibration(
    const sim::LabSpec& spec,
    const std::map<int, Eigen::Vector3d>& structure_nominal,
    const std::filesystem::path& calibration_dir,
    std::string& error) {
  sim::Lab lab(spec);
  const int reference = ReferencePlacement(calibration_dir);
  if (!PlaceAsRig(lab, reference)) {
    error = "reference placement " + std::to_string(reference) + " is not one of the virtual lab's";
    return std::nullopt;
  }
  const std::optional<geometry::RigidTransform> datum =
      evaluation::ScoringDatum(structure_nominal,
                               lab.structure().emission_centres(),
                               sim::Lab::kStructureFirstId,
                               {lab.structure().RotationAtZero(), lab.structure().Origin()});
  if (!datum) error = "scoring datum: the structure's nominal markers do not fit the truth";
  return datum;
}

}  // namespace lvt::cli
