// The QoS of every topic, in one place (STYLE: services never hand-roll QoS). Four named
// profiles; a topic's profile is part of its contract (common/dds/topics.h, docs/topics.md).
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string_view>

namespace lvt::dds {

enum class QosProfile {
  // Periodic measurements (CameraFrame, MirrorState, CameraRaw, EncoderSample, Markers3D,
  // RigidBodyPose, GroundTruth): reliable on the wire (the recorder must lose nothing),
  // KEEP_LAST so a slow reader never blocks a writer, volatile, DEADLINE from the rate,
  // AUTOMATIC liveliness so a dead producer is noticed within the lease.
  kSensorStream,
  // Orders (MirrorCommand, ServoCommand, RigCommand): reliable, a short KEEP_LAST history
  // per key, volatile (a stale order must not be replayed to a controller started later).
  kCommand,
  // Durable state (UnitCalibration): reliable, TRANSIENT_LOCAL, KEEP_LAST(1): a reader
  // started later gets the newest sample per key from the live writer.
  kDurableState,
  // ServiceStatus: durable like kDurableState plus a liveliness lease, so `lvt status`
  // started at any time sees every live instance, and a killed service turns
  // NOT_ALIVE_NO_WRITERS within the lease.
  kStatus,
};

std::string_view ProfileName(QosProfile profile);

struct QosOptions {
  // Nominal publication rate of the topic (per key), Hz; > 0 sets a DEADLINE of
  // deadline_periods / rate_hz on both writer and reader. 0 = no deadline.
  double rate_hz = 0.0;
  // Slack of the deadline in periods. 1.5 tolerates scheduling jitter of half a period and
  // still reports a stopped writer within two periods (issue 2 acceptance).
  double deadline_periods = 1.5;
  // KEEP_LAST depth; 0 = the profile's default (sensor 32, command 8, durable/status 1).
  int32_t history_depth = 0;
  // KEEP_ALL instead of KEEP_LAST: for a lossless reader (the recorder). Combined with
  // RELIABLE this throttles the writer when the reader falls behind.
  bool keep_all = false;
  // AUTOMATIC liveliness lease, s; 0 = the profile's default (1 s for sensor, command and
  // status; infinite for durable state, whose writer may legitimately be idle).
  double liveliness_lease_s = 0.0;
};

struct QosDeleter {
  void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDeleter>;

// Reader and writer QoS are built by the same function so the offered and requested sides
// of one profile always match (an incompatible pair would silently never connect).
Qos MakeWriterQos(QosProfile profile, const QosOptions& options = {});
Qos MakeReaderQos(QosProfile profile, const QosOptions& options = {});

// Deadline for a rate as used by the profiles, ns (0 when rate_hz <= 0).
int64_t DeadlineNs(const QosOptions& options);

}  // namespace lvt::dds
