// lvt-labsim: the virtual lab as a service (docs/virtual-lab.md). Reads the lab config's [sim]
// truth, then publishes the hardware topics at wall-clock rate ([services.labsim] realtime =
// true, the demo) or as fast as it can (--lockstep, for tests and batch runs).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>

#include "config/lab_config.h"
#include "labsim.h"
#include "labsim_options.h"
#include "runtime/number_option.h"
#include "runtime/service.h"

namespace {

struct Options {
  double duration_s = 0.0;  // 0 = until stopped
  bool lockstep = false;
  std::string scenario;
  std::int64_t seed = -1;
};

lvt::runtime::ServiceInfo LabsimInfo() {
  lvt::runtime::ServiceInfo info;
  info.name = "labsim";
  info.description = "the virtual lab: simulated cameras, mirrors and rig";
  return info;
}

}  // namespace

int main(int argc, char** argv) {
  auto options = std::make_shared<Options>();
  return lvt::runtime::RunService(
      argc,
      argv,
      LabsimInfo(),
      [options](CLI::App& app) {
        app.add_option("--duration-s",
                       options->duration_s,
                       "stop after this much sim time (0: run until stopped)")
            ->check(lvt::runtime::NumberIn(
                0.0, 1e7, "give the sim time in seconds, e.g. 20 (0: run until stopped)"));
        app.add_flag("--lockstep",
                     options->lockstep,
                     "run as fast as possible instead of at wall-clock rate");
        app.add_option("--scenario", options->scenario, "override [sim.subject] scenario")
            ->check(CLI::IsMember(std::vector<std::string>(lvt::labsim::ScenarioNames().begin(),
                                                           lvt::labsim::ScenarioNames().end())));
        app.add_option("--seed", options->seed, "override [sim] seed")
            ->check(lvt::runtime::IntegerIn(0, INT64_MAX, "give a seed >= 0, e.g. 1"));
      },
      [options](lvt::runtime::ServiceContext& ctx) {
        // [services.labsim] scenario / seed / realtime and [sim]; the command line wins.
        lvt::labsim::LabsimOverrides overrides;
        overrides.scenario = options->scenario;
        if (options->seed >= 0) overrides.seed = options->seed;
        overrides.lockstep = options->lockstep;
        lvt::labsim::LabsimConfig config =
            lvt::labsim::ReadLabsimConfig(ctx.lab(), ctx.name(), overrides);
        if (!config.usable()) {
          for (const auto& e : config.errors) ctx.log().error("{}", e.ToString());
          return lvt::runtime::kExitConfig;
        }
        const bool realtime = config.realtime;
        lvt::labsim::LabSimOptions sim_options;
        for (const auto& unit : ctx.lab().units)
          sim_options.encoder_rate_hz[unit.id] = unit.encoder_rate_hz;
        const std::int64_t start_ns = lvt::runtime::LabClockNs();
        if (realtime) sim_options.clock_offset_ns = start_ns;
        lvt::labsim::LabSim sim(ctx.participant(), config.spec, sim_options);
        ctx.SetRunning(std::string(realtime ? "real time" : "lockstep") + ", scenario " +
                       config.spec.subject.scenario);
        const std::int64_t end_ns = options->duration_s > 0.0
                                        ? static_cast<std::int64_t>(options->duration_s * 1e9)
                                        : INT64_MAX;
        if (realtime) {
          // Sleep until the next sample is due (at most 1 ms, to take commands promptly).
          const auto until_next_event = [&] {
            const std::int64_t wait = start_ns + sim.next_event_ns() - lvt::runtime::LabClockNs();
            return std::chrono::nanoseconds(std::clamp<std::int64_t>(wait, 0, 1'000'000));
          };
          while (!ctx.WaitFor(until_next_event())) {
            // Whole physics steps only: the lab steps past its target, and nothing may leave
            // before its time on the lab clock.
            const std::int64_t now = std::min(lvt::runtime::LabClockNs() - start_ns, end_ns);
            sim.AdvanceTo(now - now % sim.lab().physics_step_ns());
            if (now >= end_ns) break;
          }
        } else {
          std::int64_t t = 0;
          while (t < end_ns && !ctx.WaitFor(std::chrono::nanoseconds(0))) {
            t = std::min(end_ns, t + 5000000);
            sim.AdvanceTo(t);
          }
        }
        const auto& c = sim.counters();
        ctx.log().info(
            "stopped at sim time {:.3f} s: {} frames, {} encoder samples, {} truths, {} servo and "
            "{} rig "
            "commands ({} rejected), {} write errors",
            static_cast<double>(sim.now_ns()) * 1e-9,
            c.frames,
            c.encoder_samples,
            c.truths,
            c.servo_commands,
            c.rig_commands,
            c.rejected_commands,
            c.write_errors);
        return lvt::runtime::kExitOk;
      });
}
