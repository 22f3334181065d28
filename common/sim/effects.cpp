#include "sim/effects.h"

namespace lvt::sim {
namespace {

void ForEachCamera(LabSpec& spec, void (*f)(CameraSpec&)) {
  for (UnitSpec& unit : spec.units) f(unit.camera_model);
}

bool IsWall(const ReflectorSpec& r) { return r.name.rfind("wall", 0) == 0; }

std::vector<LabEffect> MakeEffects() {
  return {
      {"nonlinearity",
       "4.2.1, 4.2.3",
       "photodiode residual field the correction table cannot follow, and its degraded border",
       [](LabSpec& s) { ForEachCamera(s, [](CameraSpec& c) { c.nonlinearity_rms_su = 0.0; }); }},
      {"range-distortion",
       "4.2.1 (further work)",
       "radial distortion that changes with the marker's range",
       [](LabSpec& s) {
         ForEachCamera(s, [](CameraSpec& c) { c.radial_range_coefficient = 0.0; });
       }},
      {"intensity-bias",
       "3.3.1",
       "image shift with the spot's intensity (1.5 SU centre, 10 SU edge, saturation)",
       [](LabSpec& s) {
         ForEachCamera(s, [](CameraSpec& c) {
           c.intensity_bias_centre_su = 0.0;
           c.intensity_bias_edge_su = 0.0;
           c.saturation_bias_su = 0.0;
         });
       }},
      {"floor-reflections",
       "3.2, figure 3.5",
       "specular floor, gloss x Fresnel at the angle of incidence",
       [](LabSpec& s) { s.floor.gloss = 0.0; }},
      {"walls",
       "3.2",
       "the four painted walls as weak specular reflectors",
       [](LabSpec& s) { std::erase_if(s.reflectors, IsWall); }},
      {"panel",
       "3.2 (venetian blinds)",
       "the metal panel and any other non-wall reflector",
       [](LabSpec& s) {
         std::erase_if(s.reflectors, [](const ReflectorSpec& r) { return !IsWall(r); });
       }},
      {"background",
       "3.2",
       "residual background light after the between-pulse subtraction",
       [](LabSpec& s) { s.background.intensity = 0.0; }},
      {"table-error",
       "4.2.2",
       "rotary table angle error (3.0 arcmin)",
       [](LabSpec& s) {
         s.structure.table_error_once_rad = 0.0;
         s.structure.table_error_twice_rad = 0.0;
         s.structure.table_error_step_std_rad = 0.0;
       }},
      {"emission-shift",
       "3.3.2",
       "LED emission centre moving with the view angle (<= 0.25 mm)",
       [](LabSpec& s) { s.led.emission_shift_max_m = 0.0; }},
      {"structure-build",
       "4.2.2, table 4.2",
       "as-built structure off its nominal geometry",
       [](LabSpec& s) {
         s.structure.as_built = "nominal";
         s.structure.random_error_std_m = 0.0;
       }},
      {"distance-error",
       "4.2.2",
       "error of the marker distances measured on the structure (0.4 mm)",
       [](LabSpec& s) { s.calibration.distance_std_m = 0.0; }},
      {"encoder-error",
       "6.1.1",
       "encoder periodic error (+-30 arcsec) and repeatability",
       [](LabSpec& s) {
         for (UnitSpec& u : s.units) {
           u.encoder.periodic_amplitude_rad = 0.0;
           u.encoder.noise_std_rad = 0.0;
         }
       }},
      {"frame-latch",
       "appendix C",
       "encoder read in the frame's sync interrupt, with latency and jitter",
       [](LabSpec& s) {
         for (UnitSpec& u : s.units) {
           u.encoder.frame_latch_latency_s = 0.0;
           u.encoder.frame_latch_jitter_std_s = 0.0;
         }
       }},
  };
}

}  // namespace

const std::vector<LabEffect>& LabEffects() {
  static const std::vector<LabEffect> effects = MakeEffects();
  return effects;
}

bool SwitchOffEffect(LabSpec& spec, std::string_view name) {
  bool found = false;
  for (const LabEffect& e : LabEffects()) {
    if (name != "all" && name != e.name) continue;
    e.switch_off(spec);
    found = true;
  }
  return found;
}

std::string UnknownEffectError(std::string_view name) {
  if (name == "all") return {};
  for (const LabEffect& e : LabEffects()) {
    if (name == e.name) return {};
  }
  return "unknown effect '" + std::string(name) + "': give one of " + EffectNames() + ", or all";
}

std::string EffectNames() {
  std::string names;
  for (const LabEffect& e : LabEffects()) names += (names.empty() ? "" : ", ") + e.name;
  return names;
}

}  // namespace lvt::sim
