#include "sim/selspot_sensor.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include "sim/random.h"

namespace lvt::sim {
namespace {

constexpr double kHalfField = 2048.0;
constexpr double kPi = std::numbers::pi;

// Field coordinates normalised to [-1, 1] about the detector centre (not the principal
// point: the distortion belongs to the lens and detector, not to the calibration).
Eigen::Vector2d Normalised(const Eigen::Vector2d& su) {
  return (su - Eigen::Vector2d(kHalfField, kHalfField)) / kHalfField;
}

// Grid on which the non-linearity field is normalised to its configured rms.
constexpr int kNormalisationGrid = 64;

}  // namespace

SelspotSensor::SelspotSensor(const CameraSpec& spec) : spec_(spec) {
  if (!(spec_.nonlinearity_rms_su > 0.0)) return;
  // Resistive-layer non-uniformity: a stationary random field with its power between the
  // two wavelengths (log-uniform: as much roughness per octave), one independent field per
  // image axis. The draws are keyed by the camera's own seed so the field belongs to the
  // camera, like its serial number, and does not change with the lab's run seed.
  const auto seed = static_cast<std::uint64_t>(spec_.nonlinearity_seed);
  const double shortest = spec_.nonlinearity_wavelength_su.x();
  const double longest = spec_.nonlinearity_wavelength_su.y();
  for (int axis = 0; axis < 2; ++axis) {
    for (int k = 0; k < kNonlinearityWaves; ++k) {
      const std::uint64_t h = HashKeys(seed,
                                       Stream::kDetectorNonlinearity,
                                       static_cast<std::uint64_t>(axis),
                                       static_cast<std::uint64_t>(k));
      const double wavelength = shortest * std::pow(longest / shortest, Uniform01(Mix64(h ^ 1)));
      const double direction = 2.0 * kPi * Uniform01(Mix64(h ^ 2));
      Wave w;
      w.k_rad_per_su =
          (2.0 * kPi / wavelength) * Eigen::Vector2d(std::cos(direction), std::sin(direction));
      w.phase_rad = 2.0 * kPi * Uniform01(Mix64(h ^ 3));
      waves_[axis].push_back(w);
    }
  }
  // Unit waves first, then each axis scaled so its rms over the detector is exactly the
  // configured one (nearby wave vectors make a random sum's rms differ by ~10 %).
  wave_amplitude_su_[0] = wave_amplitude_su_[1] = 1.0;
  Eigen::Vector2d sum_sq = Eigen::Vector2d::Zero();
  for (int j = 0; j < kNormalisationGrid; ++j) {
    for (int i = 0; i < kNormalisationGrid; ++i) {
      const Eigen::Vector2d p((i + 0.5) * (kMaxSu + 1.0) / kNormalisationGrid,
                              (j + 0.5) * (kMaxSu + 1.0) / kNormalisationGrid);
      sum_sq += RawField(p).cwiseAbs2();
    }
  }
  const double n = static_cast<double>(kNormalisationGrid) * kNormalisationGrid;
  for (int axis = 0; axis < 2; ++axis) {
    wave_amplitude_su_[axis] = spec_.nonlinearity_rms_su / std::sqrt(sum_sq[axis] / n);
  }
}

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

double SelspotSensor::RadialRangeFactor(double range_m) const {
  if (!(range_m > 0.0)) return 1.0;
  return 1.0 + spec_.radial_range_coefficient * (spec_.radial_reference_range_m / range_m - 1.0);
}

Eigen::Vector2d SelspotSensor::SmoothDistortion(const Eigen::Vector2d& ideal_su,
                                                double range_m) const {
  // Our own smooth field, chosen to look like figures 4.2-4.7: a lens radial term, a
  // "pillow" anisotropy of lateral-effect photodiodes (u stretched with v^2 and v with u^2
  // by different amounts), Brown-style decentring, and low-order linearity waves of the
  // detector that keep 1-2 SU alive near the centre where the polynomial terms vanish.
  // Only the lens' radial term depends on range (focus); the detector's terms do not.
  const Eigen::Vector2d st = Normalised(ideal_su);
  const double s = st.x();
  const double t = st.y();
  const double r2 = 0.5 * (s * s + t * t);  // 1 at the corners
  const double phase = spec_.distortion_phase_rad;
  Eigen::Vector2d d = spec_.distortion_radial_su * RadialRangeFactor(range_m) * r2 * st;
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

Eigen::Vector2d SelspotSensor::RawField(const Eigen::Vector2d& ideal_su) const {
  Eigen::Vector2d f = Eigen::Vector2d::Zero();
  for (int axis = 0; axis < 2; ++axis) {
    double sum = 0.0;
    for (const Wave& w : waves_[axis]) sum += std::cos(w.k_rad_per_su.dot(ideal_su) + w.phase_rad);
    f[axis] = wave_amplitude_su_[axis] * sum;
  }
  return f;
}

double SelspotSensor::BorderGain(const Eigen::Vector2d& ideal_su) const {
  const double border = spec_.nonlinearity_border_su;
  if (!(border > 0.0)) return 1.0;
  const double edge = std::max(
      0.0, std::min({ideal_su.x(), ideal_su.y(), kMaxSu - ideal_su.x(), kMaxSu - ideal_su.y()}));
  if (edge >= border) return 1.0;
  return 1.0 + spec_.nonlinearity_border_gain * (1.0 - edge / border);
}

Eigen::Vector2d SelspotSensor::Nonlinearity(const Eigen::Vector2d& ideal_su) const {
  if (waves_[0].empty()) return Eigen::Vector2d::Zero();
  return BorderGain(ideal_su) * RawField(ideal_su);
}

Eigen::Vector2d SelspotSensor::Distortion(const Eigen::Vector2d& ideal_su, double range_m) const {
  return SmoothDistortion(ideal_su, range_m) + Nonlinearity(ideal_su);
}

Eigen::Vector2d SelspotSensor::TrueUndistortedSu(const Eigen::Vector2d& raw_su,
                                                 double range_m) const {
  // The slope of the distortion is below ~0.1 (smooth part ~0.01, non-linearity
  // 2 pi rms / wavelength times the border gain), so 12 steps reach far below 1e-6 SU.
  Eigen::Vector2d ideal = raw_su;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector2d next = raw_su - Distortion(ideal, range_m);
    // Converged: each further step costs the whole residual field again.
    const bool done = (next - ideal).squaredNorm() < 1e-18;
    ideal = next;
    if (done) break;
  }
  return ideal;
}

Eigen::Vector2d SelspotSensor::TrueNormalized(const Eigen::Vector2d& raw_su, double range_m) const {
  return (TrueUndistortedSu(raw_su, range_m) - spec_.principal_point_su) /
         spec_.principal_distance_su;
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
  double weighted_range = 0.0;
  for (const LightSpot& spot : spots) {
    // Light imaged beyond the detector's active area is not sensed at all.
    if (spot.intensity <= 0.0 || !InField(spot.ideal_su)) continue;
    total += spot.intensity;
    weighted += spot.intensity * spot.ideal_su;
    weighted_range +=
        spot.intensity * (spot.range_m > 0.0 ? spot.range_m : spec_.radial_reference_range_m);
  }
  reading.continuous_intensity = total;
  if (total < spec_.detection_threshold || total <= 0.0) return reading;
  reading.centroid_ideal_su = weighted / total;
  // One spot: its own range. Several (a reflection in view): the distortion of the merged
  // centroid at their weighted range, an approximation like the centroid itself.
  reading.range_m = weighted_range / total;
  reading.mean_su = reading.centroid_ideal_su +
                    Distortion(reading.centroid_ideal_su, reading.range_m) +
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
