// A camera calibrated with OpenCV (cv::calibrateCamera and friends), so that its pixel
// observations can be triangulated here. OpenCV's pinhole model with Brown-Conrady
// distortion, from its documentation ("Camera Calibration and 3D Reconstruction"):
//
//   x' = x / z, y' = y / z for a point (x, y, z) = R X + t in the camera frame;
//   r^2 = x'^2 + y'^2, radial = 1 + k1 r^2 + k2 r^4 + k3 r^6;
//   x'' = x' radial + 2 p1 x' y' + p2 (r^2 + 2 x'^2);
//   y'' = y' radial + p1 (r^2 + 2 y'^2) + 2 p2 x' y';
//   u = fx x'' + s y'' + cx, v = fy y'' + cy   (s = K[0][1], usually 0).
//
// The thesis' normalised coordinates (u', v') of eq. 2.5 are (x', y'): OpenCV's camera axes
// are those of eq. 2.4 (x to increasing u, y to increasing v, z along the view), so the
// camera's M is R and its projection centre x_oc = -R^T t.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry {

struct OpenCvLens {
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0, skew = 0.0;
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  // Pixels per unit of normalised coordinate at `normalized`: sqrt |det J|, J the Jacobian
  // of Distort there. An image noise given in pixels, divided by it, is the noise in
  // normalised units (isotropic to the extent J is a scaled rotation: fx = fy and a radial
  // distortion that changes slowly; off the axis a radial lens stretches the two directions
  // differently, by ~2 k1 r^2).
  double PixelsPerNormalizedAt(const Eigen::Vector2d& normalized) const;
  // The same on the axis, without distortion: sqrt(fx fy).
  double PixelsPerNormalized() const;
  // d Distort / d normalized.
  Eigen::Matrix2d Jacobian(const Eigen::Vector2d& normalized) const;
  // Normalised (x', y') -> pixel (u, v): the model above.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Pixel -> normalised: the model inverted by Newton's method from the undistorted guess.
  // Empty where it does not converge to 1e-14 relative within 50 steps (far outside the
  // calibrated field, where the polynomial folds back).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& pixel) const;
};

// The pose of eq. 2.4 from OpenCV's extrinsics: Rodrigues vector r (R = exp([r]x)) and
// translation t, X_cam = R X + t.
CameraPose PoseFromOpenCv(const Eigen::Vector3d& rodrigues, const Eigen::Vector3d& t);

}  // namespace lvt::photogrammetry
