#include "dds/service_status.h"

#include <unistd.h>

#include "dds/sample_util.h"

namespace lvt::dds {

std::string_view ServiceStateName(lvt_ServiceState state) {
  switch (state) {
    case lvt_SERVICE_STARTING:
      return "STARTING";
    case lvt_SERVICE_RUNNING:
      return "RUNNING";
    case lvt_SERVICE_DEGRADED:
      return "DEGRADED";
    case lvt_SERVICE_STOPPING:
      return "STOPPING";
    case lvt_SERVICE_FAILED:
      return "FAILED";
  }
  return "UNKNOWN";
}

namespace {

QosOptions StatusQos(double lease_s, double rate_hz) {
  QosOptions q;
  q.liveliness_lease_s = lease_s;
  q.rate_hz = rate_hz;
  return q;
}

void ThrowIfBad(const Status& s, std::string_view field) {
  if (!s.ok())
    throw Error(
        Status::Error(s.code(), "ServiceStatus." + std::string(field) + ": " + s.message()));
}

}  // namespace

ServiceStatusPublisher::ServiceStatusPublisher(const Participant& participant,
                                               ServiceIdentity identity,
                                               double lease_s,
                                               double status_rate_hz,
                                               EventOptions events)
    : identity_(std::move(identity)),
      topic_(participant),
      writer_(participant, topic_, StatusQos(lease_s, status_rate_hz), std::move(events)) {
  ThrowIfBad(SetString(sample_.service, identity_.service), "service");
  ThrowIfBad(SetString(sample_.version, identity_.version), "version");
  ThrowIfBad(SetString(sample_.config_hash, identity_.config_hash), "config_hash");
  sample_.instance_id = identity_.instance_id;
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::string_view host_view(host);
  (void)SetString(sample_.host, host_view.substr(0, sizeof sample_.host - 1));
  sample_.pid = static_cast<int32_t>(getpid());
  sample_.t_started_ns = dds_time();
}

Status ServiceStatusPublisher::Publish(lvt_ServiceState state, std::string_view message) {
  sample_.state = state;
  constexpr size_t kMax = sizeof(sample_.message) - 1;
  if (message.size() > kMax) {
    std::string cut(message.substr(0, kMax - 3));
    cut += "...";
    (void)SetString(sample_.message, cut);
  } else {
    (void)SetString(sample_.message, message);
  }
  sample_.t_ns = dds_time();
  ++sample_.heartbeat;
  return writer_.Write(sample_);
}

ServiceStatusMonitor::ServiceStatusMonitor(const Participant& participant, EventOptions events)
    : topic_(participant),
      // Deep enough that one Poll sees every instance at once; KEEP_LAST(1) per instance
      // keeps only the newest status of each.
      reader_(participant, topic_, QosOptions{}, std::move(events)) {}

Status ServiceStatusMonitor::Poll() {
  // read, not take: the cache stays the table of instances, so the instance state of a
  // service whose writer died is updated in place by Cyclone.
  Status status;
  // Every read returns all samples of the cache (read and unread, one per instance with
  // KEEP_LAST(1)), so one pass sees the whole table.
  LoanedSamples<lvt_ServiceStatus> samples = reader_.Read(256, &status);
  if (!status.ok()) return status;
  std::lock_guard lock(mutex_);
  for (const auto& s : samples) {
    const std::string service(GetString(s.data.service));
    auto& e = entries_[{service, s.data.instance_id}];
    e.service = service;
    e.instance_id = s.data.instance_id;
    if (s.valid()) {
      e.state = s.data.state;
      e.message = std::string(GetString(s.data.message));
      e.version = std::string(GetString(s.data.version));
      e.config_hash = std::string(GetString(s.data.config_hash));
      e.host = std::string(GetString(s.data.host));
      e.pid = s.data.pid;
      e.t_started_ns = s.data.t_started_ns;
      e.t_ns = s.data.t_ns;
      e.heartbeat = s.data.heartbeat;
    }
    e.alive = s.alive();
  }
  return Status::Ok();
}

std::vector<ServiceStatusEntry> ServiceStatusMonitor::Entries() const {
  std::lock_guard lock(mutex_);
  std::vector<ServiceStatusEntry> out;
  for (const auto& [key, e] : entries_) out.push_back(e);
  return out;
}

std::vector<ServiceStatusEntry> ServiceStatusMonitor::Alive() const {
  std::vector<ServiceStatusEntry> out;
  for (auto& e : Entries()) {
    if (e.alive) out.push_back(std::move(e));
  }
  return out;
}

}  // namespace lvt::dds
