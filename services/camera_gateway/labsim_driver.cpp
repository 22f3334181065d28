#include "labsim_driver.h"

#include "dds/sample_util.h"

namespace lvt::camera_gateway {
LabsimDriver::LabsimDriver(const dds::Participant& participant,
                           int unit_id,
                           dds::EventOptions events)
    : topic_(participant, unit_id),
      reader_(participant, topic_, dds::QosOptions{}, std::move(events)) {}

std::string LabsimDriver::Describe() const {
  return "labsim (CameraRaw of unit " + std::to_string(topic_.unit_id()) + ")";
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
      if (s.data.unit_id != topic_.unit_id()) {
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
