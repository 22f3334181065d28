// Where the mirror should point (thesis 6.1.4): the markers' horizontal error in the
// camera's own frames (eq. 6.1), their 3D centroid from the tracker, and the feed-forward
// rates from either; the modes and the control step are in controller.cpp.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include "controller.h"
#include "controller_detail.h"

namespace lvt::mirror_controller {

using namespace detail;

std::optional<MirrorController::View> MirrorController::ViewAt(double encoder_angle_rad) const {
  if (!unit_) return std::nullopt;
  View view;
  const double theta = calibration::MirrorAngleFromEncoder(*unit_, encoder_angle_rad);
  view.pose = calibration::VirtualCameraAtAngle(*unit_, theta);
  view.axis = calibration::MirrorAxisInGlobal(*unit_).normalized();
  view.look = view.pose.M.row(2).transpose();
  return view;
}

double MirrorController::ImageRollAngle(double encoder_angle_rad) const {
  const std::optional<View> view = ViewAt(encoder_angle_rad);
  if (!view) return encoder_angle_rad;
  // The left horizontal direction of the view (axis x principal axis) imaged in the real
  // camera: its (u', v') direction is (cos Theta, sin Theta) of eq. 6.1.
  const Eigen::Vector3d side_in_camera = view->pose.M * view->axis.cross(view->look);
  return std::atan2(side_in_camera.y(), side_in_camera.x());
}

std::optional<double> MirrorController::PointingErrorTo(const Eigen::Vector3d& point_m,
                                                        double encoder_angle_rad) const {
  const std::optional<View> view = ViewAt(encoder_angle_rad);
  if (!view) return std::nullopt;
  const Eigen::Vector3d& axis = view->axis;
  const Eigen::Vector3d& look = view->look;
  const Eigen::Vector3d r = point_m - view->pose.x_oc;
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
  const std::optional<View> view = ViewAt(encoder_angle_rad);
  const Eigen::Vector3d& axis = view->axis;
  const Eigen::Vector3d now_m = target.position_m + std::max(age, 0.0) * target.velocity_m_s;
  const Eigen::Vector3d r = now_m - view->pose.x_oc;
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
    const photogrammetry::CameraPose pose = ViewAt(angle_rad_)->pose;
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

}  // namespace lvt::mirror_controller
