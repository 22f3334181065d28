// `lvt demo` (docs/demo.md): the virtual lab end to end, in two modes.
//  - static (static_map.h): the offline accuracy map of 6.2.2 / figure 6.4 in one process
//    and in lockstep sim time: calibration run, internal (4.2.1) and LVT (5.3, 6.2)
//    calibrations, then the structure at the floor positions, triangulated with the estimated
//    and with the true calibration;
//  - live (live_demo.cpp): what a lab engineer does, with the tool's own commands: calibrate
//    (calibration_commands.h), write the run's lab config (run_config.h), start every service
//    with `lvt up`, watch the topics (live_monitor.h) and score them against the truth
//    (scoring.h).
// Both end with the report (report.h): JSON in a file, a short summary on the terminal.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lvt::demo {

struct StaticMapOptions {
  int frames_per_position = 10;  // frames averaged per position
  int positions = 0;             // 0: all of the lab's static positions
  bool floor_mat = false;        // absorbing mat on the floor during the map (3.2)
  // The LVT calibration as the thesis made it (6.2.1-6.2.2): the structure held at its nominal
  // geometry, no encoder harmonic, no measured marker distances; otherwise the project's full
  // method (structure refined, harmonic where the data carry it, distances fixing the scale).
  bool thesis_calibration = false;
  // The intensity bias (3.3.1) measured by the calibration run's filter run and removed from
  // every image before the internal correction (calibration and map). Off by default: the
  // live services do not apply it yet, and in the default lab it does not improve the map
  // (docs/calibration.md, "Intensity bias").
  bool intensity_correction = false;
  // Effects of the virtual lab switched off for this run (sim/effects.h; "all": every one),
  // to measure what each does to the map (docs/virtual-lab.md, "Effects").
  std::vector<std::string> without_effects = {};
  // A structure pose whose stated one-sigma uncertainty (worst direction) exceeds these is not
  // determined and counts as invalid (static_map.cpp JudgePose).
  double max_pose_position_std_m = 0.010;
  double max_pose_rotation_std_rad = 0.017453292519943295;  // 1 degree
};

struct LiveOptions {
  double duration_s = 0.0;    // lab time scored; 0: the subject's whole back-and-forth
  int domain = -1;            // DDS domain (-1: the lab's)
  int metrics_base_port = 0;  // > 0: services' metrics ports from here (parallel runs)
  // Bodies whose markers every mirror tracks (MirrorCommand TRACK with their marker ids) and
  // is judged on; empty: every marker the camera sees.
  std::vector<std::string> track_bodies = {};
};

struct DemoOptions {
  std::string lab;                // lab config with a [sim] section
  std::string scenario = "walk";  // static | walk | run | sprint | blind-walk
  std::string report;             // JSON report (empty: report.json in the run folder)
  std::string workdir;            // run folder (empty: a new folder under $TMPDIR)
  std::optional<std::uint64_t> seed = {};
  std::optional<int> calibration_frames = {};  // frames averaged per calibration observation
  // Live scenarios: a calibration made elsewhere (a folder of unit files, e.g. `lvt calibrate`'s
  // DIR/v2) instead of calibrating; or calibrate through the services (`lvt calibrate`) rather
  // than with the offline commands.
  std::string calibration = {};
  bool calibrate_with_services = false;
  StaticMapOptions static_map = {};
  LiveOptions live = {};
};

int RunStaticDemo(const DemoOptions& options);
int RunLiveDemo(const DemoOptions& options);

}  // namespace lvt::demo
