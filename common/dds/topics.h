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

#define LVT_DDS_TOPIC(type, topic_name, profile)                                     \
  template <>                                                                        \
  struct TopicTraits<lvt_##type> {                                                   \
    static constexpr const char* kName = topic_name;                                 \
    static constexpr QosProfile kProfile = QosProfile::profile;                      \
    static const dds_topic_descriptor_t* Descriptor() { return &lvt_##type##_desc; } \
  }

// lvt level
LVT_DDS_TOPIC(CameraFrame, "CameraFrame", kSensorStream);
LVT_DDS_TOPIC(MirrorState, "MirrorState", kSensorStream);
LVT_DDS_TOPIC(MirrorCommand, "MirrorCommand", kCommand);
LVT_DDS_TOPIC(Markers3D, "Markers3D", kSensorStream);
LVT_DDS_TOPIC(RigidBodyPose, "RigidBodyPose", kSensorStream);
LVT_DDS_TOPIC(UnitCalibration, "UnitCalibration", kDurableState);
LVT_DDS_TOPIC(ServiceStatus, "ServiceStatus", kStatus);
// hardware level (the virtual lab or drivers)
LVT_DDS_TOPIC(CameraRaw, "CameraRaw", kSensorStream);
LVT_DDS_TOPIC(EncoderSample, "EncoderSample", kSensorStream);
LVT_DDS_TOPIC(ServoCommand, "ServoCommand", kCommand);
LVT_DDS_TOPIC(RigCommand, "RigCommand", kCommand);
LVT_DDS_TOPIC(RigState, "RigState", kDurableState);
LVT_DDS_TOPIC(GroundTruth, "GroundTruth", kSensorStream);

#undef LVT_DDS_TOPIC

}  // namespace lvt::dds
