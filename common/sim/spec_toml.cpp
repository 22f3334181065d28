#include "sim/spec_toml.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "config/toml_access.h"
#include "config/toml_reader.h"

namespace lvt::sim {
namespace {

using config::Range;
using config::TableReader;

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kArcsecToRad = std::numbers::pi / (180.0 * 3600.0);
// Lengths in the lab: a hall of tens of metres (the walkway is 7.3 m, 6.2.2).
constexpr double kLabExtentM = 1000.0;

// An angle written in degrees (or arcsec with `scale`), within +-`max_written` of it.
void Angle(TableReader& r,
           const char* key,
           double& value_rad,
           double max_written,
           double scale = kDegToRad) {
  double written = value_rad / scale;
  if (r.Number(key, written, Range::Closed(-max_written, max_written))) value_rad = written * scale;
}

void ReadCamera(TableReader r, CameraSpec& c) {
  r.Number("principal_distance_su", c.principal_distance_su, Range::Closed(100.0, 1e6));
  r.Vector2("principal_point_su", c.principal_point_su, Range::Closed(0.0, 4095.0));
  r.Number("distortion_radial_su", c.distortion_radial_su, Range::Closed(-100.0, 100.0));
  r.Number("distortion_anisotropy_su", c.distortion_anisotropy_su, Range::Closed(-100.0, 100.0));
  r.Number("distortion_tangential_su", c.distortion_tangential_su, Range::Closed(-100.0, 100.0));
  r.Number("distortion_ripple_su", c.distortion_ripple_su, Range::Closed(-100.0, 100.0));
  r.Number("distortion_phase_rad", c.distortion_phase_rad, Range::Closed(-100.0, 100.0));
  // k = 1 would make the radial term vanish at infinity; a real lens' distortion changes by
  // tens of percent at most between near and far (Brown 1971).
  r.Number("radial_range_coefficient", c.radial_range_coefficient, Range::Closed(-1.0, 1.0));
  r.Number("radial_reference_range_m", c.radial_reference_range_m, Range::Closed(0.1, kLabExtentM));
  // The thesis' residual is ~1 SU; 20 SU would be a broken detector.
  r.Number("nonlinearity_rms_su", c.nonlinearity_rms_su, Range::Closed(0.0, 20.0));
  // From a few SU (the spot size) to the whole detector.
  if (r.Vector2("nonlinearity_wavelength_su",
                c.nonlinearity_wavelength_su,
                Range::Closed(10.0, 4096.0)) &&
      c.nonlinearity_wavelength_su.x() > c.nonlinearity_wavelength_su.y()) {
    r.Error("nonlinearity_wavelength_su", "expected [shortest, longest] with shortest <= longest");
  }
  r.Int("nonlinearity_seed", c.nonlinearity_seed, 0, INT64_MAX);
  r.Number("nonlinearity_border_su", c.nonlinearity_border_su, Range::Closed(0.0, 2048.0));
  r.Number("nonlinearity_border_gain", c.nonlinearity_border_gain, Range::Closed(0.0, 100.0));
  r.Number("intensity_bias_centre_su", c.intensity_bias_centre_su, Range::Closed(-100.0, 100.0));
  r.Number("intensity_bias_edge_su", c.intensity_bias_edge_su, Range::Closed(-100.0, 100.0));
  r.Number("saturation_bias_su", c.saturation_bias_su, Range::Closed(-100.0, 100.0));
  r.Number("full_scale_range_m", c.full_scale_range_m, Range::Closed(0.01, 1000.0));
  r.Number("emission_exponent", c.emission_exponent, Range::Closed(0.0, 100.0));
  r.Number("detection_threshold", c.detection_threshold, Range::Closed(0.0, 15.0));
  r.Number("noise_at_full_scale_su", c.noise_at_full_scale_su, Range::Closed(0.0, 100.0));
  r.Number("noise_exponent", c.noise_exponent, Range::Closed(0.0, 10.0));
  r.Vector2("noise_axis_factor", c.noise_axis_factor, Range::Closed(0.0, 100.0));
  r.Number("mirror_reflectance", c.mirror_reflectance, Range::Closed(0.0, 1.0));
  r.RejectUnknownKeys();
}

void ReadServo(TableReader r, ServoSpec& s) {
  r.Number("inertia_kg_m2", s.inertia_kg_m2, Range::Closed(1e-6, 100.0));
  r.Number("max_torque_nm", s.max_torque_nm, Range::Closed(1e-6, 1e4));
  r.Number("max_speed_rad_s", s.max_speed_rad_s, Range::Closed(1e-3, 1e3));
  r.Number("velocity_gain_per_s", s.velocity_gain_per_s, Range::Closed(1e-3, 1e5));
  r.Number("static_friction_nm", s.static_friction_nm, Range::Closed(0.0, 1e3));
  r.Number("coulomb_friction_nm", s.coulomb_friction_nm, Range::Closed(0.0, 1e3));
  r.RejectUnknownKeys();
}

void ReadEncoder(TableReader r, EncoderSpec& e) {
  // An encoder error of a degree is no encoder; 3600 arcsec bounds every real one.
  Angle(r, "periodic_amplitude_arcsec", e.periodic_amplitude_rad, 3600.0, kArcsecToRad);
  r.Int("periodic_cycles_per_rev", e.periodic_cycles_per_rev, 0, 10000);
  Angle(r, "periodic_phase_deg", e.periodic_phase_rad, 360.0);
  double noise_arcsec = e.noise_std_rad / kArcsecToRad;
  if (r.Number("noise_std_arcsec", noise_arcsec, Range::Closed(0.0, 3600.0))) {
    e.noise_std_rad = noise_arcsec * kArcsecToRad;
  }
  // Frame-sync latch (appendix C): an interrupt and a VMEbus command take microseconds to a
  // fraction of a millisecond; 10 ms would be two frames late.
  double latency_us = e.frame_latch_latency_s * 1e6;
  if (r.Number("frame_latch_latency_us", latency_us, Range::Closed(0.0, 10000.0))) {
    e.frame_latch_latency_s = latency_us * 1e-6;
  }
  double jitter_us = e.frame_latch_jitter_std_s * 1e6;
  if (r.Number("frame_latch_jitter_us", jitter_us, Range::Closed(0.0, 1000.0))) {
    e.frame_latch_jitter_std_s = jitter_us * 1e-6;
  }
  r.RejectUnknownKeys();
}

// [[sim.unit]]: the as-built truth of each [[unit]] the lab config declares.
void ReadUnits(TableReader& sim,
               const config::LabConfig& lab,
               const CameraSpec& camera_defaults,
               const ServoSpec& servo_defaults,
               const EncoderSpec& encoder_defaults,
               LabSpec& spec) {
  std::vector<bool> described(lab.units.size(), false);
  for (TableReader& u : sim.TableArray("unit", 64)) {
    UnitSpec unit;
    unit.camera_model = camera_defaults;
    unit.servo = servo_defaults;
    unit.encoder = encoder_defaults;
    if (!u.Int("id", unit.id, 1, 65535, true)) continue;
    std::size_t match = lab.units.size();
    for (std::size_t k = 0; k < lab.units.size(); ++k) {
      if (lab.units[k].id == unit.id) match = k;
    }
    if (match == lab.units.size()) {
      u.Error("id", "no [[unit]] with id " + std::to_string(unit.id));
      continue;
    }
    if (described[match]) {
      u.Error("id", "unit " + std::to_string(unit.id) + " is described twice");
      continue;
    }
    described[match] = true;
    const config::UnitConfig& declared = lab.units[match];
    unit.camera = declared.camera;
    unit.frame_rate_hz = declared.frame_rate_hz;
    unit.encoder.counts_per_rev = declared.mirror_drive.encoder_counts_per_rev;
    u.Vector3("camera_centre_m", unit.camera_centre_m, Range::Closed(-kLabExtentM, kLabExtentM));
    Angle(u, "look_azimuth_deg", unit.look_azimuth_rad, 720.0);
    u.Vector3("camera_misalignment_deg",
              unit.camera_misalignment_rad,
              Range::Closed(-10.0 * kDegToRad, 10.0 * kDegToRad),
              kDegToRad);
    u.Number("mirror_height_m", unit.mirror_height_m, Range::Closed(0.01, 1.0));
    u.Vector2("axis_offset_m", unit.axis_offset_m, Range::Closed(-0.1, 0.1));
    u.Vector2("axis_tilt_deg",
              unit.axis_tilt_rad,
              Range::Closed(-10.0 * kDegToRad, 10.0 * kDegToRad),
              kDegToRad);
    // gamma within 10 deg of the 45 deg design (5.2.3): the mirror model's nominal M_cm.
    Angle(u, "gamma_deg", unit.gamma_rad, 90.0);
    if (std::abs(unit.gamma_rad - std::numbers::pi / 4) > 10.0 * kDegToRad) {
      u.Error("gamma_deg", "must be within 10 deg of 45");
    }
    u.Number("mirror_offset_m", unit.mirror_offset_m, Range::Closed(-0.05, 0.05));
    u.Number("mirror_radius_m", unit.mirror_radius_m, Range::Closed(0.01, 1.0));
    Angle(u, "initial_angle_deg", unit.servo.initial_angle_rad, 720.0);
    ReadCamera(u.Table("camera"), unit.camera_model);
    ReadServo(u.Table("servo"), unit.servo);
    ReadEncoder(u.Table("encoder"), unit.encoder);
    u.RejectUnknownKeys();
    spec.units.push_back(unit);
  }
  for (std::size_t k = 0; k < lab.units.size(); ++k) {
    if (!described[k]) {
      sim.Error("unit", "no [[sim.unit]] describes unit " + std::to_string(lab.units[k].id));
    }
  }
}

void ReadPanels(TableReader& sim, LabSpec& spec) {
  for (const char* kind : {"reflector", "baffle"}) {
    for (TableReader& r : sim.TableArray(kind, 256)) {
      ReflectorSpec panel;
      panel.name = kind;
      r.String("name", panel.name);
      const Range extent = Range::Closed(-kLabExtentM, kLabExtentM);
      // A panel has no default place: an element without one (a [[sim.reflector]] header
      // written twice) is refused rather than put at the origin.
      r.Vector3("centre_m", panel.centre_m, extent, 1.0, true);
      r.Vector3("normal", panel.normal, extent, 1.0, true);
      r.Vector3("up", panel.up, extent);
      r.Number("half_width_m", panel.half_width_m, Range::Closed(0.0, 100.0));
      r.Number("half_height_m", panel.half_height_m, Range::Closed(0.0, 100.0));
      r.Number("reflectance", panel.reflectance, Range::Closed(0.0, 1.0));
      if (panel.normal.norm() < 1e-9) r.Error("normal", "must not be zero");
      if (panel.normal.cross(panel.up).norm() < 1e-9) {
        r.Error("up", "must not be parallel to normal");
      }
      r.RejectUnknownKeys();
      (std::string(kind) == "reflector" ? spec.reflectors : spec.baffles).push_back(panel);
    }
  }
}

void ReadFloorAndStructure(TableReader& sim, LabSpec& spec) {
  TableReader floor = sim.Table("floor");
  floor.Number("height_amplitude_m", spec.floor.height_amplitude_m, Range::Closed(0.0, 0.1));
  floor.Number("height_wavelength_m", spec.floor.height_wavelength_m, Range::Closed(0.1, 100.0));
  // Real floor finishes (waxes, vinyls, varnish, stone) have n of 1.3-2.0; 3 covers any
  // dielectric a lab would lay.
  floor.Number("refractive_index", spec.floor.refractive_index, Range::Closed(1.0, 3.0));
  floor.Number("gloss", spec.floor.gloss, Range::Closed(0.0, 1.0));
  floor.Vector2("min_m", spec.floor.min_m, Range::Closed(-kLabExtentM, kLabExtentM));
  floor.Vector2("max_m", spec.floor.max_m, Range::Closed(-kLabExtentM, kLabExtentM));
  floor.RejectUnknownKeys();

  TableReader structure = sim.Table("structure");
  structure.OneOf("as_built", spec.structure.as_built, {"table-4.2", "nominal", "random"});
  structure.Number(
      "random_error_std_m", spec.structure.random_error_std_m, Range::Closed(0.0, 0.1));
  structure.Number("led_standoff_m", spec.structure.led_standoff_m, Range::Closed(0.0, 0.05));
  structure.Number("post_top_height_m", spec.structure.post_top_height_m, Range::Closed(0.2, 3.0));
  Angle(structure, "level_error_deg", spec.structure.level_error_rad, 10.0);
  structure.Int("table_steps_per_rev", spec.structure.table_steps_per_rev, 1, 1 << 30);
  structure.Number("led_power", spec.structure.led_power, Range::Closed(0.0, 1000.0));
  // Rotary table error terms: 0 switches each off; a degree would be no positioning table.
  for (auto [key, value] :
       {std::pair{"table_error_once_arcsec", &spec.structure.table_error_once_rad},
        std::pair{"table_error_twice_arcsec", &spec.structure.table_error_twice_rad},
        std::pair{"table_error_step_std_arcsec", &spec.structure.table_error_step_std_rad}}) {
    double arcsec = *value / kArcsecToRad;
    if (structure.Number(key, arcsec, Range::Closed(0.0, 3600.0))) *value = arcsec * kArcsecToRad;
  }
  structure.RejectUnknownKeys();
}

void ReadLeds(TableReader& sim, LabSpec& spec) {
  TableReader led = sim.Table("led");
  // 3.3.2 bounds the shift by 0.25 mm; 5 mm is the size of the LED package itself.
  led.Number("emission_shift_max_m", spec.led.emission_shift_max_m, Range::Closed(0.0, 0.005));
  led.RejectUnknownKeys();
}

void ReadBackground(TableReader& sim, LabSpec& spec) {
  TableReader background = sim.Table("background");
  BackgroundSpec& b = spec.background;
  // 15 is full scale: a residual as bright as a marker would be no subtraction at all.
  background.Number("intensity", b.intensity, Range::Closed(0.0, 15.0));
  Angle(background, "azimuth_deg", b.azimuth_rad, 360.0);
  Angle(background, "elevation_deg", b.elevation_rad, 90.0);
  double width_deg = b.width_rad / kDegToRad;
  if (background.Number("width_deg", width_deg, Range::Closed(0.1, 180.0))) {
    b.width_rad = width_deg * kDegToRad;
  }
  background.RejectUnknownKeys();
}

void ReadPlotter(TableReader& sim, LabSpec& spec) {
  TableReader plotter = sim.Table("plotter");
  plotter.NumberList("distances_m", spec.plotter.distances_m, Range::Closed(0.3, 20.0), 16);
  plotter.Int("grid_nodes", spec.plotter.grid_nodes, 2, 1000);
  plotter.Number("coverage", spec.plotter.coverage, Range::Closed(0.05, 1.0));
  plotter.Number("led_level", spec.plotter.led_level, Range::Closed(0.0, 1000.0));
  Angle(plotter, "misalignment_deg", spec.plotter.misalignment_rad, 10.0);
  plotter.Vector2("centre_offset_m", spec.plotter.centre_offset_m, Range::Closed(-1.0, 1.0));
  plotter.Number(
      "position_error_std_m", spec.plotter.position_error_std_m, Range::Closed(0.0, 0.01));
  plotter.NumberList(
      "filter_transmissions", spec.plotter.filter_transmissions, Range::Closed(0.001, 1.0), 64);
  // At most the plotter's own 51 x 51 grid: the calibration-data format's node range.
  plotter.Int("filter_grid_nodes", spec.plotter.filter_grid_nodes, 2, 51);
  plotter.RejectUnknownKeys();
}

void ReadCalibrationRun(TableReader& sim, LabSpec& spec) {
  TableReader calibration = sim.Table("calibration");
  CalibrationRunSpec& c = spec.calibration;
  calibration.Int("frames_per_observation", c.frames_per_observation, 1, 100000);
  calibration.IntList("table_steps", c.table_steps, -(1 << 30), 1 << 30, 1000);
  calibration.Bool("floor_covered", c.floor_covered);
  calibration.NumberList("mirror_offsets_deg",
                         c.mirror_offsets_rad,
                         Range::Closed(-kDegToRad * 180, kDegToRad * 180),
                         100,
                         kDegToRad);
  calibration.Number("distance_std_m", c.distance_std_m, Range::Closed(0.0, 0.01));
  if (const toml::node* node = calibration.Raw("measured_distances")) {
    // Pairs of the structure's 16 markers (table 4.2), each pair of two different ones.
    const toml::array* pairs = node->as_array();
    std::vector<std::pair<int, int>> out;
    bool good = pairs != nullptr && pairs->size() <= 120;
    for (std::size_t i = 0; good && i < pairs->size(); ++i) {
      const toml::array* pair = (*pairs)[i].as_array();
      std::optional<std::int64_t> a, b;
      if (pair && pair->size() == 2) {
        a = (*pair)[0].value_exact<std::int64_t>();
        b = (*pair)[1].value_exact<std::int64_t>();
      }
      good = a && b && *a >= 1 && *a <= 16 && *b >= 1 && *b <= 16 && *a != *b;
      if (good) out.emplace_back(static_cast<int>(*a), static_cast<int>(*b));
    }
    if (good) {
      c.measured_distances = out;
    } else {
      calibration.Error("measured_distances",
                        "expected at most 120 [a, b] pairs of different structure markers 1..16");
    }
  }
  for (TableReader& p : calibration.TableArray("placement", 1000)) {
    PlacementSpec placement;
    // No default place (as for a panel): a [[sim.calibration.placement]] header written twice
    // is refused rather than put at the origin.
    p.Vector2(
        "position_m", placement.position_m, Range::Closed(-kLabExtentM, kLabExtentM), 1.0, true);
    Angle(p, "yaw_deg", placement.yaw_rad, 720.0);
    p.RejectUnknownKeys();
    c.placements.push_back(placement);
  }
  calibration.RejectUnknownKeys();
}

void ReadSubject(TableReader& sim, const SpecOverrides& overrides, LabSpec& spec) {
  TableReader subject = sim.Table("subject");
  SubjectSpec& s = spec.subject;
  subject.OneOf("scenario",
                s.scenario,
                {"walker", "runner", "sprinter", "blind-walk", "static-structure", "none"});
  if (!overrides.scenario.empty()) s.scenario = overrides.scenario;
  subject.Number("speed_m_s", s.speed_m_s, Range::Closed(0.0, 20.0));
  subject.Vector2("start_m", s.start_m, Range::Closed(-kLabExtentM, kLabExtentM));
  Angle(subject, "heading_deg", s.heading_rad, 720.0);
  subject.Number("path_length_m", s.path_length_m, Range::Closed(0.0, 1000.0));
  subject.Vector2("area_min_m", s.area_min_m, Range::Closed(-kLabExtentM, kLabExtentM));
  subject.Vector2("area_max_m", s.area_max_m, Range::Closed(-kLabExtentM, kLabExtentM));
  subject.Number("static_dwell_s", s.static_dwell_s, Range::Closed(0.01, 3600.0));
  subject.RejectUnknownKeys();
}

}  // namespace

std::vector<Eigen::Vector2d> DefaultStaticPositions(const Eigen::Vector2d& area_min_m,
                                                    const Eigen::Vector2d& area_max_m) {
  // Figure 6.4 spans the 7.3 m x 3 m area with 42 positions; a 7 x 6 grid does the same.
  std::vector<Eigen::Vector2d> positions;
  for (int j = 0; j < 6; ++j) {
    for (int i = 0; i < 7; ++i) {
      positions.emplace_back(area_min_m.x() + (area_max_m.x() - area_min_m.x()) * i / 6.0,
                             area_min_m.y() + (area_max_m.y() - area_min_m.y()) * j / 5.0);
    }
  }
  return positions;
}

LabSpecResult LabSpecFromConfig(const config::LabConfig& lab, const SpecOverrides& overrides) {
  LabSpecResult result;
  LabSpec& spec = result.spec;
  const config::ErrorSink sink{lab.path.string(), &result.errors};
  spec.lab_name = lab.name;
  for (const config::BodyConfig& b : lab.bodies) {
    spec.bodies.push_back({b.name, b.marker_ids, b.markers_m});
  }
  if (lab.units.empty()) sink.Add("unit", "the lab declares no [[unit]]", 0);

  TableReader sim(&config::SimTable(lab), "sim", sink, 0);
  std::int64_t seed = static_cast<std::int64_t>(spec.seed);
  if (sim.Int("seed", seed, 0, INT64_MAX)) spec.seed = static_cast<std::uint64_t>(seed);
  if (overrides.seed) spec.seed = *overrides.seed;
  double pulse_us = spec.pulse_period_s * 1e6;
  if (sim.Number("pulse_period_us", pulse_us, Range::Closed(1.0, 10000.0)))
    spec.pulse_period_s = pulse_us * 1e-6;
  double step_us = spec.physics_step_s * 1e6;
  if (sim.Number("physics_step_us", step_us, Range::Closed(1.0, 10000.0)))
    spec.physics_step_s = step_us * 1e-6;

  CameraSpec camera_defaults;
  ReadCamera(sim.Table("camera"), camera_defaults);
  ServoSpec servo_defaults;
  ReadServo(sim.Table("servo"), servo_defaults);
  EncoderSpec encoder_defaults;
  ReadEncoder(sim.Table("encoder"), encoder_defaults);
  ReadUnits(sim, lab, camera_defaults, servo_defaults, encoder_defaults, spec);
  ReadFloorAndStructure(sim, spec);
  ReadPanels(sim, spec);
  ReadBackground(sim, spec);
  ReadPlotter(sim, spec);
  ReadCalibrationRun(sim, spec);
  ReadSubject(sim, overrides, spec);
  ReadLeds(sim, spec);
  sim.RejectUnknownKeys();
  spec.static_positions_m =
      DefaultStaticPositions(spec.subject.area_min_m, spec.subject.area_max_m);
  return result;
}

LabSpecResult LabSpecFromTomlText(std::string_view text,
                                  std::string_view source_name,
                                  const std::filesystem::path& folder,
                                  const SpecOverrides& overrides) {
  const config::ConfigResult lab = config::ParseLabConfig(text, source_name, folder);
  if (!lab.usable()) {
    LabSpecResult result;
    result.errors = lab.errors;
    return result;
  }
  return LabSpecFromConfig(*lab.config, overrides);
}

std::string LabSpecResult::ErrorText() const {
  std::string text;
  for (const config::ConfigError& e : errors) {
    if (!text.empty()) text += "\n";
    text += e.ToString();
  }
  return text;
}

}  // namespace lvt::sim
