// lvt-camera-gateway: camera-gateway@U (docs/camera-gateway.md). One instance per [[unit]]
// (--instance = unit id): raw frames from the configured driver, corrected with the unit's
// internal calibration, published as CameraFrame.
#include <chrono>
#include <memory>

#include "gateway.h"
#include "labsim_driver.h"
#include "replay_driver.h"
#include "runtime/service.h"

namespace {

lvt::runtime::ServiceInfo GatewayInfo() {
  lvt::runtime::ServiceInfo info;
  info.name = "camera_gateway";
  info.description = "camera-gateway@U: raw camera frames -> corrected CameraFrame";
  info.per_unit = true;
  return info;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace lvt::camera_gateway;
  return lvt::runtime::RunService(argc, argv, GatewayInfo(), [](lvt::runtime::ServiceContext& ctx) {
    GatewayConfig config;
    const auto errors = ReadGatewayConfig(ctx.lab(), ctx.name(), config);
    for (const auto& e : errors) ctx.log().error("{}", e.ToString());
    if (!errors.empty()) return lvt::runtime::kExitConfig;
    const lvt::config::UnitConfig& unit = *ctx.unit();

    std::unique_ptr<CameraDriver> driver;
    if (config.driver == DriverKind::kReplay) {
      ReplayOptions replay_options;
      replay_options.unit_id = unit.id;
      replay_options.realtime = config.replay_realtime;
      for (const lvt::config::UnitConfig& u : ctx.lab().units)
        replay_options.lab_unit_ids.push_back(u.id);
      auto replay = std::make_unique<ReplayDriver>(config.replay_file, replay_options);
      if (!replay->open_status().ok) {
        ctx.log().error(
            "services.{}.replay_file: {}", ctx.name(), replay->open_status().ToString());
        return lvt::runtime::kExitConfig;
      }
      driver = std::move(replay);
    } else {
      driver =
          std::make_unique<LabsimDriver>(ctx.participant(), unit.id, ctx.DdsEvents("CameraRaw"));
    }

    GatewayEnvironment env;
    env.metrics = &ctx.metrics();
    env.log = &ctx.log();
    env.dds_events = [&ctx](const std::string& topic) { return ctx.DdsEvents(topic); };
    env.on_state = [&ctx](bool degraded, const std::string& message) {
      if (degraded) {
        ctx.SetDegraded(message);
      } else {
        ctx.SetRunning(message);
      }
    };
    for (const lvt::config::UnitConfig& u : ctx.lab().units) env.lab_unit_ids.push_back(u.id);
    Gateway gateway(ctx.participant(), unit, config, std::move(driver), env);
    const StartCalibration start = gateway.LoadCalibrationFile(unit);
    if (!start.error.empty()) {
      ctx.log().error("{}: {}", ctx.lab().path.string(), start.error);
      return lvt::runtime::kExitConfig;
    }
    if (!start.from_file) ctx.log().warn("unit {}: running uncorrected: {}", unit.id, start.note);
    if (config.driver == DriverKind::kReplay && config.replay_wait_for_reader_s > 0.0) {
      // In slices, so a stop request is served while waiting.
      const auto until = std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::duration<double>(config.replay_wait_for_reader_s));
      while (!gateway.WaitForReader(std::chrono::milliseconds(100))) {
        if (ctx.WaitFor(std::chrono::nanoseconds(0))) return lvt::runtime::kExitOk;
        if (std::chrono::steady_clock::now() >= until) {
          ctx.log().warn("no CameraFrame reader after {} s; replaying anyway",
                         config.replay_wait_for_reader_s);
          break;
        }
      }
    }
    // Step() blocks in the driver for at most 10 ms, so shutdown and the watchdog are served
    // at least 100 times a second.
    while (!ctx.WaitFor(std::chrono::nanoseconds(0))) {
      gateway.Step(std::chrono::milliseconds(10));
      if (gateway.driver_finished()) {
        gateway.Flush(std::chrono::seconds(2));
        const auto& c = gateway.counters();
        ctx.log().info("replay finished: {} frames published, {} refused, {} bad messages",
                       c.frames_published,
                       c.frames_rejected,
                       gateway.driver().bad_input());
        return lvt::runtime::kExitOk;
      }
    }
    const auto& c = gateway.counters();
    ctx.log().info("stopped: {} frames published, {} refused, {} input deadline misses",
                   c.frames_published,
                   c.frames_rejected,
                   c.input_deadline_misses);
    return lvt::runtime::kExitOk;
  });
}
