#include "evaluation/true_unit_model.h"

namespace lvt::evaluation {

calibration::UnitModel TrueUnitModel(const sim::Lab& lab, int unit_id) {
  const sim::ThesisUnitParameters p = lab.TrueThesisParameters(unit_id);
  calibration::UnitModel m;
  m.M_cm = p.M_cm;
  m.x_cm = p.x_cm;
  m.M_om = p.M_om;
  m.x_om = p.x_om;
  m.gamma_rad = p.gamma_rad;
  m.encoder_zero_rad = 0.0;
  const sim::EncoderSpec& e = lab.unit(unit_id).spec().encoder;
  calibration::SetEncoderReadingError(
      m, e.periodic_amplitude_rad, e.periodic_cycles_per_rev, e.periodic_phase_rad);
  return m;
}

}  // namespace lvt::evaluation
