#include "calibration/mirror_model.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace lvt::calibration {

Eigen::Matrix3d ReflectionMatrix() { return Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal(); }

Eigen::Matrix3d MirrorTiltMatrix(double gamma_rad) {
  const double c = std::cos(gamma_rad);
  const double s = std::sin(gamma_rad);
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, c, s, 0, -s, c;
  return m;
}

Eigen::Matrix3d MirrorTurnMatrix(double theta_rad) {
  const double c = std::cos(theta_rad);
  const double s = std::sin(theta_rad);
  Eigen::Matrix3d m;
  m << c, 0, -s, 0, 1, 0, s, 0, c;
  return m;
}

Eigen::Matrix3d MirrorRotationMatrix(double gamma_rad, double theta_rad) {
  const Eigen::Matrix3d m_gamma = MirrorTiltMatrix(gamma_rad);
  return m_gamma * MirrorTurnMatrix(theta_rad) * m_gamma.transpose();
}

Eigen::Vector3d MirrorAxisInMirror(double gamma_rad) {
  // M_Theta a = a requires M_gamma^-1 a = e_y (the fixed axis of M_theta): a = M_gamma e_y.
  return Eigen::Vector3d(0.0, std::cos(gamma_rad), -std::sin(gamma_rad));
}

void SetEncoderAngleCorrection(UnitModel& unit,
                               double amplitude_rad,
                               int cycles_per_rev,
                               double phase_rad) {
  // A sin(k r + phi) = A sin(phi) cos(k r) + A cos(phi) sin(k r).
  unit.encoder_harmonic_cycles = std::max(1, cycles_per_rev);
  unit.encoder_harmonic_cos_rad = amplitude_rad * std::sin(phase_rad);
  unit.encoder_harmonic_sin_rad = amplitude_rad * std::cos(phase_rad);
}

void SetEncoderReadingError(UnitModel& unit,
                            double amplitude_rad,
                            int cycles_per_rev,
                            double phase_rad) {
  // theta = r - A sin(k theta + phi) and theta - r = O(A): the correction of amplitude -A.
  SetEncoderAngleCorrection(unit, -amplitude_rad, cycles_per_rev, phase_rad);
}

double MirrorAngleFromEncoder(const UnitModel& unit, double encoder_angle_rad) {
  const double k_angle = unit.encoder_harmonic_cycles * encoder_angle_rad;
  return encoder_angle_rad - unit.encoder_zero_rad +
         unit.encoder_harmonic_cos_rad * std::cos(k_angle) +
         unit.encoder_harmonic_sin_rad * std::sin(k_angle);
}

photogrammetry::CameraPose VirtualCameraAtAngle(const UnitModel& unit, double theta_rad) {
  const Eigen::Matrix3d m_theta = MirrorRotationMatrix(unit.gamma_rad, theta_rad);
  // R' = M_Theta^T R M_Theta is the reflection across the current mirror plane, in reference
  // mirror coordinates.
  const Eigen::Matrix3d reflection = m_theta.transpose() * ReflectionMatrix() * m_theta;
  photogrammetry::CameraPose pose;
  pose.M = unit.M_cm.transpose() * reflection * unit.M_om;                             // eq. 5.21
  pose.x_oc = unit.x_om - unit.M_om.transpose() * reflection * unit.M_cm * unit.x_cm;  // 5.22
  return pose;
}

photogrammetry::CameraPose VirtualCamera(const UnitModel& unit, double encoder_angle_rad) {
  return VirtualCameraAtAngle(unit, MirrorAngleFromEncoder(unit, encoder_angle_rad));
}

photogrammetry::CameraPose RealCamera(const UnitModel& unit) {
  photogrammetry::CameraPose pose;
  pose.M = unit.M_cm.transpose() * unit.M_om;
  pose.x_oc = unit.x_om - unit.M_om.transpose() * unit.M_cm * unit.x_cm;
  return pose;
}

Eigen::Vector3d MirrorNormalInGlobal(const UnitModel& unit, double theta_rad) {
  return (MirrorRotationMatrix(unit.gamma_rad, theta_rad) * unit.M_om).row(2).transpose();
}

Eigen::Vector3d MirrorAxisInGlobal(const UnitModel& unit) {
  return unit.M_om.transpose() * MirrorAxisInMirror(unit.gamma_rad);
}

UnitModel UnitFromPhysical(const photogrammetry::CameraPose& real_camera,
                           const Eigen::Vector3d& axis_direction,
                           const Eigen::Vector3d& mirror_origin_global,
                           const Eigen::Vector3d& normal_at_zero) {
  const Eigen::Vector3d a = axis_direction.normalized();
  const Eigen::Vector3d z = normal_at_zero.normalized();
  const Eigen::Vector3d x_raw = a.cross(z);
  assert(x_raw.norm() > 1e-9 && "mirror normal parallel to its rotation axis");
  const Eigen::Vector3d x = x_raw.normalized();
  const Eigen::Vector3d y = z.cross(x);
  UnitModel unit;
  unit.M_om.row(0) = x.transpose();
  unit.M_om.row(1) = y.transpose();
  unit.M_om.row(2) = z.transpose();
  unit.x_om = mirror_origin_global;
  // The axis lies in the mirror y-z plane: a = (0, cos g, -sin g) in mirror coordinates.
  unit.gamma_rad = std::atan2(-a.dot(z), a.dot(y));
  // x_m = M_om (x_o - x_om) with x_o = M_real^T x_c + c gives 5.8 with:
  unit.M_cm = unit.M_om * real_camera.M.transpose();
  unit.x_cm = real_camera.M * (mirror_origin_global - real_camera.x_oc);
  return unit;
}

}  // namespace lvt::calibration
