#include "controller.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <utility>

namespace lvt::mirror_controller {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kMaxMarkerId = 127;                    // IDL MAX_MARKERS - 1
constexpr std::int64_t kAngleHistoryNs = 200000000;  // covers any frame's latency
// Normalised image coordinates beyond tan(45 deg) cannot come from a 30 deg camera: garbage.
constexpr double kMaxNormalized = 1.0;
// Encoder velocity estimate: first-order filter of the sample differences. 5 ms keeps the
// quantisation (2 pi / 655360 per ms = 0.0096 rad/s) out of in_position without lagging
// the 25 rad/s^2 motions much.
constexpr double kVelocityFilterS = 0.005;
// Faster than any subject turns about a unit (a sprinter at 10 m/s and 1 m: 10 rad/s).
constexpr double kMaxSubjectRateRadS = 15.0;

double Seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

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

double MirrorController::ImageRollAngle(double encoder_angle_rad) const {
  if (!unit_) return encoder_angle_rad;
  // The left horizontal direction of the view (axis x principal axis) imaged in the real
  // camera: its (u', v') direction is (cos Theta, sin Theta) of eq. 6.1.
  const double theta = calibration::MirrorAngleFromEncoder(*unit_, encoder_angle_rad);
  const photogrammetry::CameraPose pose = calibration::VirtualCameraAtAngle(*unit_, theta);
  const Eigen::Vector3d axis = calibration::MirrorAxisInGlobal(*unit_).normalized();
  const Eigen::Vector3d look = pose.M.row(2).transpose();
  const Eigen::Vector3d side = axis.cross(look);
  const Eigen::Vector3d side_in_camera = pose.M * side;
  return std::atan2(side_in_camera.y(), side_in_camera.x());
}

std::optional<double> MirrorController::PointingErrorTo(const Eigen::Vector3d& point_m,
                                                        double encoder_angle_rad) const {
  if (!unit_) return std::nullopt;
  const double theta = calibration::MirrorAngleFromEncoder(*unit_, encoder_angle_rad);
  const photogrammetry::CameraPose pose = calibration::VirtualCameraAtAngle(*unit_, theta);
  const Eigen::Vector3d axis = calibration::MirrorAxisInGlobal(*unit_).normalized();
  const Eigen::Vector3d look = pose.M.row(2).transpose();
  const Eigen::Vector3d r = point_m - pose.x_oc;
  // Azimuths about the mirror axis: the view turns 1:1 with the mirror (the derivation in
  // docs/mirror-controller.md), so the azimuth difference is the turn needed.
  const Eigen::Vector3d r_p = r - r.dot(axis) * axis;
  const Eigen::Vector3d l_p = look - look.dot(axis) * axis;
  if (r_p.norm() < 1e-6 || l_p.norm() < 1e-6) return std::nullopt;
  return std::atan2(l_p.cross(r_p).dot(axis), l_p.dot(r_p));
}

void MirrorController::OnFrame(const FrameInput& frame) {
  if (have_frame_ && frame.t_exposure_end_ns < last_frame_end_ns_) {
    ++counters_.frames_rejected;  // older than one already used
    return;
  }
  ++counters_.frames;
  have_frame_ = true;
  last_frame_seq_ = frame.frame_seq;
  last_frame_end_ns_ = frame.t_exposure_end_ns;
  double sum_t = 0.0;
  std::vector<std::pair<double, double>> uv;
  std::vector<int> ids;
  std::vector<std::int64_t> times;
  const std::int64_t mid_ns =
      frame.t_exposure_start_ns + (frame.t_exposure_end_ns - frame.t_exposure_start_ns) / 2;
  for (const ImageMarker& m : frame.markers) {
    if (!Finite(m.u_normalized) || !Finite(m.v_normalized) ||
        std::abs(m.u_normalized) > kMaxNormalized || std::abs(m.v_normalized) > kMaxNormalized) {
      ++counters_.markers_rejected;
      continue;
    }
    if (!Tracked(m.marker_id)) continue;
    uv.emplace_back(m.u_normalized, m.v_normalized);
    ids.push_back(m.marker_id);
    times.push_back(m.t_sample_ns != 0 ? m.t_sample_ns : mid_ns);
    sum_t += Seconds(times.back() - frame.t_exposure_start_ns);
  }
  const int used = static_cast<int>(uv.size());
  state_.markers_used = used;
  if (used == 0) {
    frame_error_valid_ = false;
    return;
  }
  frame_sample_ns_ =
      frame.t_exposure_start_ns + static_cast<std::int64_t>(std::llround(sum_t / used * 1e9));
  frame_angle_rad_ = AngleAt(frame_sample_ns_);
  // Eq. 6.1: each image position rotated by the mirror angle gives that marker's horizontal
  // offset; atan turns the normalised coordinate (a tangent) into the turn that centres it.
  const double roll = ImageRollAngle(frame_angle_rad_);
  const double c = std::cos(roll), s = std::sin(roll);
  if (params_.track_centre == ControllerParams::Centre::kMean) {
    double u = 0.0, v = 0.0;
    for (const auto& [mu, mv] : uv) {
      u += mu;
      v += mv;
    }
    frame_error_rad_ = std::atan((u * c + v * s) / used);
  } else {
    double lo = 1e9, hi = -1e9;
    frame_markers_.clear();
    for (std::size_t k = 0; k < uv.size(); ++k) {
      const double e = std::atan(uv[k].first * c + uv[k].second * s);
      lo = std::min(lo, e);
      hi = std::max(hi, e);
      frame_markers_.push_back({ids[k], uv[k].first, uv[k].second});
    }
    frame_error_rad_ = 0.5 * (lo + hi);
  }
  frame_roll_rad_ = roll;
  frame_error_valid_ = true;
  UpdateImageRate(ids, uv, times);
  last_seen_ns_ = frame_sample_ns_;
  last_seen_angle_rad_ = frame_angle_rad_ + frame_error_rad_;
  ever_seen_ = true;
}

void MirrorController::UpdateImageRate(const std::vector<int>& ids,
                                       const std::vector<std::pair<double, double>>& uv,
                                       const std::vector<std::int64_t>& times) {
  if (params_.image_rate_window_s <= 0.0 || ids.empty()) return;
  std::int64_t newest = times.front();
  for (std::size_t k = 0; k < ids.size(); ++k) {
    newest = std::max(newest, times[k]);
    // A marker's azimuth in encoder terms: the encoder angle when its LED pulsed plus its
    // eq. 6.1 offset in the view. The view turns 1:1 with the mirror (the derivation in
    // docs/mirror-controller.md), so this is the marker's direction about the mirror axis
    // whatever the mirror did meanwhile, and its rate is the subject's own.
    const double angle = AngleAt(times[k]);
    const double roll = ImageRollAngle(angle);
    const double az =
        angle + std::atan(uv[k].first * std::cos(roll) + uv[k].second * std::sin(roll));
    auto& h = image_azimuth_[ids[k]];
    if (!h.empty()) {
      const double dt = Seconds(times[k] - h.back().first);
      if (dt <= 0.0) continue;  // the same pulse again
      // A jump no subject makes in the time (a reflection taken for the marker) restarts the
      // marker's history rather than bending its rate.
      if (std::abs(az - h.back().second) > kMaxSubjectRateRadS * dt + 0.01) h.clear();
    }
    h.emplace_back(times[k], az);
  }
  const auto window = static_cast<std::int64_t>(params_.image_rate_window_s * 1e9);
  const double min_span_s = 1.5 / params_.frame_rate_hz;
  std::vector<double> rates;
  for (auto it = image_azimuth_.begin(); it != image_azimuth_.end();) {
    auto& h = it->second;
    while (!h.empty() && h.front().first < newest - window) h.pop_front();
    if (h.empty()) {
      it = image_azimuth_.erase(it);
      continue;
    }
    if (h.size() >= 3 && Seconds(h.back().first - h.front().first) >= min_span_s) {
      // Least-squares slope: the marker's turn rate over the window.
      double mean_t = 0.0, mean_a = 0.0;
      for (const auto& [t, a] : h) {
        mean_t += Seconds(t - h.back().first);
        mean_a += a;
      }
      mean_t /= static_cast<double>(h.size());
      mean_a /= static_cast<double>(h.size());
      double stt = 0.0, sta = 0.0;
      for (const auto& [t, a] : h) {
        const double dt = Seconds(t - h.back().first) - mean_t;
        stt += dt * dt;
        sta += dt * (a - mean_a);
      }
      if (stt > 0.0) rates.push_back(sta / stt);
    }
    ++it;
  }
  if (rates.empty()) return;
  // The median over markers: a marker whose image is disturbed (a reflection merging with it,
  // a limb swinging across) does not carry the rate.
  std::sort(rates.begin(), rates.end());
  const std::size_t n = rates.size();
  image_rate_rad_s_ = n % 2 == 1 ? rates[n / 2] : 0.5 * (rates[n / 2 - 1] + rates[n / 2]);
  image_rate_valid_ = true;
  image_rate_ns_ = frame_sample_ns_;
}

std::optional<double> MirrorController::ImageRate() const {
  if (!image_rate_valid_ || Seconds(now_ns_ - image_rate_ns_) > params_.frame_max_age_s)
    return std::nullopt;
  return image_rate_rad_s_;
}

double MirrorController::PredictedDirection(double horizon_s) const {
  const double since = std::clamp(Seconds(now_ns_ - last_seen_ns_), 0.0, horizon_s);
  return last_seen_angle_rad_ + last_rate_rad_s_ * since;
}

void MirrorController::OnMarkers3D(const Markers3DInput& markers) {
  ++counters_.markers3d;
  for (const Point3D& p : markers.markers) {
    if (!p.position_m.allFinite() || p.marker_id < 0 || p.marker_id > kMaxMarkerId) {
      ++counters_.points3d_rejected;
      continue;
    }
    const std::int64_t t = p.t_ns != 0 ? p.t_ns : markers.t_ns;
    auto& h = history3d_[p.marker_id];
    if (!h.empty() && t <= h.back().first) continue;  // repeated instant
    h.emplace_back(t, p.position_m);
    last3d_ns_ = std::max(last3d_ns_, t);
  }
  const auto window = static_cast<std::int64_t>(params_.feedforward_window_s * 1e9);
  for (auto it = history3d_.begin(); it != history3d_.end();) {
    auto& h = it->second;
    while (!h.empty() && h.front().first < last3d_ns_ - window) h.pop_front();
    it = h.empty() ? history3d_.erase(it) : std::next(it);
  }
}

MirrorController::Target3D MirrorController::Centroid3D() const {
  Target3D target;
  // Markers seen in the newest instants only: a marker that dropped out would drag the
  // centroid back to where it was last seen.
  const std::int64_t fresh_ns =
      last3d_ns_ - static_cast<std::int64_t>(1.5e9 / params_.frame_rate_hz);
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();
  int n_p = 0;
  std::vector<Eigen::Vector3d> velocities;
  for (const auto& [id, h] : history3d_) {
    if (h.empty() || h.back().first < fresh_ns || !Tracked(id)) continue;
    // Least-squares line through the window: velocity, and the position at the newest time.
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    bool has_velocity = false;
    if (h.size() >= 3 && Seconds(h.back().first - h.front().first) > 1.5 / params_.frame_rate_hz) {
      double mean_t = 0.0;
      Eigen::Vector3d mean_p = Eigen::Vector3d::Zero();
      for (const auto& [t, p] : h) {
        mean_t += Seconds(t - h.back().first);
        mean_p += p;
      }
      mean_t /= static_cast<double>(h.size());
      mean_p /= static_cast<double>(h.size());
      double stt = 0.0;
      Eigen::Vector3d stp = Eigen::Vector3d::Zero();
      for (const auto& [t, p] : h) {
        const double dt = Seconds(t - h.back().first) - mean_t;
        stt += dt * dt;
        stp += dt * (p - mean_p);
      }
      if (stt > 0.0) {
        velocity = stp / stt;
        has_velocity = true;
        sum_p += mean_p - mean_t * velocity;  // the fitted line at the newest time
      } else {
        sum_p += h.back().second;
      }
    } else {
      sum_p += h.back().second;
    }
    ++n_p;
    if (has_velocity) velocities.push_back(velocity);
  }
  if (n_p == 0) return target;
  target.valid = true;
  target.markers = n_p;
  target.position_m = sum_p / n_p;
  target.t_ns = last3d_ns_;
  if (!velocities.empty()) {
    // The median per axis, not the mean: the swinging feet and shanks move at up to twice the
    // body's speed and back; the pelvis and thighs, the majority, move with the body.
    for (int k = 0; k < 3; ++k) {
      std::vector<double> c;
      for (const Eigen::Vector3d& v : velocities) c.push_back(v[k]);
      std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
      target.velocity_m_s[k] = c[c.size() / 2];
    }
    target.has_velocity = true;
  }
  return target;
}

std::optional<double> MirrorController::FeedForwardRate(const Target3D& target,
                                                        double encoder_angle_rad) const {
  if (!unit_ || !target.valid || !target.has_velocity || params_.feedforward_gain <= 0.0)
    return std::nullopt;
  const double age = Seconds(now_ns_ - target.t_ns);
  if (age > params_.feedforward_max_age_s) return std::nullopt;
  const double theta = calibration::MirrorAngleFromEncoder(*unit_, encoder_angle_rad);
  const photogrammetry::CameraPose pose = calibration::VirtualCameraAtAngle(*unit_, theta);
  const Eigen::Vector3d axis = calibration::MirrorAxisInGlobal(*unit_).normalized();
  const Eigen::Vector3d now_m = target.position_m + std::max(age, 0.0) * target.velocity_m_s;
  const Eigen::Vector3d r = now_m - pose.x_oc;
  const Eigen::Vector3d r_p = r - r.dot(axis) * axis;
  const Eigen::Vector3d v_p = target.velocity_m_s - target.velocity_m_s.dot(axis) * axis;
  const double r2 = r_p.squaredNorm();
  if (r2 < 0.01) return std::nullopt;  // closer than 10 cm to the axis: the rate is undefined
  // Azimuth rate of the centroid about the mirror axis; the view turns 1:1 with the mirror.
  return r_p.cross(v_p).dot(axis) / r2;
}

double MirrorController::TrackError(const Target3D& target, double ff_rate) const {
  // The frame's error brought to now: minus the mirror's turn since the frame, plus the
  // subject's predicted turn (the feed-forward rate), so the 5-10 ms of frame latency do not
  // enter the loop as a delay.
  const double age = std::max(Seconds(now_ns_ - frame_sample_ns_), 0.0);
  const double shift = -(angle_rad_ - frame_angle_rad_) + ff_rate * age;
  if (params_.track_centre == ControllerParams::Centre::kMean) return frame_error_rad_ + shift;
  // The detector square: a mirror turn x moves every image point by -x (cos Theta, sin Theta)
  // (eq. 6.1 read backwards), so each marker allows the x with |u - x cos| <= h and
  // |v - x sin| <= h; the turn chosen is the middle of what all markers allow. At Theta = 0
  // this is the middle of the markers' horizontal extent; at other angles it accounts for the
  // image's roll (a marker high or low in the view has less horizontal room near a corner).
  const double h = params_.field_half_width;
  double lo = -1e9, hi = 1e9;
  auto allow = [&](double u, double v, double roll, double offset) {
    const double c = std::cos(roll), s = std::sin(roll);
    for (const auto& [a, k] : {std::pair{u, c}, std::pair{v, s}}) {
      // A component the turn barely moves (roll near 0 for v, near 90 deg for u) constrains
      // nothing it could fix: a marker above or below the field stays there whatever the turn.
      if (std::abs(k) < 0.1 || std::abs(a / k) > 0.6) continue;
      double x0 = (a - h) / k, x1 = (a + h) / k;
      if (x0 > x1) std::swap(x0, x1);
      lo = std::max(lo, x0 + offset);
      hi = std::min(hi, x1 + offset);
    }
  };
  for (const FrameMarker& m : frame_markers_) allow(m.u, m.v, frame_roll_rad_, shift);
  const double age3d = Seconds(now_ns_ - target.t_ns);
  if (unit_ && target.valid && age3d <= params_.feedforward_max_age_s) {
    // Tracked markers the camera does not report (occluded, or just outside the field) but
    // the tracker has: their image positions now, from 3D moved on at the body's velocity.
    const double theta = calibration::MirrorAngleFromEncoder(*unit_, angle_rad_);
    const photogrammetry::CameraPose pose = calibration::VirtualCameraAtAngle(*unit_, theta);
    const double roll = ImageRollAngle(angle_rad_);
    const std::int64_t fresh_ns =
        last3d_ns_ - static_cast<std::int64_t>(1.5e9 / params_.frame_rate_hz);
    for (const auto& [id, hist] : history3d_) {
      if (hist.empty() || hist.back().first < fresh_ns || !Tracked(id)) continue;
      const int marker = id;
      if (std::any_of(frame_markers_.begin(), frame_markers_.end(), [marker](const auto& m) {
            return m.id == marker;
          })) {
        continue;
      }
      const Eigen::Vector3d p =
          hist.back().second +
          (target.has_velocity ? Seconds(now_ns_ - hist.back().first) : 0.0) * target.velocity_m_s;
      const auto uv = photogrammetry::ProjectNormalizedChecked(pose, p, 0.1);
      if (!uv || std::abs(uv->x()) > 1.0 || std::abs(uv->y()) > 1.0) continue;
      allow(uv->x(), uv->y(), roll, 0.0);
    }
  }
  if (lo > 1e8 || hi < -1e8) return frame_error_rad_ + shift;  // nothing constrained
  return 0.5 * (lo + hi);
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

  double wanted = 0.0;
  bool settle_check = false;
  double target = angle_rad_;
  switch (mode_) {
    case Mode::kIdle: {
      state_.mode = Mode::kIdle;
      state_.target_angle_rad = angle_rad_;
      state_.commanded_velocity_rad_s = 0.0;
      state_.commanded_accel_rad_s2 = 0.0;
      last_command_velocity_ = velocity_rad_s_;  // a later mode starts from the actual speed
      return {false, 0.0, limits_.max_accel_rad_s2 * params_.accel_limit_fraction};
    }
    case Mode::kHold:
      if (!hold_set_) StartHold();
      target = hold_target_rad_;
      wanted = PositionLoop(target);
      settle_check = true;
      state_.mode = Mode::kHold;
      break;
    case Mode::kGoto:
      target = goto_target_rad_;
      wanted = PositionLoop(target);
      settle_check = true;
      state_.mode = Mode::kGoto;
      break;
    case Mode::kTrack:
    case Mode::kSearch:
    case Mode::kFault: {
      if (FramesStale()) {
        if (!stale_hold_) {
          stale_hold_ = true;
          ++counters_.stale_frame_holds;
          StartHold();
        }
        target = hold_target_rad_;
        wanted = PositionLoop(target);
        state_.mode = Mode::kFault;
        state_.fault = FaultReason::kFramesStale;
        break;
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
        const double e = TrackError(target3d, ff_rate);
        const double beyond = std::max(std::abs(e) - params_.dead_band_rad, 0.0);
        wanted = ff_rate + params_.track_gain_per_s * std::copysign(beyond, e);
        last_rate_rad_s_ = ff_rate;
        state_.pointing_error_rad = e;
        state_.in_position = beyond == 0.0;
        target = angle_rad_ + e;
        state_.mode = Mode::kTrack;
        break;
      }
      if (mode_ == Mode::kTrack) {
        if (ever_seen_ && Seconds(now_ns_ - last_seen_ns_) < params_.search_after_s) {
          // A short dropout (occlusion of every marker for a frame or two): follow where they
          // are predicted to be.
          target = PredictedDirection(params_.search_after_s);
          wanted = last_rate_rad_s_ + params_.track_gain_per_s * (target - angle_rad_);
          state_.mode = Mode::kTrack;
          break;
        }
        EnterMode(Mode::kSearch);
      }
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
        target = hold_target_rad_;
        wanted = PositionLoop(target);
        state_.mode = Mode::kHold;
        break;
      }
      const double age3d = Seconds(now_ns_ - target3d.t_ns);
      std::optional<double> e3;
      if (target3d.valid && age3d <= params_.search_3d_max_age_s) {
        const double ahead = std::clamp(age3d, 0.0, params_.search_predict_max_s);
        const Eigen::Vector3d predicted =
            target3d.position_m + (target3d.has_velocity ? ahead : 0.0) * target3d.velocity_m_s;
        e3 = PointingErrorTo(predicted, angle_rad_);
      }
      if (e3 && age3d <= params_.feedforward_max_age_s) {
        wanted = ff_rate + params_.track_gain_per_s * *e3;
        target = angle_rad_ + *e3;
      } else if (elapsed < params_.search_coast_s) {
        // A subject that left the field while being tracked most likely went on as it was
        // going: follow the predicted direction (the last rate) for the coast time.
        target = PredictedDirection(params_.search_after_s + params_.search_coast_s);
        wanted =
            ever_seen_ ? last_rate_rad_s_ + params_.track_gain_per_s * (target - angle_rad_) : 0.0;
        search_centre_rad_ = ever_seen_ ? target : angle_rad_;
      } else if (e3) {
        target = angle_rad_ + *e3;
        wanted = std::clamp(PositionLoop(target),
                            -params_.search_sweep_speed_rad_s,
                            params_.search_sweep_speed_rad_s);
        if (std::abs(*e3) < params_.search_sweep_half_width_rad * 0.5) search_centre_rad_ = target;
      } else if (ever_seen_ && elapsed < params_.search_coast_s + params_.search_hold_s) {
        // Then wait where the subject was predicted: a marker set that turned away or was
        // occluded most likely comes back near there, and a sweep started at once would be
        // half a field away when it does. (Nothing ever seen: sweep at once, there is no
        // better guess; measured on the live walker, whose start is 0.9 rad off one unit.)
        target =
            std::clamp(search_centre_rad_, limits_.soft_limit_min_rad, limits_.soft_limit_max_rad);
        wanted = std::clamp(PositionLoop(target),
                            -params_.search_sweep_speed_rad_s,
                            params_.search_sweep_speed_rad_s);
      } else {
        const double hi = std::min(search_centre_rad_ + params_.search_sweep_half_width_rad,
                                   limits_.soft_limit_max_rad);
        const double lo = std::max(search_centre_rad_ - params_.search_sweep_half_width_rad,
                                   limits_.soft_limit_min_rad);
        if (search_direction_ > 0 && angle_rad_ >= hi) search_direction_ = -1;
        if (search_direction_ < 0 && angle_rad_ <= lo) search_direction_ = 1;
        target = search_direction_ > 0 ? hi : lo;
        wanted = std::clamp(PositionLoop(target),
                            -params_.search_sweep_speed_rad_s,
                            params_.search_sweep_speed_rad_s);
        if (std::abs(wanted) < 0.05 * params_.search_sweep_speed_rad_s)
          search_direction_ = -search_direction_;
      }
      break;
    }
  }
  state_.target_angle_rad = target;
  if (settle_check) {
    const bool close = std::abs(target - angle_rad_) <= params_.in_position_tolerance_rad &&
                       std::abs(velocity_rad_s_) <= params_.settle_velocity_rad_s;
    if (!close) {
      settled_since_ns_ = -1;
    } else if (settled_since_ns_ < 0) {
      settled_since_ns_ = now_ns_;
    }
    state_.in_position =
        close && Seconds(now_ns_ - settled_since_ns_) >= params_.settle_time_s - 1e-9;
  }
  return Limit(wanted, dt);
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
