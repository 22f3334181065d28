#include "runtime/service.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <map>
#include <optional>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/security.h"
#include "dds/service_status.h"
#include "runtime/logging.h"
#include "runtime/metrics.h"
#include "runtime/number_option.h"
#include "runtime/systemd_notify.h"

#ifndef LVT_PROJECT_VERSION
#error "LVT_PROJECT_VERSION must be defined by common/runtime/CMakeLists.txt"
#endif

namespace lvt::runtime {

const char* ToString(ServiceState state) {
  switch (state) {
    case ServiceState::kStarting:
      return "STARTING";
    case ServiceState::kRunning:
      return "RUNNING";
    case ServiceState::kDegraded:
      return "DEGRADED";
    case ServiceState::kStopping:
      return "STOPPING";
    case ServiceState::kFailed:
      return "FAILED";
  }
  return "UNKNOWN";
}

std::int64_t LabClockNs() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

// ServiceState is lvt_ServiceState without the DDS types: same values, same order.
static_assert(static_cast<int>(ServiceState::kStarting) == lvt_SERVICE_STARTING);
static_assert(static_cast<int>(ServiceState::kRunning) == lvt_SERVICE_RUNNING);
static_assert(static_cast<int>(ServiceState::kDegraded) == lvt_SERVICE_DEGRADED);
static_assert(static_cast<int>(ServiceState::kStopping) == lvt_SERVICE_STOPPING);
static_assert(static_cast<int>(ServiceState::kFailed) == lvt_SERVICE_FAILED);

namespace {

std::int64_t MonotonicNs() {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

// Log lines counted by level; the logger exists before the metrics do (config errors are
// logged before there is an exposer), so the counters are attached once they exist.
struct LogCounters {
  std::array<std::atomic<prometheus::Counter*>, spdlog::level::n_levels> by_level{};
};

std::string HostName() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "unknown";
  return name;
}

}  // namespace

struct ServiceContext::Metrics {
  prometheus::Family<prometheus::Counter>* dds_events = nullptr;
  prometheus::Gauge* state = nullptr;
  prometheus::Counter* status_reports = nullptr;
  prometheus::Counter* watchdog_pings = nullptr;
  std::mutex dds_mutex;
  std::map<std::pair<std::string, std::string>, prometheus::Counter*> dds_counters;
  // Rate limit of DDS event log lines: last time logged and events since, per topic and kind.
  struct LogState {
    std::int64_t last_logged_ns = 0;
    std::uint64_t since = 0;
  };
  std::map<std::pair<std::string, std::string>, LogState> dds_log;
};

ServiceContext::ServiceContext(ShutdownToken& shutdown, config::LabConfig lab)
    : shutdown_(shutdown), lab_(std::move(lab)) {}

ServiceContext::~ServiceContext() { StopBackground(); }

prometheus::Registry& ServiceContext::metrics() { return metrics_server_->registry(); }

int ServiceContext::metrics_port() const { return metrics_server_->port(); }

bool ServiceContext::WaitFor(std::chrono::nanoseconds timeout) {
  Heartbeat();
  const bool stop = shutdown_.WaitFor(timeout);
  Heartbeat();
  return stop;
}

void ServiceContext::Heartbeat() {
  last_heartbeat_ns_.store(MonotonicNs(), std::memory_order_relaxed);
}

ServiceState ServiceContext::state() const {
  std::lock_guard lock(mutex_);
  return status_.state;
}

ServiceStatusReport ServiceContext::CurrentStatus() const {
  std::lock_guard lock(mutex_);
  return status_;
}

void ServiceContext::AddStatusListener(StatusListener listener) {
  std::lock_guard lock(mutex_);
  listener(status_);
  listeners_.push_back(std::move(listener));
}

void ServiceContext::SetState(ServiceState state, const std::string& message) {
  bool send_ready = false;
  bool send_stopping = false;
  {
    std::lock_guard lock(mutex_);
    const bool changed = state != status_.state || message != status_.message;
    status_.state = state;
    status_.message = message;
    if (!ready_sent_ && (state == ServiceState::kRunning || state == ServiceState::kDegraded)) {
      ready_sent_ = send_ready = true;
    }
    if (!stopping_sent_ && (state == ServiceState::kStopping || state == ServiceState::kFailed)) {
      stopping_sent_ = send_stopping = true;
    }
    if (!changed && !send_ready && !send_stopping) return;
  }
  const std::string text = std::string(ToString(state)) + ": " + message;
  if (send_ready) {
    notifier_->Ready(text);
  } else if (send_stopping) {
    notifier_->Stopping(text);
  } else {
    notifier_->Status(text);
  }
  if (metrics_ && metrics_->state) metrics_->state->Set(static_cast<double>(state));
  if (state == ServiceState::kFailed) {
    logger_->error("state {}", text);
  } else if (state == ServiceState::kDegraded) {
    logger_->warn("state {}", text);
  } else {
    logger_->info("state {}", text);
  }
  Report();
}

void ServiceContext::Report() {
  std::vector<StatusListener> listeners;
  ServiceStatusReport report;
  {
    std::lock_guard lock(mutex_);
    status_.t_ns = LabClockNs();
    ++status_.heartbeat;
    report = status_;
    listeners = listeners_;
  }
  if (metrics_ && metrics_->status_reports) metrics_->status_reports->Increment();
  for (const StatusListener& listener : listeners) {
    try {
      listener(report);
    } catch (const std::exception& e) {
      logger_->error("status listener failed: {}", e.what());
    }
  }
}

void ServiceContext::CountDdsEvent(const std::string& topic, const std::string& event) {
  if (!metrics_ || metrics_->dds_events == nullptr) return;
  prometheus::Counter* counter = nullptr;
  {
    std::lock_guard lock(metrics_->dds_mutex);
    auto& slot = metrics_->dds_counters[{topic, event}];
    if (slot == nullptr) slot = &metrics_->dds_events->Add({{"topic", topic}, {"event", event}});
    counter = slot;
  }
  counter->Increment();
}

dds::EventOptions ServiceContext::DdsEvents(const std::string& topic, dds::EventHook extra) {
  dds::EventOptions options;
  options.on_event = [this, topic, extra = std::move(extra)](const dds::Event& event) {
    const std::string_view kind = dds::EventKindName(event.kind);
    CountDdsEvent(topic, std::string(kind));
    LogDdsEvent(topic, event);
    if (extra) extra(event);
  };
  return options;
}

void ServiceContext::LogDdsEvent(const std::string& topic, const dds::Event& event) {
  const std::string kind(dds::EventKindName(event.kind));
  std::uint64_t since = 0;
  {
    std::lock_guard lock(metrics_->dds_mutex);
    auto& state = metrics_->dds_log[{topic, kind}];
    ++state.since;
    const std::int64_t now = MonotonicNs();
    // Bad data and missed deadlines come in bursts: one line per 5 s per topic and kind.
    if (state.last_logged_ns != 0 && now - state.last_logged_ns < 5'000'000'000) return;
    state.last_logged_ns = now;
    since = state.since;
    state.since = 0;
  }
  const bool bad =
      event.kind == dds::EventKind::kDeadlineMissed || event.kind == dds::EventKind::kSampleLost ||
      event.kind == dds::EventKind::kSampleRejected ||
      event.kind == dds::EventKind::kIncompatibleQos ||
      event.kind == dds::EventKind::kLivelinessLost ||
      (event.kind == dds::EventKind::kLivelinessChanged && event.not_alive_count_change > 0);
  logger_->log(bad ? spdlog::level::warn : spdlog::level::info,
               "DDS {} on {} ({} side): total {}, current {} ({} event(s) since the last line)",
               kind,
               topic,
               event.on_reader ? "reader" : "writer",
               event.total_count,
               event.current_count,
               since);
}

void ServiceContext::StartBackground(std::chrono::milliseconds status_period) {
  status_period_ = status_period;
  Heartbeat();
  background_ = std::thread([this] { StatusLoop(); });
}

void ServiceContext::StopBackground() {
  background_stop_.RequestStop("service exiting");
  if (background_.joinable()) background_.join();
}

void ServiceContext::StatusLoop() {
  using std::chrono::microseconds;
  using std::chrono::milliseconds;
  const std::optional<microseconds> watchdog = notifier_->watchdog_interval();
  // sd_watchdog_enabled(3): ping at half the interval so one late wake-up is not fatal.
  milliseconds tick = status_period_;
  if (watchdog) {
    tick = std::min(tick, std::chrono::duration_cast<milliseconds>(*watchdog / 2));
    tick = std::max(tick, milliseconds(1));
  }
  auto next_report = std::chrono::steady_clock::now() + status_period_;
  while (!background_stop_.WaitFor(tick)) {
    if (watchdog) {
      // Feed the watchdog only while the main loop shows life (WaitFor/Heartbeat) within one
      // interval; before READY the service is still starting and is fed unconditionally.
      const std::int64_t age_ns =
          MonotonicNs() - last_heartbeat_ns_.load(std::memory_order_relaxed);
      bool ready = false;
      {
        std::lock_guard lock(mutex_);
        ready = ready_sent_;
      }
      if (!ready ||
          age_ns < std::chrono::duration_cast<std::chrono::nanoseconds>(*watchdog).count()) {
        notifier_->Watchdog();
        if (metrics_->watchdog_pings) metrics_->watchdog_pings->Increment();
      }
    }
    if (std::chrono::steady_clock::now() >= next_report) {
      next_report += status_period_;
      Report();
    }
  }
}

// The start of a service process, stage by stage, for RunService: each stage returns an exit
// code when the process must stop there (with the reason logged), nothing when it may go on.
class ServiceStartup {
 public:
  ServiceStartup(const ServiceInfo& info, ShutdownToken& shutdown)
      : info_(info),
        shutdown_(shutdown),
        version_(info.version.empty() ? std::string(LVT_PROJECT_VERSION) : info.version),
        name_(info.name) {}

  std::optional<int> ParseCommandLine(int argc,
                                      char** argv,
                                      const std::function<void(CLI::App&)>& add_options);
  std::optional<int> LoadConfig();
  std::optional<int> StartMetrics();
  std::optional<int> StartDds();
  std::optional<int> CreateParticipant();
  int Run(const std::function<int(ServiceContext&)>& run);

 private:
  void RegisterServiceMetrics(prometheus::Registry& registry);

  const ServiceInfo& info_;
  ShutdownToken& shutdown_;
  const std::string version_;
  // Command line.
  std::string config_path_;
  int instance_ = -1;
  std::string name_;
  std::string log_level_option_;
  int domain_ = -1;

  std::shared_ptr<LogCounters> log_counters_ = std::make_shared<LogCounters>();
  std::shared_ptr<spdlog::logger> logger_;
  std::unique_ptr<ServiceContext> ctx_;
  std::string profile_;
};

std::optional<int> ServiceStartup::ParseCommandLine(
    int argc, char** argv, const std::function<void(CLI::App&)>& add_options) {
  CLI::App app{info_.description.empty() ? info_.name : info_.description, info_.name};
  app.add_option("-c,--config", config_path_, "lab config file (TOML)")->required();
  app.add_option("-i,--instance",
                 instance_,
                 info_.per_unit ? "unit id this instance serves (a [[unit]] id)"
                                : "instance number (default 0)")
      ->check(IntegerIn(0, 65535, "give a [[unit]] id of the lab config (instance 0..65535)"));
  app.add_option("--name",
                 name_,
                 "service name: selects [services.NAME] and the ServiceStatus name (default " +
                     info_.name + ")");
  app.add_option("--log-level",
                 log_level_option_,
                 "trace|debug|info|warn|error|critical|off (overrides LVT_LOG_LEVEL and the "
                 "config's log_level)");
  app.add_option("--domain", domain_, "DDS domain id (overrides lab.dds_domain)")
      ->check(IntegerIn(
          0, config::kMaxDomainId, "give a DDS domain id, or leave it out to use lab.dds_domain"));
  app.set_version_flag("--version", version_);
  if (add_options) add_options(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }

  logger_ = SetupServiceLogging(name_, spdlog::level::info, [counters = log_counters_](auto level) {
    if (prometheus::Counter* counter = counters->by_level[level].load()) counter->Increment();
  });
  // ServiceStatus.service is a string<32> (idl/lvt/service.idl).
  if (name_.empty() || name_.size() > 32) {
    logger_->critical("--name: expected 1 to 32 characters, got \"{}\"", name_);
    return kExitUsage;
  }
  if (instance_ < 0) {
    if (info_.per_unit) {
      logger_->critical(
          "{}: --instance UNIT_ID is required ({} runs once per [[unit]])", name_, name_);
      return kExitUsage;
    }
    instance_ = 0;
  }
  return std::nullopt;
}

std::optional<int> ServiceStartup::LoadConfig() {
  config::ConfigResult loaded = config::LoadLabConfig(config_path_);
  if (!loaded.usable()) {
    for (const config::ConfigError& error : loaded.errors)
      logger_->critical("config error: {}", error.ToString());
    logger_->critical("refusing to start: {} error(s) in {}", loaded.errors.size(), config_path_);
    return kExitConfig;
  }
  if (auto error = config::CheckInstance(*loaded.config, name_, instance_, info_.per_unit)) {
    logger_->critical("config error: {}", error->ToString());
    return kExitConfig;
  }
  const config::ServiceSection* section = loaded.config->FindService(name_);
  std::string bad_level;
  const auto level = ChooseLogLevel(
      log_level_option_, section ? section->log_level : std::optional<std::string>{}, &bad_level);
  if (!level) {
    logger_->critical(
        "config error: invalid log level {} (expected trace, debug, info, warn, "
        "error, critical or off)",
        bad_level);
    return kExitConfig;
  }
  logger_->set_level(*level);

  ctx_.reset(new ServiceContext(shutdown_, std::move(*loaded.config)));
  ServiceContext& ctx = *ctx_;
  ctx.name_ = name_;
  ctx.instance_ = instance_;
  ctx.unit_ = info_.per_unit ? ctx.lab_.FindUnit(instance_) : nullptr;
  ctx.dds_domain_ = domain_ >= 0 ? domain_ : ctx.lab_.dds_domain;
  ctx.logger_ = logger_;
  ctx.notifier_ = std::make_unique<SystemdNotifier>();
  ctx.status_.service = name_;
  ctx.status_.instance_id = instance_;
  ctx.status_.state = ServiceState::kStarting;
  ctx.status_.message = "starting";
  ctx.status_.version = version_;
  ctx.status_.config_hash = ctx.lab_.hash;
  ctx.status_.host = HostName();
  ctx.status_.pid = static_cast<int>(getpid());
  ctx.status_.t_started_ns = LabClockNs();

  // DDS profile: an operator's CYCLONEDDS_URI wins, else the lab's profile, else the
  // project's loopback profile (dds::ChooseProfile). The lab's profile is also exported, so
  // anything else in this process that creates a participant uses the same one.
  if (!ctx.lab_.cyclonedds_profile.empty()) {
    const std::string uri = "file://" + ctx.lab_.cyclonedds_profile.string();
    setenv("CYCLONEDDS_URI", uri.c_str(), /*overwrite=*/0);
  }
  return std::nullopt;
}

std::optional<int> ServiceStartup::StartMetrics() {
  // Metrics: instance i of a service listens on metrics_port + i, so per-unit instances on
  // one host do not collide (docs/configuration.md).
  const config::ServiceSection* section = ctx_->lab_.FindService(name_);
  const std::string metrics_address = section ? section->metrics_address : "127.0.0.1";
  const int base_port = section ? section->metrics_port : 0;
  const int port = base_port == 0 ? 0 : base_port + instance_;
  const std::string port_key = "services." + name_ + ".metrics_port";
  if (port > 65535) {
    logger_->critical("config error: {}: {}: {} + instance {} is above 65535",
                      config_path_,
                      port_key,
                      base_port,
                      instance_);
    return kExitConfig;
  }
  std::string metrics_error;
  ctx_->metrics_server_ = MetricsServer::Start(metrics_address, port, &metrics_error);
  if (!ctx_->metrics_server_) {
    // Not EX_CONFIG: a port still held by a previous instance frees up, so a restart helps.
    logger_->critical(
        "{}: {} / services.{}.metrics_address: {}", config_path_, port_key, name_, metrics_error);
    return kExitFailure;
  }
  RegisterServiceMetrics(ctx_->metrics_server_->registry());
  return std::nullopt;
}

void ServiceStartup::RegisterServiceMetrics(prometheus::Registry& registry) {
  ServiceContext& ctx = *ctx_;
  prometheus::BuildGauge()
      .Name("lvt_service_info")
      .Help("Constant 1; labels say which service, instance, version and config this is")
      .Register(registry)
      .Add({{"service", name_},
            {"lvt_instance", std::to_string(instance_)},
            {"version", version_},
            {"config_hash", ctx.lab_.hash}})
      .Set(1.0);
  prometheus::BuildGauge()
      .Name("lvt_service_start_time_seconds")
      .Help("Lab clock time the process started, seconds since the epoch")
      .Register(registry)
      .Add({})
      .Set(static_cast<double>(ctx.status_.t_started_ns) * 1e-9);
  ctx.metrics_ = std::make_unique<ServiceContext::Metrics>();
  ctx.metrics_->state =
      &prometheus::BuildGauge()
           .Name("lvt_service_state")
           .Help("ServiceState: 0 starting, 1 running, 2 degraded, 3 stopping, 4 failed")
           .Register(registry)
           .Add({});
  ctx.metrics_->status_reports = &prometheus::BuildCounter()
                                      .Name("lvt_service_status_reports_total")
                                      .Help("Status reports made (state changes and heartbeats)")
                                      .Register(registry)
                                      .Add({});
  ctx.metrics_->watchdog_pings = &prometheus::BuildCounter()
                                      .Name("lvt_systemd_watchdog_pings_total")
                                      .Help("WATCHDOG=1 notifications sent to systemd")
                                      .Register(registry)
                                      .Add({});
  ctx.metrics_->dds_events = &prometheus::BuildCounter()
                                  .Name("lvt_dds_status_events_total")
                                  .Help("DDS status events seen, by topic and event")
                                  .Register(registry);
  auto& log_family = prometheus::BuildCounter()
                         .Name("lvt_log_messages_total")
                         .Help("Log messages written, by level")
                         .Register(registry);
  for (int l = spdlog::level::trace; l < spdlog::level::off; ++l) {
    const auto lvl = static_cast<spdlog::level::level_enum>(l);
    const auto level_name = spdlog::level::to_string_view(lvl);
    log_counters_->by_level[l].store(
        &log_family.Add({{"level", std::string(level_name.data(), level_name.size())}}));
  }
}

// The participant, plain or secure (lab.security). A secure one is refused here with exit
// 78 and a message naming the identity and its files: a missing file before Cyclone sees
// it, a refused one (bad signature, expired, subject or domain not granted) after.
// Throws what a plain participant's creation throws.
std::optional<int> ServiceStartup::CreateParticipant() {
  ServiceContext& ctx = *ctx_;
  if (!ctx.lab_.security.secure) {
    ctx.participant_ = std::make_unique<dds::Participant>(ctx.dds_domain_, profile_);
    return std::nullopt;
  }
  const std::string identity = dds::IdentityName(name_, instance_, info_.per_unit);
  const dds::SecurityFiles files = dds::IdentityFiles(ctx.lab_.security.pki_dir, identity);
  if (const auto missing = dds::MissingSecurityFile(files)) {
    logger_->critical(
        "config error: {}: lab.security: secure lab, but identity {}'s {} is missing or "
        "unreadable; make it with `lvt pki issue --lab {} {}` (or `lvt pki init` for a new lab)",
        config_path_,
        identity,
        *missing,
        config_path_,
        identity);
    return kExitConfig;
  }
  try {
    ctx.participant_ = std::make_unique<dds::Participant>(ctx.dds_domain_, profile_, &files);
  } catch (const std::exception& e) {
    // Cyclone has logged its reason on stderr just above (a signature that does not verify,
    // an expired document, a subject that does not match, no grant for the domain).
    logger_->critical(
        "DDS Security refused identity {} in domain {}: {}. Its files: certificate {}, "
        "permissions {}, governance {}, CA {}. Cyclone's reason is the line above; `lvt pki "
        "check --lab {}` verifies every file against the lab CA, and `lvt pki issue --lab {} "
        "--force {}` issues it anew",
        identity,
        ctx.dds_domain_,
        e.what(),
        files.identity_certificate.string(),
        files.permissions.string(),
        files.governance.string(),
        files.identity_ca.string(),
        config_path_,
        config_path_,
        identity);
    return kExitConfig;
  }
  return std::nullopt;
}

std::optional<int> ServiceStartup::StartDds() {
  ServiceContext& ctx = *ctx_;
  profile_ = dds::ChooseProfile();
  const char* env_uri = std::getenv("CYCLONEDDS_URI");
  const std::string profile_text =
      profile_.empty() ? std::string(env_uri ? env_uri : "") : profile_;
  try {
    if (const auto refused = CreateParticipant()) return refused;
    dds::ServiceIdentity identity;
    identity.service = name_;
    identity.instance_id = instance_;
    identity.version = version_;
    identity.config_hash = ctx.lab_.hash;
    const double rate_hz =
        1000.0 / static_cast<double>(std::max<std::int64_t>(1, info_.status_period.count()));
    ctx.status_publisher_ = std::make_unique<dds::ServiceStatusPublisher>(
        *ctx.participant_, identity, info_.status_lease_s, rate_hz, ctx.DdsEvents("ServiceStatus"));
  } catch (const std::exception& e) {
    logger_->critical(
        "cannot set up DDS (domain {}, profile {}): {}", ctx.dds_domain_, profile_text, e.what());
    return kExitFailure;
  }
  dds::ServiceStatusPublisher* publisher = ctx.status_publisher_.get();
  ctx.AddStatusListener([publisher, raw_logger = logger_.get()](const ServiceStatusReport& report) {
    const dds::Status status =
        publisher->Publish(static_cast<lvt_ServiceState>(report.state), report.message);
    if (!status.ok()) raw_logger->warn("ServiceStatus not published: {}", status.message());
  });
  logger_->info("{}@{} {} starting: config {} (hash {}), DDS domain {} ({}), metrics {}",
                name_,
                instance_,
                version_,
                config_path_,
                ctx.lab_.hash,
                ctx.dds_domain_,
                profile_text,
                ctx.metrics_server_->url());
  return std::nullopt;
}

int ServiceStartup::Run(const std::function<int(ServiceContext&)>& run) {
  ServiceContext& ctx = *ctx_;
  ctx.StartBackground(info_.status_period);
  ServiceContext* raw = ctx_.get();
  ShutdownToken& shutdown = shutdown_;
  shutdown.OnStop([raw, &shutdown] { raw->SetState(ServiceState::kStopping, shutdown.reason()); });

  int rc = kExitFailure;
  try {
    rc = run(ctx);
  } catch (const std::exception& e) {
    ctx.SetState(ServiceState::kFailed, std::string("unhandled error: ") + e.what());
    rc = kExitFailure;
  } catch (...) {
    ctx.SetState(ServiceState::kFailed, "unhandled non-standard exception");
    rc = kExitFailure;
  }
  // The OnStop callback may still be about to run on the signal thread; make it a no-op.
  shutdown.RequestStop("service finished");
  if (rc != kExitOk && ctx.state() != ServiceState::kFailed) {
    ctx.SetState(ServiceState::kFailed, "exiting with code " + std::to_string(rc));
  } else if (ctx.state() != ServiceState::kStopping && ctx.state() != ServiceState::kFailed) {
    ctx.SetState(ServiceState::kStopping, "finished");
  }
  ctx.StopBackground();
  logger_->info("stopped (exit code {})", rc);
  ctx_.reset();
  return rc;
}

int RunService(int argc,
               char** argv,
               const ServiceInfo& info,
               const std::function<void(CLI::App&)>& add_options,
               const std::function<int(ServiceContext&)>& run) {
  // First, before any thread exists: SIGTERM must never hit the default action (instant
  // death without STOPPING or a clean DDS shutdown).
  ShutdownToken shutdown;
  SignalShutdown signals(shutdown);
  ServiceStartup startup(info, shutdown);
  if (auto rc = startup.ParseCommandLine(argc, argv, add_options)) return *rc;
  if (auto rc = startup.LoadConfig()) return *rc;
  if (auto rc = startup.StartMetrics()) return *rc;
  if (auto rc = startup.StartDds()) return *rc;
  return startup.Run(run);
}

}  // namespace lvt::runtime
