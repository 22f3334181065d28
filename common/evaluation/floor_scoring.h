// The static map scored as the thesis scored it (6.2.2): against the floor placements, not
// against a simulator's truth. The structure stood at 42 floor positions "square to the floor
// coordinates and leveled", heights from a laser level; the measured pose at one position
// (location 11) referenced all the others; and one reference-orientation adjustment about
// global Z and Y (0.75 and 1.25 deg in the thesis) took out the misalignment of the structure
// at that reference with the floor axes. What is left is the error of figures 6.6-6.11.
//
// The measured poses are in whatever global frame the calibration defined; only their
// differences from the reference enter, so no datum is needed. The adjustment turns the
// relative positions only: a misorientation common to every placement cancels in the
// orientations relative to the reference.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/rigid_transform.h"

namespace lvt::evaluation {

struct FloorPlacement {
  geometry::RigidTransform nominal_floor_from_body;  // as placed: square, levelled, measured height
  geometry::RigidTransform measured_global_from_body;  // the system's pose (any global frame)
};

struct FloorScore {
  bool usable = false;
  int reference = -1;  // index of the reference placement
  // The reference-orientation adjustment: rotations about the floor's Z then Y axes (rad).
  double adjustment_z_rad = 0.0;
  double adjustment_y_rad = 0.0;
  // Per placement other than the reference, in floor axes: position error (m) and the small
  // rotation error about the floor's X, Y, Z axes (rad; alpha, beta, gamma of figures
  // 6.9-6.11), and its angle.
  std::vector<Eigen::Vector3d> position_error_m;
  std::vector<Eigen::Vector3d> orientation_error_rad;
  std::vector<double> orientation_error_angle_rad;
};

// None usable with fewer than three placements or a reference out of range. The adjustment
// is the least-squares fit of the relative positions (Gauss-Newton on the two angles).
FloorScore ScoreAgainstFloor(const std::vector<FloorPlacement>& placements, int reference);

}  // namespace lvt::evaluation
