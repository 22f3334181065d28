// The topic contract in code: for every IDL type, its topic name, type descriptor and QoS
// profile. docs/topics.md tables the same facts (with rates, writers and readers); keep the
// two in step.
#pragma once

#include "dds/entities.h"
#include "dds/qos.h"
#include "lvt/calibration.h"
#include "lvt/camera.h"
#include "lvt/mirror.h"
#include "lvt/rig.h"
#include "lvt/service.h"
#include "lvt/sim.h"
#include "lvt/tracking.h"

namespace lvt::dds {

// The one list of topics: X(type, topic name, QoS profile). Hardware-level topics (the virtual
// lab or drivers) follow the lvt-level ones.
#define LVT_DDS_TOPICS(X)                              \
  X(CameraFrame, "CameraFrame", kSensorStream)         \
  X(MirrorState, "MirrorState", kSensorStream)         \
  X(MirrorCommand, "MirrorCommand", kCommand)          \
  X(Markers3D, "Markers3D", kSensorStream)             \
  X(RigidBodyPose, "RigidBodyPose", kSensorStream)     \
  X(UnitCalibration, "UnitCalibration", kDurableState) \
  X(ServiceStatus, "ServiceStatus", kStatus)           \
  X(CameraRaw, "CameraRaw", kSensorStream)             \
  X(EncoderSample, "EncoderSample", kSensorStream)     \
  X(ServoCommand, "ServoCommand", kCommand)            \
  X(RigCommand, "RigCommand", kCommand)                \
  X(RigState, "RigState", kDurableState)               \
  X(GroundTruth, "GroundTruth", kSensorStream)

#define LVT_DDS_TOPIC_TRAITS(type, topic_name, profile)                              \
  template <>                                                                        \
  struct TopicTraits<lvt_##type> {                                                   \
    static constexpr const char* kName = topic_name;                                 \
    static constexpr QosProfile kProfile = QosProfile::profile;                      \
    static const dds_topic_descriptor_t* Descriptor() { return &lvt_##type##_desc; } \
  };
LVT_DDS_TOPICS(LVT_DDS_TOPIC_TRAITS)
#undef LVT_DDS_TOPIC_TRAITS

// Calls `fn.template operator()<T>()` for every topic type, in the order of LVT_DDS_TOPICS:
// for code that handles every topic alike (the recorder, replay).
template <typename Fn>
void ForEachTopicType(Fn&& fn) {
#define LVT_DDS_TOPIC_VISIT(type, topic_name, profile) fn.template operator()<lvt_##type>();
  LVT_DDS_TOPICS(LVT_DDS_TOPIC_VISIT)
#undef LVT_DDS_TOPIC_VISIT
}

}  // namespace lvt::dds
