// The lab config file (TOML): one file describes the lab, its camera/mirror units, the rigid
// bodies and one section per service; every service reads it with its own instance id
// (docs/configuration.md lists every key). It is validated once at start: every problem is
// reported with the file, the key path and (where known) the line, so a service refuses a bad
// config with a message an operator can act on, instead of running on a default it guessed.
//
// Every section is read with config::TableReader (config/toml_reader.h): ranges checked, every
// error with file, key path and line, unknown keys refused. The [sim] section is the virtual
// lab's physical truth; no measuring code may read it, so it is kept as an opaque table
// (config/toml_access.h) that only the virtual lab reads and checks (sim/spec_toml.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "config/config_error.h"

namespace lvt::config {

// Holds a toml::table; defined in config/toml_access.h so that only code which really needs
// raw TOML (the virtual lab's [sim], service-specific keys) pays for the toml++ headers.
// The largest DDS domain id whose RTPS port numbers still fit in 16 bits: the default port
// mapping of DDSI-RTPS 2.5 (9.6.1.1) is 7400 + 250 d + offsets up to 11 + 2 x 119 participants.
inline constexpr int kMaxDomainId = 232;

struct OpaqueTomlTable;
class TableReader;

// Mirror servo limits of one unit (thesis 6.1.4: the tracking law is velocity and
// acceleration limited; soft limits keep the mirror off its mechanical stops).
struct MirrorDriveConfig {
  double max_speed_rad_s = 0.0;
  double max_accel_rad_s2 = 0.0;
  double soft_limit_min_rad = 0.0;
  double soft_limit_max_rad = 0.0;
  std::int64_t encoder_counts_per_rev = 0;
};

struct UnitConfig {
  int id = 0;  // >= 1, unique in the lab; the instance id of the per-unit services
  std::string camera;
  double frame_rate_hz = 0.0;
  double encoder_rate_hz = 0.0;
  // Resolved against the config file's folder; empty when the key is absent (not calibrated).
  std::filesystem::path internal_calibration;
  std::filesystem::path lvt_calibration;
  MirrorDriveConfig mirror_drive;
};

struct BodyConfig {
  std::string name;
  std::vector<int> marker_ids;             // SELSPOT LED channels, one per marker
  std::vector<Eigen::Vector3d> markers_m;  // marker positions in the body frame, metres
  // The direction each LED points in, body frame, unit (empty: not known). The tracker uses
  // them to predict how bright each reflection of the LED is (docs/tracker.md, "Reflections").
  std::vector<Eigen::Vector3d> led_axes;
};

// [[surface]]: a flat surface of the room as the lab surveyed it, which reflects the LEDs
// (floor, panel, window) or hides their reflections (a baffle): the tracker predicts from them
// where reflections fall in each camera (docs/tracker.md, "Reflections"). Not the virtual lab's
// truth ([sim] has its own), so a survey may be wrong as a real lab's may.
struct SurfaceConfig {
  std::string name;
  bool baffle = false;  // kind = "baffle"
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; reflects on this side
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();      // in-plane direction of half_height_m
  double half_width_m = 0.0;
  double half_height_m = 0.0;
  // Specular reflectance; with refractive_index, the specular fraction of its Fresnel
  // reflectance (a floor's gloss). Unused for a baffle.
  double reflectance = 0.0;
  double refractive_index = 0.0;  // 0: constant reflectance
};

// [lab.floor_frame]: where the tracker's global frame lies in the floor frame of the [[surface]]
// survey. The LVT calibration's global frame is the calibration structure's at its first
// placement (6.2.2), so the lab gives where that placement stood, as it placed it: the floor
// position of the table axis, the structure origin's height above the floor (laser-levelled),
// and the direction its LEDs faced. The structure's frame is that of its [[body]] model: y up
// the table axis, z against the LEDs' facing direction, x = y x z.
struct FloorFrameConfig {
  Eigen::Vector2d reference_position_m = Eigen::Vector2d::Zero();
  double reference_height_m = 0.0;
  double reference_facing_rad = 0.0;  // from the floor's x axis towards its y axis
  // The floor's upward normal in the global frame, as the LVT calibration's placements give it
  // (`lvt calib lvt` report "floor", calibration/floor_plane.h); absent: the global y axis
  // (the first placement's table axis taken as vertical).
  std::optional<Eigen::Vector3d> up_in_global;
};

enum class RestartPolicy { kNo, kOnFailure, kAlways };

// [services.<name>]: the keys the runtime and the launcher understand, plus the whole table for
// the service's own keys (read them with the typed getters below so errors name the key).
struct ServiceSection {
  std::string name;
  std::optional<std::string> log_level;
  std::string metrics_address = "127.0.0.1";
  // Base port: instance i listens on metrics_port + i; 0 means "pick a free port".
  int metrics_port = 0;
  // Launcher (`lvt up`) keys.
  bool enabled = true;
  bool per_unit = false;  // one instance per [[unit]], instance id = unit id
  int instances = 1;      // when not per_unit: instances 1..N
  std::string command;    // executable; empty = found by service name next to `lvt`
  std::vector<std::string> args;
  RestartPolicy restart = RestartPolicy::kOnFailure;
  int line = 0;
  std::shared_ptr<const OpaqueTomlTable> table;
};

// [lab.security]: plain DDS, or DDS Security with the lab's PKI (docs/operations.md,
// "Securing a lab"). Only the choice and the folder live here; what is in the folder is the
// DDS layer's business (common/dds/security.h) and is checked when a participant is made.
struct SecurityConfig {
  bool secure = false;
  std::filesystem::path pki_dir;  // resolved; set whenever [lab.security] is present
};

struct LabConfig {
  std::filesystem::path path;    // the file as given
  std::filesystem::path folder;  // relative paths in the file are relative to this
  std::string hash;              // ConfigHash of the file bytes
  std::string name;
  int dds_domain = 0;
  std::filesystem::path cyclonedds_profile;  // resolved; empty when the key is absent
  SecurityConfig security;
  std::vector<UnitConfig> units;
  std::vector<BodyConfig> bodies;
  std::vector<SurfaceConfig> surfaces;
  std::optional<FloorFrameConfig> floor_frame;  // absent: surfaces are in the global frame
  std::map<std::string, ServiceSection> services;
  std::shared_ptr<const OpaqueTomlTable> sim;  // [sim], opaque; empty table when absent

  const UnitConfig* FindUnit(int id) const;
  const ServiceSection* FindService(std::string_view service) const;
  std::filesystem::path Resolve(const std::filesystem::path& relative_or_absolute) const;
};

// Result of loading: either a usable config or every error found (not just the first, so an
// operator fixes a file in one pass).
struct ConfigResult {
  std::optional<LabConfig> config;
  std::vector<ConfigError> errors;

  bool usable() const { return config.has_value() && errors.empty(); }
  std::string ErrorText() const;  // one error per line
};

// Reads and validates the file. Never throws for bad input.
ConfigResult LoadLabConfig(const std::filesystem::path& file);

// Validates TOML text; `file_name` is used in messages, `folder` to resolve relative paths.
ConfigResult ParseLabConfig(std::string_view toml_text,
                            std::string_view file_name,
                            const std::filesystem::path& folder);

// 64-bit FNV-1a of the bytes as 16 lowercase hex digits. It identifies which version of a
// config file a service runs with (ServiceStatus, metrics); it is not a security hash.
std::string ConfigHash(std::string_view bytes);

// Checks that `instance` is valid for `service` in `lab`: a per-unit service needs a [[unit]]
// with that id (the error names the instance and lists the units). Returns the error, if any.
std::optional<ConfigError> CheckInstance(const LabConfig& lab,
                                         std::string_view service,
                                         int instance,
                                         bool per_unit);

// Typed access to a service's own keys in [services.<name>]. Missing keys give `fallback`;
// a key of the wrong type or out of range is recorded in `errors` (naming file, key and line)
// and `fallback` is returned, so a service collects every problem before refusing to start.
// Once the service has read all its keys, RejectUnknownKeys() refuses every other key of the
// section (the runtime's own keys, ServiceSection's, count as known): a typo in a key name
// is refused at start instead of silently leaving the default.
class ServiceKeys {
 public:
  ServiceKeys(const LabConfig& lab, std::string_view service);
  ~ServiceKeys();
  ServiceKeys(const ServiceKeys&) = delete;
  ServiceKeys& operator=(const ServiceKeys&) = delete;

  std::int64_t Int(std::string_view key,
                   std::int64_t fallback,
                   std::int64_t min_value,
                   std::int64_t max_value);
  double Number(std::string_view key, double fallback, double min_value, double max_value);
  bool Bool(std::string_view key, bool fallback);
  std::string String(std::string_view key, const std::string& fallback);
  // A string that must be one of `choices`.
  std::string OneOf(std::string_view key,
                    const std::string& fallback,
                    const std::vector<std::string_view>& choices);
  bool Has(std::string_view key) const;
  // Keys the service handles itself (read through the raw table) count as known.
  void Known(std::initializer_list<std::string_view> keys);
  void RejectUnknownKeys();
  // An error at `key` (e.g. a check across two keys).
  void Error(std::string_view key, std::string message);

  const std::vector<ConfigError>& errors() const { return errors_; }

 private:
  std::vector<ConfigError> errors_;
  std::unique_ptr<TableReader> reader_;
};

// The keys of [services.<name>] that the runtime and `lvt up` read (ServiceSection).
const std::vector<std::string>& RuntimeServiceKeys();

}  // namespace lvt::config
