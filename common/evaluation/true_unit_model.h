// The unit model the virtual lab was built with: what a perfect calibration would return.
// Solving the same frames with it and with an estimated calibration separates calibration
// error from the sensor's own noise.
#pragma once

#include "calibration/mirror_model.h"
#include "sim/lab.h"

namespace lvt::evaluation {

// The unit's thesis parameters (sim::Lab::TrueThesisParameters) with its encoder's true
// periodic error; the encoder zero is the physical angle zero, as the sim defines it.
calibration::UnitModel TrueUnitModel(const sim::Lab& lab, int unit_id);

}  // namespace lvt::evaluation
