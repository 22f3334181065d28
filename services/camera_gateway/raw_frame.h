// A camera's raw frame as the gateway's drivers hand it over: the fields of lvt::CameraRaw
// (idl/lvt/camera.idl), same names, units and clock, plus where the frame came from. The
// drivers fill it from the wire (LabsimDriver, a hardware driver) or from a recording's
// CameraRaw channel (ReplayDriver); the checks and the correction (frame_correction.h) read
// only this, so a replay is judged exactly as live input.
#pragma once

#include <cstdint>
#include <vector>

namespace lvt::camera_gateway {

// One marker as in lvt::RawMarker. u/v are meaningless when !detected.
struct RawMarkerSample {
  std::uint16_t marker_id = 0;
  std::uint16_t u_su = 0;
  std::uint16_t v_su = 0;
  std::uint8_t intensity = 0;
  bool detected = false;
  std::int64_t t_sample_ns = 0;  // lab clock: middle of this marker's LED pulse
};

struct RawFrame {
  int unit_id = 0;
  std::uint64_t frame_seq = 0;
  std::int64_t t_exposure_start_ns = 0;
  std::int64_t t_exposure_end_ns = 0;
  std::vector<RawMarkerSample> markers;  // in pulse order
  // Not on the wire: identifies the producer (a DDS publication handle, 0 for a file), so a
  // consumer can tell a restarted camera (frame_seq from 0 again) from a frame counter going
  // backwards.
  std::uint64_t source_id = 0;
  // Not on the wire: the 1-based index of the recording's CameraRaw message the frame was
  // read from (0 from the wire), so a refusal of a replayed frame can name the message.
  int recording_index = 0;
};

}  // namespace lvt::camera_gateway
