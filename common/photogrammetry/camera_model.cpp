#include "photogrammetry/camera_model.h"

#include <cassert>
#include <cmath>

namespace lvt::photogrammetry {

bool IsValidRawSu(const Eigen::Vector2d& raw_su) {
  return raw_su.allFinite() && raw_su.x() >= kSelspotMinSu && raw_su.x() <= kSelspotMaxSu &&
         raw_su.y() >= kSelspotMinSu && raw_su.y() <= kSelspotMaxSu;
}

Eigen::Vector3d CameraFromGlobal(const CameraPose& pose, const Eigen::Vector3d& x_o) {
  return pose.M * (x_o - pose.x_oc);
}

Eigen::Vector2d ProjectNormalized(const CameraPose& pose, const Eigen::Vector3d& x_o) {
  const Eigen::Vector3d x_c = CameraFromGlobal(pose, x_o);
  assert(x_c.z() != 0.0);
  return x_c.head<2>() / x_c.z();
}

std::optional<Eigen::Vector2d> ProjectNormalizedChecked(const CameraPose& pose,
                                                        const Eigen::Vector3d& x_o,
                                                        double min_depth_m) {
  const Eigen::Vector3d x_c = CameraFromGlobal(pose, x_o);
  if (!(x_c.z() > min_depth_m)) return std::nullopt;  // also rejects NaN
  const Eigen::Vector2d n = x_c.head<2>() / x_c.z();
  if (!n.allFinite()) return std::nullopt;
  return n;
}

Ray RayThroughNormalized(const CameraPose& pose, const Eigen::Vector2d& normalized) {
  // M^-1 = M^T for any orthogonal M, proper or improper.
  const Eigen::Vector3d direction =
      pose.M.transpose() * Eigen::Vector3d(normalized.x(), normalized.y(), 1.0);
  return Ray{pose.x_oc, direction.normalized()};
}

Eigen::Vector2d CorrectedFromRaw(const CameraIntrinsics& intrinsics,
                                 const Eigen::Vector2d& raw_su,
                                 const Eigen::Vector2d& correction_su) {
  return raw_su - intrinsics.principal_point_su + correction_su;
}

Eigen::Vector2d NormalizedFromCorrected(const CameraIntrinsics& intrinsics,
                                        const Eigen::Vector2d& corrected_su) {
  assert(intrinsics.principal_distance_su != 0.0);
  return corrected_su / intrinsics.principal_distance_su;
}

Eigen::Vector2d CorrectedFromNormalized(const CameraIntrinsics& intrinsics,
                                        const Eigen::Vector2d& normalized) {
  return normalized * intrinsics.principal_distance_su;
}

Eigen::Vector2d RawFromCorrected(const CameraIntrinsics& intrinsics,
                                 const Eigen::Vector2d& corrected_su,
                                 const Eigen::Vector2d& correction_su) {
  return corrected_su + intrinsics.principal_point_su - correction_su;
}

Eigen::Vector2d NormalizedFromRaw(const CameraIntrinsics& intrinsics,
                                  const Eigen::Vector2d& raw_su,
                                  const Eigen::Vector2d& correction_su) {
  return NormalizedFromCorrected(intrinsics, CorrectedFromRaw(intrinsics, raw_su, correction_su));
}

Eigen::Vector2d ProjectCorrected(const Camera& camera, const Eigen::Vector3d& x_o) {
  return CorrectedFromNormalized(camera.intrinsics, ProjectNormalized(camera.pose, x_o));
}

}  // namespace lvt::photogrammetry
