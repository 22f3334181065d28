// The camera gateway's [services.camera_gateway] options (docs/camera-gateway.md
// "Configuration"), read without DDS: the service and `lvt check-config` read the same keys
// with the same checks.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "config/config_error.h"
#include "config/lab_config.h"
#include "frame_correction.h"

namespace lvt::camera_gateway {

// The nominal principal distance used without an internal calibration: a 30 degree field
// across the 4096 SU detector (thesis 1.4 and 6.1.1), d = 2048 / tan(15 deg) = 7643.2 SU.
inline constexpr double kNominalPrincipalDistanceSu = 7643.2;

enum class DriverKind { kLabsim, kReplay };

// [services.camera_gateway] keys (docs/camera-gateway.md "Configuration").
struct GatewayConfig {
  DriverKind driver = DriverKind::kLabsim;
  std::filesystem::path replay_file;  // resolved against the config folder
  bool replay_realtime = true;
  // A replay starts once a CameraFrame reader matched, waiting at most this long (0: start at
  // once), so a replay started together with its consumers does not lose its beginning.
  double replay_wait_for_reader_s = 10.0;
  Thresholds thresholds;
  double nominal_principal_distance_su = kNominalPrincipalDistanceSu;
};

// Reads the keys with config::ServiceKeys; every problem is returned, naming the key.
std::vector<config::ConfigError> ReadGatewayConfig(const config::LabConfig& lab,
                                                   const std::string& service,
                                                   GatewayConfig& config);

// Every problem of [services.camera_gateway], as a gateway would refuse it at start.
std::vector<config::ConfigError> CheckCameraGatewayConfig(const config::LabConfig& lab);

}  // namespace lvt::camera_gateway
