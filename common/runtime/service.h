// RunService(): everything a Large Volume TRACK service process needs before and after its
// own work, so that a service's main.cpp is a few lines (STYLE: "a library plus a tiny main"):
//
//   int main(int argc, char** argv) {
//     return lvt::runtime::RunService(argc, argv, {.name = "tracker", .per_unit = false},
//         [](lvt::runtime::ServiceContext& ctx) {
//           Tracker tracker(ctx.lab(), ...);           // set up DDS entities etc.
//           ctx.SetRunning("tracking");                // READY=1, ServiceStatus RUNNING
//           while (!ctx.WaitFor(std::chrono::milliseconds(10))) tracker.Step();
//           return 0;
//         });
//   }
//
// In order: signal handling (SIGTERM/SIGINT/SIGHUP -> shutdown token), the common command
// line (--config, --instance, --name, --log-level, --domain, plus the service's own options),
// loading and validating the lab config (exit 78 = EX_CONFIG with the file and key named),
// logging, the Prometheus exposer, CYCLONEDDS_URI from the lab's profile, systemd
// notifications and the watchdog, and the status reports (ServiceStatus) of the service.
#pragma once

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config/lab_config.h"
#include "dds/events.h"
#include "runtime/shutdown.h"

namespace CLI {
class App;
}

namespace lvt::dds {
class Participant;
class ServiceStatusPublisher;
}  // namespace lvt::dds

namespace prometheus {
class Registry;
}

namespace lvt::runtime {

class MetricsServer;
class SystemdNotifier;

// Exit codes (sysexits.h): a unit file can say RestartPreventExitStatus=78 so that systemd,
// like `lvt up`, does not restart a service whose configuration is wrong.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 64;   // EX_USAGE: bad command line
inline constexpr int kExitConfig = 78;  // EX_CONFIG: the lab config was refused

// Mirrors lvt::ServiceState in idl/lvt/service.idl (same order), without the DDS types.
enum class ServiceState { kStarting, kRunning, kDegraded, kStopping, kFailed };
const char* ToString(ServiceState state);

struct ServiceStatusReport {
  std::string service;
  int instance_id = 0;
  ServiceState state = ServiceState::kStarting;
  std::string message;
  std::string version;
  std::string config_hash;
  std::string host;
  int pid = 0;
  std::int64_t t_started_ns = 0;  // lab clock (CLOCK_REALTIME), ns
  std::int64_t t_ns = 0;          // lab clock, ns: when this report was made
  std::uint64_t heartbeat = 0;    // +1 per report
};

// Receives every status report (state changes and the periodic heartbeat). The DDS
// ServiceStatus writer is the first such listener; tests may add their own.
using StatusListener = std::function<void(const ServiceStatusReport&)>;

struct ServiceInfo {
  std::string name;         // default [services.<name>] section and ServiceStatus.service
  std::string description;  // --help text
  bool per_unit = false;    // --instance must be a [[unit]] id
  std::string version;      // ServiceStatus.version; empty = the project version (CMake)
  // Period of the heartbeat status report (ServiceStatus, sd_notify watchdog check).
  std::chrono::milliseconds status_period{1000};
  // Liveliness lease of the ServiceStatus writer: a killed service is seen gone by
  // `lvt status` and other monitors within about this time.
  double status_lease_s = 1.0;
};

class ServiceContext {
 public:
  ~ServiceContext();
  ServiceContext(const ServiceContext&) = delete;
  ServiceContext& operator=(const ServiceContext&) = delete;

  const std::string& name() const { return name_; }
  int instance() const { return instance_; }
  const config::LabConfig& lab() const { return lab_; }
  // The unit this instance serves; nullptr for services that are not per unit.
  const config::UnitConfig* unit() const { return unit_; }
  // [services.<name>]; nullptr when the file has no such section (all defaults).
  const config::ServiceSection* section() const { return lab_.FindService(name_); }
  // The DDS domain: --domain if given, else lab.dds_domain.
  int dds_domain() const { return dds_domain_; }

  spdlog::logger& log() { return *logger_; }
  std::shared_ptr<spdlog::logger> shared_logger() const { return logger_; }
  prometheus::Registry& metrics();
  int metrics_port() const;
  ShutdownToken& shutdown() { return shutdown_; }

  // Waits on the shutdown token; true when the service should stop. Counts as a heartbeat for
  // the systemd watchdog, so a loop built on it keeps the watchdog fed while it runs.
  bool WaitFor(std::chrono::nanoseconds timeout);
  // Marks the main loop alive for the watchdog (for loops that block elsewhere, e.g. on DDS).
  void Heartbeat();

  // State changes: reported to the status listeners, to systemd (STATUS=, and READY=1 the
  // first time the service reaches RUNNING or DEGRADED) and to the log.
  void SetState(ServiceState state, const std::string& message);
  void SetRunning(const std::string& message) { SetState(ServiceState::kRunning, message); }
  void SetDegraded(const std::string& message) { SetState(ServiceState::kDegraded, message); }
  ServiceState state() const;

  // Adds a listener and immediately gives it the current report.
  void AddStatusListener(StatusListener listener);
  ServiceStatusReport CurrentStatus() const;

  // The service's DDS participant, in dds_domain(); its profile is CYCLONEDDS_URI if set, else
  // lab.cyclonedds_profile, else the project's loopback profile (never Cyclone's default).
  // ServiceStatus is published on it.
  const dds::Participant& participant() const { return *participant_; }

  // EventOptions for a reader or writer on `topic`: every status event is counted in
  // lvt_dds_status_events_total{topic,event} and logged (at most once per 5 s per topic and
  // kind, with the count since); `extra` is called too, e.g. to drop a stale unit.
  dds::EventOptions DdsEvents(const std::string& topic, dds::EventHook extra = nullptr);

  // Counts a DDS status event (deadline_missed, liveliness_changed, sample_lost,
  // sample_rejected, publication_matched, subscription_matched, ...) in the metric
  // lvt_dds_status_events_total{topic, event}. Thread-safe; callable from DDS listeners.
  void CountDdsEvent(const std::string& topic, const std::string& event);

 private:
  friend class ServiceStartup;  // RunService's stages (service.cpp)
  ServiceContext(ShutdownToken& shutdown, config::LabConfig lab);
  void Report();
  void LogDdsEvent(const std::string& topic, const dds::Event& event);
  void StatusLoop();
  void StartBackground(std::chrono::milliseconds status_period);
  void StopBackground();

  struct Metrics;
  ShutdownToken& shutdown_;
  config::LabConfig lab_;
  std::string name_;
  int instance_ = 0;
  const config::UnitConfig* unit_ = nullptr;
  int dds_domain_ = 0;
  std::shared_ptr<spdlog::logger> logger_;
  std::unique_ptr<MetricsServer> metrics_server_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<SystemdNotifier> notifier_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::ServiceStatusPublisher> status_publisher_;

  mutable std::mutex mutex_;
  ServiceStatusReport status_;
  std::vector<StatusListener> listeners_;
  bool ready_sent_ = false;
  bool stopping_sent_ = false;
  std::atomic<std::int64_t> last_heartbeat_ns_{0};

  std::chrono::milliseconds status_period_{1000};
  ShutdownToken background_stop_;
  std::thread background_;
};

// Runs a service process; returns the exit code for main(). `add_options` may add the
// service's own command-line options (called before parsing); `run` does the work and returns
// the exit code. Exceptions from `run` are logged, reported as FAILED and give exit code 1.
int RunService(int argc,
               char** argv,
               const ServiceInfo& info,
               const std::function<void(CLI::App&)>& add_options,
               const std::function<int(ServiceContext&)>& run);

inline int RunService(int argc,
                      char** argv,
                      const ServiceInfo& info,
                      const std::function<int(ServiceContext&)>& run) {
  return RunService(argc, argv, info, nullptr, run);
}

// Lab clock: CLOCK_REALTIME in ns (every host of a lab runs NTP/PTP; docs/operations.md).
std::int64_t LabClockNs();

}  // namespace lvt::runtime
