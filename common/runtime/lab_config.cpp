// Lab config parsing and validation. toml++ stays in this translation unit (and in users of
// toml_access.h) because its headers are heavy to compile.
#include "runtime/lab_config.h"

#include <arpa/inet.h>

#include <Eigen/Geometry>  // cross product
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <set>
#include <sstream>

#include "photogrammetry/rigid_body.h"
#include "runtime/toml_access.h"

namespace lvt::runtime {

std::string ConfigError::ToString() const {
  std::string text = file;
  text += ": ";
  if (!key_path.empty()) {
    text += key_path;
    text += ": ";
  }
  text += message;
  if (line > 0) {
    text += " (line " + std::to_string(line) + ")";
  }
  return text;
}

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
  return lab.sim ? lab.sim->table : kEmpty;
}

const toml::table& ServiceTable(const LabConfig& lab, std::string_view service) {
  static const toml::table kEmpty;
  const ServiceSection* section = lab.FindService(service);
  return section && section->table ? section->table->table : kEmpty;
}

namespace {

int LineOf(const toml::node& node) { return static_cast<int>(node.source().begin.line); }

// How a value is shown in an error: strings quoted, numbers as written, containers by kind.
std::string Describe(const toml::node& node) {
  if (node.is_table()) return "a table";
  if (const auto* text = node.as_string()) {
    // Shown as the operator would write it in TOML, with double quotes.
    std::string quoted = "\"";
    for (const char c : text->get()) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    return quoted + "\"";
  }
  std::ostringstream os;
  node.visit([&os](auto&& value) { os << value; });
  std::string text = os.str();
  if (node.is_array() && text.size() > 60) {
    text = "an array of " + std::to_string(node.as_array()->size()) + " elements";
  }
  return text;
}

std::string Join(const std::vector<std::string>& items) {
  std::string text;
  for (const std::string& item : items) {
    if (!text.empty()) text += ", ";
    text += item;
  }
  return text;
}

// Collects errors for one file; every accessor names the full key path.
class Checker {
 public:
  Checker(std::string file, std::vector<ConfigError>& errors)
      : file_(std::move(file)), errors_(errors) {}

  void Error(const std::string& key_path, std::string message, int line) {
    errors_.push_back({file_, key_path, std::move(message), line});
  }

  static std::string Path(const std::string& prefix, std::string_view key) {
    return prefix.empty() ? std::string(key) : prefix + "." + std::string(key);
  }

  // Reports keys of `table` that are not in `allowed` (catches typos such as frame_rate).
  void OnlyKeys(const toml::table& table,
                const std::string& prefix,
                std::initializer_list<std::string_view> allowed) {
    for (auto&& [key, node] : table) {
      if (std::find(allowed.begin(), allowed.end(), key.str()) == allowed.end()) {
        std::vector<std::string> names(allowed.begin(), allowed.end());
        Error(
            Path(prefix, key.str()), "unknown key (known keys: " + Join(names) + ")", LineOf(node));
      }
    }
  }

  const toml::node* Find(const toml::table& table,
                         const std::string& prefix,
                         std::string_view key,
                         bool required,
                         std::string_view expected,
                         int table_line) {
    const toml::node* node = table.get(key);
    if (node == nullptr && required) {
      Error(Path(prefix, key),
            "missing required key (expected " + std::string(expected) + ")",
            table_line);
    }
    return node;
  }

  std::optional<std::string> String(const toml::table& table,
                                    const std::string& prefix,
                                    std::string_view key,
                                    bool required,
                                    int table_line,
                                    bool allow_empty = false) {
    constexpr std::string_view kExpected = "a non-empty string";
    const toml::node* node = Find(table, prefix, key, required, kExpected, table_line);
    if (node == nullptr) return std::nullopt;
    const auto* value = node->as_string();
    if (value == nullptr || (!allow_empty && value->get().empty())) {
      Error(Path(prefix, key),
            "expected " + std::string(kExpected) + ", got " + Describe(*node),
            LineOf(*node));
      return std::nullopt;
    }
    return value->get();
  }

  std::optional<std::int64_t> Int(const toml::table& table,
                                  const std::string& prefix,
                                  std::string_view key,
                                  bool required,
                                  int table_line,
                                  std::int64_t min_value,
                                  std::int64_t max_value) {
    const std::string expected =
        "an integer in [" + std::to_string(min_value) + ", " + std::to_string(max_value) + "]";
    const toml::node* node = Find(table, prefix, key, required, expected, table_line);
    if (node == nullptr) return std::nullopt;
    return IntValue(*node, Path(prefix, key), min_value, max_value);
  }

  std::optional<std::int64_t> IntValue(const toml::node& node,
                                       const std::string& key_path,
                                       std::int64_t min_value,
                                       std::int64_t max_value) {
    const auto* value = node.as_integer();
    if (value == nullptr || value->get() < min_value || value->get() > max_value) {
      Error(key_path,
            "expected an integer in [" + std::to_string(min_value) + ", " +
                std::to_string(max_value) + "], got " + Describe(node),
            LineOf(node));
      return std::nullopt;
    }
    return value->get();
  }

  // A TOML integer is accepted where a number is expected: `frame_rate_hz = 200` is fine.
  static std::optional<double> AsNumber(const toml::node& node) {
    if (const auto* f = node.as_floating_point()) return f->get();
    if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
  }

  // A number in its documented range (docs/configuration.md): (lo, hi] when lo_open,
  // else [lo, hi].
  std::optional<double> Number(const toml::table& table,
                               const std::string& prefix,
                               std::string_view key,
                               bool required,
                               int table_line,
                               double lo,
                               double hi,
                               bool lo_open) {
    const std::string expected =
        "a number in " + std::string(lo_open ? "(" : "[") + Short(lo) + ", " + Short(hi) + "]";
    const toml::node* node = Find(table, prefix, key, required, expected, table_line);
    if (node == nullptr) return std::nullopt;
    const std::optional<double> value = AsNumber(*node);
    if (!value || !std::isfinite(*value) || (lo_open ? !(*value > lo) : !(*value >= lo)) ||
        !(*value <= hi)) {
      Error(Path(prefix, key), "expected " + expected + ", got " + Describe(*node), LineOf(*node));
      return std::nullopt;
    }
    return value;
  }
  static std::string Short(double v) {
    std::ostringstream out;
    out << v;
    return out.str();
  }

  std::optional<bool> Bool(const toml::table& table,
                           const std::string& prefix,
                           std::string_view key,
                           int table_line) {
    const toml::node* node = Find(table, prefix, key, false, "true or false", table_line);
    if (node == nullptr) return std::nullopt;
    const auto* value = node->as_boolean();
    if (value == nullptr) {
      Error(Path(prefix, key), "expected true or false, got " + Describe(*node), LineOf(*node));
      return std::nullopt;
    }
    return value->get();
  }

  const toml::table* Table(const toml::table& table,
                           const std::string& prefix,
                           std::string_view key,
                           bool required,
                           int table_line) {
    const toml::node* node = Find(table, prefix, key, required, "a table", table_line);
    if (node == nullptr) return nullptr;
    if (!node->is_table()) {
      Error(Path(prefix, key), "expected a table, got " + Describe(*node), LineOf(*node));
      return nullptr;
    }
    return node->as_table();
  }

  const toml::array* Array(const toml::table& table,
                           const std::string& prefix,
                           std::string_view key,
                           bool required,
                           std::string_view expected,
                           int table_line) {
    const toml::node* node = Find(table, prefix, key, required, expected, table_line);
    if (node == nullptr) return nullptr;
    if (!node->is_array()) {
      Error(Path(prefix, key),
            "expected " + std::string(expected) + ", got " + Describe(*node),
            LineOf(*node));
      return nullptr;
    }
    return node->as_array();
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<ConfigError>& errors_;
};

void ParseLab(Checker& check, const toml::table& root, LabConfig& lab) {
  const toml::table* table = check.Table(root, "", "lab", true, 1);
  if (table == nullptr) return;
  const int line = LineOf(*table);
  check.OnlyKeys(*table, "lab", {"name", "dds_domain", "cyclonedds_profile"});
  if (auto name = check.String(*table, "lab", "name", true, line)) lab.name = *name;
  // 232 is the largest domain id whose RTPS port numbers still fit in 16 bits.
  if (auto domain = check.Int(*table, "lab", "dds_domain", false, line, 0, 232)) {
    lab.dds_domain = static_cast<int>(*domain);
  }
  if (auto profile = check.String(*table, "lab", "cyclonedds_profile", false, line)) {
    lab.cyclonedds_profile = lab.Resolve(*profile);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(lab.cyclonedds_profile, ec)) {
      check.Error("lab.cyclonedds_profile",
                  "file not found: " + lab.cyclonedds_profile.string(),
                  LineOf(*table->get("cyclonedds_profile")));
    }
  }
}

void ParseMirrorDrive(Checker& check,
                      const toml::table& unit_table,
                      const std::string& prefix,
                      int unit_line,
                      MirrorDriveConfig& drive) {
  const toml::table* table = check.Table(unit_table, prefix, "mirror_drive", true, unit_line);
  if (table == nullptr) return;
  const std::string path = prefix + ".mirror_drive";
  const int line = LineOf(*table);
  check.OnlyKeys(*table,
                 path,
                 {"max_speed_rad_s",
                  "max_accel_rad_s2",
                  "soft_limit_min_rad",
                  "soft_limit_max_rad",
                  "encoder_counts_per_rev"});
  // Ranges: a direct-drive mirror servo (thesis 6.1.1: Dynaserv DM1015B, ~4.5 rad/s peak in
  // the sprint) is far inside them; a value outside is a typo or a unit mistake.
  if (auto v = check.Number(*table, path, "max_speed_rad_s", true, line, 0.0, 1000.0, true)) {
    drive.max_speed_rad_s = *v;
  }
  if (auto v = check.Number(*table, path, "max_accel_rad_s2", true, line, 0.0, 1e5, true)) {
    drive.max_accel_rad_s2 = *v;
  }
  const auto min_rad =
      check.Number(*table, path, "soft_limit_min_rad", true, line, -100.0, 100.0, false);
  const auto max_rad =
      check.Number(*table, path, "soft_limit_max_rad", true, line, -100.0, 100.0, false);
  if (min_rad && max_rad) {
    if (!(*min_rad < *max_rad)) {
      check.Error(path + ".soft_limit_max_rad",
                  "must be greater than soft_limit_min_rad (" + std::to_string(*min_rad) +
                      "), got " + std::to_string(*max_rad),
                  LineOf(*table->get("soft_limit_max_rad")));
    }
    drive.soft_limit_min_rad = *min_rad;
    drive.soft_limit_max_rad = *max_rad;
  }
  if (auto v =
          check.Int(*table, path, "encoder_counts_per_rev", true, line, 1, std::int64_t{1} << 40)) {
    drive.encoder_counts_per_rev = *v;
  }
}

void ParseUnits(Checker& check, const toml::table& root, LabConfig& lab) {
  const toml::array* units =
      check.Array(root, "", "unit", false, "an array of tables ([[unit]])", 1);
  if (units == nullptr) return;
  std::set<int> seen_ids;
  for (std::size_t i = 0; i < units->size(); ++i) {
    const std::string prefix = "unit[" + std::to_string(i) + "]";
    const toml::node& node = (*units)[i];
    const toml::table* table = node.as_table();
    if (table == nullptr) {
      check.Error(prefix, "expected a table ([[unit]]), got " + Describe(node), LineOf(node));
      continue;
    }
    const int line = LineOf(*table);
    check.OnlyKeys(*table,
                   prefix,
                   {"id",
                    "camera",
                    "frame_rate_hz",
                    "encoder_rate_hz",
                    "internal_calibration",
                    "lvt_calibration",
                    "mirror_drive"});
    UnitConfig unit;
    if (auto id = check.Int(*table, prefix, "id", true, line, 1, 65535)) {
      unit.id = static_cast<int>(*id);
      if (!seen_ids.insert(unit.id).second) {
        check.Error(prefix + ".id",
                    "duplicate unit id " + std::to_string(unit.id),
                    LineOf(*table->get("id")));
      }
    }
    if (auto camera = check.String(*table, prefix, "camera", true, line)) unit.camera = *camera;
    // SELSPOT II: up to 10 kHz with one LED; a 1 MHz encoder is far beyond any servo loop.
    if (auto v = check.Number(*table, prefix, "frame_rate_hz", true, line, 0.0, 10000.0, true)) {
      unit.frame_rate_hz = *v;
    }
    if (auto v = check.Number(*table, prefix, "encoder_rate_hz", true, line, 0.1, 1e6, false)) {
      unit.encoder_rate_hz = *v;
    }
    if (auto p = check.String(*table, prefix, "internal_calibration", false, line)) {
      unit.internal_calibration = lab.Resolve(*p);
    }
    if (auto p = check.String(*table, prefix, "lvt_calibration", false, line)) {
      unit.lvt_calibration = lab.Resolve(*p);
    }
    ParseMirrorDrive(check, *table, prefix, line, unit.mirror_drive);
    lab.units.push_back(std::move(unit));
  }
}

// SELSPOT II LED channels (idl/lvt/types.idl MAX_MARKERS): no lab has more markers.
constexpr std::size_t kMaxMarkersPerLab = 128;

void ParseBodies(Checker& check, const toml::table& root, LabConfig& lab) {
  const toml::array* bodies =
      check.Array(root, "", "body", false, "an array of tables ([[body]])", 1);
  if (bodies == nullptr) return;
  std::set<std::string> seen_names;
  std::set<std::int64_t> seen_markers;
  for (std::size_t i = 0; i < bodies->size(); ++i) {
    const std::string prefix = "body[" + std::to_string(i) + "]";
    const toml::node& node = (*bodies)[i];
    const toml::table* table = node.as_table();
    if (table == nullptr) {
      check.Error(prefix, "expected a table ([[body]]), got " + Describe(node), LineOf(node));
      continue;
    }
    const int line = LineOf(*table);
    check.OnlyKeys(*table, prefix, {"name", "marker_ids", "markers_m"});
    BodyConfig body;
    if (auto name = check.String(*table, prefix, "name", true, line)) {
      body.name = *name;
      if (!seen_names.insert(body.name).second) {
        check.Error(prefix + ".name",
                    "duplicate body name \"" + body.name + "\"",
                    LineOf(*table->get("name")));
      }
    }
    bool markers_ok = true;
    const toml::array* ids =
        check.Array(*table, prefix, "marker_ids", true, "an array of marker ids", line);
    // SELSPOT II addresses at most 128 LEDs (idl/lvt/types.idl MAX_MARKERS): a longer list
    // is refused at once, before any of its elements is looked at, so the check costs the
    // same however long the list is.
    if (ids != nullptr && ids->size() > kMaxMarkersPerLab) {
      check.Error(prefix + ".marker_ids",
                  "has " + std::to_string(ids->size()) + " ids; a lab has at most " +
                      std::to_string(kMaxMarkersPerLab) + " markers (SELSPOT II channels 0..127)",
                  LineOf(*ids));
      ids = nullptr;
      markers_ok = false;
    }
    if (ids != nullptr) {
      for (std::size_t k = 0; k < ids->size(); ++k) {
        const std::string path = prefix + ".marker_ids[" + std::to_string(k) + "]";
        // SELSPOT II samples at most 128 LEDs; their addresses on the wire are 0..127
        // (idl/lvt/types.idl MAX_MARKERS, CameraMarker.marker_id).
        if (auto id = check.IntValue((*ids)[k], path, 0, 127)) {
          if (!seen_markers.insert(*id).second) {
            check.Error(path,
                        "marker id " + std::to_string(*id) + " is used twice in the lab",
                        LineOf((*ids)[k]));
          }
          body.marker_ids.push_back(static_cast<int>(*id));
        } else {
          markers_ok = false;
        }
      }
    } else {
      markers_ok = false;
    }
    const toml::array* points =
        check.Array(*table, prefix, "markers_m", true, "an array of [x, y, z] in metres", line);
    if (points != nullptr && points->size() > kMaxMarkersPerLab) {
      check.Error(prefix + ".markers_m",
                  "has " + std::to_string(points->size()) + " points; a lab has at most " +
                      std::to_string(kMaxMarkersPerLab) + " markers",
                  LineOf(*points));
      points = nullptr;
    }
    if (points != nullptr) {
      for (std::size_t k = 0; k < points->size(); ++k) {
        const std::string path = prefix + ".markers_m[" + std::to_string(k) + "]";
        const toml::array* xyz = (*points)[k].as_array();
        Eigen::Vector3d point;
        bool point_ok = xyz != nullptr && xyz->size() == 3;
        for (std::size_t c = 0; point_ok && c < 3; ++c) {
          const auto value = Checker::AsNumber((*xyz)[c]);
          point_ok = value.has_value() && std::isfinite(*value);
          if (point_ok) point[static_cast<Eigen::Index>(c)] = *value;
        }
        if (!point_ok) {
          check.Error(path,
                      "expected [x, y, z] (three numbers, metres), got " + Describe((*points)[k]),
                      LineOf((*points)[k]));
          markers_ok = false;
          continue;
        }
        body.markers_m.push_back(point);
      }
      if (markers_ok && body.markers_m.size() != body.marker_ids.size()) {
        check.Error(prefix + ".markers_m",
                    "has " + std::to_string(body.markers_m.size()) + " points but marker_ids has " +
                        std::to_string(body.marker_ids.size()),
                    LineOf(*points));
        markers_ok = false;
      }
    } else {
      markers_ok = false;
    }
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
        check.Error(prefix + ".markers_m", why.str(), line);
      }
    }
    lab.bodies.push_back(std::move(body));
  }
}

void ParseServices(Checker& check, const toml::table& root, LabConfig& lab) {
  const toml::table* services = check.Table(root, "", "services", false, 1);
  if (services == nullptr) return;
  for (auto&& [key, node] : *services) {
    const std::string name(key.str());
    const std::string prefix = "services." + name;
    const toml::table* table = node.as_table();
    if (table == nullptr) {
      check.Error(prefix,
                  "expected a table ([services." + name + "]), got " + Describe(node),
                  LineOf(node));
      continue;
    }
    const int line = LineOf(*table);
    ServiceSection section;
    section.name = name;
    section.line = line;
    if (auto level = check.String(*table, prefix, "log_level", false, line)) {
      static const std::set<std::string> kLevels = {
          "trace", "debug", "info", "warn", "error", "critical", "off"};
      if (kLevels.count(*level) == 0) {
        check.Error(prefix + ".log_level",
                    "expected one of trace, debug, info, warn, error, critical, off, got \"" +
                        *level + "\"",
                    LineOf(*table->get("log_level")));
      } else {
        section.log_level = *level;
      }
    }
    if (auto address = check.String(*table, prefix, "metrics_address", false, line)) {
      // A numeric IPv4 or IPv6 address to bind (no name lookup at start).
      in6_addr parsed6{};
      in_addr parsed4{};
      if (inet_pton(AF_INET, address->c_str(), &parsed4) != 1 &&
          inet_pton(AF_INET6, address->c_str(), &parsed6) != 1) {
        check.Error(prefix + ".metrics_address",
                    "expected a numeric IPv4 or IPv6 address (e.g. \"127.0.0.1\"), got \"" +
                        *address + "\"",
                    LineOf(*table->get("metrics_address")));
      } else {
        section.metrics_address = *address;
      }
    }
    if (auto port = check.Int(*table, prefix, "metrics_port", false, line, 0, 65535)) {
      section.metrics_port = static_cast<int>(*port);
    }
    if (auto enabled = check.Bool(*table, prefix, "enabled", line)) section.enabled = *enabled;
    if (auto per_unit = check.Bool(*table, prefix, "per_unit", line)) section.per_unit = *per_unit;
    if (auto instances = check.Int(*table, prefix, "instances", false, line, 1, 64)) {
      section.instances = static_cast<int>(*instances);
      if (section.per_unit) {
        check.Error(prefix + ".instances",
                    "not allowed with per_unit = true (a per-unit service runs once per unit)",
                    LineOf(*table->get("instances")));
      }
    }
    if (auto command = check.String(*table, prefix, "command", false, line)) {
      section.command = *command;
    }
    if (const toml::array* args =
            check.Array(*table, prefix, "args", false, "an array of strings", line)) {
      for (std::size_t k = 0; k < args->size(); ++k) {
        const auto* arg = (*args)[k].as_string();
        if (arg == nullptr) {
          check.Error(prefix + ".args[" + std::to_string(k) + "]",
                      "expected a string, got " + Describe((*args)[k]),
                      LineOf((*args)[k]));
          continue;
        }
        section.args.push_back(arg->get());
      }
    }
    if (auto restart = check.String(*table, prefix, "restart", false, line)) {
      if (*restart == "no") {
        section.restart = RestartPolicy::kNo;
      } else if (*restart == "on-failure") {
        section.restart = RestartPolicy::kOnFailure;
      } else if (*restart == "always") {
        section.restart = RestartPolicy::kAlways;
      } else {
        check.Error(prefix + ".restart",
                    "expected \"no\", \"on-failure\" or \"always\", got \"" + *restart + "\"",
                    LineOf(*table->get("restart")));
      }
    }
    auto opaque = std::make_shared<OpaqueTomlTable>();
    opaque->table = *table;
    section.table = std::move(opaque);
    lab.services.emplace(name, std::move(section));
  }
}

}  // namespace

ConfigResult ParseLabConfig(std::string_view toml_text,
                            std::string_view file_name,
                            const std::filesystem::path& folder) {
  ConfigResult result;
  Checker check(std::string(file_name), result.errors);
  toml::table root;
  try {
    root = toml::parse(toml_text, file_name);
  } catch (const toml::parse_error& e) {
    check.Error("",
                "TOML syntax error: " + std::string(e.description()),
                static_cast<int>(e.source().begin.line));
    return result;
  }
  LabConfig lab;
  lab.path = std::filesystem::path(file_name);
  lab.folder = folder;
  lab.hash = ConfigHash(toml_text);
  check.OnlyKeys(root, "", {"lab", "unit", "body", "services", "sim"});
  ParseLab(check, root, lab);
  ParseUnits(check, root, lab);
  ParseBodies(check, root, lab);
  ParseServices(check, root, lab);
  auto sim = std::make_shared<OpaqueTomlTable>();
  if (const toml::node* node = root.get("sim")) {
    if (const toml::table* table = node->as_table()) {
      sim->table = *table;
    } else {
      check.Error("sim", "expected a table ([sim]), got " + Describe(*node), LineOf(*node));
    }
  }
  lab.sim = std::move(sim);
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
  return ConfigError{
      lab.path.string(),
      "--instance",
      std::string(service) +
          " runs once per unit, but there is no [[unit]] with "
          "id = " +
          std::to_string(instance) +
          (ids.empty() ? " (the file has no units)" : " (units in the file: " + Join(ids) + ")"),
      0};
}

ServiceKeys::ServiceKeys(const LabConfig& lab, std::string_view service)
    : lab_(lab), service_(service), section_(lab.FindService(service)) {}

namespace {
const toml::node* ServiceNode(const ServiceSection* section, std::string_view key) {
  if (section == nullptr || !section->table) return nullptr;
  return section->table->table.get(key);
}
}  // namespace

bool ServiceKeys::Has(std::string_view key) const { return ServiceNode(section_, key) != nullptr; }

std::int64_t ServiceKeys::Int(std::string_view key,
                              std::int64_t fallback,
                              std::int64_t min_value,
                              std::int64_t max_value) {
  const toml::node* node = ServiceNode(section_, key);
  if (node == nullptr) return fallback;
  Checker check(lab_.path.string(), errors_);
  const auto value =
      check.IntValue(*node, "services." + service_ + "." + std::string(key), min_value, max_value);
  return value.value_or(fallback);
}

double ServiceKeys::Number(std::string_view key,
                           double fallback,
                           double min_value,
                           double max_value) {
  const toml::node* node = ServiceNode(section_, key);
  if (node == nullptr) return fallback;
  const auto value = Checker::AsNumber(*node);
  if (!value || !std::isfinite(*value) || *value < min_value || *value > max_value) {
    std::ostringstream expected;
    expected << "expected a number in [" << min_value << ", " << max_value << "], got "
             << Describe(*node);
    errors_.push_back({lab_.path.string(),
                       "services." + service_ + "." + std::string(key),
                       expected.str(),
                       LineOf(*node)});
    return fallback;
  }
  return *value;
}

bool ServiceKeys::Bool(std::string_view key, bool fallback) {
  const toml::node* node = ServiceNode(section_, key);
  if (node == nullptr) return fallback;
  if (const auto* value = node->as_boolean()) return value->get();
  errors_.push_back({lab_.path.string(),
                     "services." + service_ + "." + std::string(key),
                     "expected true or false, got " + Describe(*node),
                     LineOf(*node)});
  return fallback;
}

std::string ServiceKeys::String(std::string_view key, const std::string& fallback) {
  const toml::node* node = ServiceNode(section_, key);
  if (node == nullptr) return fallback;
  if (const auto* value = node->as_string()) return value->get();
  errors_.push_back({lab_.path.string(),
                     "services." + service_ + "." + std::string(key),
                     "expected a string, got " + Describe(*node),
                     LineOf(*node)});
  return fallback;
}

}  // namespace lvt::runtime
