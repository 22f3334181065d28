// LabsimDriver: the virtual lab's camera (lvt-labsim) as a CameraDriver. Reads CameraRaw of
// one unit over DDS. A topic filter on unit_id keeps other units' frames out of the reader's
// cache (so its history and status events concern this unit only); the key is checked again
// on every sample, which costs nothing and keeps a misbehaving filter from mixing units.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "camera_driver.h"
#include "camera_raw_sample.h"
#include "dds/entities.h"
#include "dds/topics.h"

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
  static bool FilterUnit(const void* sample, void* arg);
  std::unique_ptr<int> unit_id_;  // stable address: the topic filter's argument
  dds::Topic<lvt_CameraRaw> topic_;
  dds::Reader<lvt_CameraRaw> reader_;
  std::uint64_t other_unit_ = 0;
};

}  // namespace lvt::camera_gateway
