#include "calibration/lvt_problem_builder.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

namespace lvt::calibration {

double TableAngleFromStep(std::int64_t step, std::int64_t steps_per_rev) {
  return 2.0 * std::numbers::pi * static_cast<double>(step) / static_cast<double>(steps_per_rev);
}

double MirrorAngleFromCount(std::int64_t count, std::int64_t counts_per_rev) {
  return 2.0 * std::numbers::pi * static_cast<double>(count) / static_cast<double>(counts_per_rev);
}

namespace {

// The structure's markers (in input order) and its measured distances; false with out->error.
bool AddStructure(const LvtProblemInput& input,
                  std::map<int, int>& marker_index,
                  LvtProblemBuild* out) {
  for (const auto& [id, position] : input.structure_m) {
    if (!position.allFinite()) {
      out->error = "structure marker " + std::to_string(id) + ": non-finite position";
      return false;
    }
    marker_index[id] = static_cast<int>(out->problem.structure_markers.size());
    out->problem.structure_markers.push_back(position);
    out->marker_ids.push_back(id);
  }
  for (const MeasuredStructureDistance& d : input.measured_distances) {
    const std::string name =
        "structure distance " + std::to_string(d.marker_a) + "-" + std::to_string(d.marker_b);
    if (marker_index.count(d.marker_a) == 0 || marker_index.count(d.marker_b) == 0) {
      out->error = name + ": marker id not in the structure";
      return false;
    }
    if (d.marker_a == d.marker_b || !(d.distance_m > 0.0) || !std::isfinite(d.distance_m)) {
      out->error = name + ": needs two different markers and a positive length";
      return false;
    }
    if (!(d.std_m >= 0.0) || !std::isfinite(d.std_m)) {
      out->error = name + ": its standard deviation must be a finite number >= 0";
      return false;
    }
    out->problem.structure_distances.push_back(
        {marker_index[d.marker_a], marker_index[d.marker_b], d.distance_m, d.std_m});
  }
  return true;
}

// The units that have structure images, with their encoder reading error; false with
// out->error.
bool AddUnits(const LvtProblemInput& input,
              const std::vector<LvtImageRow>& rows,
              std::map<int, int>* unit_index,
              std::vector<const LvtUnitImaging*>* imaging,
              LvtProblemBuild* out) {
  std::set<int> observed;
  for (const LvtImageRow& r : rows) observed.insert(r.unit_id);
  for (const LvtUnitImaging& u : input.units) {
    if (observed.count(u.unit_id) == 0) continue;
    if (unit_index->count(u.unit_id) != 0) {
      out->error = "unit " + std::to_string(u.unit_id) + " is given twice";
      return false;
    }
    if (!(u.intrinsics.principal_distance_su > 0.0) || u.encoder_counts_per_rev <= 0) {
      out->error = "unit " + std::to_string(u.unit_id) +
                   ": principal distance and encoder counts per revolution must be positive";
      return false;
    }
    if (!(u.encoder_repeatability_rad >= 0.0) || !std::isfinite(u.encoder_repeatability_rad)) {
      out->error = "unit " + std::to_string(u.unit_id) +
                   ": encoder repeatability must be a finite number >= 0";
      return false;
    }
    (*unit_index)[u.unit_id] = static_cast<int>(out->problem.units.size());
    LvtUnitSetup setup;
    setup.unit_id = u.unit_id;
    setup.principal_distance_su = u.intrinsics.principal_distance_su;
    // A recorded count is rounded to an integer: uniform error of one count, sigma 1/sqrt(12).
    const double count_rad = MirrorAngleFromCount(1, u.encoder_counts_per_rev);
    setup.encoder_sigma_rad = std::hypot(u.encoder_repeatability_rad, count_rad / std::sqrt(12.0));
    out->problem.units.push_back(setup);
    out->unit_ids.push_back(u.unit_id);
    out->rejected_total[u.unit_id] = 0;
    imaging->push_back(&u);
  }
  return true;
}

// One observation per usable image row (u' through the unit's correction table where it has
// one); false with out->error for a row that names an unknown unit, marker or placement.
bool AddObservations(const LvtProblemInput& input,
                     const std::vector<LvtImageRow>& rows,
                     const std::map<int, int>& marker_index,
                     const std::map<int, int>& unit_index,
                     const std::vector<const LvtUnitImaging*>& imaging,
                     int* max_placement_out,
                     LvtProblemBuild* out) {
  int max_placement = -1;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const LvtImageRow& r = rows[i];
    const std::string where = "row " + std::to_string(i) + ": ";
    const auto unit = unit_index.find(r.unit_id);
    if (unit == unit_index.end()) {
      out->error = where + "unit " + std::to_string(r.unit_id) +
                   " has structure images but no imaging model (internal calibration)";
      return false;
    }
    const auto marker = marker_index.find(r.marker_id);
    if (marker == marker_index.end()) {
      out->error = where + "marker " + std::to_string(r.marker_id) + " is not in the structure";
      return false;
    }
    if (r.placement < 0) {
      out->error = where + "negative placement";
      return false;
    }
    const LvtUnitImaging& u = *imaging[static_cast<std::size_t>(unit->second)];
    LvtObservation ob;
    ob.unit = unit->second;
    ob.placement = r.placement;
    ob.table_angle_rad = TableAngleFromStep(r.table_step, input.table_steps_per_rev);
    ob.encoder_angle_rad = MirrorAngleFromCount(r.encoder_count, u.encoder_counts_per_rev);
    ob.marker = marker->second;
    const Eigen::Vector2d raw =
        u.intensity_table != nullptr
            ? Eigen::Vector2d(r.image_su - u.intensity_table->Shift(r.image_su, r.intensity))
            : r.image_su;
    if (u.table != nullptr) {
      // u' = (u + du(u) - u_p) / d (2.1.3, 4.2.1). A point whose correction is not
      // trustworthy is dropped and counted, never used raw.
      const photogrammetry::NormalizedResult n =
          photogrammetry::NormalizedFromRaw(u.intrinsics, *u.table, raw);
      if (!n.usable()) {
        ++out->rejected[r.unit_id][n.status];
        ++out->rejected_total[r.unit_id];
        continue;
      }
      ob.normalized = n.normalized;
    } else {
      if (!raw.allFinite()) {
        ++out->rejected[r.unit_id][photogrammetry::CorrectionStatus::kNotFinite];
        ++out->rejected_total[r.unit_id];
        continue;
      }
      ob.normalized = (raw - u.intrinsics.principal_point_su) / u.intrinsics.principal_distance_su;
    }
    out->problem.observations.push_back(ob);
    max_placement = std::max(max_placement, r.placement);
  }
  *max_placement_out = max_placement;
  return true;
}

}  // namespace

LvtProblemBuild BuildLvtProblem(const LvtProblemInput& input,
                                const std::vector<LvtImageRow>& rows) {
  LvtProblemBuild out;
  if (input.table_steps_per_rev <= 0) {
    out.error = "table steps per revolution must be positive";
    return out;
  }
  std::map<int, int> marker_index;
  std::map<int, int> unit_index;
  std::vector<const LvtUnitImaging*> imaging;
  int max_placement = -1;
  if (!AddStructure(input, marker_index, &out) ||
      !AddUnits(input, rows, &unit_index, &imaging, &out) ||
      !AddObservations(input, rows, marker_index, unit_index, imaging, &max_placement, &out)) {
    return out;
  }
  out.problem.num_placements = max_placement + 1;
  out.problem.reference_placement = input.reference_placement;
  out.problem.global_from_reference_structure = geometry::RigidTransform::Identity();
  if (input.reference_placement < 0 || input.reference_placement > max_placement) {
    out.error = "reference placement " + std::to_string(input.reference_placement) +
                " has no structure images";
  }
  return out;
}

}  // namespace lvt::calibration
