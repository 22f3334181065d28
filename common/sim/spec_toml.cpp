#include "sim/spec_toml.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <optional>
#include <sstream>

namespace lvt::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kArcsecToRad = std::numbers::pi / (180.0 * 3600.0);

// Reads typed keys of one table, remembering the first error with the key's full path. Keys
// that are absent leave the default in place: the [sim] table is sparse by design.
class Reader {
 public:
  Reader(const toml::table* table, std::string path, std::string* error)
      : table_(table), path_(std::move(path)), error_(error) {}

  bool ok() const { return error_->empty(); }
  const toml::table* table() const { return table_; }
  const std::string& path() const { return path_; }

  void Fail(const std::string& key, const std::string& what) {
    if (error_->empty()) *error_ = Key(key) + ": " + what;
  }
  std::string Key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  void Number(const char* key, double& value, double min = -1e300, double max = 1e300) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    std::optional<double> v = node->value<double>();  // accepts integers too
    if (!v || !std::isfinite(*v)) return Fail(key, "expected a number");
    if (*v < min || *v > max) {
      std::ostringstream msg;
      msg << "must be in [" << min << ", " << max << "], got " << *v;
      return Fail(key, msg.str());
    }
    value = *v;
  }
  void Angle(const char* key, double& value_rad, double scale = kDegToRad) {
    double v = value_rad / scale;
    Number(key, v);
    value_rad = v * scale;
  }
  void Integer(const char* key, std::int64_t& value, std::int64_t min, std::int64_t max) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    std::optional<std::int64_t> v = node->value_exact<std::int64_t>();
    if (!v) return Fail(key, "expected an integer");
    if (*v < min || *v > max) {
      return Fail(key,
                  "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                      std::to_string(*v));
    }
    value = *v;
  }
  void Int(const char* key, int& value, int min, int max) {
    std::int64_t v = value;
    Integer(key, v, min, max);
    value = static_cast<int>(v);
  }
  void Unsigned(const char* key, std::uint64_t& value) {
    std::int64_t v = static_cast<std::int64_t>(value);
    Integer(key, v, 0, INT64_MAX);
    value = static_cast<std::uint64_t>(v);
  }
  void String(const char* key, std::string& value) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    std::optional<std::string> v = node->value<std::string>();
    if (!v) return Fail(key, "expected a string");
    value = *v;
  }
  // Fixed-size numeric arrays (vectors in the spec).
  template <int N>
  void Vector(const char* key, Eigen::Matrix<double, N, 1>& value, double scale = 1.0) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    const toml::array* array = node->as_array();
    if (!array || array->size() != N) {
      return Fail(key, "expected an array of " + std::to_string(N) + " numbers");
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      std::optional<double> x = (*array)[static_cast<std::size_t>(i)].value<double>();
      if (!x || !std::isfinite(*x)) {
        return Fail(key, "expected an array of " + std::to_string(N) + " numbers");
      }
      v[i] = *x * scale;
    }
    value = v;
  }
  void NumberList(const char* key, std::vector<double>& value, double scale = 1.0) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    const toml::array* array = node->as_array();
    if (!array) return Fail(key, "expected an array of numbers");
    std::vector<double> out;
    for (const toml::node& element : *array) {
      std::optional<double> x = element.value<double>();
      if (!x || !std::isfinite(*x)) return Fail(key, "expected an array of numbers");
      out.push_back(*x * scale);
    }
    value = out;
  }
  void IntegerList(const char* key, std::vector<std::int64_t>& value) {
    if (!table_) return;
    const toml::node* node = table_->get(key);
    if (!node) return;
    const toml::array* array = node->as_array();
    if (!array) return Fail(key, "expected an array of integers");
    std::vector<std::int64_t> out;
    for (const toml::node& element : *array) {
      std::optional<std::int64_t> x = element.value_exact<std::int64_t>();
      if (!x) return Fail(key, "expected an array of integers");
      out.push_back(*x);
    }
    value = out;
  }
  Reader Sub(const char* key) {
    const toml::table* sub = nullptr;
    if (table_) {
      const toml::node* node = table_->get(key);
      if (node) {
        sub = node->as_table();
        if (!sub) Fail(key, "expected a table");
      }
    }
    return Reader(sub, Key(key), error_);
  }
  const toml::array* ArrayOfTables(const char* key) {
    if (!table_) return nullptr;
    const toml::node* node = table_->get(key);
    if (!node) return nullptr;
    const toml::array* array = node->as_array();
    if (!array || !array->is_array_of_tables()) {
      Fail(key, "expected an array of tables ([[" + Key(key) + "]])");
      return nullptr;
    }
    return array;
  }
  std::string* error() { return error_; }

 private:
  const toml::table* table_;
  std::string path_;
  std::string* error_;
};

void ReadCamera(Reader r, CameraSpec& c) {
  r.Number("principal_distance_su", c.principal_distance_su, 100.0, 1e6);
  r.Vector<2>("principal_point_su", c.principal_point_su);
  r.Number("distortion_radial_su", c.distortion_radial_su, -100.0, 100.0);
  r.Number("distortion_anisotropy_su", c.distortion_anisotropy_su, -100.0, 100.0);
  r.Number("distortion_tangential_su", c.distortion_tangential_su, -100.0, 100.0);
  r.Number("distortion_ripple_su", c.distortion_ripple_su, -100.0, 100.0);
  r.Number("distortion_phase_rad", c.distortion_phase_rad);
  r.Number("intensity_bias_centre_su", c.intensity_bias_centre_su, -100.0, 100.0);
  r.Number("intensity_bias_edge_su", c.intensity_bias_edge_su, -100.0, 100.0);
  r.Number("saturation_bias_su", c.saturation_bias_su, -100.0, 100.0);
  r.Number("full_scale_range_m", c.full_scale_range_m, 0.01, 1000.0);
  r.Number("emission_exponent", c.emission_exponent, 0.0, 100.0);
  r.Number("detection_threshold", c.detection_threshold, 0.0, 15.0);
  r.Number("noise_at_full_scale_su", c.noise_at_full_scale_su, 0.0, 100.0);
  r.Number("noise_exponent", c.noise_exponent, 0.0, 10.0);
  r.Vector<2>("noise_axis_factor", c.noise_axis_factor);
  r.Number("mirror_reflectance", c.mirror_reflectance, 0.0, 1.0);
}

void ReadServo(Reader r, ServoSpec& s) {
  r.Number("inertia_kg_m2", s.inertia_kg_m2, 1e-6, 100.0);
  r.Number("max_torque_nm", s.max_torque_nm, 1e-6, 1e4);
  r.Number("max_speed_rad_s", s.max_speed_rad_s, 1e-3, 1e3);
  r.Number("velocity_gain_per_s", s.velocity_gain_per_s, 1e-3, 1e5);
  r.Number("static_friction_nm", s.static_friction_nm, 0.0, 1e3);
  r.Number("coulomb_friction_nm", s.coulomb_friction_nm, 0.0, 1e3);
}

void ReadEncoder(Reader r, EncoderSpec& e) {
  r.Angle("periodic_amplitude_arcsec", e.periodic_amplitude_rad, kArcsecToRad);
  r.Int("periodic_cycles_per_rev", e.periodic_cycles_per_rev, 0, 10000);
  r.Angle("periodic_phase_deg", e.periodic_phase_rad);
  r.Angle("noise_std_arcsec", e.noise_std_rad, kArcsecToRad);
  if (e.noise_std_rad < 0.0) r.Fail("noise_std_arcsec", "must be >= 0");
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

LabSpecResult LabSpecFromToml(const toml::table& root) {
  LabSpecResult result;
  std::string error;
  LabSpec& spec = result.spec;
  Reader top(&root, "", &error);
  Reader lab = top.Sub("lab");
  lab.String("name", spec.lab_name);

  // [[unit]]: the units the software knows about; the [sim] truth must describe each.
  struct Declared {
    int id;
    std::string camera;
    double frame_rate_hz;
    std::int64_t counts_per_rev;
  };
  std::vector<Declared> declared;
  if (const toml::array* units = top.ArrayOfTables("unit")) {
    for (std::size_t i = 0; i < units->size(); ++i) {
      Reader u((*units)[i].as_table(), "unit[" + std::to_string(i) + "]", &error);
      Declared d{0, "selspot", 200.0, 655360};
      if (!u.table()->get("id")) u.Fail("id", "missing");
      u.Int("id", d.id, 1, 1000000);
      u.String("camera", d.camera);
      u.Number("frame_rate_hz", d.frame_rate_hz, 1.0, 10000.0);
      u.Sub("mirror_drive").Integer("encoder_counts_per_rev", d.counts_per_rev, 1, INT64_MAX / 4);
      for (const Declared& other : declared) {
        if (other.id == d.id) u.Fail("id", "duplicate unit id " + std::to_string(d.id));
      }
      declared.push_back(d);
    }
  }
  if (declared.empty() && error.empty()) error = "unit: the lab declares no [[unit]]";

  if (const toml::array* bodies = top.ArrayOfTables("body")) {
    for (std::size_t i = 0; i < bodies->size(); ++i) {
      Reader b((*bodies)[i].as_table(), "body[" + std::to_string(i) + "]", &error);
      BodyMarkers body;
      b.String("name", body.name);
      std::vector<std::int64_t> ids;
      b.IntegerList("marker_ids", ids);
      for (std::int64_t id : ids) body.marker_ids.push_back(static_cast<int>(id));
      if (const toml::node* node = b.table()->get("markers_m")) {
        const toml::array* array = node->as_array();
        bool good = array != nullptr;
        if (array) {
          for (const toml::node& element : *array) {
            const toml::array* xyz = element.as_array();
            if (!xyz || xyz->size() != 3) {
              good = false;
              break;
            }
            Eigen::Vector3d p;
            for (int k = 0; k < 3; ++k) {
              std::optional<double> x = (*xyz)[static_cast<std::size_t>(k)].value<double>();
              if (!x) good = false;
              p[k] = x.value_or(0.0);
            }
            body.markers_m.push_back(p);
          }
        }
        if (!good) b.Fail("markers_m", "expected an array of [x, y, z] numbers");
      }
      if (body.markers_m.size() != body.marker_ids.size()) {
        b.Fail("markers_m", "needs one [x, y, z] per entry of marker_ids");
      }
      spec.bodies.push_back(body);
    }
  }

  Reader sim = top.Sub("sim");
  sim.Unsigned("seed", spec.seed);
  double pulse_us = spec.pulse_period_s * 1e6;
  sim.Number("pulse_period_us", pulse_us, 1.0, 10000.0);
  spec.pulse_period_s = pulse_us * 1e-6;
  double step_us = spec.physics_step_s * 1e6;
  sim.Number("physics_step_us", step_us, 1.0, 10000.0);
  spec.physics_step_s = step_us * 1e-6;

  CameraSpec camera_defaults;
  ReadCamera(sim.Sub("camera"), camera_defaults);
  ServoSpec servo_defaults;
  ReadServo(sim.Sub("servo"), servo_defaults);
  EncoderSpec encoder_defaults;
  ReadEncoder(sim.Sub("encoder"), encoder_defaults);

  std::vector<bool> described(declared.size(), false);
  if (const toml::array* units = sim.ArrayOfTables("unit")) {
    for (std::size_t i = 0; i < units->size(); ++i) {
      Reader u((*units)[i].as_table(), "sim.unit[" + std::to_string(i) + "]", &error);
      UnitSpec unit;
      unit.camera_model = camera_defaults;
      unit.servo = servo_defaults;
      unit.encoder = encoder_defaults;
      if (!u.table()->get("id")) u.Fail("id", "missing");
      u.Int("id", unit.id, 1, 1000000);
      std::size_t match = declared.size();
      for (std::size_t k = 0; k < declared.size(); ++k) {
        if (declared[k].id == unit.id) match = k;
      }
      if (match == declared.size()) {
        u.Fail("id", "no [[unit]] with id " + std::to_string(unit.id));
        continue;
      }
      described[match] = true;
      unit.camera = declared[match].camera;
      unit.frame_rate_hz = declared[match].frame_rate_hz;
      unit.encoder.counts_per_rev = declared[match].counts_per_rev;
      u.Vector<3>("camera_centre_m", unit.camera_centre_m);
      u.Angle("look_azimuth_deg", unit.look_azimuth_rad);
      u.Vector<3>("camera_misalignment_deg", unit.camera_misalignment_rad, kDegToRad);
      u.Number("mirror_height_m", unit.mirror_height_m, 0.01, 1.0);
      u.Vector<2>("axis_offset_m", unit.axis_offset_m);
      u.Vector<2>("axis_tilt_deg", unit.axis_tilt_rad, kDegToRad);
      u.Angle("gamma_deg", unit.gamma_rad);
      if (std::abs(unit.gamma_rad - std::numbers::pi / 4) > 10.0 * kDegToRad) {
        u.Fail("gamma_deg", "must be within 10 deg of 45");
      }
      u.Number("mirror_offset_m", unit.mirror_offset_m, -0.05, 0.05);
      u.Number("mirror_radius_m", unit.mirror_radius_m, 0.01, 1.0);
      u.Angle("initial_angle_deg", unit.servo.initial_angle_rad);
      ReadCamera(u.Sub("camera"), unit.camera_model);
      ReadServo(u.Sub("servo"), unit.servo);
      ReadEncoder(u.Sub("encoder"), unit.encoder);
      spec.units.push_back(unit);
    }
  }
  for (std::size_t k = 0; k < declared.size() && error.empty(); ++k) {
    if (!described[k]) {
      error = "sim.unit: no [[sim.unit]] describes unit " + std::to_string(declared[k].id);
    }
  }

  Reader floor = sim.Sub("floor");
  floor.Number("height_amplitude_m", spec.floor.height_amplitude_m, 0.0, 0.1);
  floor.Number("height_wavelength_m", spec.floor.height_wavelength_m, 0.1, 100.0);
  floor.Number("reflectance", spec.floor.reflectance, 0.0, 1.0);
  floor.Vector<2>("min_m", spec.floor.min_m);
  floor.Vector<2>("max_m", spec.floor.max_m);

  for (const char* kind : {"reflector", "baffle"}) {
    const toml::array* panels = sim.ArrayOfTables(kind);
    if (!panels) continue;
    for (std::size_t i = 0; i < panels->size(); ++i) {
      Reader r((*panels)[i].as_table(),
               std::string("sim.") + kind + "[" + std::to_string(i) + "]",
               &error);
      ReflectorSpec panel;
      panel.name = kind;
      r.String("name", panel.name);
      r.Vector<3>("centre_m", panel.centre_m);
      r.Vector<3>("normal", panel.normal);
      r.Vector<3>("up", panel.up);
      r.Number("half_width_m", panel.half_width_m, 0.0, 100.0);
      r.Number("half_height_m", panel.half_height_m, 0.0, 100.0);
      r.Number("reflectance", panel.reflectance, 0.0, 1.0);
      if (panel.normal.norm() < 1e-9) r.Fail("normal", "must not be zero");
      if (panel.normal.cross(panel.up).norm() < 1e-9) {
        r.Fail("up", "must not be parallel to normal");
      }
      (std::string(kind) == "reflector" ? spec.reflectors : spec.baffles).push_back(panel);
    }
  }

  Reader structure = sim.Sub("structure");
  structure.String("as_built", spec.structure.as_built);
  if (spec.structure.as_built != "table-4.2" && spec.structure.as_built != "nominal" &&
      spec.structure.as_built != "random") {
    structure.Fail("as_built", "must be \"table-4.2\", \"nominal\" or \"random\"");
  }
  structure.Number("random_error_std_m", spec.structure.random_error_std_m, 0.0, 0.1);
  structure.Number("led_standoff_m", spec.structure.led_standoff_m, 0.0, 0.05);
  structure.Number("post_top_height_m", spec.structure.post_top_height_m, 0.2, 3.0);
  structure.Angle("level_error_deg", spec.structure.level_error_rad);
  structure.Integer("table_steps_per_rev", spec.structure.table_steps_per_rev, 1, 1 << 30);
  structure.Number("led_power", spec.structure.led_power, 0.0, 1000.0);

  Reader plotter = sim.Sub("plotter");
  plotter.NumberList("distances_m", spec.plotter.distances_m);
  for (double d : spec.plotter.distances_m) {
    if (d < 0.3 || d > 20.0) plotter.Fail("distances_m", "each distance must be in [0.3, 20] m");
  }
  plotter.Int("grid_nodes", spec.plotter.grid_nodes, 2, 1000);
  plotter.Number("coverage", spec.plotter.coverage, 0.05, 1.0);
  plotter.Number("led_level", spec.plotter.led_level, 0.0, 1000.0);
  plotter.Angle("misalignment_deg", spec.plotter.misalignment_rad);
  plotter.Vector<2>("centre_offset_m", spec.plotter.centre_offset_m);
  plotter.Number("position_error_std_m", spec.plotter.position_error_std_m, 0.0, 0.01);

  Reader calibration = sim.Sub("calibration");
  calibration.Int("frames_per_observation", spec.calibration.frames_per_observation, 1, 100000);
  calibration.IntegerList("table_steps", spec.calibration.table_steps);
  if (const toml::node* node =
          calibration.table() ? calibration.table()->get("floor_covered") : nullptr) {
    if (!node->is_boolean()) {
      calibration.Fail("floor_covered", "expected true or false");
    } else {
      spec.calibration.floor_covered = node->value_or(true);
    }
  }
  calibration.NumberList("mirror_offsets_deg", spec.calibration.mirror_offsets_rad, kDegToRad);
  calibration.Number("distance_std_m", spec.calibration.distance_std_m, 0.0, 0.01);
  if (const toml::node* node =
          calibration.table() ? calibration.table()->get("measured_distances") : nullptr) {
    const toml::array* pairs = node->as_array();
    std::vector<std::pair<int, int>> out;
    bool good = pairs != nullptr;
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
      spec.calibration.measured_distances = out;
    } else {
      calibration.Fail("measured_distances",
                       "expected an array of [a, b] pairs of different structure markers 1..16");
    }
  }
  if (const toml::array* placements = calibration.ArrayOfTables("placement")) {
    for (std::size_t i = 0; i < placements->size(); ++i) {
      Reader p((*placements)[i].as_table(),
               "sim.calibration.placement[" + std::to_string(i) + "]",
               &error);
      PlacementSpec placement;
      p.Vector<2>("position_m", placement.position_m);
      p.Angle("yaw_deg", placement.yaw_rad);
      spec.calibration.placements.push_back(placement);
    }
  }

  Reader subject = sim.Sub("subject");
  subject.String("scenario", spec.subject.scenario);
  static const char* kScenarios[] = {
      "walker", "runner", "sprinter", "blind-walk", "static-structure", "none"};
  bool known = false;
  for (const char* name : kScenarios) known = known || spec.subject.scenario == name;
  if (!known) {
    subject.Fail("scenario",
                 "must be one of walker, runner, sprinter, blind-walk, static-structure, none");
  }
  subject.Number("speed_m_s", spec.subject.speed_m_s, 0.0, 20.0);
  subject.Vector<2>("start_m", spec.subject.start_m);
  subject.Angle("heading_deg", spec.subject.heading_rad);
  subject.Number("path_length_m", spec.subject.path_length_m, 0.0, 1000.0);
  subject.Vector<2>("area_min_m", spec.subject.area_min_m);
  subject.Vector<2>("area_max_m", spec.subject.area_max_m);
  subject.Number("static_dwell_s", spec.subject.static_dwell_s, 0.01, 3600.0);
  spec.static_positions_m =
      DefaultStaticPositions(spec.subject.area_min_m, spec.subject.area_max_m);

  result.ok = error.empty();
  result.error = error;
  return result;
}

LabSpecResult LabSpecFromTomlText(std::string_view text, std::string_view source_name) {
  try {
    const toml::table root = toml::parse(text, source_name);
    return LabSpecFromToml(root);
  } catch (const toml::parse_error& e) {
    LabSpecResult result;
    std::ostringstream msg;
    msg << source_name << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
        << e.description();
    result.error = msg.str();
    return result;
  }
}

}  // namespace lvt::sim
