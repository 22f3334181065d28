// The process supervisor behind `lvt up LAB.toml`: starts every service the lab config
// names as a child process, tags each output line with [service@instance], restarts a child
// that dies the way systemd's Restart=on-failure would (with a growing delay and a start
// limit), and on SIGTERM/SIGINT stops them all: SIGTERM to each child's process group, then
// SIGKILL after a grace period. Production runs the same programs under systemd units; this is
// for demos, development and integration tests (docs/operations.md).
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "config/lab_config.h"

namespace lvt::runtime {

struct ProcessSpec {
  std::string service;
  int instance = 0;
  std::string executable;         // absolute path
  std::vector<std::string> args;  // argv[1..]
  config::RestartPolicy restart = config::RestartPolicy::kOnFailure;

  std::string tag() const { return service + "@" + std::to_string(instance); }
};

struct LaunchOverrides {
  std::filesystem::path bin_dir;  // where service executables are looked up first
  std::optional<int> dds_domain;  // passed as --domain to every child
  std::string log_level;          // passed as --log-level when not empty
  std::vector<std::string> only;  // when not empty: start only these services
};

struct LaunchPlan {
  std::vector<ProcessSpec> processes;
  std::vector<config::ConfigError> errors;
  bool usable() const { return errors.empty() && !processes.empty(); }
};

// Which processes a lab runs (docs/configuration.md, "[services.<name>]"): one per enabled
// [services.X] section, or one per [[unit]] when per_unit = true (instance = unit id), or
// `instances` of them numbered 0..N-1. The executable is `command` (a path relative to the
// config file, or a name looked up in bin_dir then PATH), else the first of X, lvt-X, and the
// same with '-' and '_' swapped, found in bin_dir then PATH.
LaunchPlan PlanLaunch(const config::LabConfig& lab, const LaunchOverrides& overrides);

struct SupervisorOptions {
  std::chrono::milliseconds grace{5000};              // SIGTERM -> SIGKILL
  std::chrono::milliseconds restart_delay{100};       // first restart (systemd RestartSec)
  std::chrono::milliseconds max_restart_delay{5000};  // the delay doubles up to this
  std::chrono::milliseconds healthy_after{10000};     // a run this long resets the backoff
  int max_restarts = 5;  // consecutive failed runs after which a service is given up
  int output_fd = 2;     // where tagged child output and the supervisor's own lines go
};

// Runs until every child has stopped: returns 0 after a requested stop (SIGTERM, SIGINT,
// SIGHUP) or when all children exited with 0, 1 otherwise. Precondition: the calling process
// has no other threads (signals are taken synchronously with a signalfd, which only works
// when no other thread can receive them).
int Supervise(const std::vector<ProcessSpec>& processes, const SupervisorOptions& options);

}  // namespace lvt::runtime
