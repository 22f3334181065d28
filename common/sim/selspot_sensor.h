// The SELSPOT-II class detector as the virtual lab models it (thesis 3.2, 3.3, 4.2.1, 6.1.1):
// a pinhole with principal distance d and point u_p, a smooth anisotropic distortion field,
// an intensity-dependent bias, 4-bit intensity with saturation, noise growing as intensity
// falls, and 12-bit quantisation. The lateral-effect photodiode reports the
// intensity-weighted centroid of all light on it (3.2), so reflections shift the point.
//
// This is the lab's own camera model; it shares no code with photogrammetry/.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/spec.h"

namespace lvt::sim {

inline constexpr double kFullScaleIntensity = 15.0;
inline constexpr int kMaxSu = 4095;

// One patch of light on the detector: where an ideal pinhole puts it, and how bright it is
// in continuous intensity units (15 = 4-bit full scale).
struct LightSpot {
  Eigen::Vector2d ideal_su = Eigen::Vector2d::Zero();
  double intensity = 0.0;
};

struct SensorReading {
  bool detected = false;
  int u_su = 0;  // 12-bit raw coordinates
  int v_su = 0;
  int intensity = 0;  // 4-bit reported intensity
  bool saturated = false;
  double continuous_intensity = 0.0;
  Eigen::Vector2d centroid_ideal_su = Eigen::Vector2d::Zero();  // weighted ideal centroid
  Eigen::Vector2d mean_su = Eigen::Vector2d::Zero();            // expected reading before noise
  Eigen::Vector2d noise_std_su = Eigen::Vector2d::Zero();
};

class SelspotSensor {
 public:
  explicit SelspotSensor(const CameraSpec& spec) : spec_(spec) {}

  const CameraSpec& spec() const { return spec_; }

  // Pinhole image of a point in camera coordinates (eq. 2.4 form, our implementation):
  // u = u_p + d x_c / z_c. Precondition: z_c > 0.
  Eigen::Vector2d IdealImage(const Eigen::Vector3d& point_in_camera) const;
  // Whether an ideal image point falls on the detector's active area (0..4095 SU).
  static bool InField(const Eigen::Vector2d& ideal_su);
  // The camera-frame direction (z = 1) through an ideal image point.
  Eigen::Vector3d DirectionThrough(const Eigen::Vector2d& ideal_su) const;

  // raw_mean = ideal + Distortion(ideal) + IntensityBias(ideal, intensity).
  Eigen::Vector2d Distortion(const Eigen::Vector2d& ideal_su) const;
  Eigen::Vector2d IntensityBias(const Eigen::Vector2d& ideal_su, double intensity) const;
  // The true internal correction, for references that solve with the true calibration: the
  // ideal image whose distorted reading is `raw_su` (raw = ideal + Distortion(ideal), inverted
  // by fixed-point iteration, which contracts because the distortion's slope is far below 1). The
  // intensity bias is not a calibration quantity and stays in.
  Eigen::Vector2d TrueUndistortedSu(const Eigen::Vector2d& raw_su) const;
  // ... and through the true pinhole: u' = (ideal - u_p) / d.
  Eigen::Vector2d TrueNormalized(const Eigen::Vector2d& raw_su) const;
  // Per-axis noise standard deviation at a continuous intensity (figure 3.2).
  Eigen::Vector2d NoiseStd(double intensity) const;

  // Combines the spots into one reading. normal_u, normal_v are standard-normal draws.
  SensorReading Read(const std::vector<LightSpot>& spots, double normal_u, double normal_v) const;

 private:
  CameraSpec spec_;
};

}  // namespace lvt::sim
