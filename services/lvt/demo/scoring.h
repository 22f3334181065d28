// The live demo's scoring against the virtual lab's truth (docs/demo.md, "Live scenarios",
// step 5). Free of DDS: the monitor (live_monitor.h) turns samples into the instants below.
//
// A marker's 3D error is against its true position at its own pulse; the tracker's estimated
// global frame is mapped to the sim frame by the scoring datum (evaluation/truth_fit.h). The
// services' solutions (estimated calibration) and the in-process tracker's (true
// calibration) are compared over the same instants and markers.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "evaluation/statistics.h"
#include "geometry/rigid_transform.h"

namespace lvt::demo {

// One instant of the virtual lab's GroundTruth.
struct TruthInstant {
  std::int64_t t_ns = 0;                      // frame start
  std::map<int, Eigen::Vector3d> markers;     // id -> position at its pulse (sim frame)
  std::map<int, std::int64_t> pulse_ns;       // id -> pulse time
  std::map<int, std::set<int>> direct;        // unit -> markers seen by the direct path
  std::map<int, std::set<int>> out_of_field;  // unit -> in reach but off the detector
  std::set<int> reflected;                    // markers some unit saw a reflection of
  std::map<int, double> mirror_angle_rad;     // unit -> true physical angle
  bool subject_in_area = false;               // the markers' centroid over the measurement area
};

// One solution of an instant, from the services (estimated calibration, estimated global
// frame) or from the in-process true-calibration tracker (sim frame).
struct SolvedInstant {
  std::map<int, Eigen::Vector3d> markers;  // id -> position, POINT_OK only
  std::map<int, std::string> not_ok;       // id -> the tracker's verdict on the others
  std::map<int, std::int64_t> pulse_ns;
  std::map<std::string, geometry::RigidTransform> bodies;  // valid poses
};

// The markers two units saw directly at an instant, and what became of them.
struct MarkerCounts {
  int visible_to_two = 0;
  int tracked = 0;
  // Those no reflection reached in either camera: a SELSPOT centroid cannot be told apart
  // from a reflection of the same pulse (3.2), so these are the ones the cameras can measure.
  int visible_to_two_no_reflection = 0;
  int tracked_no_reflection = 0;
  int tracked_no_reflection_true_calibration = 0;
  // Why the others were not: no solution for the instant, or the tracker's verdict.
  int missed_no_solution = 0;
  int missed_reflection_reached = 0;
  std::map<std::string, int> missed_by_verdict;  // high_skew, extrapolated, not_reconstructed
};

// Per unit: how well its mirror kept the tracked markers in view while the subject crossed
// the measurement area, and the true mirror motion.
struct MirrorScore {
  int unit_id = 0;
  int frames = 0;  // frames with the subject over the area and a tracked marker in reach
  int frames_all_tracked_in_view = 0;
  int frames_some_tracked_seen = 0;
  double peak_speed_rad_s = 0.0;
  double peak_accel_rad_s2 = 0.0;
};

struct LiveScores {
  std::size_t truth_frames = 0;
  std::size_t solutions = 0;
  std::size_t solutions_true_calibration = 0;
  MarkerCounts markers = {};
  // Over the markers both solutions have at the same instants, unless named otherwise.
  evaluation::Stats error_mm = {}, error_mm_true = {};
  evaluation::Stats error_mm_no_reflection = {}, error_mm_no_reflection_true = {};
  evaluation::Stats error_mm_every_tracked_marker = {};
  evaluation::Stats body_position_mm = {}, body_position_mm_true = {};
  evaluation::Stats body_orientation_deg = {}, body_orientation_deg_true = {};
  std::vector<MirrorScore> mirrors = {};
  // RigidBodyPose samples the tracker published, per body: valid, and withheld (valid = false:
  // too few markers, or a fit whose residuals do not fit the noise, docs/tracker.md).
  std::map<std::string, int> poses_valid = {}, poses_withheld = {};
};

// A body's nominal marker model: id -> body frame, m.
using BodyModel = std::map<int, Eigen::Vector3d>;

class LiveScore {
 public:
  // `tracked`: the markers the mirrors were told to track (empty: all).
  LiveScore(const geometry::RigidTransform& sim_from_estimated,
            std::set<int> tracked,
            std::map<std::string, BodyModel> bodies);

  void AddTruth(TruthInstant truth);
  // Estimated solutions are keyed by the instant they solve (Markers3D.t_ns, which the
  // instant's RigidBodyPose samples carry too), not by the tracker's seq: a restarted
  // tracker counts from 1 again, and keying by seq let its solutions overwrite the earlier
  // ones. An instant solved twice keeps the later solution.
  void AddEstimated(std::int64_t instant_ns, SolvedInstant solved);
  void AddEstimatedBody(std::int64_t instant_ns,
                        const std::string& name,
                        const geometry::RigidTransform& pose);
  // A RigidBodyPose published with valid = false.
  void AddWithheldBody(const std::string& name) { ++poses_withheld_[name]; }
  void AddTrue(SolvedInstant solved);

  LiveScores Score(const std::vector<int>& units);

  // For the status line: truth instants scored, and the running mean 3D error of the
  // estimated solutions (NaN before the first).
  std::size_t truths() const { return truths_.size(); }
  double running_error_mean_mm() const;

 private:
  struct ErrorSamples;
  std::optional<std::int64_t> InstantOf(const SolvedInstant& s) const;
  void ScoreMarkers(const TruthInstant& truth,
                    const SolvedInstant* estimated,
                    const SolvedInstant* true_solution,
                    MarkerCounts& counts,
                    ErrorSamples& samples) const;
  void ScoreBodies(const TruthInstant& truth,
                   const SolvedInstant& estimated,
                   const SolvedInstant& true_solution,
                   ErrorSamples& samples) const;
  MirrorScore ScoreMirror(int unit) const;

  geometry::RigidTransform sim_from_estimated_;
  std::set<int> tracked_;
  std::map<std::string, BodyModel> bodies_;
  std::map<std::int64_t, TruthInstant> truths_;
  std::map<std::pair<int, std::int64_t>, std::int64_t> pulse_to_instant_;  // (id, pulse) -> t
  std::map<std::int64_t, SolvedInstant> estimated_;                        // by Markers3D.t_ns
  std::map<std::int64_t, std::map<std::string, geometry::RigidTransform>> pending_bodies_;
  std::vector<SolvedInstant> true_;
  std::map<std::string, int> poses_valid_, poses_withheld_;
  double running_error_sum_mm_ = 0.0;
  long long running_error_n_ = 0;
};

}  // namespace lvt::demo
