// A lab brought up for one job by an `lvt` command (`lvt calibrate`, `lvt verify`): the lab
// config rewritten into the job's folder with only the services the job needs, run under
// `lvt up`, watched through ServiceStatus, stopped at the end. The rewritten config resolves
// every relative path, so it works from the job folder.
#pragma once

#include <toml++/toml.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/lab_config.h"
#include "dds/service_status.h"
#include "runtime/subprocess.h"

namespace lvt::cli {

struct SessionOptions {
  std::filesystem::path folder;       // the job's folder: lab.toml and logs/ go here
  std::vector<std::string> services;  // [services.X] to run; every other section is disabled
  int domain = -1;                    // -1: the lab's
  int metrics_base_port = -1;         // -1: the lab's ports; 0: ephemeral; N: N, N+10, ...
  std::optional<std::uint64_t> seed;  // the virtual lab's [sim] seed
  std::string scenario;               // the virtual lab's subject (labsim), empty: the lab's
  // Further edits of the rewritten config (a service's own keys).
  std::function<void(toml::table& root)> edit;
};

// The "deploy/..." file of the project: from the working directory (a checkout's root, as
// ./lvt is used) or beside the build tree this binary lives in (build*/bin/lvt -> ../..).
std::string ProjectFile(const std::string& relative);

// [lab.floor_frame] of `lab_table` with the floor as an LVT calibration's placements measured it
// (the "floor" of `lvt calib lvt`'s report; tracker::WithMeasuredFloor). Nothing when the lab
// has no floor frame or the report no usable floor.
void ApplyMeasuredFloor(toml::table& lab_table,
                        const config::LabConfig& lab,
                        const std::filesystem::path& lvt_report);

// The lab's file as a table to rewrite for a run elsewhere: its [lab] cyclonedds_profile made
// absolute (a relative one would not resolve from the run's folder). False with `error` naming
// the file and line when it does not parse or has no [lab].
bool ReadLabFile(const config::LabConfig& lab, toml::table& root, std::string& error);

// "20261218T191846Z": the UTC time, for a job's folder name.
std::string SessionStamp();

// Writes options.folder/lab.toml from the lab's file; false with `error` naming the problem.
bool WriteSessionConfig(const config::LabConfig& lab,
                        const SessionOptions& options,
                        std::string& error);

class LabSession {
 public:
  // Starts `lvt up` on a config WriteSessionConfig wrote (its output in <its folder>/logs/
  // lvt-up.log) and watches ServiceStatus on the config's domain.
  explicit LabSession(std::filesystem::path config_path);
  ~LabSession();
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::filesystem::path& config_path() const { return config_path_; }
  std::filesystem::path logs() const { return config_path_.parent_path() / "logs"; }
  // The services' ServiceStatus, on the session's domain.
  dds::ServiceStatusMonitor& status() { return *monitor_; }
  // Until `result` exists (true), the calibrator is gone without it (false; it was seen alive
  // and then not for 3 s: killed, crashed, refused), or `budget` passed (false). Prints each
  // new ServiceStatus message of the calibrator as "[calibrator] ..."; `each_pass` runs every
  // pass (5 ms). `calibrator_seen` says whether it ever ran.
  bool FollowCalibrator(const std::filesystem::path& result,
                        std::chrono::duration<double> budget,
                        const std::function<void()>& each_pass,
                        bool& calibrator_seen);
  // Stops `lvt up` and its services; its exit code.
  int Stop();

 private:
  std::filesystem::path config_path_;
  std::string error_;
  std::unique_ptr<runtime::Subprocess> up_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::ServiceStatusMonitor> monitor_;
  bool stopped_ = false;
};

}  // namespace lvt::cli
