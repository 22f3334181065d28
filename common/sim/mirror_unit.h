// One camera/mirror unit as physically built (thesis 5.2.3, figure 5.10; 6.1): a real camera
// looking up along a near-vertical axis into a flat circular mirror at ~45 deg, the mirror on
// a direct-drive servo with a velocity loop, and the servo's integral encoder.
//
// Images through the mirror are computed here the physical way: reflect the source across
// the current mirror plane and project it into the real camera. No virtual-camera formula
// (eqs 5.20-5.22) is used to make an image.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>

#include "sim/selspot_sensor.h"
#include "sim/spec.h"

namespace lvt::sim {

struct Plane {
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit

  double SignedDistance(const Eigen::Vector3d& p) const { return (p - point_m).dot(normal); }
  Eigen::Vector3d Reflect(const Eigen::Vector3d& p) const {
    return p - 2.0 * SignedDistance(p) * normal;
  }
};

// Where the light from one source lands after the unit's mirror (or directly, for the
// plotter run with the mirror removed).
struct OpticalPath {
  bool valid = false;
  Eigen::Vector2d ideal_su = Eigen::Vector2d::Zero();
  Eigen::Vector3d point_in_camera = Eigen::Vector3d::Zero();
  double unfolded_length_m = 0.0;                            // camera -> mirror -> source
  Eigen::Vector3d first_bounce_m = Eigen::Vector3d::Zero();  // where light leaving the source goes
};

// Dynaserv velocity loop (figure 6.2, inner loop): torque = J G (V_c - V_s) within the
// torque limit, opposed by static (breakaway) and running friction; speed limited.
struct ServoState {
  double angle_rad = 0.0;
  double velocity_rad_s = 0.0;
  double acceleration_rad_s2 = 0.0;
};

class MirrorUnit {
 public:
  explicit MirrorUnit(const UnitSpec& spec);

  const UnitSpec& spec() const { return spec_; }
  int id() const { return spec_.id; }
  const SelspotSensor& sensor() const { return sensor_; }

  // Real camera (eq. 2.4 form): x_c = camera_from_global (x_o - camera_centre).
  const Eigen::Matrix3d& camera_from_global() const { return camera_from_global_; }
  const Eigen::Vector3d& camera_centre_m() const { return spec_.camera_centre_m; }
  // Rotation axis line (unit direction, right-hand positive rotation).
  const Eigen::Vector3d& axis_point_m() const { return axis_point_m_; }
  const Eigen::Vector3d& axis_direction() const { return axis_direction_; }
  // The reflecting plane, and its circular aperture centre, at a physical mirror angle.
  Plane MirrorPlaneAt(double angle_rad) const;
  Eigen::Vector3d MirrorCentreAt(double angle_rad) const;

  // The image of `source_m` seen through the mirror at `angle_rad`: valid if both camera and
  // source are in front of the reflecting side, the ray meets the circular mirror, and the
  // image is in front of the camera.
  OpticalPath ThroughMirror(const Eigen::Vector3d& source_m, double angle_rad) const;
  // The image of a point seen directly (mirror removed), for the plotter run.
  OpticalPath Direct(const Eigen::Vector3d& source_m) const;

  // Servo. Commands hold until replaced; Integrate advances by dt with the command constant.
  void CommandVelocity(double velocity_rad_s) { command_rad_s_ = velocity_rad_s; }
  double commanded_velocity() const { return command_rad_s_; }
  void Integrate(double dt_s);
  const ServoState& state() const { return state_; }
  // Teleports the mirror (rig set-up between runs, tests); clears the motion.
  void SetAngle(double angle_rad);

  // Encoder reading for a true angle, with the periodic error and a standard-normal draw.
  std::int64_t EncoderCount(double true_angle_rad, double normal_draw) const;
  double EncoderError(double true_angle_rad) const;  // periodic part only (rad)

 private:
  UnitSpec spec_;
  SelspotSensor sensor_;
  Eigen::Matrix3d camera_from_global_;
  Eigen::Vector3d axis_point_m_;
  Eigen::Vector3d axis_direction_;
  Eigen::Vector3d mirror_centre_zero_m_;
  Eigen::Vector3d mirror_normal_zero_;
  ServoState state_;
  double command_rad_s_ = 0.0;
};

}  // namespace lvt::sim
