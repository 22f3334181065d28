// Random but physically sensible scenes for the photogrammetry property tests: cameras a few
// metres from the origin looking at it, points inside a ~1 m working volume.
#pragma once

#include <Eigen/Dense>
#include <random>

#include "geometry/rotation.h"
#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry::testing {

// SELSPOT II: 30 degree field over 4096 SU gives d = 2048 / tan(15 deg) ~ 7643 SU.
inline constexpr double kSelspotPrincipalDistanceSu = 7643.0;

inline Eigen::Vector3d RandomInBox(std::mt19937_64& rng, double half_size_m) {
  std::uniform_real_distribution<double> u(-half_size_m, half_size_m);
  return Eigen::Vector3d(u(rng), u(rng), u(rng));
}

// A camera at distance `range_m` from `target`, looking at it, with random roll. The camera
// frame has z along the principal axis (eq. 2.4). With `mirror`, the pose is that of a
// virtual camera through a mirror: M gets det -1 (one image axis flipped).
inline CameraPose LookAtCamera(std::mt19937_64& rng,
                               const Eigen::Vector3d& target,
                               double range_m,
                               bool mirror = false) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  CameraPose pose;
  pose.x_oc = target - range_m * dir;
  const Eigen::Vector3d z = dir;
  Eigen::Vector3d x = z.unitOrthogonal();
  const double roll = std::uniform_real_distribution<double>(-3.14159, 3.14159)(rng);
  x = geometry::RotationFromVector(roll * z) * x;
  const Eigen::Vector3d y = z.cross(x);
  pose.M.row(0) = x.transpose();
  pose.M.row(1) = y.transpose();
  pose.M.row(2) = z.transpose();
  if (mirror) pose.M.row(1) = -pose.M.row(1);
  return pose;
}

}  // namespace lvt::photogrammetry::testing
