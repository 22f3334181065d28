// A small physical lab for the calibration tests: camera/mirror units built from physical
// quantities (a camera, a rotation axis, a mirror plane) and images made by reflecting the
// marker across the physical mirror plane and projecting it into the real camera. It never
// uses the model under test (eqs 5.17-5.22); the only bridge is UnitFromPhysical, which is
// itself tested here against these images.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "photogrammetry/camera_model.h"

namespace lvt::calibration::testing {

inline constexpr double kPi = 3.14159265358979323846;
inline double Deg(double d) { return d * kPi / 180.0; }

// The two forms in which an encoder's periodic error can be stated (docs/mirror-model.md,
// "Encoder periodic error: two forms"), with psi the shaft angle from the encoder's zero:
enum class EncoderErrorForm {
  kReadingError,     // reading = psi + A sin(k psi + phase): what the encoder shows
  kAngleCorrection,  // psi = reading + A sin(k reading + phase): what to add to a reading
};

struct PhysicalUnit {
  photogrammetry::CameraPose camera;                          // real camera, x_c = M (x - x_oc)
  Eigen::Vector3d axis_direction = Eigen::Vector3d::UnitY();  // unit, right-hand positive
  Eigen::Vector3d mirror_origin = Eigen::Vector3d::Zero();    // axis meets mirror surface
  Eigen::Vector3d normal_at_zero = Eigen::Vector3d::UnitZ();  // physical angle 0
  // physical angle = psi + encoder_offset, psi from the reading by `harmonic_form`.
  double encoder_offset_rad = 0.0;
  EncoderErrorForm harmonic_form = EncoderErrorForm::kAngleCorrection;
  double harmonic_amplitude_rad = 0.0;
  int harmonic_cycles = 1;
  double harmonic_phase_rad = 0.0;
  double principal_distance_su = 3000.0;
};

// The physical mirror angle at an encoder reading.
inline double PhysicalAngle(const PhysicalUnit& u, double encoder_rad) {
  const auto periodic = [&](double x) {
    return u.harmonic_amplitude_rad * std::sin(u.harmonic_cycles * x + u.harmonic_phase_rad);
  };
  double psi = encoder_rad + periodic(encoder_rad);
  if (u.harmonic_form == EncoderErrorForm::kReadingError) {
    // Solve reading = psi + periodic(psi): a contraction by k A (~1e-4), exact in a few steps.
    psi = encoder_rad;
    for (int i = 0; i < 8; ++i) psi = encoder_rad - periodic(psi);
  }
  return psi + u.encoder_offset_rad;
}

// The mirror normal after the drive turned the mirror by `angle_rad` about its axis.
inline Eigen::Vector3d PhysicalNormal(const PhysicalUnit& u, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, u.axis_direction) * u.normal_at_zero;
}

inline Eigen::Vector3d ReflectAcrossPlane(const Eigen::Vector3d& x,
                                          const Eigen::Vector3d& plane_point,
                                          const Eigen::Vector3d& unit_normal) {
  return x - 2.0 * (x - plane_point).dot(unit_normal) * unit_normal;
}

// Normalised image of a marker through the mirror at a physical angle, or empty when the
// marker is behind the mirror, the camera is behind it, or the image is behind the camera or
// outside a +-half_fov_tan field.
inline std::optional<Eigen::Vector2d> ObserveThroughMirror(const PhysicalUnit& u,
                                                           double physical_angle_rad,
                                                           const Eigen::Vector3d& marker,
                                                           double half_fov_tan = 0.3) {
  const Eigen::Vector3d n = PhysicalNormal(u, physical_angle_rad);
  if ((marker - u.mirror_origin).dot(n) <= 0.0) return std::nullopt;
  if ((u.camera.x_oc - u.mirror_origin).dot(n) <= 0.0) return std::nullopt;
  const Eigen::Vector3d image_point = ReflectAcrossPlane(marker, u.mirror_origin, n);
  const Eigen::Vector3d xc = u.camera.M * (image_point - u.camera.x_oc);
  if (xc.z() <= 0.0) return std::nullopt;
  const Eigen::Vector2d uv = xc.head<2>() / xc.z();
  if (std::abs(uv.x()) > half_fov_tan || std::abs(uv.y()) > half_fov_tan) return std::nullopt;
  return uv;
}

// A unit after the thesis' layout (5.2.3, 6.1): a camera looking straight up (global y up)
// at a mirror about 15 cm above it, tilted gamma from the vertical rotation axis so that at
// angle 0 the virtual camera looks along `view_direction` (horizontal). Misalignments: axis
// tilt up to `axis_tilt_max` (rad), mirror tilt gamma = 45 deg +- `gamma_dev_max`, camera
// axis off the rotation axis by up to `camera_tilt_max`, offsets up to `offset_max` (m).
struct UnitLayout {
  Eigen::Vector3d camera_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d view_direction = Eigen::Vector3d::UnitZ();
  double mirror_height_m = 0.15;
  double axis_tilt_max = Deg(1.0);
  double gamma_dev_max = Deg(1.0);
  double camera_tilt_max = Deg(1.0);
  double offset_max = 0.02;
  double encoder_offset_max = Deg(5.0);
};

inline Eigen::Vector3d RandomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

// A rotation by a uniformly random angle up to `max_angle` about a random axis.
inline Eigen::Matrix3d RandomSmallRotation(std::mt19937& rng, double max_angle) {
  std::uniform_real_distribution<double> a(0.0, max_angle);
  return Eigen::AngleAxisd(a(rng), RandomUnitVector(rng)).toRotationMatrix();
}

inline PhysicalUnit MakeUnit(std::mt19937& rng, const UnitLayout& layout) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  PhysicalUnit u;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  u.axis_direction = RandomSmallRotation(rng, layout.axis_tilt_max) * up;
  const Eigen::Vector3d offset(
      layout.offset_max * sym(rng), layout.offset_max * sym(rng), layout.offset_max * sym(rng));
  u.mirror_origin = layout.camera_centre + layout.mirror_height_m * up + offset;
  const double gamma = Deg(45.0) + layout.gamma_dev_max * sym(rng);
  // Horizontal (w.r.t. the axis) direction the virtual camera looks along at angle zero.
  Eigen::Vector3d h =
      layout.view_direction - layout.view_direction.dot(u.axis_direction) * u.axis_direction;
  h.normalize();
  // Normal into real space: down towards the camera and out towards the scene, at gamma
  // from the plane perpendicular to the axis (so axis . normal = -sin gamma).
  u.normal_at_zero = (-std::sin(gamma) * u.axis_direction + std::cos(gamma) * h).normalized();
  // Camera: optical axis up, image x along global x, then tilted.
  Eigen::Matrix3d m;
  m.row(0) = Eigen::Vector3d::UnitX().transpose();
  m.row(1) = (-Eigen::Vector3d::UnitZ()).transpose();
  m.row(2) = up.transpose();
  u.camera.M = m * RandomSmallRotation(rng, layout.camera_tilt_max);
  u.camera.x_oc = layout.camera_centre;
  u.encoder_offset_rad = layout.encoder_offset_max * sym(rng);
  return u;
}

// Encoder reading that turns the virtual camera's view towards `target` (ignoring the
// harmonic error: the rig commands with the nominal encoder).
inline double EncoderPointingAt(const PhysicalUnit& u, const Eigen::Vector3d& target) {
  const Eigen::Vector3d a = u.axis_direction;
  // The view direction at angle zero is the reflection of the camera's optical axis.
  const Eigen::Vector3d optical = u.camera.M.row(2).transpose();
  Eigen::Vector3d v0 = optical - 2.0 * optical.dot(u.normal_at_zero) * u.normal_at_zero;
  Eigen::Vector3d d = target - u.mirror_origin;
  v0 -= v0.dot(a) * a;
  d -= d.dot(a) * a;
  const double angle = std::atan2(a.dot(v0.cross(d)), v0.dot(d));
  return angle - u.encoder_offset_rad;
}

// Thesis table 4.2 nominal structure (mm -> m), structure frame: y along the table axis,
// markers at z = -0.1025 m.
inline std::vector<Eigen::Vector3d> ThesisStructure() {
  const double xy[16][2] = {{-220.6, 102.1},
                            {0.0, 206.2},
                            {220.6, 102.1},
                            {324.7, -118.5},
                            {220.6, -339.1},
                            {0.0, -443.2},
                            {-220.6, -339.1},
                            {-324.7, -118.5},
                            {-220.6, 426.8},
                            {220.6, 426.8},
                            {545.3, 102.1},
                            {545.3, -339.1},
                            {220.6, -663.8},
                            {-220.6, -663.8},
                            {-545.3, -339.1},
                            {-545.3, 102.1}};
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : xy) out.emplace_back(p[0] / 1000.0, p[1] / 1000.0, -0.1025);
  return out;
}

}  // namespace lvt::calibration::testing
