// DDS status events (deadline missed, liveliness, sample lost/rejected, matched, incompatible
// QoS) as counters and callbacks. The runtime feeds the counters to prometheus; this layer
// does not link it (docs/dds.md).
#pragma once

#include <dds/dds.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace lvt::dds {

enum class EventKind {
  kDeadlineMissed,       // reader: requested deadline missed; writer: offered deadline missed
  kLivelinessChanged,    // reader: a matched writer became alive or not alive
  kLivelinessLost,       // writer: this writer failed to assert liveliness in its lease
  kSampleLost,           // reader: a sample never reached the history
  kSampleRejected,       // reader: a sample was refused (resource limits)
  kPublicationMatched,   // writer: a reader matched or unmatched
  kSubscriptionMatched,  // reader: a writer matched or unmatched
  kIncompatibleQos,      // either side: an endpoint of the topic could not match on QoS
};

std::string_view EventKindName(EventKind kind);

// One event, as delivered to a hook. Valid only during the call.
struct Event {
  EventKind kind;
  bool on_reader;              // true: reader side, false: writer side
  std::string_view topic;      // topic name
  uint32_t total_count;        // Cyclone's cumulative count for this status
  int32_t total_count_change;  // change since the previous callback of this kind
  // kLivelinessChanged: alive writers; k*Matched: current matches; otherwise 0.
  uint32_t current_count;
  // kLivelinessChanged: change of the not-alive writer count (> 0: a writer was lost).
  int32_t not_alive_count_change;
  // kDeadlineMissed / kSampleRejected: the instance concerned; matched/liveliness: the peer.
  dds_instance_handle_t handle;
};

// Cumulative counters of one endpoint (or shared by several: pass the same pointer).
// Plain atomics so a metrics exporter can read them from any thread.
struct EventCounters {
  std::atomic<uint64_t> deadline_missed{0};
  std::atomic<uint64_t> liveliness_lost{0};      // reader: writers seen lost; writer: own losses
  std::atomic<uint64_t> liveliness_regained{0};  // reader: writers seen (again) alive
  std::atomic<uint64_t> sample_lost{0};
  std::atomic<uint64_t> sample_rejected{0};
  std::atomic<uint64_t> matched{0};    // matches made (publication or subscription)
  std::atomic<uint64_t> unmatched{0};  // matches ended
  std::atomic<uint64_t> incompatible_qos{0};
  std::atomic<int64_t> current_matched{0};  // peers matched now
};

using EventHook = std::function<void(const Event&)>;

// What a reader or writer reports to. Hooks run on a Cyclone listener thread: keep them
// short, never delete the entity from inside them.
struct EventOptions {
  std::shared_ptr<EventCounters> counters;  // null: the endpoint makes its own
  EventHook on_event;                       // optional
  std::function<void()> on_data_available;  // readers only, optional
};

namespace detail {

// Lives at a stable address for as long as the entity, which Cyclone's listener arg needs.
struct ListenerContext {
  std::string topic;
  std::shared_ptr<EventCounters> counters;
  EventHook on_event;
  std::function<void()> on_data_available;
  void Deliver(const Event& event) const;
};

struct ListenerDeleter {
  void operator()(dds_listener_t* listener) const { dds_delete_listener(listener); }
};
using Listener = std::unique_ptr<dds_listener_t, ListenerDeleter>;

Listener MakeReaderListener(ListenerContext* context);
Listener MakeWriterListener(ListenerContext* context);

}  // namespace detail
}  // namespace lvt::dds
