// mirror_controller_core: the mirror controller of one camera/mirror unit, free of DDS, files
// and logging (docs/mirror-controller.md). The service (mirror_controller_service.h) feeds it
// the encoder, the camera frames, the tracker's 3D markers and MirrorCommands, and sends what
// Update() returns to the drive; the closed-loop tests feed it from the virtual lab directly.
//
// Modes: IDLE (drive disabled), HOLD (stop, then hold where it stopped), GOTO (go to an encoder
// angle and report in_position once settled), TRACK (thesis 6.1.4: the mean image position of
// the active markers rotated by the mirror angle, eq. 6.1, is the pointing error; proportional
// control with a dead band, plus a feed-forward rate from the tracker's 3D markers), SEARCH
// (reacquire a lost subject) and FAULT (holding: encoder fault or camera frames stale).
//
// All times are lab-clock ns taken from the inputs (the newest encoder sample is "now"), so the
// core runs the same in real time and in lockstep simulation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/mirror_model.h"

namespace lvt::mirror_controller {

// Same order as lvt::MirrorMode in idl/lvt/mirror.idl (MIRROR_SEARCH appended last there).
enum class Mode { kIdle, kHold, kGoto, kTrack, kFault, kSearch };
const char* ToString(Mode mode);

// The drive limits of the unit ([[unit]] mirror_drive in the lab config).
struct DriveLimits {
  double max_speed_rad_s = 12.566;
  double max_accel_rad_s2 = 25.0;
  double soft_limit_min_rad = -3.1;
  double soft_limit_max_rad = 3.1;
  std::int64_t encoder_counts_per_rev = calibration::kThesisEncoderCountsPerRev;
  bool IsValid(std::string* why) const;
};

// Tuning: the [services.mirror_controller] keys (docs/mirror-controller.md lists each key,
// its default and why). Defaults are for the SELSPOT/Dynaserv unit of thesis 6.1.
struct ControllerParams {
  double frame_rate_hz = 200.0;  // the unit's frame_rate_hz (sets the frame deadline)
  Mode start_mode = Mode::kTrack;

  // TRACK (6.1.4). The point tracked: the thesis' mean of the active markers' eq. 6.1
  // coordinates, or the middle of their extent (min + max) / 2, which keeps a spread-out
  // marker set (a sprinter's legs at 3 m span nearly the whole field) inside the field.
  enum class Centre { kMean, kExtent };
  Centre track_centre = Centre::kExtent;
  // Half the detector in normalised units (2048 SU / d = tan 15 deg = 0.268), a little less.
  double field_half_width = 0.262;
  double track_gain_per_s = 15.0;       // velocity per rad of pointing error
  double dead_band_rad = 0.004;         // no proportional action within this error
  double feedforward_gain = 1.0;        // 0 turns the 3D feed-forward off
  double feedforward_window_s = 0.1;    // 3D history used for the velocity fit
  double feedforward_max_age_s = 0.06;  // newer 3D data than this feeds forward
  // The camera's own feed-forward: each tracked marker's azimuth (encoder angle at its sample
  // time plus its eq. 6.1 offset) fitted over this window gives the subject's turn rate without
  // any 3D data (used when the tracker's 3D is not fresh; 0 turns it off).
  double image_rate_window_s = 0.04;
  double frame_max_age_s = 0.05;       // older pointing errors are not used
  double accel_limit_fraction = 0.95;  // of max_accel, headroom for the drive's own loop

  // GOTO / HOLD.
  double position_gain_per_s = 30.0;
  double brake_accel_fraction = 0.8;  // braking curve sqrt(2 a e) with this share of max_accel
  double in_position_tolerance_rad = 1e-3;
  double settle_velocity_rad_s = 0.02;
  double settle_time_s = 0.05;

  // Safety: frames older than deadline_periods / frame_rate_hz + frame_latency_s (lab time,
  // newest exposure end vs newest encoder sample) stop TRACK and SEARCH: FAULT, holding.
  double frame_deadline_periods = 1.5;
  double frame_latency_s = 0.01;
  double encoder_timeout_s = 0.05;  // Update() with no newer encoder sample: FAULT, stop

  // SEARCH.
  double search_after_s = 0.03;       // TRACK with no active marker this long -> SEARCH
  double search_coast_s = 0.2;        // first: follow the predicted direction this long
  double search_hold_s = 1.0;         // no 3D: then wait where the subject was predicted
  double search_3d_max_age_s = 3.0;   // a 3D position this recent is steered to
  double search_predict_max_s = 0.5;  // 3D extrapolation horizon at its fitted velocity
  double search_sweep_speed_rad_s = 1.0;
  double search_sweep_half_width_rad = 0.6;
  double search_timeout_s = 10.0;  // then HOLD until the markers come back (0 = never)

  bool IsValid(std::string* why) const;
};

// One marker of a CameraFrame as the controller needs it.
struct ImageMarker {
  int marker_id = 0;
  double u_normalized = 0.0;  // u' = ubar / d, real camera frame
  double v_normalized = 0.0;
  std::int64_t t_sample_ns = 0;
};

struct FrameInput {
  std::uint64_t frame_seq = 0;
  std::int64_t t_exposure_start_ns = 0;
  std::int64_t t_exposure_end_ns = 0;
  std::vector<ImageMarker> markers;  // usable markers only (the caller drops bad status)
};

struct Point3D {
  int marker_id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // global
  std::int64_t t_ns = 0;                                 // lab clock
};

struct Markers3DInput {
  std::int64_t t_ns = 0;
  std::vector<Point3D> markers;  // POINT_OK markers only
};

enum class RefuseReason { kNone, kUnknownMode, kNonFinite, kBeyondSoftLimits, kBadMarkerId };
const char* ToString(RefuseReason reason);

struct CommandInput {
  std::uint64_t seq = 0;
  int mode = 0;  // lvt::MirrorMode value as received (may be out of range)
  double target_angle_rad = 0.0;
  std::vector<int> track_marker_ids;
  std::string issuer;
};

struct CommandResult {
  bool accepted = false;
  bool duplicate = false;  // same seq as the last command acted on: ignored, not refused
  RefuseReason reason = RefuseReason::kNone;
  std::string message;  // names what was wrong
};

struct ServoOutput {
  bool enabled = true;  // false: SERVO_DISABLED
  double velocity_rad_s = 0.0;
  double max_accel_rad_s2 = 0.0;
};

enum class FaultReason { kNone, kFramesStale, kEncoderFault, kEncoderStale };
const char* ToString(FaultReason reason);

// Where TRACK's feed-forward rate came from.
enum class FeedForwardSource { kNone, kMarkers3D, kImage };
const char* ToString(FeedForwardSource source);

struct ControllerState {
  std::int64_t t_ns = 0;
  Mode mode = Mode::kTrack;            // what the mirror does now (reported)
  Mode requested_mode = Mode::kTrack;  // last accepted command / start mode
  FaultReason fault = FaultReason::kNone;
  double encoder_angle_rad = 0.0;
  double velocity_rad_s = 0.0;    // estimated from the encoder
  double target_angle_rad = 0.0;  // GOTO/HOLD target; TRACK: where the markers are now
  bool in_position = false;
  double pointing_error_rad = 0.0;  // TRACK: eq. 6.1 error brought to now (rad)
  int markers_used = 0;             // active markers in the newest frame
  bool feedforward_active = false;
  double feedforward_rad_s = 0.0;
  FeedForwardSource feedforward_source = FeedForwardSource::kNone;
  double commanded_velocity_rad_s = 0.0;
  double commanded_accel_rad_s2 = 0.0;
  bool soft_limited = false;  // the last command was cut by a soft limit
  // Diagnostics (the service's trace and metrics): how old the inputs were at this step.
  double frame_age_s = -1.0;      // now - newest frame's exposure end (-1: no frame yet)
  double sample_age_s = -1.0;     // now - the pointing error's mean sample time (-1: none)
  double markers3d_age_s = -1.0;  // now - newest 3D marker time (-1: none)
  int markers3d_fresh = 0;        // tracked 3D markers of the newest instants
};

struct ControllerCounters {
  std::uint64_t encoder_samples = 0;
  std::uint64_t encoder_gaps = 0;      // samples missing (seq jumps)
  std::uint64_t encoder_rejected = 0;  // out of order / duplicate time
  std::uint64_t frames = 0;
  std::uint64_t frames_rejected = 0;   // out of order
  std::uint64_t markers_rejected = 0;  // non-finite or absurd normalised coordinates
  std::uint64_t markers3d = 0;
  std::uint64_t points3d_rejected = 0;  // non-finite positions
  std::uint64_t commands_accepted = 0;
  std::uint64_t commands_duplicate = 0;
  std::map<RefuseReason, std::uint64_t> commands_refused;
  std::uint64_t stale_frame_holds = 0;  // entries into FAULT because frames went stale
  std::uint64_t searches = 0;           // entries into SEARCH
  std::uint64_t reacquisitions = 0;     // SEARCH -> TRACK with markers seen again
  std::uint64_t soft_limit_clamps = 0;  // updates whose command a soft limit cut
};

class MirrorController {
 public:
  // Precondition: params.IsValid() and limits.IsValid() (checked by the service at start).
  // `unit` is the unit's LVT calibration; without it there is no 3D feed-forward and SEARCH
  // cannot steer to a 3D position (it coasts and sweeps only).
  MirrorController(ControllerParams params,
                   DriveLimits limits,
                   std::optional<calibration::UnitModel> unit);

  // Encoder reading: count as latched (unwrapped), at t_ns. Drives the clock.
  void OnEncoder(std::uint64_t seq, std::int64_t t_ns, std::int64_t count, bool fault);
  void OnFrame(const FrameInput& frame);
  void OnMarkers3D(const Markers3DInput& markers);
  CommandResult OnCommand(const CommandInput& command);
  // A new calibration (or none) at run time.
  void SetUnitModel(std::optional<calibration::UnitModel> unit);

  // One control step at the newest encoder time (call after each OnEncoder batch).
  ServoOutput Update();
  // The encoder stopped (no sample for encoder_timeout_s of wall time, judged by the caller):
  // FAULT, and a stop command the drive executes at its own acceleration limit.
  ServoOutput EncoderLost();

  const ControllerState& state() const { return state_; }
  const ControllerCounters& counters() const { return counters_; }
  const ControllerParams& params() const { return params_; }
  const DriveLimits& limits() const { return limits_; }
  std::int64_t now_ns() const { return now_ns_; }

  // Eq. 6.1 generalised: the image roll angle Theta at an encoder angle, so that
  // e = u' cos Theta + v' sin Theta is the horizontal pointing error (positive: turn the mirror
  // positively). From the calibration when there is one, else the nominal Theta = encoder
  // angle (docs/mirror-controller.md, derivation).
  double ImageRollAngle(double encoder_angle_rad) const;
  // The mirror turn (rad) that brings a global point to the centre of view at an encoder
  // angle; empty without a calibration.
  std::optional<double> PointingErrorTo(const Eigen::Vector3d& point_m,
                                        double encoder_angle_rad) const;

 private:
  struct Target3D {
    bool valid = false;
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // centroid at t_ns
    Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();
    bool has_velocity = false;
    std::int64_t t_ns = 0;
    int markers = 0;  // tracked markers in the centroid
  };
  // What one control step asks of the drive: a velocity, the angle it steers to (reported as
  // target_angle_rad) and whether in_position is judged by settling there (HOLD, GOTO).
  struct Steering {
    double wanted_rad_s = 0.0;
    double target_rad = 0.0;
    bool settle_check = false;
  };
  // TRACK, SEARCH and the FAULT of stale frames (docs/mirror-controller.md, modes).
  Steering SteerToMarkers();
  Steering Search(const Target3D& target3d, double ff_rate);
  // The view at an encoder angle (eqs 5.17-5.22, with the calibration): the virtual camera,
  // the mirror's rotation axis and the viewing direction, all global. Empty without one.
  struct View {
    photogrammetry::CameraPose pose;
    Eigen::Vector3d axis = Eigen::Vector3d::UnitY();  // unit
    Eigen::Vector3d look = Eigen::Vector3d::UnitZ();  // the principal axis, unit
  };
  std::optional<View> ViewAt(double encoder_angle_rad) const;
  double AngleAt(std::int64_t t_ns) const;  // encoder angle interpolated from the history
  double CountsToRad(std::int64_t count) const;
  bool FramesStale() const;
  Target3D Centroid3D() const;
  std::optional<double> FeedForwardRate(const Target3D& target, double encoder_angle_rad) const;
  // TRACK's error now from the newest frame; with the extent centre, markers the camera does
  // not see but the tracker has (fresh 3D) widen the extent.
  double TrackError(const Target3D& target, double ff_rate) const;
  void UpdateImageRate(const std::vector<int>& ids,
                       const std::vector<std::pair<double, double>>& uv,
                       const std::vector<std::int64_t>& times);
  // The subject's turn rate from the camera's own frames (image_rate_window_s), if fresh.
  std::optional<double> ImageRate() const;
  // Where the markers are expected now after they were last seen: the last seen direction
  // moved on at the last rate, for at most `horizon_s`.
  double PredictedDirection(double horizon_s) const;
  double PositionLoop(double target_rad) const;
  void EnterMode(Mode mode);
  void StartHold();
  ServoOutput Limit(double wanted_rad_s, double dt_s);
  bool Tracked(int marker_id) const;

  ControllerParams params_;
  DriveLimits limits_;
  std::optional<calibration::UnitModel> unit_;
  ControllerState state_;
  ControllerCounters counters_;

  // Encoder.
  bool have_encoder_ = false;
  std::uint64_t last_encoder_seq_ = 0;
  std::int64_t now_ns_ = 0;
  std::int64_t last_update_ns_ = 0;
  bool encoder_fault_ = false;
  double angle_rad_ = 0.0;
  double velocity_rad_s_ = 0.0;
  std::deque<std::pair<std::int64_t, double>> angle_history_;  // (t_ns, encoder angle)

  // Frames.
  bool have_frame_ = false;
  std::uint64_t last_frame_seq_ = 0;
  std::int64_t last_frame_end_ns_ = 0;
  bool frame_error_valid_ = false;
  double frame_error_rad_ = 0.0;      // eq. 6.1 at the frame's mean sample time
  std::int64_t frame_sample_ns_ = 0;  // mean sample time of the markers used
  double frame_angle_rad_ = 0.0;      // encoder angle at that time
  struct FrameMarker {
    int id = 0;
    double u = 0.0, v = 0.0;  // normalised image position
  };
  std::vector<FrameMarker> frame_markers_;  // the newest frame's active markers
  double frame_roll_rad_ = 0.0;             // Theta of eq. 6.1 at the frame
  std::int64_t last_seen_ns_ = 0;           // newest frame with an active marker
  double last_seen_angle_rad_ = 0.0;
  bool ever_seen_ = false;
  // Image feed-forward: per tracked marker, recent (sample time, azimuth in encoder terms).
  std::map<int, std::deque<std::pair<std::int64_t, double>>> image_azimuth_;
  bool image_rate_valid_ = false;
  double image_rate_rad_s_ = 0.0;
  std::int64_t image_rate_ns_ = 0;
  double last_rate_rad_s_ = 0.0;  // the feed-forward rate of the last step with markers seen

  // 3D markers: per marker, recent (t_ns, position).
  std::map<int, std::deque<std::pair<std::int64_t, Eigen::Vector3d>>> history3d_;
  std::int64_t last3d_ns_ = 0;

  // Commands and modes.
  bool have_command_ = false;
  std::uint64_t last_command_seq_ = 0;
  std::vector<int> track_ids_;
  Mode mode_ = Mode::kTrack;  // internal mode: IDLE, HOLD, GOTO, TRACK or SEARCH
  double goto_target_rad_ = 0.0;
  double hold_target_rad_ = 0.0;
  bool hold_set_ = false;
  std::int64_t settled_since_ns_ = -1;
  bool stale_hold_ = false;  // holding because frames are stale (reported FAULT)
  std::int64_t search_start_ns_ = 0;
  double search_centre_rad_ = 0.0;
  int search_direction_ = 1;
  bool search_expired_ = false;
  double last_command_velocity_ = 0.0;
};

}  // namespace lvt::mirror_controller
