// LabsimDriver: the virtual lab's camera (lvt-labsim) as a CameraDriver. Reads CameraRaw of
// one unit over DDS through a dds::UnitTopic (other units' frames never reach the reader's
// cache); the key is checked again on every sample.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "camera_driver.h"
#include "camera_raw_sample.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "dds/unit_topic.h"

namespace lvt::camera_gateway {

class LabsimDriver : public CameraDriver {
 public:
  // `events` receives the reader's DDS status events (the runtime counts and logs them).
  LabsimDriver(const dds::Participant& participant, int unit_id, dds::EventOptions events = {});

  std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) override;
  std::string Describe() const override;

  const dds::Reader<lvt_CameraRaw>& reader() const { return reader_; }
  std::uint64_t other_unit_samples() const { return other_unit_; }

 private:
  dds::UnitTopic<lvt_CameraRaw> topic_;
  dds::Reader<lvt_CameraRaw> reader_;
  std::uint64_t other_unit_ = 0;
};

}  // namespace lvt::camera_gateway
