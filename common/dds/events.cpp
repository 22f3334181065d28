#include "dds/events.h"

namespace lvt::dds {

std::string_view EventKindName(EventKind kind) {
  switch (kind) {
    case EventKind::kDeadlineMissed:
      return "deadline_missed";
    case EventKind::kLivelinessChanged:
      return "liveliness_changed";
    case EventKind::kLivelinessLost:
      return "liveliness_lost";
    case EventKind::kSampleLost:
      return "sample_lost";
    case EventKind::kSampleRejected:
      return "sample_rejected";
    case EventKind::kPublicationMatched:
      return "publication_matched";
    case EventKind::kSubscriptionMatched:
      return "subscription_matched";
    case EventKind::kIncompatibleQos:
      return "incompatible_qos";
  }
  return "?";
}

namespace detail {
namespace {

ListenerContext* Ctx(void* arg) { return static_cast<ListenerContext*>(arg); }

uint64_t Positive(int32_t change) { return change > 0 ? static_cast<uint64_t>(change) : 0; }

void CountMatch(EventCounters& counters, int32_t current_change) {
  if (current_change > 0) counters.matched += static_cast<uint64_t>(current_change);
  if (current_change < 0) counters.unmatched += static_cast<uint64_t>(-current_change);
  counters.current_matched += current_change;
}

void OnRequestedDeadlineMissed(dds_entity_t,
                               const dds_requested_deadline_missed_status_t s,
                               void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->deadline_missed += Positive(s.total_count_change);
  c->Deliver({EventKind::kDeadlineMissed,
              true,
              c->topic,
              s.total_count,
              s.total_count_change,
              0,
              0,
              s.last_instance_handle});
}

void OnOfferedDeadlineMissed(dds_entity_t,
                             const dds_offered_deadline_missed_status_t s,
                             void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->deadline_missed += Positive(s.total_count_change);
  c->Deliver({EventKind::kDeadlineMissed,
              false,
              c->topic,
              s.total_count,
              s.total_count_change,
              0,
              0,
              s.last_instance_handle});
}

void OnLivelinessChanged(dds_entity_t, const dds_liveliness_changed_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  // A writer whose lease expired moves from alive to not-alive (not_alive_count_change > 0);
  // a writer that leaves cleanly only drops from alive and is counted as unmatched instead.
  c->counters->liveliness_lost += Positive(s.not_alive_count_change);
  c->counters->liveliness_regained += Positive(s.alive_count_change);
  c->Deliver({EventKind::kLivelinessChanged,
              true,
              c->topic,
              s.alive_count + s.not_alive_count,
              s.alive_count_change,
              s.alive_count,
              s.not_alive_count_change,
              s.last_publication_handle});
}

void OnLivelinessLost(dds_entity_t, const dds_liveliness_lost_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->liveliness_lost += Positive(s.total_count_change);
  c->Deliver(
      {EventKind::kLivelinessLost, false, c->topic, s.total_count, s.total_count_change, 0, 0, 0});
}

void OnSampleLost(dds_entity_t, const dds_sample_lost_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->sample_lost += Positive(s.total_count_change);
  c->Deliver(
      {EventKind::kSampleLost, true, c->topic, s.total_count, s.total_count_change, 0, 0, 0});
}

void OnSampleRejected(dds_entity_t, const dds_sample_rejected_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->sample_rejected += Positive(s.total_count_change);
  c->Deliver({EventKind::kSampleRejected,
              true,
              c->topic,
              s.total_count,
              s.total_count_change,
              0,
              0,
              s.last_instance_handle});
}

void OnPublicationMatched(dds_entity_t, const dds_publication_matched_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  CountMatch(*c->counters, s.current_count_change);
  c->Deliver({EventKind::kPublicationMatched,
              false,
              c->topic,
              s.total_count,
              s.current_count_change,
              s.current_count,
              0,
              s.last_subscription_handle});
}

void OnSubscriptionMatched(dds_entity_t, const dds_subscription_matched_status_t s, void* arg) {
  ListenerContext* c = Ctx(arg);
  CountMatch(*c->counters, s.current_count_change);
  c->Deliver({EventKind::kSubscriptionMatched,
              true,
              c->topic,
              s.total_count,
              s.current_count_change,
              s.current_count,
              0,
              s.last_publication_handle});
}

void OnRequestedIncompatibleQos(dds_entity_t,
                                const dds_requested_incompatible_qos_status_t s,
                                void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->incompatible_qos += Positive(s.total_count_change);
  c->Deliver({EventKind::kIncompatibleQos,
              true,
              c->topic,
              s.total_count,
              s.total_count_change,
              s.last_policy_id,
              0,
              0});
}

void OnOfferedIncompatibleQos(dds_entity_t,
                              const dds_offered_incompatible_qos_status_t s,
                              void* arg) {
  ListenerContext* c = Ctx(arg);
  c->counters->incompatible_qos += Positive(s.total_count_change);
  c->Deliver({EventKind::kIncompatibleQos,
              false,
              c->topic,
              s.total_count,
              s.total_count_change,
              s.last_policy_id,
              0,
              0});
}

void OnDataAvailable(dds_entity_t, void* arg) {
  ListenerContext* c = Ctx(arg);
  if (c->on_data_available) c->on_data_available();
}

}  // namespace

void ListenerContext::Deliver(const Event& event) const {
  if (on_event) on_event(event);
}

// reset_on_invoke = true everywhere: the *_change fields then hold the change since the
// previous callback, which is what the counters add up.
Listener MakeReaderListener(ListenerContext* context) {
  Listener l(dds_create_listener(context));
  dds_lset_requested_deadline_missed_arg(l.get(), OnRequestedDeadlineMissed, context, true);
  dds_lset_liveliness_changed_arg(l.get(), OnLivelinessChanged, context, true);
  dds_lset_sample_lost_arg(l.get(), OnSampleLost, context, true);
  dds_lset_sample_rejected_arg(l.get(), OnSampleRejected, context, true);
  dds_lset_subscription_matched_arg(l.get(), OnSubscriptionMatched, context, true);
  dds_lset_requested_incompatible_qos_arg(l.get(), OnRequestedIncompatibleQos, context, true);
  if (context->on_data_available) {
    dds_lset_data_available_arg(l.get(), OnDataAvailable, context, true);
  }
  return l;
}

Listener MakeWriterListener(ListenerContext* context) {
  Listener l(dds_create_listener(context));
  dds_lset_offered_deadline_missed_arg(l.get(), OnOfferedDeadlineMissed, context, true);
  dds_lset_liveliness_lost_arg(l.get(), OnLivelinessLost, context, true);
  dds_lset_publication_matched_arg(l.get(), OnPublicationMatched, context, true);
  dds_lset_offered_incompatible_qos_arg(l.get(), OnOfferedIncompatibleQos, context, true);
  return l;
}

}  // namespace detail
}  // namespace lvt::dds
