#include "sim/mirror_unit.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace lvt::sim {

MirrorUnit::MirrorUnit(const UnitSpec& spec) : spec_(spec), sensor_(spec.camera_model) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d look(std::cos(spec.look_azimuth_rad), std::sin(spec.look_azimuth_rad), 0.0);
  // Nominal camera axes: z_c up the mirror axis; x_c horizontal, to the left of the view so
  // that it stays horizontal in the virtual camera; y_c = z_c x x_c = -look, which the
  // mirror turns into "down" in the virtual image.
  Eigen::Matrix3d global_from_camera_nominal;
  global_from_camera_nominal.col(0) = up.cross(look);
  global_from_camera_nominal.col(1) = -look;
  global_from_camera_nominal.col(2) = up;
  Eigen::Matrix3d misalignment = Eigen::Matrix3d::Identity();
  if (spec.camera_misalignment_rad.norm() > 0.0) {
    misalignment = Eigen::AngleAxisd(spec.camera_misalignment_rad.norm(),
                                     spec.camera_misalignment_rad.normalized())
                       .toRotationMatrix();
  }
  camera_from_global_ = (misalignment * global_from_camera_nominal).transpose();

  // The drive (axis and mirror together) is tilted as a whole by the axis tilt.
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(spec.axis_tilt_rad.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(spec.axis_tilt_rad.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  axis_direction_ = tilt * up;
  axis_point_m_ =
      spec.camera_centre_m + Eigen::Vector3d(spec.axis_offset_m.x(), spec.axis_offset_m.y(), 0.0);
  // Design normal: turns the upward view towards `look`; gamma is the angle between the
  // mirror plane and the axis' perpendicular plane, so n . axis = -sin(gamma) (5.17: the
  // axis is the mirror y axis turned by -gamma about x).
  mirror_normal_zero_ =
      (tilt * (std::cos(spec.gamma_rad) * look - std::sin(spec.gamma_rad) * up)).normalized();
  mirror_centre_zero_m_ = axis_point_m_ + spec.mirror_height_m * axis_direction_ +
                          spec.mirror_offset_m * mirror_normal_zero_;
  SetAngle(spec.servo.initial_angle_rad);
}

Plane MirrorUnit::MirrorPlaneAt(double angle_rad) const {
  const Eigen::AngleAxisd turn(angle_rad, axis_direction_);
  Plane plane;
  plane.normal = turn * mirror_normal_zero_;
  plane.point_m = axis_point_m_ + turn * (mirror_centre_zero_m_ - axis_point_m_);
  return plane;
}

Eigen::Vector3d MirrorUnit::MirrorCentreAt(double angle_rad) const {
  return axis_point_m_ +
         Eigen::AngleAxisd(angle_rad, axis_direction_) * (mirror_centre_zero_m_ - axis_point_m_);
}

OpticalPath MirrorUnit::ThroughMirror(const Eigen::Vector3d& source_m, double angle_rad) const {
  OpticalPath path;
  const Plane plane = MirrorPlaneAt(angle_rad);
  const Eigen::Vector3d& centre = spec_.camera_centre_m;
  const double source_side = plane.SignedDistance(source_m);
  const double camera_side = plane.SignedDistance(centre);
  if (source_side <= 0.0 || camera_side <= 0.0) return path;
  const Eigen::Vector3d image = plane.Reflect(source_m);  // the source's mirror image
  const Eigen::Vector3d to_image = image - centre;
  // The camera-to-image segment crosses the plane where the light is reflected.
  const double fraction = camera_side / (camera_side - plane.SignedDistance(image));
  const Eigen::Vector3d hit = centre + fraction * to_image;
  if ((hit - plane.point_m).norm() > spec_.mirror_radius_m) return path;
  const Eigen::Vector3d in_camera = camera_from_global_ * to_image;
  if (in_camera.z() <= 1e-9) return path;
  path.valid = true;
  path.point_in_camera = in_camera;
  path.ideal_su = sensor_.IdealImage(in_camera);
  path.unfolded_length_m = to_image.norm();
  path.first_bounce_m = hit;
  return path;
}

OpticalPath MirrorUnit::Direct(const Eigen::Vector3d& source_m) const {
  OpticalPath path;
  const Eigen::Vector3d in_camera = camera_from_global_ * (source_m - spec_.camera_centre_m);
  if (in_camera.z() <= 1e-9) return path;
  path.valid = true;
  path.point_in_camera = in_camera;
  path.ideal_su = sensor_.IdealImage(in_camera);
  path.unfolded_length_m = in_camera.norm();
  path.first_bounce_m = spec_.camera_centre_m;
  return path;
}

void MirrorUnit::SetAngle(double angle_rad) {
  state_ = ServoState{};
  state_.angle_rad = angle_rad;
  command_rad_s_ = 0.0;
}

void MirrorUnit::Integrate(double dt_s) {
  const ServoSpec& s = spec_.servo;
  const double command = std::clamp(command_rad_s_, -s.max_speed_rad_s, s.max_speed_rad_s);
  const double motor_torque =
      std::clamp(s.inertia_kg_m2 * s.velocity_gain_per_s * (command - state_.velocity_rad_s),
                 -s.max_torque_nm,
                 s.max_torque_nm);
  double velocity = state_.velocity_rad_s;
  double torque = 0.0;
  if (velocity == 0.0) {
    // At rest the rotor stays put until the loop's torque breaks static friction: the
    // reason the MCC needs dead-band compensation at low speed (6.1.4).
    if (std::abs(motor_torque) > s.static_friction_nm) {
      torque = motor_torque - std::copysign(s.coulomb_friction_nm, motor_torque);
    }
  } else {
    torque = motor_torque - std::copysign(s.coulomb_friction_nm, velocity);
  }
  const double acceleration = torque / s.inertia_kg_m2;
  double next = velocity + acceleration * dt_s;
  // Friction can stop the rotor but never reverse it.
  if (velocity != 0.0 && (next * velocity < 0.0) &&
      std::abs(motor_torque) <= s.static_friction_nm) {
    next = 0.0;
  }
  next = std::clamp(next, -s.max_speed_rad_s, s.max_speed_rad_s);
  state_.angle_rad += 0.5 * (velocity + next) * dt_s;
  state_.acceleration_rad_s2 = (next - velocity) / dt_s;
  state_.velocity_rad_s = next;
}

double MirrorUnit::EncoderError(double true_angle_rad) const {
  const EncoderSpec& e = spec_.encoder;
  return e.periodic_amplitude_rad *
         std::sin(e.periodic_cycles_per_rev * true_angle_rad + e.periodic_phase_rad);
}

std::int64_t MirrorUnit::EncoderCount(double true_angle_rad, double normal_draw) const {
  const EncoderSpec& e = spec_.encoder;
  const double measured =
      true_angle_rad + EncoderError(true_angle_rad) + e.noise_std_rad * normal_draw;
  return static_cast<std::int64_t>(
      std::llround(measured / (2.0 * std::numbers::pi) * static_cast<double>(e.counts_per_rev)));
}

}  // namespace lvt::sim
