#include "labsim_options.h"

#include "sim/spec_toml.h"

namespace lvt::labsim {

const std::vector<std::string_view>& ScenarioNames() {
  static const std::vector<std::string_view> kNames = {
      "walk", "walker", "runner", "sprinter", "blind-walk", "static-structure", "none"};
  return kNames;
}

LabsimConfig ReadLabsimConfig(const config::LabConfig& lab,
                              std::string_view service_name,
                              const LabsimOverrides& overrides) {
  LabsimConfig out;
  config::ServiceKeys keys(lab, service_name);
  sim::SpecOverrides spec_overrides;
  spec_overrides.scenario = keys.OneOf("scenario", "", ScenarioNames());
  if (!overrides.scenario.empty()) spec_overrides.scenario = overrides.scenario;
  if (spec_overrides.scenario == "walk") spec_overrides.scenario = "walker";
  std::int64_t seed = keys.Int("seed", -1, 0, INT64_MAX);
  if (overrides.seed) seed = *overrides.seed;
  if (seed >= 0) spec_overrides.seed = static_cast<std::uint64_t>(seed);
  out.realtime = keys.Bool("realtime", true) && !overrides.lockstep;
  keys.RejectUnknownKeys();
  out.errors = keys.errors();
  if (!out.errors.empty()) return out;
  sim::LabSpecResult spec = sim::LabSpecFromConfig(lab, spec_overrides);
  out.errors = std::move(spec.errors);
  out.spec = std::move(spec.spec);
  return out;
}

std::vector<config::ConfigError> CheckLabsimConfig(const config::LabConfig& lab) {
  return ReadLabsimConfig(lab, "labsim").errors;
}

}  // namespace lvt::labsim
