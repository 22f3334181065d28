// Direct Linear Transformation (thesis 4.1, eqs 4.3-4.4; Abdel-Aziz and Karara [1]).
//
//   u = (L1 x + L2 y + L3 z + L4) / (L9 x + L10 y + L11 z + 1)
//   v = (L5 x + L6 y + L7 z + L8) / (L9 x + L10 y + L11 z + 1)
//
// The 11 coefficients are found as the null vector of the homogeneous 2n x 12 system in
// normalised coordinates (Hartley's normalisation: each point set is centred and divided by one
// isotropic scale), by SVD, then denormalised and scaled so that L12 = 1. Normalising makes the
// algebraic minimiser well conditioned; it also defines which algebraic minimiser is meant, so
// published coefficients can only be reproduced with the same normalisation (see
// docs/calibration.md).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace lvt::calibration {

using DltCoefficients = Eigen::Matrix<double, 11, 1>;  // L1..L11 (L12 = 1)

struct DltResult {
  DltCoefficients L = DltCoefficients::Zero();
  double rms_residual = 0.0;  // sqrt(mean(du^2 + dv^2)), in the image units of the input
  int num_points = 0;
  // Ratio of the two smallest singular values of the normalised system: near 1 means the
  // null vector is not determined (e.g. coplanar control points).
  double conditioning = 0.0;
  // Shape of the control field (principal standard deviations s1 >= s2 >= s3 of the points
  // about their centroid): width_ratio = s2 / s1 (0 for collinear points), depth_ratio =
  // s3 / s1 (0 for coplanar points).
  double width_ratio = 0.0;
  double depth_ratio = 0.0;
  bool ok = false;
  std::string reason;  // why the result is not usable, empty when ok
  bool usable() const { return ok; }
};

struct DltOptions {
  // Smallest accepted depth_ratio (and width_ratio) of the control field. Coplanar points do
  // not determine the DLT at all; points within a slab thinner than 1 % of its width determine
  // the coefficients along the slab's normal about 1 / depth_ratio times worse than the rest,
  // which no image accuracy makes up for. A control frame for the DLT must be 3D.
  double min_depth_ratio = 0.01;
};

// Needs >= 6 points (11 unknowns) in a 3D field (DltOptions); points.size() == image.size().
DltResult CalibrateDlt(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector2d>& image,
                       const DltOptions& options = {});

// Eqs 4.3-4.4. Returns false (and leaves `image`) when the point is on the camera's
// vanishing plane (denominator 0).
bool DltProject(const DltCoefficients& L, const Eigen::Vector3d& point, Eigen::Vector2d* image);

// The 3x4 projective matrix [L1..L4; L5..L8; L9 L10 L11 1].
Eigen::Matrix<double, 3, 4> DltMatrix(const DltCoefficients& L);

struct DltView {
  DltCoefficients L;
  Eigen::Vector2d image;
};

struct DltReconstruction {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double rms_residual = 0.0;  // reprojection RMS over the views, image units
  bool ok = false;
  std::string reason;
  bool usable() const { return ok; }
};

// Reconstruction from n >= 2 cameras (4.1, "second case"): each view gives the two planes
// (L1 - u L9) x + (L2 - u L10) y + (L3 - u L11) z + (L4 - u) = 0 and the same with v; the
// point is the homogeneous least-squares solution (SVD null vector), dehomogenised.
DltReconstruction ReconstructDlt(const std::vector<DltView>& views);

}  // namespace lvt::calibration
