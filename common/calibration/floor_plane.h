// The floor in the LVT calibration's global frame, from the structure's placements (6.2.2).
//
// The global frame is the structure's at its first placement, defined by the structure's
// nominal geometry; a structure levelled with a bubble stands within a fraction of a degree
// of vertical, and that frame is within a few milliradians of it. A reflector survey mapped
// into the global frame by assuming the frame's y axis vertical (the [lab.floor_frame]
// placement alone) puts the floor a few milliradians off: 20 mm at 5 m, enough to move every
// predicted floor image by tens of SU (docs/tracker.md, "Reflections"). Every placement stood
// on the same floor with the same post height, so the post tops t_k lie on a plane parallel to
// the floor; the plane through them, over metres of floor, gives the floor's normal to about
// the floor's relief over its extent (3 mm in 3 m: 1 mrad).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "geometry/rigid_transform.h"

namespace lvt::calibration {

struct FloorPlaneFit {
  bool ok = false;
  std::string reason;  // why not, when !ok
  // The floor's upward normal in the global frame (unit; on the side the structure's table
  // axis points to).
  Eigen::Vector3d up_in_global = Eigen::Vector3d::UnitY();
  // The global origin's height above the plane of the post tops, m: what the first
  // placement's post top stands above (or, negative, below) the mean of the placements.
  double origin_above_plane_m = 0.0;
  double rms_m = 0.0;  // the post tops' distances from their plane
  int placements = 0;
};

// `table_axis_in_structure`: the rotary table's axis in the structure frame (the structure's
// up), as LvtCalibrationResult::structure.table_axis gives it. Needs three placements spread
// at least 0.25 m rms across their best line.
FloorPlaneFit FitFloorFromPlacements(
    const std::vector<geometry::RigidTransform>& global_from_placement,
    const std::vector<bool>& placement_observed,
    const Eigen::Vector3d& table_axis_in_structure);

}  // namespace lvt::calibration
