#include "sim/selspot_sensor.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

namespace lvt::sim {
namespace {

constexpr double kHalfField = 2048.0;
constexpr double kPi = std::numbers::pi;

// Field coordinates normalised to [-1, 1] about the detector centre (not the principal
// point: the distortion belongs to the lens and detector, not to the calibration).
Eigen::Vector2d Normalised(const Eigen::Vector2d& su) {
  return (su - Eigen::Vector2d(kHalfField, kHalfField)) / kHalfField;
}

}  // namespace

bool SelspotSensor::InField(const Eigen::Vector2d& ideal_su) {
  return ideal_su.x() >= 0.0 && ideal_su.x() <= kMaxSu && ideal_su.y() >= 0.0 &&
         ideal_su.y() <= kMaxSu;
}

Eigen::Vector2d SelspotSensor::IdealImage(const Eigen::Vector3d& point_in_camera) const {
  assert(point_in_camera.z() > 0.0);
  return spec_.principal_point_su +
         spec_.principal_distance_su * point_in_camera.head<2>() / point_in_camera.z();
}

Eigen::Vector3d SelspotSensor::DirectionThrough(const Eigen::Vector2d& ideal_su) const {
  const Eigen::Vector2d xy = (ideal_su - spec_.principal_point_su) / spec_.principal_distance_su;
  return {xy.x(), xy.y(), 1.0};
}

Eigen::Vector2d SelspotSensor::Distortion(const Eigen::Vector2d& ideal_su) const {
  // Our own smooth field, chosen to look like figures 4.2-4.7: a lens radial term, a
  // "pillow" anisotropy of lateral-effect photodiodes (u stretched with v^2 and v with u^2
  // by different amounts), Brown-style decentring, and low-order linearity waves of the
  // detector that keep 1-2 SU alive near the centre where the polynomial terms vanish.
  const Eigen::Vector2d st = Normalised(ideal_su);
  const double s = st.x();
  const double t = st.y();
  const double r2 = 0.5 * (s * s + t * t);  // 1 at the corners
  const double phase = spec_.distortion_phase_rad;
  Eigen::Vector2d d = spec_.distortion_radial_su * r2 * st;
  d.x() += spec_.distortion_anisotropy_su * s * t * t;
  d.y() -= 0.6 * spec_.distortion_anisotropy_su * t * s * s;
  const double p1 = spec_.distortion_tangential_su * std::cos(phase);
  const double p2 = spec_.distortion_tangential_su * std::sin(phase);
  d.x() += 0.5 * (p1 * (r2 + 2.0 * s * s) + 2.0 * p2 * s * t);
  d.y() += 0.5 * (p2 * (r2 + 2.0 * t * t) + 2.0 * p1 * s * t);
  d.x() += spec_.distortion_ripple_su * std::sin(kPi * s + phase) * std::cos(0.5 * kPi * t);
  d.y() += spec_.distortion_ripple_su * std::cos(0.8 * kPi * t + 2.0 * phase) *
           std::sin(0.5 * kPi * s + phase);
  return d;
}

Eigen::Vector2d SelspotSensor::TrueUndistortedSu(const Eigen::Vector2d& raw_su) const {
  Eigen::Vector2d ideal = raw_su;
  for (int i = 0; i < 8; ++i) ideal = raw_su - Distortion(ideal);
  return ideal;
}

Eigen::Vector2d SelspotSensor::TrueNormalized(const Eigen::Vector2d& raw_su) const {
  return (TrueUndistortedSu(raw_su) - spec_.principal_point_su) / spec_.principal_distance_su;
}

Eigen::Vector2d SelspotSensor::IntensityBias(const Eigen::Vector2d& ideal_su,
                                             double intensity) const {
  // 3.3.1: the mean moves repeatably with intensity, by 1-2 SU near the centre and 10 or
  // more at the edges, in a direction that depends on where in the field the image is.
  const Eigen::Vector2d st = Normalised(ideal_su);
  const double edge = std::min(1.0, std::max(std::abs(st.x()), std::abs(st.y())));
  const double magnitude =
      spec_.intensity_bias_centre_su +
      (spec_.intensity_bias_edge_su - spec_.intensity_bias_centre_su) * edge * edge;
  const double angle =
      spec_.distortion_phase_rad + 1.3 * st.x() - 0.9 * st.y() + std::atan2(st.y(), st.x() + 1e-9);
  const Eigen::Vector2d direction(std::cos(angle), std::sin(angle));
  if (intensity <= kFullScaleIntensity) {
    const double dim = 1.0 - std::max(0.0, intensity) / kFullScaleIntensity;
    return dim * magnitude * direction;
  }
  // Saturated: the detector's centroid is pulled towards the field centre.
  const double excess = std::min(3.0, intensity / kFullScaleIntensity - 1.0);
  return -excess * spec_.saturation_bias_su * st;
}

Eigen::Vector2d SelspotSensor::NoiseStd(double intensity) const {
  const double level =
      std::clamp(intensity, std::max(spec_.detection_threshold, 0.05), kFullScaleIntensity);
  const double sigma =
      spec_.noise_at_full_scale_su * std::pow(kFullScaleIntensity / level, spec_.noise_exponent);
  return sigma * spec_.noise_axis_factor;
}

SensorReading SelspotSensor::Read(const std::vector<LightSpot>& spots,
                                  double normal_u,
                                  double normal_v) const {
  SensorReading reading;
  double total = 0.0;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  for (const LightSpot& spot : spots) {
    // Light imaged beyond the detector's active area is not sensed at all.
    if (spot.intensity <= 0.0 || !InField(spot.ideal_su)) continue;
    total += spot.intensity;
    weighted += spot.intensity * spot.ideal_su;
  }
  reading.continuous_intensity = total;
  if (total < spec_.detection_threshold || total <= 0.0) return reading;
  reading.centroid_ideal_su = weighted / total;
  reading.mean_su = reading.centroid_ideal_su + Distortion(reading.centroid_ideal_su) +
                    IntensityBias(reading.centroid_ideal_su, total);
  reading.noise_std_su = NoiseStd(total);
  const double u = reading.mean_su.x() + reading.noise_std_su.x() * normal_u;
  const double v = reading.mean_su.y() + reading.noise_std_su.y() * normal_v;
  // A centroid off the detector produces no valid reading.
  if (!(u >= -0.5 && u < kMaxSu + 0.5 && v >= -0.5 && v < kMaxSu + 0.5)) return reading;
  reading.detected = true;
  reading.u_su = std::clamp(static_cast<int>(std::lround(u)), 0, kMaxSu);
  reading.v_su = std::clamp(static_cast<int>(std::lround(v)), 0, kMaxSu);
  reading.saturated = total > kFullScaleIntensity;
  reading.intensity =
      std::clamp(static_cast<int>(std::floor(total)), 1, static_cast<int>(kFullScaleIntensity));
  return reading;
}

}  // namespace lvt::sim
