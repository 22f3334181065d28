// The SELSPOT-II class detector as the virtual lab models it (thesis 3.2, 3.3, 4.2.1, 6.1.1):
// a pinhole with principal distance d and point u_p, a smooth anisotropic distortion field
// whose radial part changes with the range of the source, a rough residual non-linearity that
// the 81 SU correction table cannot follow (worse in a border), an intensity-dependent bias, 4-bit
// intensity with saturation, noise growing as intensity falls, and 12-bit quantisation. The
// lateral-effect photodiode reports the intensity-weighted centroid of all light on it (3.2), so
// reflections shift the point.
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
  // Depth of the source (or of its mirror image) along the camera axis, z_c (m): the lens'
  // radial distortion depends on it. 0: unknown, taken as the reference range.
  double range_m = 0.0;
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
  double range_m = 0.0;  // intensity-weighted depth of the spots (0: reference range)
};

class SelspotSensor {
 public:
  explicit SelspotSensor(const CameraSpec& spec);

  const CameraSpec& spec() const { return spec_; }

  // Pinhole image of a point in camera coordinates (eq. 2.4 form, our implementation):
  // u = u_p + d x_c / z_c. Precondition: z_c > 0.
  Eigen::Vector2d IdealImage(const Eigen::Vector3d& point_in_camera) const;
  // Whether an ideal image point falls on the detector's active area (0..4095 SU).
  static bool InField(const Eigen::Vector2d& ideal_su);
  // The camera-frame direction (z = 1) through an ideal image point.
  Eigen::Vector3d DirectionThrough(const Eigen::Vector2d& ideal_su) const;

  // raw_mean = ideal + Distortion(ideal, range) + IntensityBias(ideal, intensity).
  // Distortion = the smooth lens and detector field (its radial term scaled by
  // RadialRangeFactor(range_m)) + Nonlinearity(ideal). range_m <= 0 means the reference range
  // (radial_reference_range_m), where the factor is 1.
  Eigen::Vector2d Distortion(const Eigen::Vector2d& ideal_su, double range_m = 0.0) const;
  // 1 + k (z_ref / z - 1); 1 at z_ref or for range_m <= 0.
  double RadialRangeFactor(double range_m) const;
  // The detector's residual non-linearity alone (SU), border gain included: a random field
  // of plane waves fixed by nonlinearity_seed.
  Eigen::Vector2d Nonlinearity(const Eigen::Vector2d& ideal_su) const;
  // 1 + border_gain (1 - e / border) within `nonlinearity_border_su` of the nearest detector
  // edge (e = distance to it), 1 inside.
  double BorderGain(const Eigen::Vector2d& ideal_su) const;
  Eigen::Vector2d IntensityBias(const Eigen::Vector2d& ideal_su, double intensity) const;
  // The true internal correction, for references that solve with the true calibration: the
  // ideal image whose distorted reading is `raw_su` (raw = ideal + Distortion(ideal, range),
  // inverted by fixed-point iteration, which contracts because the distortion's slope is far
  // below 1). Without a range it is the correction at the reference range: everything a
  // correction of image position alone could remove (a table as dense as the detector, 4.2.1
  // "Further Work"), the range dependence not. The intensity bias is not a calibration
  // quantity and stays in.
  Eigen::Vector2d TrueUndistortedSu(const Eigen::Vector2d& raw_su, double range_m = 0.0) const;
  // ... and through the true pinhole: u' = (ideal - u_p) / d.
  Eigen::Vector2d TrueNormalized(const Eigen::Vector2d& raw_su, double range_m = 0.0) const;
  // Per-axis noise standard deviation at a continuous intensity (figure 3.2).
  Eigen::Vector2d NoiseStd(double intensity) const;

  // Combines the spots into one reading. normal_u, normal_v are standard-normal draws.
  SensorReading Read(const std::vector<LightSpot>& spots, double normal_u, double normal_v) const;

  // Number of plane waves per image axis in the non-linearity field.
  static constexpr int kNonlinearityWaves = 64;

 private:
  struct Wave {
    Eigen::Vector2d k_rad_per_su = Eigen::Vector2d::Zero();  // wave vector
    double phase_rad = 0.0;
  };
  Eigen::Vector2d SmoothDistortion(const Eigen::Vector2d& ideal_su, double range_m) const;
  Eigen::Vector2d RawField(const Eigen::Vector2d& ideal_su) const;  // before the border gain

  CameraSpec spec_;
  std::vector<Wave> waves_[2];                // u and v components, independent fields
  double wave_amplitude_su_[2] = {0.0, 0.0};  // of each wave, so each axis has the rms
};

}  // namespace lvt::sim
