// lvt-calibrator's work (docs/calibrator.md): runs an LVT plan over DDS through the lab's own
// services (the mirrors by MirrorCommand, the structure and table by RigCommand), averages the
// CameraFrames of every step into the calibration-data file, solves it with `lvt calib lvt`
// (the command a researcher re-runs offline on the same file), keeps every result in a
// versioned folder and publishes the accepted ones as UnitCalibration.
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "io/calibration_data.h"
#include "lab_link.h"
#include "plan.h"
#include "result_folder.h"
#include "runtime/service.h"

namespace lvt::calibrator {

struct CalibratorOptions {
  CalibrationPlan plan;
  std::filesystem::path output_dir;  // the versioned calibration folders (result_folder.h)
  std::filesystem::path lvt_tool;    // the `lvt` executable that solves
  bool republish_latest = true;      // at start, publish the newest published version again
};

// What one run of the plan gave; written as the version folder's calibration.json.
struct RunOutcome {
  bool collected = false;  // every step observed
  std::string error;       // why the run stopped, when it did
  ResultSummary result;    // the solve and what was published
};

class Calibrator {
 public:
  Calibrator(runtime::ServiceContext& ctx, CalibratorOptions options);

  // Checks that the lab config has what the plan needs (units, the structure body); empty when
  // it does, else the reason.
  std::string CheckLab() const;
  // The newest version of the output folder whose calibration was published, published again
  // (a calibrator restarted keeps serving the calibration in force). False when there is none.
  bool RepublishLatest();
  // Runs the plan to the end (or until stopped or failed); the result folder is complete (its
  // calibration.json written last) or has none, and nothing reads it.
  RunOutcome Run();
  // A "verify" plan: each placement's structure pose as the tracker gives it, averaged, into
  // <output_dir>/verification.json (docs/calibrator.md, "Verification"); empty or the error.
  std::string RunVerify();

 private:
  struct Aim {
    double angle_rad = 0.0;
    Eigen::Vector2d dc_drad = Eigen::Vector2d::Zero();  // image centroid motion per radian
    bool found = false;
  };

  // The part of a unit's mirror travel the calibrator uses: its soft limits less the plan's
  // margin (the controller refuses a GOTO beyond them).
  double Travel(int unit_id, double angle_rad) const;
  // Scans and centres the mirrors of `units` (the others keep their aims), then centres every
  // found unit.
  WaitResult Acquire(int placement_step, const std::set<int>& units);
  WaitResult Recentre();
  // Secant steps that bring each unit's structure image to the detector centre.
  WaitResult Centre(std::map<int, Aim>& aims);
  WaitResult ObserveStep(int placement, std::int64_t table_step, double offset_rad);
  std::map<int, Centroid> LookAt(const std::map<int, double>& angles, WaitResult& r);
  void Progress(const std::string& what);
  io::CalibrationData DataFile() const;
  std::chrono::duration<double> timeout() const {
    return std::chrono::duration<double>(options_.plan.step_timeout_s);
  }
  // For collecting `frames` frames (or poses): the step timeout plus twice their duration at
  // the slowest unit's frame rate.
  std::chrono::duration<double> timeout(int frames) const;

  runtime::ServiceContext& ctx_;
  CalibratorOptions options_;
  std::vector<int> unit_ids_;
  std::set<int> structure_ids_;
  LabLink link_;
  std::map<int, Aim> aims_;
  // Per unit not found at this placement: the table angle of its last scan. The table turns
  // the LEDs towards other units (the 4-unit lab's half turn); a unit is scanned again only
  // once the table has turned well away from where it last saw nothing.
  std::map<int, double> scanned_at_table_rad_;
  std::vector<io::LvtObservation> observations_;
  int steps_done_ = 0;
  std::uint64_t markers_rejected_ = 0;
  std::uint64_t unsteady_ = 0;
  std::chrono::steady_clock::time_point started_;
  double table_angle_rad_ = 0.0;  // as the rig was last told
};

}  // namespace lvt::calibrator
