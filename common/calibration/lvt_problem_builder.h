// The one mapping from calibration records (what a rig or the virtual lab records during the
// LVT calibration run of 6.2.2: unit, placement, table step, mirror encoder count, marker id,
// averaged raw image) to the LvtProblem the solver takes. `lvt calib lvt` (rows of a
// calibration-data file), `lvt sim` and `lvt demo` (records of sim::RunCalibration) all go
// through it, so the angle conventions, the internal correction and the refusal rules exist
// once.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calibration/lvt_calibration.h"
#include "calibration/mirror_model.h"
#include "photogrammetry/camera_model.h"
#include "photogrammetry/intensity_correction.h"
#include "photogrammetry/lut_correction.h"

namespace lvt::calibration {

// One averaged image of one structure marker by one unit, as recorded.
struct LvtImageRow {
  int unit_id = 0;
  int placement = 0;               // structure placement on the floor, 0 ..
  std::int64_t table_step = 0;     // rotary table position (steps)
  std::int64_t encoder_count = 0;  // mirror encoder reading while averaging (counts)
  int marker_id = 0;               // structure marker id, a key of LvtProblemInput::structure_m
  Eigen::Vector2d image_su = Eigen::Vector2d::Zero();  // mean raw image (SU)
  double intensity = 0.0;                              // mean 4-bit intensity
};

// How one unit's raw SU become normalised image coordinates (2.1.3, 4.2.1).
struct LvtUnitImaging {
  int unit_id = 0;
  std::int64_t encoder_counts_per_rev = kThesisEncoderCountsPerRev;
  photogrammetry::CameraIntrinsics intrinsics;
  // The unit's correction table (lvt calib internal); null: no correction (u' = (u - u_p)/d).
  const photogrammetry::InternalCorrectionTable* table = nullptr;
  // Its intensity-bias table (3.3.1; lvt calib internal with an intensity run), subtracted
  // from the raw image before `table`; null: none.
  const photogrammetry::IntensityCorrectionTable* intensity_table = nullptr;
  // Random error of one recorded reading about the true mirror angle beyond the periodic error
  // (the encoder's repeatability, reduced by the frames averaged into the reading). The
  // rounding of the recorded count, 1 count / sqrt(12), is added to it: the problem's
  // LvtUnitSetup::encoder_sigma_rad.
  double encoder_repeatability_rad = 0.0;
};

// A distance measured on the real structure between two markers, by marker id.
struct MeasuredStructureDistance {
  int marker_a = 0;
  int marker_b = 0;
  double distance_m = 0.0;
  double std_m = 0.0;  // of the measurement; 0: taken as exact
};

struct LvtProblemInput {
  std::map<int, Eigen::Vector3d> structure_m;  // marker id -> structure frame (m), known geometry
  // Optional: they fix the structure's scale instead of its nominal size (docs/calibration.md).
  std::vector<MeasuredStructureDistance> measured_distances;
  std::int64_t table_steps_per_rev = 36000;
  std::vector<LvtUnitImaging> units;  // units without rows are left out of the problem
  int reference_placement = 0;        // its structure frame at table step 0 is the global frame
};

struct LvtProblemBuild {
  LvtProblem problem;
  std::vector<int> marker_ids;  // problem marker index -> marker id
  std::vector<int> unit_ids;    // problem unit index -> unit id
  // Rows the correction table refused (grid square touching an invalid node, border):
  // dropped, never used uncorrected. Unit id -> reason -> count, and the total per unit.
  std::map<int, std::map<photogrammetry::CorrectionStatus, int>> rejected;
  std::map<int, int> rejected_total;
  std::string error;  // empty when usable: names the first bad row or missing unit
  bool usable() const { return error.empty(); }
};

// 2 pi step / steps_per_rev and 2 pi count / counts_per_rev (the rig's conventions, 6.1.1).
double TableAngleFromStep(std::int64_t step, std::int64_t steps_per_rev);
double MirrorAngleFromCount(std::int64_t count, std::int64_t counts_per_rev);

LvtProblemBuild BuildLvtProblem(const LvtProblemInput& input, const std::vector<LvtImageRow>& rows);

}  // namespace lvt::calibration
