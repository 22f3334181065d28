#include "dds/qos.h"

#include <cassert>
#include <cmath>

namespace lvt::dds {
namespace {

constexpr int64_t kDefaultLeaseNs = DDS_SECS(1);
// A reliable writer blocks at most this long when a KEEP_ALL reader is full before
// dds_write returns DDS_RETCODE_TIMEOUT.
constexpr int64_t kMaxBlockingNs = DDS_MSECS(100);

int32_t DefaultDepth(QosProfile profile) {
  switch (profile) {
    case QosProfile::kSensorStream:
      return 32;
    case QosProfile::kCommand:
      return 8;
    case QosProfile::kDurableState:
    case QosProfile::kStatus:
      return 1;
  }
  return 1;
}

int64_t LeaseNs(QosProfile profile, const QosOptions& options) {
  if (options.liveliness_lease_s > 0.0) {
    return static_cast<int64_t>(std::llround(options.liveliness_lease_s * 1e9));
  }
  return profile == QosProfile::kDurableState ? DDS_INFINITY : kDefaultLeaseNs;
}

Qos MakeCommon(QosProfile profile, const QosOptions& options) {
  assert(options.deadline_periods > 0.0);
  Qos qos(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, kMaxBlockingNs);
  const int32_t depth = options.history_depth > 0 ? options.history_depth : DefaultDepth(profile);
  if (options.keep_all) {
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
  } else {
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, depth);
  }
  const bool durable = profile == QosProfile::kDurableState || profile == QosProfile::kStatus;
  dds_qset_durability(qos.get(),
                      durable ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (const int64_t deadline = DeadlineNs(options); deadline > 0) {
    dds_qset_deadline(qos.get(), deadline);
  }
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, LeaseNs(profile, options));
  return qos;
}

}  // namespace

std::string_view ProfileName(QosProfile profile) {
  switch (profile) {
    case QosProfile::kSensorStream:
      return "sensor-stream";
    case QosProfile::kCommand:
      return "command";
    case QosProfile::kDurableState:
      return "durable-state";
    case QosProfile::kStatus:
      return "status";
  }
  return "?";
}

int64_t DeadlineNs(const QosOptions& options) {
  if (!(options.rate_hz > 0.0)) return 0;
  return static_cast<int64_t>(std::llround(options.deadline_periods * 1e9 / options.rate_hz));
}

// A sensor-stream writer keeps more than its readers: its history is what a datagram lost on
// the way (a receiver's socket buffer full while its process waited for a core) is sent
// again from. 32 samples are 32 ms of a 1 kHz stream; on a loaded 2-core machine the recorder
// saw longer stalls and the samples were gone, and Cyclone reports the resulting GAP to the
// reader as nothing at all (not SAMPLE_LOST). 256 is a quarter of a second at 1 kHz, ~400 KB
// per CameraFrame key. History is not matched between writer and reader (no RxO), so the
// readers keep 32.
constexpr int32_t kSensorWriterDepth = 256;

Qos MakeWriterQos(QosProfile profile, const QosOptions& options) {
  QosOptions writer_options = options;
  if (profile == QosProfile::kSensorStream && options.history_depth == 0 && !options.keep_all)
    writer_options.history_depth = kSensorWriterDepth;
  Qos qos = MakeCommon(profile, writer_options);
  // A writer that disappears (crash, SIGKILL, clean exit) leaves its instances
  // NOT_ALIVE_NO_WRITERS rather than DISPOSED: "the producer is gone" is not "the unit was
  // removed" (STACK-NOTES). Services dispose explicitly when a unit is really retired.
  dds_qset_writer_data_lifecycle(qos.get(), false);
  return qos;
}

Qos MakeReaderQos(QosProfile profile, const QosOptions& options) {
  Qos qos = MakeCommon(profile, options);
  // Requested-vs-offered: a reader matches writers whose lease is <= the requested one, and
  // liveliness loss is detected from the WRITER's offered lease. Requesting infinity lets a
  // reader match a writer configured with any lease without losing detection.
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  return qos;
}

}  // namespace lvt::dds
