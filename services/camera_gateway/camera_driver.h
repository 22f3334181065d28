// CameraDriver: where camera-gateway@U gets its raw frames. Three implementations ship:
// the virtual lab (LabsimDriver: CameraRaw of its unit over DDS), replay (ReplayDriver: a
// recording's CameraRaw), and this interface, which a lab implements for its
// own camera hardware (docs/camera-gateway.md "Writing a driver for a camera").
//
// The contract a driver must keep:
//  - What: one RawFrame per camera frame, for this gateway's unit only (unit_id = the
//    lab config's [[unit]] id), markers in pulse order with every addressed LED present
//    (detected = false for a pulse that gave no detection), at most MAX_MARKERS (128), u/v
//    as the detector's raw 12-bit readings 0..4095 (no correction of any kind: the gateway
//    applies the internal calibration), intensity as the 4-bit reading 0..15. frame_seq is
//    the camera's own frame counter, +1 per frame; a gap means frames were lost and is fine.
//    source_id must change when the counter restarts (a reconnected camera), and stay the
//    same otherwise.
//  - Timestamps: on the lab clock (CLOCK_REALTIME of a host kept by NTP/PTP,
//    docs/operations.md), in ns: t_exposure_start_ns when the first LED pulse of the frame
//    begins, t_exposure_end_ns when the last ends, and per marker t_sample_ns = the middle
//    of its own pulse (~100 us apart on SELSPOT II), strictly increasing and inside the
//    exposure. The tracker interpolates the mirror angle at t_sample_ns, so the error of
//    these times is an angular error: stamp them in hardware or from the controller's
//    pulse schedule, never with the time the frame reached the host.
//  - Threading: the gateway calls Poll() from one thread only, its main loop; a driver that
//    acquires on its own thread (an interrupt, a USB callback) queues frames and hands them
//    over in Poll(). Poll() must return within about its timeout so the loop can notice a
//    shutdown and feed the watchdog; it must not throw (bad hardware data is the gateway's
//    to refuse, so pass it on; a lost connection is reported through status()).
//  - Staleness: a driver that knows its nominal rate reports missed frame deadlines in
//    input_deadline_misses() (cumulative). The virtual-lab driver takes them from the DDS
//    DEADLINE of CameraRaw.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "raw_frame.h"

namespace lvt::camera_gateway {

class CameraDriver {
 public:
  virtual ~CameraDriver() = default;

  // Waits up to `timeout` for frames and appends every frame available to `frames` (in
  // arrival order). Returns the number appended; 0 on timeout.
  virtual std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) = 0;

  // True when no more frames will come (a replay reached its end); live drivers never finish.
  virtual bool finished() const { return false; }

  // Cumulative count of periods in which an expected frame did not arrive.
  virtual std::uint64_t input_deadline_misses() const { return 0; }

  // Cumulative count of input the driver itself could not turn into a frame (a malformed
  // log line, a corrupt packet).
  virtual std::uint64_t bad_input() const { return 0; }
  // One message per bad input since the last call ("where: what is wrong"), oldest
  // first, for the gateway to log; a driver keeps at most a bounded number between calls.
  virtual std::vector<std::string> TakeBadInputMessages() { return {}; }

  // Where a frame came from, for a log line about it ("take.mcap: CameraRaw message 17" for
  // a replayed frame); empty for live input, which its frame_seq names.
  virtual std::string Origin(const RawFrame& /*frame*/) const { return {}; }

  // One line for the log and ServiceStatus: "labsim (CameraRaw unit 1)", "replay take.mcap".
  virtual std::string Describe() const = 0;
};

}  // namespace lvt::camera_gateway
