// Where a calibration's global frame stands in the virtual lab (evaluation/truth_fit.h,
// ScoringDatum): the structure frame of the calibration's reference placement at table angle 0,
// as the structure's nominal geometry defines it. For `lvt verify` and `lvt demo` with a
// calibration made elsewhere (`lvt calibrate`): the virtual lab places the structure for a rig
// placement index as labsim does, so the reference placement's truth is computed here.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "geometry/rigid_transform.h"
#include "sim/lab.h"

namespace lvt::cli {

// The rig placement whose structure frame is the calibration's global frame: the first of the
// LVT plan the calibrator ran (its copy in the folder), else 0 (`lvt calib lvt`'s default
// reference, the data file's placement 0).
int ReferencePlacement(const std::filesystem::path& calibration_dir);

// The structure where the virtual lab puts it for a rig placement index (labsim.h); false for
// an index the lab does not have.
bool PlaceAsRig(sim::Lab& lab, int index);

// sim_from_estimated for the calibration in `calibration_dir`; none with `error`.
std::optional<geometry::RigidTransform> DatumOfCalibration(
    const sim::LabSpec& spec,
    const std::map<int, Eigen::Vector3d>& structure_nominal,
    const std::filesystem::path& calibration_dir,
    std::string& error);

}  // namespace lvt::cli
