// The virtual lab service's configuration, readable without DDS (lvt check-config): its
// [services.labsim] keys and the [sim] truth they select.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "config/config_error.h"
#include "config/lab_config.h"
#include "sim/spec.h"

namespace lvt::labsim {

// The subject scenarios (sim.subject.scenario), and "walk" for the walker as lvt demo says it.
const std::vector<std::string_view>& ScenarioNames();

// What the command line may override ([services.labsim] and [sim] otherwise).
struct LabsimOverrides {
  std::string scenario;              // empty: the config's
  std::optional<std::int64_t> seed;  // unset: the config's
  bool lockstep = false;             // run as fast as possible
};

struct LabsimConfig {
  sim::LabSpec spec;
  bool realtime = true;
  std::vector<config::ConfigError> errors;
  bool usable() const { return errors.empty(); }
};

// [services.labsim] scenario / seed / realtime (unknown keys refused), then the [sim] truth
// with those choices; the overrides win over the file.
LabsimConfig ReadLabsimConfig(const config::LabConfig& lab,
                              std::string_view service_name,
                              const LabsimOverrides& overrides = {});

// Every error ReadLabsimConfig would refuse the service's start with.
std::vector<config::ConfigError> CheckLabsimConfig(const config::LabConfig& lab);

}  // namespace lvt::labsim
