// `lvt up LAB.toml`: run every service of a lab as child processes of this one, for demos,
// development and integration tests; production runs the same programs under systemd
// (docs/operations.md). The rules for which processes start are in runtime/supervisor.h.
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "command_registry.h"
#include "config/lab_config.h"
#include "own_folder.h"
#include "runtime/number_option.h"
#include "runtime/service.h"
#include "runtime/supervisor.h"

LVT_REGISTER_COMMAND(up, [](CLI::App& app) {
  app.description(
      "start every service a lab config names, restart those that die, stop all on Ctrl-C or "
      "SIGTERM");
  struct Options {
    std::string config;
    int domain = -1;
    std::string log_level;
    std::vector<std::string> only;
    std::string bin_dir;
    int grace_ms = 5000;
    int restart_delay_ms = 100;
    int max_restarts = 5;
    bool dry_run = false;
  };
  auto options = std::make_shared<Options>();
  app.add_option("config", options->config, "lab config file (TOML)")->required();
  app.add_option("--domain", options->domain, "DDS domain for every service (overrides the lab's)")
      ->check(lvt::runtime::IntegerIn(0, lvt::config::kMaxDomainId, "give a DDS domain id"));
  app.add_option("--log-level", options->log_level, "log level for every service")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--only", options->only, "start only these services (repeatable)");
  app.add_option("--bin-dir",
                 options->bin_dir,
                 "where service executables are looked up first (default: lvt's own folder)");
  app.add_option("--grace-ms", options->grace_ms, "SIGTERM to SIGKILL grace period")
      ->check(lvt::runtime::IntegerIn(0, 600000, "give milliseconds, e.g. the default 5000"));
  app.add_option("--restart-delay-ms",
                 options->restart_delay_ms,
                 "first restart delay; it doubles per failure up to 5 s")
      ->check(lvt::runtime::IntegerIn(0, 60000, "give milliseconds, e.g. the default 100"));
  app.add_option("--max-restarts",
                 options->max_restarts,
                 "consecutive failures after which a service is given up")
      ->check(lvt::runtime::IntegerIn(0, 1000, "give a count, e.g. the default 5"));
  app.add_flag("--dry-run", options->dry_run, "print the command of every process and exit");
  return [options] {
    namespace rt = lvt::runtime;
    const lvt::config::ConfigResult loaded = lvt::config::LoadLabConfig(options->config);
    if (!loaded.usable()) {
      std::cerr << loaded.ErrorText() << "\nlvt up: refusing to start: the lab config has errors\n";
      return rt::kExitConfig;
    }
    rt::LaunchOverrides overrides;
    overrides.bin_dir =
        options->bin_dir.empty() ? lvt::cli::OwnFolder() : std::filesystem::path(options->bin_dir);
    if (options->domain >= 0) overrides.dds_domain = options->domain;
    overrides.log_level = options->log_level;
    overrides.only = options->only;
    const rt::LaunchPlan plan = rt::PlanLaunch(*loaded.config, overrides);
    if (!plan.usable()) {
      for (const lvt::config::ConfigError& error : plan.errors)
        std::cerr << error.ToString() << "\n";
      std::cerr << "lvt up: refusing to start\n";
      return rt::kExitConfig;
    }
    if (options->dry_run) {
      for (const rt::ProcessSpec& spec : plan.processes) {
        std::cout << spec.tag() << ": " << spec.executable;
        for (const std::string& arg : spec.args) std::cout << ' ' << arg;
        std::cout << "\n";
      }
      return 0;
    }
    rt::SupervisorOptions supervisor;
    supervisor.grace = std::chrono::milliseconds(options->grace_ms);
    supervisor.restart_delay = std::chrono::milliseconds(options->restart_delay_ms);
    supervisor.max_restarts = options->max_restarts;
    supervisor.output_fd = STDERR_FILENO;
    return rt::Supervise(plan.processes, supervisor);
  };
});
