// lvt-mirror-controller --config LAB.toml --instance UNIT: the mirror controller of one unit
// (docs/mirror-controller.md). The logic is mirror_controller_core / _service; this file only
// runs it under lvt::runtime.
#include <chrono>
#include <string>
#include <vector>

#include "mirror_controller_service.h"
#include "runtime/service.h"

int main(int argc, char** argv) {
  lvt::runtime::ServiceInfo info;
  info.name = "mirror_controller";
  info.description = "mirror controller of one camera/mirror unit (thesis 6.1.4)";
  info.per_unit = true;
  return lvt::runtime::RunService(argc, argv, info, [](lvt::runtime::ServiceContext& ctx) {
    lvt::mirror_controller::ServiceConfig config;
    const std::vector<lvt::config::ConfigError> errors =
        lvt::mirror_controller::ReadServiceConfig(ctx.lab(), *ctx.unit(), ctx.name(), config);
    if (!errors.empty()) {
      for (const auto& e : errors) ctx.log().critical("config error: {}", e.ToString());
      return lvt::runtime::kExitConfig;
    }
    lvt::mirror_controller::MirrorControllerService service(ctx, config);
    ctx.log().info("unit {}: {}; start mode {}",
                   config.unit_id,
                   service.LoadCalibrationFile(*ctx.unit()),
                   lvt::mirror_controller::ToString(config.params.start_mode));
    ctx.SetRunning(std::string("mode ") +
                   lvt::mirror_controller::ToString(config.params.start_mode));
    while (!ctx.WaitFor(std::chrono::nanoseconds(0))) {
      service.WaitForInput(std::chrono::milliseconds(2));
      service.Step();
    }
    return lvt::runtime::kExitOk;
  });
}
