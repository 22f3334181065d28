// The appendix B experiment (thesis B.2) rebuilt as a simulation: two SELSPOT cameras on a
// horizontal beam, baseline ~3.5 m, each converging 45 degrees so the principal axes cross
// at 90 degrees at the body; the 12-marker three-facet plexiglass body of table B.1 rotated
// by hand about the vertical axis through about +-45 degrees for 2 s at 200 Hz.
//
// Frames: global y is vertical, the body origin at the global origin, and at neutral the
// body frame equals the global frame (body z towards the cameras). LEDs face the facet's
// inner normal; a camera sees a marker while the angle between that normal and the line to
// the camera is below kVisibilityCone. With that, at neutral camera 1 sees facets 2 and 3
// and camera 2 facets 1 and 2, as in the thesis. (Its sign of rotation is the opposite of
// ours: the thesis' +45 degrees, where camera 2 sees all facets, is our -45.)
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "geometry/rotation.h"
#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry::testing {

// Table B.1, metres, body frame. Index i is marker i+1.
inline const std::array<Eigen::Vector3d, 12>& TableB1() {
  static const std::array<Eigen::Vector3d, 12> m = {Eigen::Vector3d(0.0804, -0.0450, -0.0146),
                                                    Eigen::Vector3d(0.1086, 0.0000, 0.0136),
                                                    Eigen::Vector3d(0.0804, 0.0450, -0.0146),
                                                    Eigen::Vector3d(0.0662, 0.0000, -0.0288),
                                                    Eigen::Vector3d(0.0300, 0.0300, -0.0500),
                                                    Eigen::Vector3d(0.0300, -0.0300, -0.0500),
                                                    Eigen::Vector3d(-0.0300, 0.0300, -0.0500),
                                                    Eigen::Vector3d(-0.0300, -0.0300, -0.0500),
                                                    Eigen::Vector3d(-0.0662, 0.0000, -0.0288),
                                                    Eigen::Vector3d(-0.0804, 0.0450, -0.0146),
                                                    Eigen::Vector3d(-0.1086, 0.0000, 0.0136),
                                                    Eigen::Vector3d(-0.0804, -0.0450, -0.0146)};
  return m;
}

// Facet of marker i (0-based): 1 for markers 1-4, 2 for 5-8, 3 for 9-12.
inline int FacetOf(int marker_index) { return 1 + marker_index / 4; }

inline Eigen::Vector3d FacetNormal(int facet) {
  const double s = std::numbers::sqrt2 / 2.0;
  switch (facet) {
    case 1:
      return {-s, 0.0, s};
    case 2:
      return {0.0, 0.0, 1.0};
    default:
      return {s, 0.0, s};
  }
}

inline constexpr double kVisibilityCone = 70.0 * std::numbers::pi / 180.0;
inline constexpr double kHalfBaselineM = 1.75;

// Camera 1 (index 0) on the +x side, camera 2 on the -x side, both looking at the origin.
inline std::vector<CameraPose> AppendixBCameras() {
  std::vector<CameraPose> cams;
  for (double side : {1.0, -1.0}) {
    CameraPose c;
    c.x_oc = Eigen::Vector3d(side * kHalfBaselineM, 0.0, kHalfBaselineM);
    const Eigen::Vector3d z = -c.x_oc.normalized();
    const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
    c.M.row(0) = y.cross(z);
    c.M.row(1) = y;
    c.M.row(2) = z;
    cams.push_back(c);
  }
  return cams;
}

inline bool Visible(const CameraPose& cam,
                    const Eigen::Matrix3d& global_from_body_rotation,
                    const Eigen::Vector3d& marker_global,
                    int marker_index) {
  const Eigen::Vector3d normal = global_from_body_rotation * FacetNormal(FacetOf(marker_index));
  const Eigen::Vector3d to_cam = (cam.x_oc - marker_global).normalized();
  return std::acos(std::clamp(normal.dot(to_cam), -1.0, 1.0)) < kVisibilityCone;
}

}  // namespace lvt::photogrammetry::testing
