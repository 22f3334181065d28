// A CameraRaw sample (from the wire or a recording) as the gateway's drivers hand frames over.
#pragma once

#include <cstdint>

#include "lvt/camera.h"
#include "raw_frame.h"

namespace lvt::camera_gateway {

// `source_id` tells producers apart (a DDS publication handle; 0 for a file).
RawFrame FromCameraRaw(const lvt_CameraRaw& raw, std::uint64_t source_id);

}  // namespace lvt::camera_gateway
