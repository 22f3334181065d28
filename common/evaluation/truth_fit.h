// Comparing what was measured with the virtual lab's truth.
//
// A body's measured pose is its NOMINAL marker model placed in space, so its truth is the
// nominal model fitted to the true marker positions of the same instant, not the sim's own
// body frame: the as-built deviations of the markers and the LED standoff are then not
// counted as measuring error. The same fit on the calibration structure at placement 0 is
// the scoring datum, which maps the estimated global frame onto the sim frame.
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <vector>

#include "geometry/rigid_transform.h"

namespace lvt::evaluation {

// The pose (sim_from_body) that puts `model_m` (marker id -> body frame) best onto `true_m`
// (marker id -> sim frame), least squares over the markers both hold (Kabsch). None with
// fewer than three such markers or a degenerate set.
std::optional<geometry::RigidTransform> FitModelToTruth(
    const std::map<int, Eigen::Vector3d>& model_m, const std::map<int, Eigen::Vector3d>& true_m);

// The scoring datum, sim_from_estimated. A calibration's global frame is the structure of
// placement 0 at table step 0 as its nominal geometry (`structure_nominal_m`) defines it.
// `structure_true_m[i]` is the as-built marker `first_marker_id + i` in the structure frame
// and `sim_from_structure` that placement. Using the sim's structure frame instead shows a
// common rotation of ~0.5 deg that is a datum definition, not a calibration error (the
// thesis met the same offset, 6.2.2: a 0.75 and 1.25 deg reference adjustment).
std::optional<geometry::RigidTransform> ScoringDatum(
    const std::map<int, Eigen::Vector3d>& structure_nominal_m,
    const std::vector<Eigen::Vector3d>& structure_true_m,
    int first_marker_id,
    const geometry::RigidTransform& sim_from_structure);

// Error figures in the reports' units.
double DistanceMm(const Eigen::Vector3d& a, const Eigen::Vector3d& b);
// The angle of the rotation that takes orientation b to a.
double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace lvt::evaluation
