// The tracker's computation, free of DDS (docs/tracker.md): it groups one instant's camera
// frames across units, finds each unit's mirror angle at every marker's own sample time,
// builds the virtual cameras of thesis 5.2 (eqs 5.21, 5.22), triangulates every marker seen by
// two or more units (2.2, eq. 2.24) with the skew check and leave-one-out, and solves the
// configured rigid bodies from 3D points (2.3) or directly from image rays (appendix B).
//
// The service (tracker_service.h) feeds it from the wire; the live demo runs a second
// TrackerCore in-process with the virtual lab's true calibration on the same frames. Nothing
// here reads a clock: every time is an argument (lab clock ns), so a run is reproducible.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calibration/mirror_model.h"
#include "geometry/rigid_transform.h"
#include "photogrammetry/direct_pose.h"
#include "photogrammetry/reflections.h"
#include "photogrammetry/triangulation.h"

namespace lvt::tracker {

constexpr int kMaxMarkerId = 127;  // SELSPOT II: 128 LED addresses (idl MAX_MARKERS)

// Values of lvt_Marker3DQuality (idl/lvt/tracking.idl), without the DDS header.
enum MarkerQuality : int {
  kPointOk = 0,
  kPointHighSkew = 1,
  kPointExtrapolated = 2,
  kPointRejectedByBody = 3,
  kPointReflectionUncorrected = 4,
};

struct MarkerObservation {
  int marker_id = -1;                                    // LED address 0..127
  bool usable = false;                                   // CameraMarker.status == MARKER_OK
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();  // (x_c/z_c, y_c/z_c), real camera
  int intensity = 15;                                    // 0..15
  std::int64_t t_sample_ns = 0;                          // lab clock: middle of the LED pulse
};

struct FrameInput {
  int unit_id = 0;
  std::uint64_t frame_seq = 0;
  std::int64_t t_exposure_start_ns = 0;
  std::int64_t t_exposure_end_ns = 0;
  double principal_distance_su = 0.0;  // d the gateway normalised with (for SU figures)
  std::vector<MarkerObservation> markers;
};

inline std::int64_t MidExposure(const FrameInput& frame) {
  return frame.t_exposure_start_ns + (frame.t_exposure_end_ns - frame.t_exposure_start_ns) / 2;
}

struct BodyDefinition {
  std::string name;
  std::vector<int> marker_ids;
  std::vector<Eigen::Vector3d> markers_m;  // body frame, m
  // Where each marker's LED points, body frame, unit (one per marker; empty: not known). With
  // the body's pose it tells the reflection model the LED's emission towards each path.
  std::vector<Eigen::Vector3d> led_axes;
};

enum class GroupingMode {
  // Frames whose mid-exposure times lie within grouping_tolerance_ns of the instant's first
  // frame belong together. Default: it needs nothing shared between cameras but the lab clock,
  // and survives a camera whose frame counter was restarted.
  kExposureTime,
  // Frames with the same frame_seq belong together: for cameras driven by one master clock
  // whose counters start together (the SELSPOT II of the thesis runs both cameras from one
  // control unit), and for replays whose clock offsets are unknown.
  kFrameSeq,
};

struct TrackerOptions {
  GroupingMode grouping = GroupingMode::kExposureTime;
  // Half a 200 Hz frame period is the widest that cannot merge two consecutive frames.
  std::int64_t grouping_tolerance_ns = 2'000'000;
  // An instant is solved with what it has once frames this much newer than its own have
  // arrived (data time: the newest exposure end of any unit): a missing frame, or mirror
  // samples that did not reach past the last marker, no longer hold it. Data time rather than
  // the clock, so that a pause of the whole pipeline (a loaded machine: the live walker's
  // frames reached the tracker up to 30-600 ms late in bursts) does not force out instants
  // whose frames are still queued behind it. It costs latency only when a frame is really
  // missing; a stopped unit is stale within two frame periods and no longer waited for.
  std::int64_t max_wait_ns = 100'000'000;
  // Backstop on the lab clock for when every stream stops: past this since its newest frame
  // ended, an instant is solved with what it has.
  std::int64_t max_wait_wall_ns = 1'000'000'000;
  // Extrapolating a mirror angle further than this past the newest (or before the oldest)
  // encoder sample drops the ray instead: at 10 rad/s, 50 ms is 0.5 rad of guessing.
  std::int64_t max_extrapolation_ns = 50'000'000;
  // Skew gate and leave-one-out (thesis 2.2.2; photogrammetry::TriangulationOptions).
  // 3e-3 is about 23 SU at d = 7600 SU: room for what no calibration removes from two honest
  // rays, the intensity-dependent centroid bias of 3.3.1 (10 SU or more at the edge of the
  // field) plus the ~5 SU noise of a dim marker (fig. 3.2), while a reflection merged into a
  // centroid (3.2, tens to hundreds of SU) is still refused. At 1.5e-3 the live walker lost
  // 1.7 % of its reflection-free two-unit markers, with the true calibration as much.
  double max_skew_normalized = 3.0e-3;
  bool leave_one_out = true;
  int min_rays = 2;
  // Weights from the 4-bit intensity (thesis 3.1, fig. 3.2) instead of equal weights.
  bool intensity_weights = true;
  // Rigid bodies: a fit to points needs this many triangulated markers (absolute orientation
  // is determined by three non-colinear points, 2.3).
  int min_points_for_fit = 3;
  // A fit whose rms marker residual exceeds this is refused, whatever its chi-square: a safety
  // cap only. The gate is the chi-square test, which scales with each point's own noise (a
  // two-ray point at 8 m is known to ~10 mm along the rays' bisector; 10 mm refused good
  // distant bodies once the fit weighted the points by their covariance).
  double max_point_fit_rms_m = 0.025;
  // The robust fit's gates (photogrammetry/robust_rigid_body.h): a marker whose squared
  // Mahalanobis residual exceeds body_marker_gate_chi2 is left out (16.27: chi-square(3) at
  // 0.001); a fit whose chi-square exceeds its quantile at body_consistency_sigmas is invalid.
  double body_marker_gate_chi2 = 16.27;
  double body_consistency_sigmas = 3.09;
  // Direct pose from rays (appendix B) when fewer points were triangulated.
  bool direct_pose = true;
  int min_direct_observations = 4;
  // Rms distance of the posed markers from their rays above which a direct pose is refused.
  double max_direct_rms_m = 0.010;
  // A body with a valid pose at most this long ago is tracked: its direct pose starts from
  // that pose, the linear start and a shared marker, never from the 24 rotations of the
  // global search (photogrammetry/direct_pose.h), which is for acquiring a body. Measured on
  // the walk (docs/tracker.md): after a failed warm start the global search found a pose in
  // 1 % of its runs and was most of the tracker's CPU. 0: always search (before issue 17).
  std::int64_t global_search_after_ns = 100'000'000;
  // After a direct pose that was allowed the global search and still refused, that body's next
  // global search waits this long (a re-acquisition rate: 20 Hz instead of every instant). On
  // the walk no direct pose passes (docs/tracker.md), and the search for bodies no unit pair
  // determines was a quarter of the live tracker's CPU after the changes above. 0: every instant.
  std::int64_t global_search_retry_ns = 50'000'000;
  double image_noise_normalized = 1.3e-4;  // ~1 SU at d = 7600 SU
  // Remove the centroid bias the room's reflectors give each ray (thesis 3.2;
  // photogrammetry/reflections.h) when a reflection model is set (SetReflectionModel).
  bool reflection_correction = true;
  // A body's pose at most this old gives its markers' LED axes to the reflection model;
  // older, the axis is taken along each ray (docs/tracker.md, "Reflections").
  std::int64_t led_axis_max_age_ns = 100'000'000;
  // A correction is not used (the plain point is) when its fixed point did not settle or moved
  // the point further than this from the plain intersection: a floor reflection at the far
  // edge of the area moves a two-ray point by ~0.5 m at most (the walk's worst, docs/tracker.md).
  double max_reflection_shift_m = 0.5;
  // Nor when the rays meet worse with it than without by this many sigmas of a two-ray skew
  // (image_noise_normalized x sqrt 2): the predicted reflection is not in the image (a limb
  // hid its path, or it fell off the detector).
  double reflection_skew_margin_sigmas = 3.0;
  double max_rotation_std_rad = 0.01;
  double max_translation_std_m = 0.005;
  // Encoder samples older than the oldest pending instant minus this are dropped.
  std::int64_t mirror_history_ns = 2'000'000'000;
  // Frames queued per unit before the oldest instants are forced out (bounds memory when a
  // unit's mirror stream stops).
  int max_pending_instants = 64;

  bool IsValid(std::string* why) const;
};

struct MarkerSolution {
  int marker_id = -1;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // global frame
  double skew_normalized = 0.0;
  double rms_ray_distance_m = 0.0;
  int quality = kPointOk;        // MarkerQuality / lvt_Marker3DQuality
  std::int64_t t_sample_ns = 0;  // mean sample time of the rays used
  std::vector<int> unit_ids;     // units whose rays were used
  int rays_rejected = 0;         // by leave-one-out
  // First-order covariance of position_m from the image noise (image_noise_normalized and the
  // rays' weights), m^2: what the rigid-body fit judges its residual against.
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Identity();
};

struct BodySolution {
  std::string name;
  bool valid = false;
  bool from_rays = false;  // true: appendix B direct pose; false: fit to 3D points
  geometry::RigidTransform global_from_body;
  double rms_residual_m = 0.0;  // points: rms fit residual; rays: rms marker-to-ray distance
  std::vector<int> marker_ids;  // markers used
  std::string reason;           // why it is not valid (empty when valid)
};

struct SolutionStats {
  int rays = 0;                  // usable rays formed (all units, all markers)
  int rays_rejected = 0;         // dropped by leave-one-out (likely reflections)
  int rays_extrapolated = 0;     // mirror angle extrapolated past the encoder samples
  int rays_no_mirror_angle = 0;  // dropped: no encoder sample near enough
  int markers_single_ray = 0;    // seen by one unit only (still used by direct poses)
  int markers_high_skew = 0;
  int markers_rejected_by_body = 0;  // left out by their body's robust fit (kPointRejectedByBody)
  int markers_three_rays = 0;  // triangulated from three or more rays (leave-one-out possible)
  int markers_reflection_corrected = 0;     // a ray's predicted reflection bias removed
  int markers_reflection_uncorrected = 0;   // kPointReflectionUncorrected: no fixed point near
  int markers_reflection_contradicted = 0;  // correction refused: the rays met better without
  bool forced = false;  // solved because its wait expired or newer frames overtook it
};

struct Solution {
  std::uint64_t seq = 0;
  std::int64_t t_ns = 0;  // lab clock: mean mid-exposure time of the frames used
  std::vector<int> units_used;
  std::vector<int> units_stale;         // known units that are stale or have no calibration
  std::vector<int> units_missing;       // live units whose frame for this instant never came
  std::vector<MarkerSolution> markers;  // sorted by marker id
  std::vector<BodySolution> bodies;     // in definition order
  SolutionStats stats;
};

// Bad input seen so far; none of it is fatal (docs/tracker.md "Bad input").
struct InputCounters {
  std::uint64_t frames = 0;                // accepted
  std::uint64_t frames_bad_unit = 0;       // unit id < 1
  std::uint64_t frames_bad_time = 0;       // end before start
  std::uint64_t frames_non_monotonic = 0;  // exposure not after the unit's previous frame
  std::uint64_t frames_late = 0;           // for an instant already solved
  std::uint64_t frames_uncalibrated = 0;   // from a unit without calibration
  std::uint64_t markers_bad_id = 0;        // outside 0..127
  std::uint64_t markers_non_finite = 0;    // NaN/inf coordinates on a usable marker
  std::uint64_t markers_duplicate = 0;     // same id twice in one frame
  std::uint64_t mirror_samples_bad_unit = 0;
  std::uint64_t mirror_samples_non_finite = 0;
  std::uint64_t mirror_samples_non_monotonic = 0;
  std::uint64_t calibrations_refused = 0;
  std::uint64_t instants_dropped = 0;  // pushed out by max_pending_instants
  std::uint64_t bad_input() const {
    return frames_bad_unit + frames_bad_time + frames_non_monotonic + frames_late + markers_bad_id +
           markers_non_finite + markers_duplicate + mirror_samples_bad_unit +
           mirror_samples_non_finite + mirror_samples_non_monotonic + calibrations_refused;
  }
};

// A mirror angle at a time, from a unit's encoder samples.
struct AngleEstimate {
  bool available = false;     // false: no sample, or too far outside the samples
  bool extrapolated = false;  // past the newest (or before the oldest) sample
  double encoder_angle_rad = 0.0;
};

// Linear interpolation in (t, angle) pairs sorted by time; linear extrapolation from the
// two end samples up to max_extrapolation_ns beyond them.
AngleEstimate InterpolateAngle(const std::deque<std::pair<std::int64_t, double>>& samples,
                               std::int64_t t_ns,
                               std::int64_t max_extrapolation_ns);

class TrackerCore {
 public:
  TrackerCore(TrackerOptions options, std::vector<BodyDefinition> bodies);

  // Replaces the unit's model (version is reported back by calibration_version). Refuses
  // (false, counted) a model with non-finite values or rotations that are not orthonormal.
  bool SetCalibration(int unit_id, const calibration::UnitModel& model, std::uint32_t version);
  void RemoveCalibration(int unit_id);
  std::uint32_t calibration_version(int unit_id) const;  // 0 = none

  // (t_ns, encoder angle rad) pairs, oldest first. Non-finite and non-increasing times are
  // refused one by one (counted); equal repeats of the newest sample are ignored.
  void AddMirrorSamples(int unit_id,
                        const std::vector<std::pair<std::int64_t, double>>& t_ns_encoder_angle);
  // `received_ns`: when the frame reached the tracker, on the clock Poll's now_ns is read from;
  // the max_wait_wall backstop counts from it. Without it the frame's exposure end stands in,
  // which is the same live but not for a replay of an old recording (its data times lie
  // hours before the clock, and every instant would be forced out at once).
  void AddFrame(const FrameInput& frame, std::int64_t received_ns);
  void AddFrame(const FrameInput& frame) { AddFrame(frame, frame.t_exposure_end_ns); }
  // A stale unit (deadline missed, writer gone) is not waited for; its frames are still used
  // when they come.
  void SetUnitStale(int unit_id, bool stale);
  bool unit_stale(int unit_id) const;

  // Solves every instant that is complete (every live unit's frame there and its mirror
  // samples past the frame's last marker time) or whose wait expired at now_ns (lab clock),
  // oldest first.
  std::vector<Solution> Poll(std::int64_t now_ns);
  // Solves every pending instant regardless of completeness (end of a replay).
  std::vector<Solution> Flush();

  const InputCounters& counters() const { return counters_; }
  const TrackerOptions& options() const { return options_; }
  const std::vector<BodyDefinition>& bodies() const { return bodies_; }

  // The room's reflectors and baffles in the tracker's global frame (tracker_options.h
  // ReflectionModelOf); empty (the default): no reflection is predicted.
  void SetReflectionModel(photogrammetry::ReflectionModel model) {
    reflections_ = std::move(model);
  }
  std::size_t pending_instants() const { return instants_.size(); }
  // Units known (calibrated, stale-flagged, or seen sending frames), ascending.
  std::vector<int> known_units() const;

 private:
  struct UnitState {
    std::optional<calibration::UnitModel> model;
    std::uint32_t version = 0;
    bool stale = false;
    bool seen = false;
    std::deque<std::pair<std::int64_t, double>> mirror;  // (t_ns, encoder angle)
    std::int64_t last_exposure_start_ns = INT64_MIN;
    std::int64_t newest_frame_mid_ns = INT64_MIN;
    std::uint64_t newest_frame_seq = 0;
  };
  struct Instant {
    std::int64_t t_ref_ns = 0;  // mid-exposure of the first frame
    std::uint64_t frame_seq = 0;
    std::int64_t t_newest_end_ns = 0;
    std::int64_t t_last_received_ns = 0;  // newest frame's arrival (max_wait_wall)
    std::map<int, FrameInput> frames;     // by unit
  };
  // One marker ray of one unit at its own mirror angle.
  struct UnitRay {
    int unit_id = 0;
    int marker_id = 0;
    photogrammetry::RayObservation ray;
    std::int64_t t_sample_ns = 0;
    bool extrapolated = false;
  };

  UnitState& Unit(int unit_id) { return units_[unit_id]; }
  bool UnitLive(int unit_id, const UnitState& unit) const;
  bool Ready(const Instant& instant, std::int64_t now_ns, bool* forced) const;
  bool MirrorCovers(const UnitState& unit, const FrameInput& frame) const;
  Solution Solve(const Instant& instant, bool forced);
  std::vector<UnitRay> CollectRays(const Instant& instant, Solution& solution, double* t_sum) const;
  void TriangulateMarkers(const std::vector<UnitRay>& rays,
                          const Instant& instant,
                          std::map<int, std::vector<int>>& excluded,
                          Solution& solution);
  bool FitBodyToPoints(std::size_t b,
                       const std::vector<MarkerSolution*>& points_by_id,
                       BodySolution& out,
                       SolutionStats& stats);
  void FitBodyToRays(std::size_t b,
                     std::int64_t t_ns,
                     const std::vector<UnitRay>& rays,
                     const std::map<int, std::vector<int>>& excluded,
                     BodySolution& out);
  void SolveBodies(const std::vector<UnitRay>& rays,
                   const std::map<int, std::vector<int>>& rejected_rays,
                   Solution& solution);
  void PruneMirrorSamples();

  TrackerOptions options_;
  std::vector<BodyDefinition> bodies_;
  std::map<int, UnitState> units_;
  std::deque<Instant> instants_;  // ordered by t_ref_ns (or frame_seq)
  std::uint64_t next_seq_ = 1;
  std::int64_t newest_exposure_end_ns_ = INT64_MIN;  // data time (max_wait_ns)
  std::int64_t last_solved_t_ns_ = INT64_MIN;
  std::uint64_t last_solved_seq_ = 0;
  bool solved_any_ = false;
  // What the tracker remembers of a body between instants (its direct pose's starts).
  struct BodyTrack {
    std::optional<geometry::RigidTransform> pose;     // the last valid pose: the warm start
    std::int64_t pose_t_ns = 0;                       // its instant
    std::optional<std::int64_t> refused_search_t_ns;  // the last global search that found none
  };
  std::vector<BodyTrack> tracks_;  // per body
  photogrammetry::ReflectionModel reflections_;
  // marker id -> (body index, index in the body) of the body that carries it, for LED axes.
  std::vector<std::pair<int, int>> body_of_marker_;
  std::optional<Eigen::Vector3d> LedAxis(int marker_id, std::int64_t t_ns) const;
  photogrammetry::TriangulatedPoint TriangulateMarker(
      const std::vector<photogrammetry::RayObservation>& rays,
      int marker_id,
      std::int64_t t_ns,
      const photogrammetry::TriangulationOptions& triangulation,
      SolutionStats& stats,
      bool* uncorrected) const;
  // Scratch of TriangulateMarkers, kept so a steady stream of instants does not allocate it
  // again for every one (issue 17); holds nothing between instants.
  std::vector<std::pair<int, int>> scratch_by_marker_;  // (marker id, ray index)
  std::vector<photogrammetry::RayObservation> scratch_obs_;
  std::vector<int> scratch_indices_;
  std::vector<int> scratch_used_;
  // Of SolveBodies and FitBodyToPoints: the instant's points by marker id (null: none) and a
  // body's fit inputs.
  std::vector<MarkerSolution*> scratch_points_by_id_;
  std::vector<Eigen::Vector3d> scratch_body_pts_, scratch_global_pts_;
  std::vector<Eigen::Matrix3d> scratch_covariances_;
  std::vector<MarkerSolution*> scratch_markers_;
  InputCounters counters_;
};

}  // namespace lvt::tracker
