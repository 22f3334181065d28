// UnitTopic<T>: a topic of a per-unit type (one with an `int32 unit_id` field) whose readers
// in this participant keep one unit's samples only. Cyclone applies a topic's filter when a
// sample arrives, before it enters a reader's cache: the other units' samples never wake the
// service, fill its history or raise its status events. A per-unit service (camera gateway,
// mirror controller) otherwise takes every unit's 1 kHz EncoderSample or frames and throws
// most away, a cost that grows with the square of the number of units.
//
// The filter must be set before the reader is created (Cyclone 0.10), which is why it is a
// topic and not a reader option. Readers should still check unit_id (cheap, and it keeps a
// broken filter from mixing units).
#pragma once

#include <memory>

#include "dds/entities.h"

namespace lvt::dds {

template <typename T>
class UnitTopic {
 public:
  UnitTopic(const Participant& participant, int unit_id)
      : unit_id_(std::make_unique<int>(unit_id)), topic_(participant) {
    const dds_return_t rc = dds_set_topic_filter_and_arg(topic_.handle(), &Keep, unit_id_.get());
    if (rc != DDS_RETCODE_OK)
      throw Error(Status::FromReturn(rc, "dds_set_topic_filter_and_arg(" + topic_.name() + ")"));
  }
  const Topic<T>& topic() const { return topic_; }
  operator const Topic<T>&() const { return topic_; }  // NOLINT: used where a Topic is taken
  int unit_id() const { return *unit_id_; }

 private:
  static bool Keep(const void* sample, void* unit_id) {
    return static_cast<const T*>(sample)->unit_id == *static_cast<const int*>(unit_id);
  }
  std::unique_ptr<int> unit_id_;  // stable address: the filter's argument
  Topic<T> topic_;
};

}  // namespace lvt::dds
