// The mirror controller's options and its unit's [[unit]] drive (docs/mirror-controller.md
// "Configuration"), read without DDS: the service and `lvt check-config` read the same keys
// with the same checks.
#pragma once

#include <string>
#include <vector>

#include "config/config_error.h"
#include "config/lab_config.h"
#include "controller.h"

namespace lvt::mirror_controller {

// Everything the service needs, read and checked at start.
struct ServiceConfig {
  int unit_id = 0;
  double encoder_rate_hz = 1000.0;
  ControllerParams params;
  DriveLimits limits;
  bool use_calibration = true;  // the [[unit]] lvt_calibration file and UnitCalibration samples
};

// Reads [services.<service_name>] and the unit's [[unit]] into `out`. Every problem (wrong
// type, out of range, unknown start_mode, unknown key, invalid drive limits) is returned,
// naming file and key.
std::vector<config::ConfigError> ReadServiceConfig(const config::LabConfig& lab,
                                                   const config::UnitConfig& unit,
                                                   const std::string& service_name,
                                                   ServiceConfig& out);

// Every problem of [services.mirror_controller] with every [[unit]], as the controllers would
// refuse them at start (a problem of the section is listed once, not once per unit).
std::vector<config::ConfigError> CheckMirrorControllerConfig(const config::LabConfig& lab);

}  // namespace lvt::mirror_controller
