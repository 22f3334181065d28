// ServiceStatus helpers shared by common/runtime (publishing) and `lvt status` / the
// launcher (monitoring). The topic is TRANSIENT_LOCAL with a liveliness lease (QosProfile::
// kStatus), so a monitor started at any time sees every live instance, and a service that
// dies without a word turns NOT_ALIVE_NO_WRITERS within its lease.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "dds/entities.h"
#include "dds/topics.h"

namespace lvt::dds {

struct ServiceIdentity {
  std::string service;      // e.g. "camera-gateway" (<= 32 chars)
  int32_t instance_id = 0;  // unit id for per-unit services, 0 otherwise
  std::string version;      // <= 32 chars
  std::string config_hash;  // <= 64 chars
};

std::string_view ServiceStateName(lvt_ServiceState state);

class ServiceStatusPublisher {
 public:
  // lease_s: liveliness lease of the status writer; a killed service is seen gone by
  // monitors within about this time. status_rate_hz: how often the caller will Publish
  // (sets the DEADLINE; 0 = none).
  ServiceStatusPublisher(const Participant& participant,
                         ServiceIdentity identity,
                         double lease_s = 1.0,
                         double status_rate_hz = 0.0,
                         EventOptions events = {});
  // Writes the state with host, pid, times and heartbeat filled in. A too-long message is
  // cut to the bound with "..." (a status must still be published); a too-long identity is
  // refused at construction.
  Status Publish(lvt_ServiceState state, std::string_view message);
  const ServiceIdentity& identity() const { return identity_; }
  const Writer<lvt_ServiceStatus>& writer() const { return writer_; }

 private:
  ServiceIdentity identity_;
  Topic<lvt_ServiceStatus> topic_;
  Writer<lvt_ServiceStatus> writer_;
  lvt_ServiceStatus sample_{};
};

// One service instance as a monitor knows it: its newest status and whether its writer is
// alive (instance ALIVE) or gone (NOT_ALIVE_NO_WRITERS / DISPOSED).
struct ServiceStatusEntry {
  std::string service;
  int32_t instance_id = 0;
  lvt_ServiceState state = lvt_SERVICE_STARTING;
  std::string message;
  std::string version;
  std::string config_hash;
  std::string host;
  int32_t pid = 0;
  int64_t t_started_ns = 0;
  int64_t t_ns = 0;
  uint64_t heartbeat = 0;
  bool alive = false;
};

class ServiceStatusMonitor {
 public:
  explicit ServiceStatusMonitor(const Participant& participant, EventOptions events = {});
  // Folds new samples and instance-state changes into the table; call periodically.
  Status Poll();
  // Every instance ever seen (sorted by service, instance), alive or not.
  std::vector<ServiceStatusEntry> Entries() const;
  // Only the live ones.
  std::vector<ServiceStatusEntry> Alive() const;
  // Polls until `predicate(Entries())` holds or timeout; returns whether it held.
  template <typename Predicate>
  bool WaitUntil(Predicate predicate, std::chrono::nanoseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      Poll();
      if (predicate(Entries())) return true;
      if (std::chrono::steady_clock::now() >= deadline) return false;
      reader_.WaitForData(std::chrono::milliseconds(20));
    }
  }
  const Reader<lvt_ServiceStatus>& reader() const { return reader_; }

 private:
  Topic<lvt_ServiceStatus> topic_;
  Reader<lvt_ServiceStatus> reader_;
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, int32_t>, ServiceStatusEntry> entries_;
};

}  // namespace lvt::dds
