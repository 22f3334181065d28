// The static accuracy map (docs/demo.md, "Static map", step 3; thesis 6.2.2, figure 6.4):
// the structure at the lab's floor positions, square to the floor and facing the units, its
// markers triangulated with the estimated and with the true calibration and scored against
// the virtual lab's truth.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "demo/static_calibration.h"
#include "evaluation/floor_scoring.h"

namespace lvt::demo {

// What became of the structure poses of the map (one per position), static_map.cpp JudgePose.
struct PoseCounts {
  int valid = 0;
  int no_pose = 0;         // too few markers, or the fit failed
  int inconsistent = 0;    // residuals do not fit the noise
  int not_determined = 0;  // consistent, but its stated uncertainty beyond the pose limits
  // Valid poses whose error against the truth exceeds 3 of their own stated sigmas (position
  // or orientation): an uncertainty the map understated.
  int beyond_3_sigma = 0;
  std::vector<double> position_sigmas = {};  // per valid pose: |error| in its stated sigmas
  int invalid() const { return no_pose + inconsistent + not_determined; }
};

struct StaticMapResult {
  int positions = 0;
  int frames_per_unit = 0;
  int markers_expected = 0;
  int markers_triangulated = 0;
  int markers_triangulated_true = 0;
  int ray_failures = 0;  // observations the internal table refused (border, invalid squares)
  // Markers one of whose rays had a centroid bias from a predicted reflection removed
  // (photogrammetry/reflections.h), estimated calibration.
  int markers_reflection_corrected = 0;
  std::vector<double> error_mm = {}, error_true_mm = {};
  // Markers whose image no extra light path (floor, metal panel) reached: two units cannot
  // reject a reflection merged into a centroid, which says nothing about calibration (3.2).
  std::vector<double> error_clean_mm = {}, error_true_clean_mm = {};
  // The structure's robust fit (photogrammetry/robust_rigid_body.h): markers its geometry
  // contradicted and left out (of them, how many a reflection had reached: the lab's truth),
  // and poses refused because their residuals do not fit the stated noise; the pose figures
  // below are of the valid poses only.
  int markers_left_out_by_body = 0, markers_left_out_reflected = 0;
  PoseCounts estimated_poses = {}, true_poses = {};
  std::vector<double> body_position_mm = {}, body_orientation_deg = {};
  std::vector<double> body_position_true_mm = {}, body_orientation_true_deg = {};
  // Positions where no reflection reached any marker's image.
  std::vector<double> body_position_clean_mm = {}, body_orientation_clean_deg = {};
  // Scored as the thesis scored (6.2.2, evaluation/floor_scoring.h): the structure poses
  // against their floor placements, relative to the position nearest figure 6.4's
  // location 11, after the reference-orientation adjustment; no simulator truth involved.
  // `clean`: only the positions free of reflections (the reference among them), so that a
  // reflection at the reference does not turn every other position.
  evaluation::FloorScore floor_score = {}, floor_score_true = {}, floor_score_clean = {};
  Eigen::Vector2d floor_reference_m = Eigen::Vector2d::Zero();
};

// `count` of `all`, spread over the whole area rather than the first rows (0: all).
std::vector<Eigen::Vector2d> ChoosePositions(const std::vector<Eigen::Vector2d>& all, int count);

// `sim_from_estimated` is the scoring datum (evaluation/truth_fit.h). Progress on stdout.
StaticMapResult MapStaticPositions(sim::Lab& lab,
                                   const StaticLab& static_lab,
                                   const StaticCalibration& calibration,
                                   const geometry::RigidTransform& sim_from_estimated,
                                   const std::vector<Eigen::Vector2d>& positions,
                                   const StaticMapOptions& options,
                                   const Stopwatch& clock);

}  // namespace lvt::demo
