// Lab config parsing and validation with the one TOML reader (config/toml_reader.h). toml++
// stays in this translation unit and in users of toml_access.h, because its headers are
// heavy to compile.
#include "config/lab_config.h"

#include <arpa/inet.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "config/toml_access.h"
#include "config/toml_reader.h"
#include "photogrammetry/rigid_body.h"

namespace lvt::config {

std::string ConfigResult::ErrorText() const {
  std::string text;
  for (const ConfigError& error : errors) {
    if (!text.empty()) text += "\n";
    text += error.ToString();
  }
  return text;
}

std::string ConfigHash(std::string_view bytes) {
  // FNV-1a, 64-bit offset basis and prime (Fowler/Noll/Vo).
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (const char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001b3ULL;
  }
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

const UnitConfig* LabConfig::FindUnit(int id) const {
  for (const UnitConfig& unit : units) {
    if (unit.id == id) return &unit;
  }
  return nullptr;
}

const ServiceSection* LabConfig::FindService(std::string_view service) const {
  const auto it = services.find(std::string(service));
  return it == services.end() ? nullptr : &it->second;
}

std::filesystem::path LabConfig::Resolve(const std::filesystem::path& relative_or_absolute) const {
  if (relative_or_absolute.empty() || relative_or_absolute.is_absolute()) {
    return relative_or_absolute;
  }
  return (folder / relative_or_absolute).lexically_normal();
}

const toml::table& SimTable(const LabConfig& lab) {
  static const toml::table kEmpty;
  return lab.sim && lab.sim->table ? *lab.sim->table : kEmpty;
}

const toml::table& ServiceTable(const LabConfig& lab, std::string_view service) {
  static const toml::table kEmpty;
  const ServiceSection* section = lab.FindService(service);
  return section && section->table && section->table->table ? *section->table->table : kEmpty;
}

const std::vector<std::string>& RuntimeServiceKeys() {
  static const std::vector<std::string> kKeys = {"log_level",
                                                 "metrics_address",
                                                 "metrics_port",
                                                 "enabled",
                                                 "per_unit",
                                                 "instances",
                                                 "command",
                                                 "args",
                                                 "restart"};
  return kKeys;
}

namespace {

// SELSPOT II LED channels (idl/lvt/types.idl MAX_MARKERS): no lab has more markers.
constexpr std::size_t kMaxMarkersPerLab = 128;
// idl/lvt/types.idl MAX_UNITS and MAX_BODIES: what the topics can carry.
constexpr std::size_t kMaxUnits = 16;
constexpr std::size_t kMaxBodies = 32;
// A room's floor, walls, panels and baffles; more is a mistake, and each costs every ray.
constexpr std::size_t kMaxSurfaces = 64;

void ParseLab(TableReader& root, LabConfig& lab) {
  TableReader table = root.Table("lab", true);
  table.String("name", lab.name, true);
  table.Int("dds_domain", lab.dds_domain, 0, kMaxDomainId);
  std::string profile;
  if (table.String("cyclonedds_profile", profile)) {
    lab.cyclonedds_profile = lab.Resolve(profile);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(lab.cyclonedds_profile, ec)) {
      table.Error("cyclonedds_profile", "file not found: " + lab.cyclonedds_profile.string());
    }
  }
  TableReader security = table.Table("security");
  if (security.present()) {
    std::string mode = "plain";
    security.String("mode", mode);
    std::string pki_dir = "pki";
    security.String("pki_dir", pki_dir);
    lab.security.pki_dir = lab.Resolve(pki_dir);
    if (mode == "secure") {
      lab.security.secure = true;
    } else if (mode != "plain") {
      security.Error("mode", "must be \"plain\" or \"secure\", got \"" + mode + "\"");
    }
    security.RejectUnknownKeys();
  }
  TableReader floor = table.Table("floor_frame");
  if (floor.present()) {
    FloorFrameConfig frame;
    floor.Vector2("reference_position_m",
                  frame.reference_position_m,
                  Range::Closed(-1000.0, 1000.0),
                  1.0,
                  true);
    floor.Number(
        "reference_height_m", frame.reference_height_m, Range::Closed(-100.0, 100.0), true);
    double facing_deg = 0.0;
    floor.Number("reference_facing_deg", facing_deg, Range::Closed(-360.0, 360.0), true);
    frame.reference_facing_rad = facing_deg * 3.14159265358979323846 / 180.0;
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    if (floor.Vector3("up_in_global", up, Range::Closed(-1.0, 1.0))) {
      if (!(up.norm() > 0.5) || !(up.normalized().y() > 0.9)) {
        floor.Error("up_in_global",
                    "must be a unit vector within 25 degrees of the global y axis (the "
                    "structure's table axis at its first placement)");
      } else {
        frame.up_in_global = up.normalized();
      }
    }
    floor.RejectUnknownKeys();
    lab.floor_frame = frame;
  }
  table.RejectUnknownKeys();
}

void ParseMirrorDrive(TableReader& unit, MirrorDriveConfig& drive) {
  TableReader table = unit.Table("mirror_drive", true);
  // Ranges: a direct-drive mirror servo (thesis 6.1.1: Dynaserv DM1015B, ~4.5 rad/s peak in
  // the sprint) is far inside them; a value outside is a typo or a unit mistake.
  table.Number("max_speed_rad_s", drive.max_speed_rad_s, Range::AboveZero(1000.0), true);
  table.Number("max_accel_rad_s2", drive.max_accel_rad_s2, Range::AboveZero(1e5), true);
  const bool have_min = table.Number(
      "soft_limit_min_rad", drive.soft_limit_min_rad, Range::Closed(-100.0, 100.0), true);
  const bool have_max = table.Number(
      "soft_limit_max_rad", drive.soft_limit_max_rad, Range::Closed(-100.0, 100.0), true);
  if (have_min && have_max && !(drive.soft_limit_min_rad < drive.soft_limit_max_rad)) {
    table.Error("soft_limit_max_rad",
                "must be greater than soft_limit_min_rad (" +
                    std::to_string(drive.soft_limit_min_rad) + "), got " +
                    std::to_string(drive.soft_limit_max_rad));
  }
  table.Int("encoder_counts_per_rev", drive.encoder_counts_per_rev, 1, std::int64_t{1} << 40, true);
  table.RejectUnknownKeys();
}

void ParseUnits(TableReader& root, LabConfig& lab) {
  std::set<int> seen_ids;
  for (TableReader& table : root.TableArray("unit", kMaxUnits)) {
    UnitConfig unit;
    if (table.Int("id", unit.id, 1, 65535, true) && !seen_ids.insert(unit.id).second) {
      table.Error("id", "duplicate unit id " + std::to_string(unit.id));
    }
    table.String("camera", unit.camera, true);
    // SELSPOT II: up to 10 kHz with one LED; a 1 MHz encoder is far beyond any servo loop.
    table.Number("frame_rate_hz", unit.frame_rate_hz, Range::AboveZero(10000.0), true);
    table.Number("encoder_rate_hz", unit.encoder_rate_hz, Range::Closed(0.1, 1e6), true);
    std::string path;
    if (table.String("internal_calibration", path)) unit.internal_calibration = lab.Resolve(path);
    if (table.String("lvt_calibration", path)) unit.lvt_calibration = lab.Resolve(path);
    ParseMirrorDrive(table, unit.mirror_drive);
    table.RejectUnknownKeys();
    lab.units.push_back(std::move(unit));
  }
}

// `led_axis` (every LED of the body points the same way) or `led_axes` (one per marker), in
// the body frame; normalised here. Either may be absent: the axes are then unknown.
void ParseLedAxes(TableReader& table, BodyConfig& body) {
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> axes;
  const bool one = table.Vector3("led_axis", axis, Range::Closed(-1.0, 1.0));
  const bool each =
      table.Vector3List("led_axes", axes, Range::Closed(-1.0, 1.0), kMaxMarkersPerLab);
  if (one && each) {
    table.Error("led_axes",
                "give led_axis (one for the body) or led_axes (one per marker), not both");
    return;
  }
  if (one) axes.assign(body.marker_ids.size(), axis);
  if (each && axes.size() != body.marker_ids.size()) {
    table.Error("led_axes",
                "has " + std::to_string(axes.size()) + " axes but marker_ids has " +
                    std::to_string(body.marker_ids.size()));
    return;
  }
  for (Eigen::Vector3d& a : axes) {
    if (!(a.norm() > 0.5)) {
      table.Error(one ? "led_axis" : "led_axes", "an axis must be a unit vector (length 1)");
      return;
    }
    a.normalize();
  }
  body.led_axes = std::move(axes);
}

void ParseBodies(TableReader& root, LabConfig& lab) {
  std::set<std::string> seen_names;
  std::set<std::int64_t> seen_markers;
  for (TableReader& table : root.TableArray("body", kMaxBodies)) {
    BodyConfig body;
    if (table.String("name", body.name, true) && !seen_names.insert(body.name).second) {
      table.Error("name", "duplicate body name \"" + body.name + "\"");
    }
    // SELSPOT II addresses at most 128 LEDs, 0..127 on the wire (idl/lvt/types.idl
    // MAX_MARKERS, CameraMarker.marker_id); a longer list is refused before it is read.
    std::vector<std::int64_t> ids;
    bool markers_ok = table.IntList("marker_ids", ids, 0, 127, kMaxMarkersPerLab, true);
    for (std::size_t k = 0; markers_ok && k < ids.size(); ++k) {
      if (!seen_markers.insert(ids[k]).second) {
        const toml::node& element = (*table.table()->get("marker_ids")->as_array())[k];
        table.sink().Add(table.KeyPath("marker_ids") + "[" + std::to_string(k) + "]",
                         "marker id " + std::to_string(ids[k]) + " is used twice in the lab",
                         LineOf(element));
      }
      body.marker_ids.push_back(static_cast<int>(ids[k]));
    }
    markers_ok =
        table.Vector3List(
            "markers_m", body.markers_m, Range::Closed(-100.0, 100.0), kMaxMarkersPerLab, true) &&
        markers_ok;
    if (markers_ok && body.markers_m.size() != body.marker_ids.size()) {
      table.Error("markers_m",
                  "has " + std::to_string(body.markers_m.size()) + " points but marker_ids has " +
                      std::to_string(body.marker_ids.size()));
      markers_ok = false;
    }
    ParseLedAxes(table, body);
    if (markers_ok) {
      // A 6-DOF pose needs three markers not on one line (thesis appendix B), and the tracker
      // refuses every pose of a nearly colinear set (photogrammetry::AnalyseMarkers, the
      // same measure and limit): such a body is refused here, once, instead of per instant.
      const photogrammetry::MarkerConditioning shape =
          photogrammetry::AnalyseMarkers(body.markers_m);
      const double needed = photogrammetry::RigidBodyOptions{}.min_conditioning;
      if (body.markers_m.size() < 3 || !(shape.conditioning >= needed)) {
        std::ostringstream why;
        why << "a rigid body needs at least three markers not on one line (conditioning "
            << shape.conditioning << ", at least " << needed << " needed)";
        table.Error("markers_m", why.str());
      }
    }
    table.RejectUnknownKeys();
    lab.bodies.push_back(std::move(body));
  }
}

void ParseSurfaces(TableReader& root, LabConfig& lab) {
  std::set<std::string> seen_names;
  for (TableReader& table : root.TableArray("surface", kMaxSurfaces)) {
    SurfaceConfig surface;
    if (table.String("name", surface.name, true) && !seen_names.insert(surface.name).second) {
      table.Error("name", "duplicate surface name \"" + surface.name + "\"");
    }
    std::string kind = "reflector";
    table.OneOf("kind", kind, {"reflector", "baffle"});
    surface.baffle = kind == "baffle";
    table.Vector3("centre_m", surface.centre_m, Range::Closed(-1000.0, 1000.0), 1.0, true);
    const bool have_normal =
        table.Vector3("normal", surface.normal, Range::Closed(-1.0, 1.0), 1.0, true);
    const bool have_up = table.Vector3("up", surface.up, Range::Closed(-1.0, 1.0), 1.0, true);
    table.Number("half_width_m", surface.half_width_m, Range::AboveZero(1000.0), true);
    table.Number("half_height_m", surface.half_height_m, Range::AboveZero(1000.0), true);
    table.Number("reflectance", surface.reflectance, Range::Closed(0.0, 1.0), !surface.baffle);
    table.Number("refractive_index", surface.refractive_index, Range::Closed(1.0, 5.0));
    if (have_normal) {
      if (!(surface.normal.norm() > 0.5)) {
        table.Error("normal",
                    "must be a unit vector (length 1), got length " +
                        std::to_string(surface.normal.norm()));
      } else {
        surface.normal.normalize();
      }
    }
    if (have_normal && have_up &&
        !((surface.up - surface.up.dot(surface.normal) * surface.normal).norm() > 0.5)) {
      table.Error("up", "must be a unit vector in the surface's plane (across its normal)");
    }
    table.RejectUnknownKeys();
    lab.surfaces.push_back(std::move(surface));
  }
}

void ParseService(TableReader& table,
                  const std::string& name,
                  const std::shared_ptr<const toml::table>& document,
                  LabConfig& lab) {
  ServiceSection section;
  section.name = name;
  section.line = table.line();
  std::string level;
  if (table.OneOf(
          "log_level", level, {"trace", "debug", "info", "warn", "error", "critical", "off"})) {
    section.log_level = level;
  }
  std::string address;
  if (table.String("metrics_address", address)) {
    // A numeric IPv4 or IPv6 address to bind (no name lookup at start).
    in6_addr parsed6{};
    in_addr parsed4{};
    if (inet_pton(AF_INET, address.c_str(), &parsed4) != 1 &&
        inet_pton(AF_INET6, address.c_str(), &parsed6) != 1) {
      table.Error(
          "metrics_address",
          "expected a numeric IPv4 or IPv6 address (e.g. \"127.0.0.1\"), got \"" + address + "\"");
    } else {
      section.metrics_address = address;
    }
  }
  table.Int("metrics_port", section.metrics_port, 0, 65535);
  table.Bool("enabled", section.enabled);
  table.Bool("per_unit", section.per_unit);
  if (table.Int("instances", section.instances, 1, 64) && section.per_unit) {
    table.Error("instances",
                "not allowed with per_unit = true (a per-unit service runs once per unit)");
  }
  table.String("command", section.command);
  table.StringList("args", section.args, 256);
  std::string restart;
  if (table.OneOf("restart", restart, {"no", "on-failure", "always"})) {
    section.restart = restart == "no"           ? RestartPolicy::kNo
                      : restart == "on-failure" ? RestartPolicy::kOnFailure
                                                : RestartPolicy::kAlways;
  }
  // The service's own keys are read, and unknown keys refused, by the service itself
  // (ServiceKeys): only it knows them.
  section.table = std::make_shared<OpaqueTomlTable>(OpaqueTomlTable{document, table.table()});
  lab.services.emplace(name, std::move(section));
}

void ParseServices(TableReader& root,
                   const std::shared_ptr<const toml::table>& document,
                   LabConfig& lab) {
  TableReader services = root.Table("services");
  if (services.table() == nullptr) return;
  for (auto&& [key, node] : *services.table()) {
    const std::string name(key.str());
    TableReader table = services.Table(name);
    if (table.table() != nullptr) ParseService(table, name, document, lab);
  }
}

}  // namespace

ConfigResult ParseLabConfig(std::string_view toml_text,
                            std::string_view file_name,
                            const std::filesystem::path& folder) {
  ConfigResult result;
  const ErrorSink sink{std::string(file_name), &result.errors};
  std::optional<toml::table> root_table = ParseToml(toml_text, sink);
  if (!root_table) return result;
  const auto document = std::make_shared<const toml::table>(std::move(*root_table));
  LabConfig lab;
  lab.path = std::filesystem::path(file_name);
  lab.folder = folder;
  lab.hash = ConfigHash(toml_text);
  TableReader root(document.get(), "", sink, 1);
  ParseLab(root, lab);
  ParseUnits(root, lab);
  ParseBodies(root, lab);
  ParseSurfaces(root, lab);
  ParseServices(root, document, lab);
  auto sim = std::make_shared<OpaqueTomlTable>(OpaqueTomlTable{document, nullptr});
  if (const toml::node* node = root.Raw("sim")) {
    if (const toml::table* table = node->as_table()) {
      sim->table = table;
    } else {
      root.Error("sim", "expected a table ([sim]), got " + Describe(*node));
    }
  }
  lab.sim = std::move(sim);
  root.RejectUnknownKeys();
  result.config = std::move(lab);
  return result;
}

ConfigResult LoadLabConfig(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    ConfigResult result;
    std::error_code ec;
    const bool exists = std::filesystem::exists(file, ec);
    result.errors.push_back(
        {file.string(), "", exists ? "cannot read the file" : "file not found", 0});
    return result;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::path folder = file.parent_path();
  if (folder.empty()) folder = ".";
  std::error_code ec;
  const std::filesystem::path absolute_folder = std::filesystem::absolute(folder, ec);
  return ParseLabConfig(bytes, file.string(), ec ? folder : absolute_folder.lexically_normal());
}

std::optional<ConfigError> CheckInstance(const LabConfig& lab,
                                         std::string_view service,
                                         int instance,
                                         bool per_unit) {
  if (instance < 0) {
    return ConfigError{lab.path.string(),
                       "--instance",
                       "expected an instance id >= 0, got " + std::to_string(instance),
                       0};
  }
  if (!per_unit || lab.FindUnit(instance) != nullptr) return std::nullopt;
  std::vector<std::string> ids;
  for (const UnitConfig& unit : lab.units) ids.push_back(std::to_string(unit.id));
  return ConfigError{lab.path.string(),
                     "--instance",
                     std::string(service) +
                         " runs once per unit, but there is no [[unit]] with "
                         "id = " +
                         std::to_string(instance) +
                         (ids.empty() ? " (the file has no units)"
                                      : " (units in the file: " + CommaList(ids) + ")"),
                     0};
}

ServiceKeys::ServiceKeys(const LabConfig& lab, std::string_view service) {
  const ServiceSection* section = lab.FindService(service);
  const toml::table* table = section != nullptr && section->table ? section->table->table : nullptr;
  reader_ = std::make_unique<TableReader>(table,
                                          "services." + std::string(service),
                                          ErrorSink{lab.path.string(), &errors_},
                                          section != nullptr ? section->line : 0);
  for (const std::string& key : RuntimeServiceKeys()) reader_->Known({key});
}

ServiceKeys::~ServiceKeys() = default;

bool ServiceKeys::Has(std::string_view key) const {
  return reader_->table() != nullptr && reader_->table()->get(key) != nullptr;
}

std::int64_t ServiceKeys::Int(std::string_view key,
                              std::int64_t fallback,
                              std::int64_t min_value,
                              std::int64_t max_value) {
  std::int64_t value = fallback;
  return reader_->Int(key, value, min_value, max_value) ? value : fallback;
}

double ServiceKeys::Number(std::string_view key,
                           double fallback,
                           double min_value,
                           double max_value) {
  double value = fallback;
  return reader_->Number(key, value, Range::Closed(min_value, max_value)) ? value : fallback;
}

bool ServiceKeys::Bool(std::string_view key, bool fallback) {
  bool value = fallback;
  return reader_->Bool(key, value) ? value : fallback;
}

std::string ServiceKeys::String(std::string_view key, const std::string& fallback) {
  std::string value = fallback;
  return reader_->String(key, value, false, true) ? value : fallback;
}

std::string ServiceKeys::OneOf(std::string_view key,
                               const std::string& fallback,
                               const std::vector<std::string_view>& choices) {
  std::string value = fallback;
  return reader_->OneOf(key, value, choices) ? value : fallback;
}

void ServiceKeys::Known(std::initializer_list<std::string_view> keys) { reader_->Known(keys); }

void ServiceKeys::RejectUnknownKeys() { reader_->RejectUnknownKeys(); }

void ServiceKeys::Error(std::string_view key, std::string message) {
  reader_->Error(key, std::move(message));
}

}  // namespace lvt::config
