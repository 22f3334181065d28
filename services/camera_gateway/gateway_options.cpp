#include "gateway_options.h"

#include <system_error>

namespace lvt::camera_gateway {

std::vector<config::ConfigError> ReadGatewayConfig(const config::LabConfig& lab,
                                                   const std::string& service,
                                                   GatewayConfig& config) {
  config::ServiceKeys keys(lab, service);
  std::vector<config::ConfigError> errors;
  const auto key_path = [&](const char* key) { return "services." + service + "." + key; };
  const std::string driver = keys.String("driver", "labsim");
  if (driver == "labsim") {
    config.driver = DriverKind::kLabsim;
  } else if (driver == "replay") {
    config.driver = DriverKind::kReplay;
  } else {
    errors.push_back({lab.path.string(),
                      key_path("driver"),
                      "expected \"labsim\" or \"replay\", got \"" + driver + "\"",
                      0});
  }
  const std::string replay = keys.String("replay_file", "");
  if (!replay.empty()) config.replay_file = lab.Resolve(replay);
  if (config.driver == DriverKind::kReplay) {
    std::error_code ec;
    if (replay.empty()) {
      errors.push_back(
          {lab.path.string(), key_path("replay_file"), "required when driver = \"replay\"", 0});
    } else if (!std::filesystem::is_regular_file(config.replay_file, ec)) {
      errors.push_back({lab.path.string(),
                        key_path("replay_file"),
                        "no such file: " + config.replay_file.string(),
                        0});
    }
  }
  config.replay_realtime = keys.Bool("replay_realtime", true);
  config.replay_wait_for_reader_s =
      keys.Number("replay_wait_for_reader_s", config.replay_wait_for_reader_s, 0.0, 3600.0);
  if (keys.Has("raw_log_file")) {
    keys.Known({"raw_log_file"});
    keys.Error("raw_log_file",
               "no longer exists: the recorder keeps every unit's CameraRaw (add "
               "[services.recorder], docs/recording.md)");
  }
  config.thresholds.min_intensity =
      static_cast<int>(keys.Int("min_intensity", config.thresholds.min_intensity, 0, 16));
  config.thresholds.saturation_level =
      static_cast<int>(keys.Int("saturation_level", config.thresholds.saturation_level, 1, 16));
  config.nominal_principal_distance_su = keys.Number(
      "nominal_principal_distance_su", config.nominal_principal_distance_su, 100.0, 1.0e6);
  keys.RejectUnknownKeys();
  errors.insert(errors.begin(), keys.errors().begin(), keys.errors().end());
  return errors;
}

std::vector<config::ConfigError> CheckCameraGatewayConfig(const config::LabConfig& lab) {
  GatewayConfig config;
  return ReadGatewayConfig(lab, "camera_gateway", config);
}

}  // namespace lvt::camera_gateway
