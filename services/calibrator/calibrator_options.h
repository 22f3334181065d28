// [services.calibrator] (docs/calibrator.md, "Configuration"), readable without DDS so that
// `lvt check-config` checks it: the plan file, the output folder and what to do when done.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "config/config_error.h"
#include "config/lab_config.h"

namespace lvt::calibrator {

struct CalibratorConfig {
  std::filesystem::path plan;        // empty: serve the latest published calibration only
  std::filesystem::path output_dir;  // the versioned calibration folders
  bool exit_when_done = false;       // `lvt calibrate`: stop once the plan's result is written
  bool republish_latest = true;
};

// Paths are resolved against the lab config's folder; the command line's win (non-empty).
std::vector<config::ConfigError> ReadCalibratorConfig(const config::LabConfig& lab,
                                                      const std::string& service_name,
                                                      CalibratorConfig& out);
std::vector<config::ConfigError> CheckCalibratorConfig(const config::LabConfig& lab);

}  // namespace lvt::calibrator
