#include "controller.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <utility>

#include "controller_detail.h"

namespace lvt::mirror_controller {

using namespace detail;

const char* ToString(Mode mode) {
  switch (mode) {
    case Mode::kIdle:
      return "idle";
    case Mode::kHold:
      return "hold";
    case Mode::kGoto:
      return "goto";
    case Mode::kTrack:
      return "track";
    case Mode::kFault:
      return "fault";
    case Mode::kSearch:
      return "search";
  }
  return "unknown";
}

const char* ToString(RefuseReason reason) {
  switch (reason) {
    case RefuseReason::kNone:
      return "none";
    case RefuseReason::kUnknownMode:
      return "unknown_mode";
    case RefuseReason::kNonFinite:
      return "non_finite";
    case RefuseReason::kBeyondSoftLimits:
      return "beyond_soft_limits";
    case RefuseReason::kBadMarkerId:
      return "bad_marker_id";
  }
  return "unknown";
}

const char* ToString(FaultReason reason) {
  switch (reason) {
    case FaultReason::kNone:
      return "none";
    case FaultReason::kFramesStale:
      return "frames_stale";
    case FaultReason::kEncoderFault:
      return "encoder_fault";
    case FaultReason::kEncoderStale:
      return "encoder_stale";
  }
  return "unknown";
}

const char* ToString(FeedForwardSource source) {
  switch (source) {
    case FeedForwardSource::kNone:
      return "none";
    case FeedForwardSource::kMarkers3D:
      return "markers3d";
    case FeedForwardSource::kImage:
      return "image";
  }
  return "unknown";
}

bool DriveLimits::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!(max_speed_rad_s > 0.0) || !Finite(max_speed_rad_s))
    return fail("mirror_drive.max_speed_rad_s must be > 0");
  if (!(max_accel_rad_s2 > 0.0) || !Finite(max_accel_rad_s2))
    return fail("mirror_drive.max_accel_rad_s2 must be > 0");
  if (!Finite(soft_limit_min_rad) || !Finite(soft_limit_max_rad) ||
      !(soft_limit_min_rad < soft_limit_max_rad))
    return fail("mirror_drive.soft_limit_min_rad must be below soft_limit_max_rad");
  if (encoder_counts_per_rev <= 0) return fail("mirror_drive.encoder_counts_per_rev must be > 0");
  return true;
}

bool ControllerParams::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  auto positive = [](double v) { return Finite(v) && v > 0.0; };
  auto non_negative = [](double v) { return Finite(v) && v >= 0.0; };
  if (!positive(frame_rate_hz)) return fail("frame_rate_hz must be > 0");
  if (start_mode == Mode::kFault) return fail("start_mode cannot be fault");
  if (!positive(track_gain_per_s)) return fail("track_gain_per_s must be > 0");
  if (!positive(field_half_width) || field_half_width > 1.0)
    return fail("field_half_width must be in (0, 1]");
  if (!non_negative(dead_band_rad)) return fail("dead_band_rad must be >= 0");
  if (!non_negative(feedforward_gain) || feedforward_gain > 2.0)
    return fail("feedforward_gain must be in 0..2");
  if (!positive(feedforward_window_s)) return fail("feedforward_window_s must be > 0");
  if (!positive(feedforward_max_age_s)) return fail("feedforward_max_age_s must be > 0");
  if (!non_negative(image_rate_window_s) || image_rate_window_s > 1.0)
    return fail("image_rate_window_s must be in 0..1");
  if (!positive(frame_max_age_s)) return fail("frame_max_age_s must be > 0");
  if (!positive(accel_limit_fraction) || accel_limit_fraction > 1.0)
    return fail("accel_limit_fraction must be in (0, 1]");
  if (!positive(position_gain_per_s)) return fail("position_gain_per_s must be > 0");
  if (!positive(brake_accel_fraction) || brake_accel_fraction > 1.0)
    return fail("brake_accel_fraction must be in (0, 1]");
  if (!positive(in_position_tolerance_rad)) return fail("in_position_tolerance_rad must be > 0");
  if (!positive(settle_velocity_rad_s)) return fail("settle_velocity_rad_s must be > 0");
  if (!non_negative(settle_time_s)) return fail("settle_time_s must be >= 0");
  if (!positive(frame_deadline_periods)) return fail("frame_deadline_periods must be > 0");
  if (!non_negative(frame_latency_s)) return fail("frame_latency_s must be >= 0");
  if (!positive(encoder_timeout_s)) return fail("encoder_timeout_s must be > 0");
  if (!non_negative(search_after_s)) return fail("search_after_s must be >= 0");
  if (!non_negative(search_coast_s)) return fail("search_coast_s must be >= 0");
  if (!non_negative(search_hold_s)) return fail("search_hold_s must be >= 0");
  if (!non_negative(search_3d_max_age_s)) return fail("search_3d_max_age_s must be >= 0");
  if (!non_negative(search_predict_max_s)) return fail("search_predict_max_s must be >= 0");
  if (!positive(search_sweep_speed_rad_s)) return fail("search_sweep_speed_rad_s must be > 0");
  if (!positive(search_sweep_half_width_rad))
    return fail("search_sweep_half_width_rad must be > 0");
  if (!non_negative(search_timeout_s)) return fail("search_timeout_s must be >= 0");
  return true;
}

MirrorController::MirrorController(ControllerParams params,
                                   DriveLimits limits,
                                   std::optional<calibration::UnitModel> unit)
    : params_(params), limits_(limits), unit_(std::move(unit)) {
  mode_ = params_.start_mode;
  state_.requested_mode = mode_;
  state_.mode = mode_;
  if (mode_ == Mode::kSearch) search_start_ns_ = 0;
}

void MirrorController::SetUnitModel(std::optional<calibration::UnitModel> unit) {
  unit_ = std::move(unit);
}

double MirrorController::CountsToRad(std::int64_t count) const {
  return 2.0 * kPi * static_cast<double>(count) /
         static_cast<double>(limits_.encoder_counts_per_rev);
}

void MirrorController::OnEncoder(std::uint64_t seq,
                                 std::int64_t t_ns,
                                 std::int64_t count,
                                 bool fault) {
  if (have_encoder_ && t_ns <= now_ns_) {
    ++counters_.encoder_rejected;  // a duplicate or a sample from the past: time must advance
    return;
  }
  const double angle = CountsToRad(count);
  if (have_encoder_) {
    if (seq > last_encoder_seq_ + 1) counters_.encoder_gaps += seq - last_encoder_seq_ - 1;
    const double dt = Seconds(t_ns - now_ns_);
    const double raw = (angle - angle_rad_) / dt;
    const double alpha = dt / (kVelocityFilterS + dt);
    velocity_rad_s_ += alpha * (raw - velocity_rad_s_);
  }
  have_encoder_ = true;
  last_encoder_seq_ = seq;
  now_ns_ = t_ns;
  angle_rad_ = angle;
  encoder_fault_ = fault;
  angle_history_.emplace_back(t_ns, angle);
  while (!angle_history_.empty() && angle_history_.front().first < t_ns - kAngleHistoryNs)
    angle_history_.pop_front();
  ++counters_.encoder_samples;
}

double MirrorController::AngleAt(std::int64_t t_ns) const {
  if (angle_history_.empty()) return angle_rad_;
  if (t_ns <= angle_history_.front().first) return angle_history_.front().second;
  if (t_ns >= angle_history_.back().first) return angle_history_.back().second;
  auto it = std::lower_bound(
      angle_history_.begin(), angle_history_.end(), t_ns, [](const auto& s, std::int64_t t) {
        return s.first < t;
      });
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double f = Seconds(t_ns - a.first) / Seconds(b.first - a.first);
  return a.second + f * (b.second - a.second);
}

bool MirrorController::Tracked(int marker_id) const {
  return track_ids_.empty() ||
         std::find(track_ids_.begin(), track_ids_.end(), marker_id) != track_ids_.end();
}

bool MirrorController::FramesStale() const {
  if (!have_frame_) return true;
  const double limit =
      params_.frame_deadline_periods / params_.frame_rate_hz + params_.frame_latency_s;
  return Seconds(now_ns_ - last_frame_end_ns_) > limit;
}

double MirrorController::PositionLoop(double target_rad) const {
  // Proportional near the target; far from it the braking curve sqrt(2 a e), so the mirror
  // arrives with zero speed without exceeding the acceleration limit.
  const double e = target_rad - angle_rad_;
  const double brake = limits_.max_accel_rad_s2 * params_.brake_accel_fraction;
  return std::copysign(
      std::min(std::sqrt(2.0 * brake * std::abs(e)), params_.position_gain_per_s * std::abs(e)), e);
}

void MirrorController::StartHold() {
  // Hold where a maximal braking stops the mirror, inside the soft limits.
  const double brake = limits_.max_accel_rad_s2 * params_.brake_accel_fraction;
  const double stop = angle_rad_ + velocity_rad_s_ * std::abs(velocity_rad_s_) / (2.0 * brake);
  hold_target_rad_ = std::clamp(stop, limits_.soft_limit_min_rad, limits_.soft_limit_max_rad);
  hold_set_ = true;
  settled_since_ns_ = -1;
}

void MirrorController::EnterMode(Mode mode) {
  mode_ = mode;
  settled_since_ns_ = -1;
  search_expired_ = false;
  stale_hold_ = false;
  hold_set_ = false;
  if (mode == Mode::kHold) StartHold();
  if (mode == Mode::kSearch) {
    ++counters_.searches;
    search_start_ns_ = now_ns_;
    search_centre_rad_ = ever_seen_ ? last_seen_angle_rad_ : angle_rad_;
    search_direction_ = last_command_velocity_ < 0.0 ? -1 : 1;
  }
}

CommandResult MirrorController::OnCommand(const CommandInput& command) {
  CommandResult result;
  if (have_command_ && command.seq == last_command_seq_) {
    ++counters_.commands_duplicate;
    result.duplicate = true;
    result.message = "seq " + std::to_string(command.seq) + " already acted on";
    return result;
  }
  have_command_ = true;
  last_command_seq_ = command.seq;
  auto refuse = [&](RefuseReason reason, const std::string& message) {
    ++counters_.commands_refused[reason];
    result.reason = reason;
    result.message = message;
    return result;
  };
  Mode mode;
  switch (command.mode) {
    case 0:
      mode = Mode::kIdle;
      break;
    case 1:
      mode = Mode::kHold;
      break;
    case 2:
      mode = Mode::kGoto;
      break;
    case 3:
      mode = Mode::kTrack;
      break;
    case 5:
      mode = Mode::kSearch;
      break;
    case 4:
      return refuse(RefuseReason::kUnknownMode, "MIRROR_FAULT is a state, not a command");
    default:
      return refuse(RefuseReason::kUnknownMode,
                    "mode " + std::to_string(command.mode) + " is not a MirrorMode");
  }
  if (mode == Mode::kGoto) {
    if (!Finite(command.target_angle_rad))
      return refuse(RefuseReason::kNonFinite, "target_angle_rad is not finite");
    if (command.target_angle_rad < limits_.soft_limit_min_rad ||
        command.target_angle_rad > limits_.soft_limit_max_rad) {
      return refuse(RefuseReason::kBeyondSoftLimits,
                    "target_angle_rad " + std::to_string(command.target_angle_rad) +
                        " is outside the soft limits [" +
                        std::to_string(limits_.soft_limit_min_rad) + ", " +
                        std::to_string(limits_.soft_limit_max_rad) + "]");
    }
  }
  for (int id : command.track_marker_ids) {
    if (id < 0 || id > kMaxMarkerId)
      return refuse(RefuseReason::kBadMarkerId,
                    "track_marker_ids has " + std::to_string(id) + " (markers are 0..127)");
  }
  ++counters_.commands_accepted;
  result.accepted = true;
  state_.requested_mode = mode;
  if (mode == Mode::kTrack || mode == Mode::kSearch) track_ids_ = command.track_marker_ids;
  if (mode == Mode::kGoto) goto_target_rad_ = command.target_angle_rad;
  EnterMode(mode);
  return result;
}

ServoOutput MirrorController::Limit(double wanted_rad_s, double dt_s) {
  const double accel = limits_.max_accel_rad_s2 * params_.accel_limit_fraction;
  const double brake = limits_.max_accel_rad_s2 * params_.brake_accel_fraction;
  double v = std::clamp(wanted_rad_s, -limits_.max_speed_rad_s, limits_.max_speed_rad_s);
  // Soft limits: never faster towards a limit than a braking at `brake` can stop before it.
  const double room_up = limits_.soft_limit_max_rad - angle_rad_;
  const double room_down = angle_rad_ - limits_.soft_limit_min_rad;
  const double up = room_up > 0.0 ? std::sqrt(2.0 * brake * room_up) : 0.0;
  const double down = room_down > 0.0 ? std::sqrt(2.0 * brake * room_down) : 0.0;
  state_.soft_limited = false;
  if (v > up || v < -down) {
    v = std::clamp(v, -down, up);
    state_.soft_limited = true;
    ++counters_.soft_limit_clamps;
  }
  v = std::clamp(v, last_command_velocity_ - accel * dt_s, last_command_velocity_ + accel * dt_s);
  state_.commanded_accel_rad_s2 = (v - last_command_velocity_) / dt_s;
  state_.commanded_velocity_rad_s = v;
  last_command_velocity_ = v;
  return {true, v, accel};
}

ServoOutput MirrorController::Update() {
  const double default_dt = 1e-3;
  double dt = last_update_ns_ > 0 && now_ns_ > last_update_ns_ ? Seconds(now_ns_ - last_update_ns_)
                                                               : default_dt;
  dt = std::clamp(dt, 1e-5, 0.05);
  last_update_ns_ = now_ns_;
  state_.t_ns = now_ns_;
  state_.encoder_angle_rad = angle_rad_;
  state_.velocity_rad_s = velocity_rad_s_;
  state_.fault = FaultReason::kNone;
  state_.in_position = false;
  state_.feedforward_active = false;
  state_.feedforward_rad_s = 0.0;
  state_.frame_age_s = have_frame_ ? Seconds(now_ns_ - last_frame_end_ns_) : -1.0;
  state_.sample_age_s = frame_error_valid_ ? Seconds(now_ns_ - frame_sample_ns_) : -1.0;
  state_.markers3d_age_s = last3d_ns_ > 0 ? Seconds(now_ns_ - last3d_ns_) : -1.0;

  if (encoder_fault_) {
    // The count cannot be trusted: no position loop; stop at the drive's acceleration.
    state_.mode = Mode::kFault;
    state_.fault = FaultReason::kEncoderFault;
    state_.target_angle_rad = angle_rad_;
    hold_set_ = false;
    return Limit(0.0, dt);
  }
  Steering steer;
  switch (mode_) {
    case Mode::kIdle:
      state_.mode = Mode::kIdle;
      state_.target_angle_rad = angle_rad_;
      state_.commanded_velocity_rad_s = 0.0;
      state_.commanded_accel_rad_s2 = 0.0;
      last_command_velocity_ = velocity_rad_s_;  // a later mode starts from the actual speed
      return {false, 0.0, limits_.max_accel_rad_s2 * params_.accel_limit_fraction};
    case Mode::kHold:
      if (!hold_set_) StartHold();
      steer = {PositionLoop(hold_target_rad_), hold_target_rad_, true};
      state_.mode = Mode::kHold;
      break;
    case Mode::kGoto:
      steer = {PositionLoop(goto_target_rad_), goto_target_rad_, true};
      state_.mode = Mode::kGoto;
      break;
    case Mode::kTrack:
    case Mode::kSearch:
    case Mode::kFault:
      steer = SteerToMarkers();
      break;
  }
  state_.target_angle_rad = steer.target_rad;
  if (steer.settle_check) {
    const bool close =
        std::abs(steer.target_rad - angle_rad_) <= params_.in_position_tolerance_rad &&
        std::abs(velocity_rad_s_) <= params_.settle_velocity_rad_s;
    if (!close) {
      settled_since_ns_ = -1;
    } else if (settled_since_ns_ < 0) {
      settled_since_ns_ = now_ns_;
    }
    state_.in_position =
        close && Seconds(now_ns_ - settled_since_ns_) >= params_.settle_time_s - 1e-9;
  }
  return Limit(steer.wanted_rad_s, dt);
}

MirrorController::Steering MirrorController::SteerToMarkers() {
  if (FramesStale()) {
    if (!stale_hold_) {
      stale_hold_ = true;
      ++counters_.stale_frame_holds;
      StartHold();
    }
    state_.mode = Mode::kFault;
    state_.fault = FaultReason::kFramesStale;
    return {PositionLoop(hold_target_rad_), hold_target_rad_, false};
  }
  if (stale_hold_) {
    stale_hold_ = false;
    hold_set_ = false;
  }
  const Target3D target3d = Centroid3D();
  state_.markers3d_fresh = target3d.markers;
  // The feed-forward: the tracker's 3D when fresh (it knows the range, so its rate is the
  // subject's now), else the camera's own marker azimuths (a rate over the last
  // image_rate_window_s). With two units the tracker has 3D only for markers both see,
  // so a subject one unit alone sees still gets a feed-forward from that unit's frames.
  std::optional<double> ff = FeedForwardRate(target3d, angle_rad_);
  state_.feedforward_source = ff ? FeedForwardSource::kMarkers3D : FeedForwardSource::kNone;
  if (!ff && params_.feedforward_gain > 0.0) {
    ff = ImageRate();
    if (ff) state_.feedforward_source = FeedForwardSource::kImage;
  }
  const double ff_rate = ff ? params_.feedforward_gain * *ff : 0.0;
  state_.feedforward_active = ff.has_value();
  state_.feedforward_rad_s = ff_rate;
  const bool seen =
      frame_error_valid_ && Seconds(now_ns_ - frame_sample_ns_) <= params_.frame_max_age_s;
  if (seen) {
    if (mode_ == Mode::kSearch) {
      ++counters_.reacquisitions;
      mode_ = Mode::kTrack;
      search_expired_ = false;
    }
    // TRACK: eq. 6.1's error through the gain, on top of the feed-forward.
    const double e = TrackError(target3d, ff_rate);
    const double beyond = std::max(std::abs(e) - params_.dead_band_rad, 0.0);
    last_rate_rad_s_ = ff_rate;
    state_.pointing_error_rad = e;
    state_.in_position = beyond == 0.0;
    state_.mode = Mode::kTrack;
    return {ff_rate + params_.track_gain_per_s * std::copysign(beyond, e), angle_rad_ + e, false};
  }
  if (mode_ == Mode::kTrack) {
    if (ever_seen_ && Seconds(now_ns_ - last_seen_ns_) < params_.search_after_s) {
      // A short dropout (occlusion of every marker for a frame or two): follow where they
      // are predicted to be.
      const double target = PredictedDirection(params_.search_after_s);
      state_.mode = Mode::kTrack;
      return {last_rate_rad_s_ + params_.track_gain_per_s * (target - angle_rad_), target, false};
    }
    EnterMode(Mode::kSearch);
  }
  return Search(target3d, ff_rate);
}

MirrorController::Steering MirrorController::Search(const Target3D& target3d, double ff_rate) {
  // SEARCH (docs/mirror-controller.md): steer to a fresh 3D position; else coast at the
  // last velocity; then head for the last known 3D position or sweep about the last
  // seen direction; after the timeout hold until the markers come back.
  state_.mode = Mode::kSearch;
  const double elapsed = Seconds(now_ns_ - search_start_ns_);
  if (params_.search_timeout_s > 0.0 && elapsed > params_.search_timeout_s) {
    if (!search_expired_) {
      search_expired_ = true;
      StartHold();
    }
    state_.mode = Mode::kHold;
    return {PositionLoop(hold_target_rad_), hold_target_rad_, false};
  }
  const double age3d = Seconds(now_ns_ - target3d.t_ns);
  std::optional<double> e3;
  if (target3d.valid && age3d <= params_.search_3d_max_age_s) {
    const double ahead = std::clamp(age3d, 0.0, params_.search_predict_max_s);
    const Eigen::Vector3d predicted =
        target3d.position_m + (target3d.has_velocity ? ahead : 0.0) * target3d.velocity_m_s;
    e3 = PointingErrorTo(predicted, angle_rad_);
  }
  const auto sweep_limited = [&](double target) {
    return Steering{std::clamp(PositionLoop(target),
                               -params_.search_sweep_speed_rad_s,
                               params_.search_sweep_speed_rad_s),
                    target,
                    false};
  };
  if (e3 && age3d <= params_.feedforward_max_age_s) {
    return {ff_rate + params_.track_gain_per_s * *e3, angle_rad_ + *e3, false};
  }
  if (elapsed < params_.search_coast_s) {
    // A subject that left the field while being tracked most likely went on as it was
    // going: follow the predicted direction (the last rate) for the coast time.
    const double target = PredictedDirection(params_.search_after_s + params_.search_coast_s);
    search_centre_rad_ = ever_seen_ ? target : angle_rad_;
    return {ever_seen_ ? last_rate_rad_s_ + params_.track_gain_per_s * (target - angle_rad_) : 0.0,
            target,
            false};
  }
  if (e3) {
    const double target = angle_rad_ + *e3;
    if (std::abs(*e3) < params_.search_sweep_half_width_rad * 0.5) search_centre_rad_ = target;
    return sweep_limited(target);
  }
  if (ever_seen_ && elapsed < params_.search_coast_s + params_.search_hold_s) {
    // Then wait where the subject was predicted: a marker set that turned away or was
    // occluded most likely comes back near there, and a sweep started at once would be
    // half a field away when it does. (Nothing ever seen: sweep at once, there is no
    // better guess; measured on the live walker, whose start is 0.9 rad off one unit.)
    return sweep_limited(
        std::clamp(search_centre_rad_, limits_.soft_limit_min_rad, limits_.soft_limit_max_rad));
  }
  const double hi = std::min(search_centre_rad_ + params_.search_sweep_half_width_rad,
                             limits_.soft_limit_max_rad);
  const double lo = std::max(search_centre_rad_ - params_.search_sweep_half_width_rad,
                             limits_.soft_limit_min_rad);
  if (search_direction_ > 0 && angle_rad_ >= hi) search_direction_ = -1;
  if (search_direction_ < 0 && angle_rad_ <= lo) search_direction_ = 1;
  const Steering steer = sweep_limited(search_direction_ > 0 ? hi : lo);
  if (std::abs(steer.wanted_rad_s) < 0.05 * params_.search_sweep_speed_rad_s)
    search_direction_ = -search_direction_;
  return steer;
}

ServoOutput MirrorController::EncoderLost() {
  state_.mode = Mode::kFault;
  state_.fault = FaultReason::kEncoderStale;
  state_.in_position = false;
  state_.commanded_velocity_rad_s = 0.0;
  state_.commanded_accel_rad_s2 = 0.0;
  last_command_velocity_ = 0.0;
  hold_set_ = false;
  stale_hold_ = false;
  return {true, 0.0, limits_.max_accel_rad_s2 * params_.accel_limit_fraction};
}

}  // namespace lvt::mirror_controller
