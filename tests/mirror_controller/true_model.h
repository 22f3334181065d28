// The virtual lab's true unit parameters as the mirror model takes them, for the controller
// tests that run with the true calibration (the encoder's periodic error is left out: the
// pointing law does not need it).
#pragma once

#include "calibration/mirror_model.h"
#include "sim/lab.h"

namespace lvt::mirror_controller::testing {

inline calibration::UnitModel TrueModel(const sim::Lab& lab, int unit_id) {
  const sim::ThesisUnitParameters p = lab.TrueThesisParameters(unit_id);
  calibration::UnitModel m;
  m.M_cm = p.M_cm;
  m.x_cm = p.x_cm;
  m.M_om = p.M_om;
  m.x_om = p.x_om;
  m.gamma_rad = p.gamma_rad;
  return m;
}

}  // namespace lvt::mirror_controller::testing
