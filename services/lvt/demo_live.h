// `lvt demo --scenario walk|run|sprint|blind-walk`: the live system on the virtual lab
// (docs/demo.md). It does what a lab engineer would do, with the tool's own commands:
//   1. collect calibration data in the virtual lab (`lvt sim calibration-data`) and calibrate
//      (`lvt calib internal`, `lvt calib lvt`);
//   2. write a lab config for the run that points every unit at those calibration files;
//   3. start the virtual lab and every service with `lvt up` on the loopback profile;
//   4. watch the topics: score Markers3D and RigidBodyPose against GroundTruth, and solve the
//      same CameraFrame/MirrorState data in process with the virtual lab's TRUE calibration
//      (a second tracker::TrackerCore), so that noise cannot hide a calibration error;
//   5. stop everything and report (printed and JSON).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lvt::cli {

struct LiveDemoOptions {
  std::string lab;                // lab config with a [sim] section
  std::string scenario = "walk";  // walk | run | sprint | blind-walk
  double duration_s = 0.0;        // 0: the subject's whole pass, plus a second
  std::string report;             // JSON report file (empty: none)
  std::string workdir;            // run folder (empty: a new folder under $TMPDIR)
  int domain = -1;                // DDS domain (-1: the lab's)
  int metrics_base_port = 0;      // > 0: services' metrics ports from here (parallel runs)
  std::optional<std::uint64_t> seed;
  std::optional<int> calibration_frames;
  // Bodies whose markers every mirror tracks (MirrorCommand TRACK with their marker ids) and
  // is judged on; empty: every marker the camera sees.
  std::vector<std::string> track_bodies;
};

int RunLiveDemo(const LiveDemoOptions& options);

}  // namespace lvt::cli
