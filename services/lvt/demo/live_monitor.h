// The live demo's monitor (docs/demo.md, "Live scenarios", step 4): a DDS participant of its
// own that watches a run. It reads GroundTruth, Markers3D and RigidBodyPose into the scoring
// (scoring.h), and solves the same CameraFrame and MirrorState the tracker gets a second time
// in process with the virtual lab's TRUE calibration: the same frames, only the calibration
// differs. With tracked markers it sends every controller MirrorCommand TRACK.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "demo/scoring.h"
#include "sim/lab.h"
#include "tracker_core.h"

namespace lvt::demo {

struct MonitorSetup {
  int domain = 0;
  std::string cyclonedds_profile = {};  // the lab's profile file (empty: the default)
  double frame_rate_hz = 0.0;           // the cameras' (the frame reader's deadline)
  std::vector<int> unit_ids = {};
  std::vector<std::uint16_t> track_marker_ids = {};  // empty: no TRACK command
  double duration_s = 0.0;                           // lab time scored
};

// Latency of an instant in three legs (lab clock), in microseconds: the end of its exposure
// -> the last of its CameraFrames written (labsim hands it over, the gateway corrects it) ->
// its Markers3D written (delivery to the tracker, grouping, solving) -> received here
// (delivery, plus up to one 5 ms pass of the demo's loop). `total` is the first two
// together: from the end of the exposure, where the tracker's own metric starts at
// mid-exposure (t_ns).
struct LatencySamples {
  std::vector<double> total = {};
  std::vector<double> to_camera_frame = {};
  std::vector<double> to_markers3d = {};
  std::vector<double> to_demo = {};
};

class LiveMonitor {
 public:
  // `truth_lab` gives the sensors' true normalisation and the measurement area; `true_tracker`
  // holds the true unit models. Both must outlive the monitor.
  LiveMonitor(const MonitorSetup& setup,
              const sim::Lab& truth_lab,
              tracker::TrackerCore& true_tracker,
              LiveScore& score);
  ~LiveMonitor();

  // One pass over every reader, then the true-calibration tracker's solutions.
  void Poll();
  // After the run: the true-calibration tracker's pending instants.
  void Flush();

  // Scoring runs `duration_s` of lab time from one second after every unit's rays are first
  // in triangulated points (the services start in any order, and the mirrors need a moment
  // to find the subject).
  bool scoring_started() const { return scoring_from_ns_ != 0; }
  bool scoring_done() const { return scoring_done_; }

  std::uint64_t camera_frames() const { return camera_frames_; }
  std::uint64_t markers_received() const { return markers_received_; }
  const LatencySamples& latency() const { return latency_; }
  std::uint64_t deadline_missed() const;

 private:
  struct Readers;
  struct FrameTimes {
    std::int64_t exposure_end_ns = 0;
    std::int64_t last_published_ns = 0;  // the latest of the units' CameraFrames
    std::size_t frames = 0;              // units whose frame the demo has received
  };
  void SendTrackCommands();
  void TakeTruth();
  void TakeCameraFrames();
  void TakeMirrorStates();
  void TakeMarkers(std::int64_t now_ns);
  void TakePoses();
  void AddLatency(std::int64_t last_pulse_ns, std::int64_t published_ns, std::int64_t now_ns);

  MonitorSetup setup_;
  const sim::Lab& truth_lab_;
  tracker::TrackerCore& true_tracker_;
  LiveScore& score_;
  std::unique_ptr<Readers> readers_;
  std::chrono::steady_clock::time_point last_command_;
  std::int64_t scoring_from_ns_ = 0;  // 0: not started
  bool scoring_done_ = false;
  std::uint64_t camera_frames_ = 0;
  std::uint64_t markers_received_ = 0;
  // All units expose together (one LED pulse is sampled by every camera), so the frame
  // start names the instant.
  std::map<std::int64_t, FrameTimes> exposure_;
  LatencySamples latency_;
};

}  // namespace lvt::demo
