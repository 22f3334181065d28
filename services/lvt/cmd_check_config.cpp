// `lvt check-config LAB.toml`: every check a lab's services would make of its config at start,
// without starting any: the lab file itself (config::LoadLabConfig), the processes `lvt up`
// would launch (their executables found), each service's own [services.<name>] keys (unknown
// keys refused, naming the nearest known one) and the virtual lab's [sim]. Prints every error
// with file, key and line; exits 0 when there is none, else kExitConfig (78).
#include <functional>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "calibrator_options.h"
#include "command_registry.h"
#include "config/lab_config.h"
#include "config/toml_access.h"
#include "gateway_options.h"
#include "labsim_options.h"
#include "mirror_controller_options.h"
#include "own_folder.h"
#include "recorder_options.h"
#include "runtime/service.h"
#include "runtime/supervisor.h"
#include "tracker_options.h"

namespace {

using ServiceCheck =
    std::function<std::vector<lvt::config::ConfigError>(const lvt::config::LabConfig&)>;

// The services whose own keys can be checked here, by the name of their [services.*] section.
const std::map<std::string, ServiceCheck>& ServiceChecks() {
  static const std::map<std::string, ServiceCheck> kChecks = {
      {"calibrator", lvt::calibrator::CheckCalibratorConfig},
      {"camera_gateway", lvt::camera_gateway::CheckCameraGatewayConfig},
      {"labsim", lvt::labsim::CheckLabsimConfig},
      {"mirror_controller", lvt::mirror_controller::CheckMirrorControllerConfig},
      {"recorder", lvt::recorder::CheckRecorderConfig},
      {"tracker", lvt::tracker::CheckTrackerConfig},
  };
  return kChecks;
}

struct CheckConfigOptions {
  std::string config;
  std::string bin_dir;
};

int RunCheckConfig(const CheckConfigOptions& options) {
  namespace config = lvt::config;
  const config::ConfigResult loaded = config::LoadLabConfig(options.config);
  if (!loaded.usable()) {
    std::cerr << loaded.ErrorText() << "\n"
              << options.config << ": " << loaded.errors.size()
              << " error(s) in the lab file; fix them and run lvt check-config again\n";
    return lvt::runtime::kExitConfig;
  }
  const config::LabConfig& lab = *loaded.config;
  std::vector<config::ConfigError> errors;
  lvt::runtime::LaunchOverrides overrides;
  overrides.bin_dir =
      options.bin_dir.empty() ? lvt::cli::OwnFolder() : std::filesystem::path(options.bin_dir);
  const lvt::runtime::LaunchPlan plan = lvt::runtime::PlanLaunch(lab, overrides);
  errors.insert(errors.end(), plan.errors.begin(), plan.errors.end());
  std::vector<std::string> checked;
  for (const auto& [name, check] : ServiceChecks()) {
    // The virtual lab's [sim] is checked whenever the file has one, even if no labsim runs
    // (`lvt demo` and `lvt sim` read it too).
    const bool has_sim = name == "labsim" && !config::SimTable(lab).empty();
    if (lab.FindService(name) == nullptr && !has_sim) continue;
    const std::vector<config::ConfigError> found = check(lab);
    errors.insert(errors.end(), found.begin(), found.end());
    checked.push_back(name);
  }
  for (const config::ConfigError& e : errors) std::cerr << e.ToString() << "\n";
  if (!errors.empty()) {
    std::cerr << options.config << ": " << errors.size()
              << " error(s); the services would refuse to start\n";
    return lvt::runtime::kExitConfig;
  }
  std::cout << options.config << ": ok (" << lab.units.size() << " unit(s), " << lab.bodies.size()
            << " bod" << (lab.bodies.size() == 1 ? "y" : "ies") << ", " << plan.processes.size()
            << " process(es) to launch; service keys checked:";
  for (const std::string& name : checked) std::cout << " " << name;
  std::cout << ")\n";
  return 0;
}

}  // namespace

LVT_REGISTER_COMMAND(check_config, [](CLI::App& app) {
  app.description("check a lab config as every service would at start, without starting any");
  auto options = std::make_shared<CheckConfigOptions>();
  app.add_option("config", options->config, "lab config file (TOML)")->required();
  app.add_option("--bin-dir",
                 options->bin_dir,
                 "where service executables are looked up first (default: lvt's own folder)");
  return [options] { return RunCheckConfig(*options); };
});
