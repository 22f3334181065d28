// lvt-labsim: the virtual lab as a service (docs/virtual-lab.md). Reads the lab config's [sim]
// truth, then publishes the hardware topics at wall-clock rate ([services.labsim] realtime =
// true, the demo) or as fast as it can (--lockstep, for tests and batch runs).
#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>

#include "labsim.h"
#include "runtime/service.h"
#include "sim/spec_toml.h"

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
                       "stop after this much sim time (0: run until stopped)");
        app.add_flag("--lockstep",
                     options->lockstep,
                     "run as fast as possible instead of at wall-clock rate");
        app.add_option("--scenario", options->scenario, "override [sim.subject] scenario");
        app.add_option("--seed", options->seed, "override [sim] seed");
      },
      [options](lvt::runtime::ServiceContext& ctx) {
        toml::table root;
        try {
          root = toml::parse_file(ctx.lab().path.string());
        } catch (const toml::parse_error& e) {
          ctx.log().error("{}: {}", ctx.lab().path.string(), e.description());
          return lvt::runtime::kExitConfig;
        }
        // [services.labsim] scenario / seed / realtime (the shared schema's keys).
        bool realtime = true;
        if (const toml::table* section = root["services"]["labsim"].as_table()) {
          if (auto s = (*section)["scenario"].value<std::string>()) {
            if (options->scenario.empty()) options->scenario = *s == "walk" ? "walker" : *s;
          }
          if (auto seed = (*section)["seed"].value<std::int64_t>(); seed && options->seed < 0) {
            options->seed = *seed;
          }
          if (auto r = (*section)["realtime"].value<bool>()) realtime = *r;
        }
        if (options->lockstep) realtime = false;
        if (!options->scenario.empty()) {
          if (auto* sim = root["sim"].as_table()) {
            if (!(*sim)["subject"]) sim->insert("subject", toml::table{});
            if (auto* subject = (*sim)["subject"].as_table()) {
              subject->insert_or_assign("scenario", options->scenario);
            }
          }
        }
        lvt::sim::LabSpecResult spec = lvt::sim::LabSpecFromToml(root);
        if (!spec.usable()) {
          ctx.log().error("{}: {}", ctx.lab().path.string(), spec.error);
          return lvt::runtime::kExitConfig;
        }
        if (options->seed >= 0) spec.spec.seed = static_cast<std::uint64_t>(options->seed);
        lvt::labsim::LabSimOptions sim_options;
        for (const auto& unit : ctx.lab().units)
          sim_options.encoder_rate_hz[unit.id] = unit.encoder_rate_hz;
        const std::int64_t start_ns = lvt::runtime::LabClockNs();
        if (realtime) sim_options.clock_offset_ns = start_ns;
        lvt::labsim::LabSim sim(ctx.participant(), spec.spec, sim_options);
        ctx.SetRunning(std::string(realtime ? "real time" : "lockstep") + ", scenario " +
                       spec.spec.subject.scenario);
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
