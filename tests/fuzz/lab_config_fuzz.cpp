// libFuzzer target for the lab config (common/config/lab_config.h, docs/configuration.md): any
// text goes to lvt::config::ParseLabConfig, which must give a usable config or errors naming
// file, key and line, never throw or crash. For a usable config every service's own reader of
// [services.<name>] runs as `lvt check-config` runs it (CheckTrackerConfig, CheckLabsimConfig
// with the virtual lab's [sim], CheckCameraGatewayConfig, CheckMirrorControllerConfig,
// CheckRecorderConfig), each of which must also only return errors.
// Built by tests/fuzz/CMakeLists.txt (-DLVT_FUZZ=ON); run with tests/fuzz/run.sh lab_config.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "config/lab_config.h"
#include "gateway_options.h"
#include "labsim_options.h"
#include "mirror_controller_options.h"
#include "recorder_options.h"
#include "tracker_options.h"

volatile std::uint64_t lvt_lab_config_fuzz_sink = 0;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace config = lvt::config;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // The shipped labs' folder (deploy/labs), so "../cyclonedds/loopback.xml" resolves as it does
  // for them and the seeds are usable configs.
  const config::ConfigResult result =
      config::ParseLabConfig(text, "fuzz-lab.toml", LVT_FUZZ_LAB_FOLDER);
  std::uint64_t touched = result.errors.size();
  if (!result.usable()) {
    if (result.errors.empty()) {
      std::fprintf(stderr, "ParseLabConfig: not usable yet no error\n");
      std::abort();
    }
    touched += result.ErrorText().size();
    lvt_lab_config_fuzz_sink = touched;
    return 0;
  }
  const config::LabConfig& lab = *result.config;
  touched += lab.units.size() + lab.bodies.size() + lab.services.size();
  using Check = std::vector<config::ConfigError> (*)(const config::LabConfig&);
  for (const Check check : {Check{lvt::tracker::CheckTrackerConfig},
                            Check{lvt::labsim::CheckLabsimConfig},
                            Check{lvt::camera_gateway::CheckCameraGatewayConfig},
                            Check{lvt::mirror_controller::CheckMirrorControllerConfig},
                            Check{lvt::recorder::CheckRecorderConfig}}) {
    for (const config::ConfigError& e : check(lab)) touched += e.ToString().size();
  }
  lvt_lab_config_fuzz_sink = touched;
  return 0;
}
