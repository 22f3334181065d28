#include "labsim_driver.h"

#include "dds/sample_util.h"
#include "dds/status.h"

namespace lvt::camera_gateway {
namespace {

// The topic must carry its filter before the reader is made (Cyclone: "set the filter
// function, and only then create the reader").
dds::Topic<lvt_CameraRaw> FilteredTopic(const dds::Participant& participant,
                                        bool (*filter)(const void*, void*),
                                        int* unit_id) {
  dds::Topic<lvt_CameraRaw> topic(participant);
  const dds_return_t rc = dds_set_topic_filter_and_arg(topic.handle(), filter, unit_id);
  if (rc != DDS_RETCODE_OK) {
    throw dds::Error(dds::Status::FromReturn(rc, "dds_set_topic_filter_and_arg(CameraRaw)"));
  }
  return topic;
}

}  // namespace

bool LabsimDriver::FilterUnit(const void* sample, void* arg) {
  return static_cast<const lvt_CameraRaw*>(sample)->unit_id == *static_cast<const int*>(arg);
}

LabsimDriver::LabsimDriver(const dds::Participant& participant,
                           int unit_id,
                           dds::EventOptions events)
    : unit_id_(std::make_unique<int>(unit_id)),
      topic_(FilteredTopic(participant, &LabsimDriver::FilterUnit, unit_id_.get())),
      reader_(participant, topic_, dds::QosOptions{}, std::move(events)) {}

std::string LabsimDriver::Describe() const {
  return "labsim (CameraRaw of unit " + std::to_string(*unit_id_) + ")";
}

std::size_t LabsimDriver::Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) {
  if (!reader_.WaitForData(timeout)) return 0;
  std::size_t added = 0;
  for (;;) {
    dds::Status status;
    const dds::LoanedSamples<lvt_CameraRaw> samples = reader_.Take(64, &status);
    if (!status.ok() || samples.empty()) break;
    for (const auto& s : samples) {
      // Invalid samples only report instance state (the writer went away): nothing to do, the
      // staleness monitor notices the silence.
      if (!s.valid()) continue;
      if (s.data.unit_id != *unit_id_) {
        ++other_unit_;
        continue;
      }
      frames.push_back(FromCameraRaw(s.data, s.info.publication_handle));
      ++added;
    }
  }
  return added;
}

}  // namespace lvt::camera_gateway
