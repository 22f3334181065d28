#include "camera_raw_sample.h"

#include "dds/sample_util.h"

namespace lvt::camera_gateway {

RawFrame FromCameraRaw(const lvt_CameraRaw& raw, std::uint64_t source_id) {
  RawFrame f;
  f.unit_id = raw.unit_id;
  f.frame_seq = raw.frame_seq;
  f.t_exposure_start_ns = raw.t_exposure_start_ns;
  f.t_exposure_end_ns = raw.t_exposure_end_ns;
  f.source_id = source_id;
  const auto markers = dds::ViewSequence(raw.markers);
  f.markers.reserve(markers.size());
  for (const lvt_RawMarker& m : markers) {
    f.markers.push_back({m.marker_id, m.u_su, m.v_su, m.intensity, m.detected, m.t_sample_ns});
  }
  return f;
}

}  // namespace lvt::camera_gateway
