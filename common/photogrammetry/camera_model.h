// The camera model of thesis section 2.1 (eqs 2.4-2.9) and the chain of image units
//   raw SELSPOT units u (0..4095)  ->  corrected ubar = u - u_p + du  ->  normalised u' = ubar/d
// with du from the internal correction table (lut_correction.h, section 4.2.1).
//
// Frames: x_o is a point in the global frame (metres); x_c = M (x_o - x_oc) is the same point
// in camera coordinates (eq. 2.4), camera z along the principal axis, x and y parallel to the
// image u and v axes. M is orthogonal; det M = -1 for a virtual camera seen through a mirror
// (chapter 5, eq. 5.21), and every function here holds for either sign because only M^T = M^-1
// is used.
#pragma once

#include <Eigen/Dense>
#include <optional>

namespace lvt::photogrammetry {

// SELSPOT II digitises each axis to 12 bits.
inline constexpr double kSelspotMinSu = 0.0;
inline constexpr double kSelspotMaxSu = 4095.0;
// The detector centre, 2048 SU on each axis: the nominal principal point before an internal
// calibration measures it (4.2.1).
inline constexpr double kSelspotCentreSu = 2048.0;

// True when both raw coordinates are finite and inside 0..4095.
bool IsValidRawSu(const Eigen::Vector2d& raw_su);

// Exterior orientation, eq. 2.4: camera_from_global rotation M and projection centre x_oc
// in the global frame.
struct CameraPose {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_oc = Eigen::Vector3d::Zero();
};

// Interior orientation (section 2.1.3): principal distance d and principal point u_p, in SU.
struct CameraIntrinsics {
  double principal_distance_su = 1.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d::Zero();
};

// A line in the global frame; `direction` has unit length and points from the projection
// centre towards the object (the side where z_c > 0).
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

// Eq. 2.4.
Eigen::Vector3d CameraFromGlobal(const CameraPose& pose, const Eigen::Vector3d& x_o);

// Eqs 2.8, 2.9: (u', v') = (x_c/z_c, y_c/z_c). Precondition: z_c != 0. A point behind the
// camera (z_c < 0) still gets a number, as the algebra does; use ProjectNormalizedChecked
// when the caller must know.
Eigen::Vector2d ProjectNormalized(const CameraPose& pose, const Eigen::Vector3d& x_o);

// As ProjectNormalized, but empty when the point is not in front of the camera
// (z_c <= min_depth_m) or the result is not finite.
std::optional<Eigen::Vector2d> ProjectNormalizedChecked(const CameraPose& pose,
                                                        const Eigen::Vector3d& x_o,
                                                        double min_depth_m = 1e-9);

// Eq. 2.26 with z_c free: x_o = x_oc + z_c M^-1 (u', v', 1)^T. The direction is normalised.
Ray RayThroughNormalized(const CameraPose& pose, const Eigen::Vector2d& normalized);

// Unit conversions of section 2.1.3. `correction_su` is (du, dv) at the raw point, from the
// internal correction table (zero for an ideal camera).
Eigen::Vector2d CorrectedFromRaw(const CameraIntrinsics& intrinsics,
                                 const Eigen::Vector2d& raw_su,
                                 const Eigen::Vector2d& correction_su = Eigen::Vector2d::Zero());
Eigen::Vector2d NormalizedFromCorrected(const CameraIntrinsics& intrinsics,
                                        const Eigen::Vector2d& corrected_su);
Eigen::Vector2d CorrectedFromNormalized(const CameraIntrinsics& intrinsics,
                                        const Eigen::Vector2d& normalized);
// Inverse of CorrectedFromRaw for a known correction: u = ubar + u_p - du.
Eigen::Vector2d RawFromCorrected(const CameraIntrinsics& intrinsics,
                                 const Eigen::Vector2d& corrected_su,
                                 const Eigen::Vector2d& correction_su = Eigen::Vector2d::Zero());
Eigen::Vector2d NormalizedFromRaw(const CameraIntrinsics& intrinsics,
                                  const Eigen::Vector2d& raw_su,
                                  const Eigen::Vector2d& correction_su = Eigen::Vector2d::Zero());

// Full camera: interior + exterior orientation.
struct Camera {
  CameraPose pose;
  CameraIntrinsics intrinsics;
};

// Projection to corrected SU (eq. 2.6): ubar = d x_c / z_c.
Eigen::Vector2d ProjectCorrected(const Camera& camera, const Eigen::Vector3d& x_o);

}  // namespace lvt::photogrammetry
