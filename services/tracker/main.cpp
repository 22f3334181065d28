// lvt-tracker: the lab's tracker (docs/tracker.md). All logic is in TrackerService /
// TrackerCore; this only runs it under lvt::runtime.
#include <chrono>

#include "runtime/service.h"
#include "tracker_service.h"

int main(int argc, char** argv) {
  lvt::runtime::ServiceInfo info;
  info.name = "tracker";
  info.description = "groups camera frames across units, triangulates markers, solves rigid bodies";
  return lvt::runtime::RunService(argc, argv, info, [](lvt::runtime::ServiceContext& ctx) {
    std::vector<lvt::config::ConfigError> errors;
    const lvt::tracker::TrackerServiceOptions options =
        lvt::tracker::LoadTrackerServiceOptions(ctx.lab(), errors);
    if (!errors.empty()) {
      for (const auto& e : errors) ctx.log().error("{}", e.ToString());
      return lvt::runtime::kExitConfig;
    }
    lvt::tracker::TrackerService service(ctx, options);
    const int calibrated = service.LoadCalibrationFiles();
    const int units = static_cast<int>(ctx.lab().units.size());
    const std::string message = std::to_string(calibrated) + " of " + std::to_string(units) +
                                " units calibrated from files, " +
                                std::to_string(ctx.lab().bodies.size()) + " bodies";
    if (calibrated < units)
      ctx.SetDegraded(message);
    else
      ctx.SetRunning(message);
    while (!ctx.WaitFor(std::chrono::nanoseconds(0))) service.Step(std::chrono::milliseconds(1));
    ctx.log().info("stopped: {} instants published, {} frames, bad input {}",
                   service.published(),
                   service.core().counters().frames,
                   service.core().counters().bad_input());
    return lvt::runtime::kExitOk;
  });
}
