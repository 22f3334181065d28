#include "evaluation/floor_scoring.h"

#include <Eigen/Dense>

#include "geometry/rotation.h"

namespace lvt::evaluation {
namespace {

// The reference-orientation adjustment: about the floor's Z, then Y (6.2.2).
Eigen::Matrix3d Adjustment(double z_rad, double y_rad) {
  return geometry::RotationZ(z_rad) * geometry::RotationY(y_rad);
}

}  // namespace

FloorScore ScoreAgainstFloor(const std::vector<FloorPlacement>& placements, int reference) {
  FloorScore score;
  const int n = static_cast<int>(placements.size());
  if (n < 3 || reference < 0 || reference >= n) return score;
  score.reference = reference;
  const FloorPlacement& ref = placements[static_cast<std::size_t>(reference)];
  const Eigen::Matrix3d& s_ref = ref.nominal_floor_from_body.rotation;
  const geometry::RigidTransform body_ref_from_global = ref.measured_global_from_body.Inverse();

  // Each placement relative to the reference: measured, carried into floor axes by the
  // reference's nominal orientation (the thesis' "reference to the lab coordinates"), and the
  // nominal displacement on the floor.
  std::vector<Eigen::Vector3d> measured, nominal;
  std::vector<Eigen::Matrix3d> measured_rotation;
  std::vector<int> index;
  for (int i = 0; i < n; ++i) {
    if (i == reference) continue;
    const FloorPlacement& p = placements[static_cast<std::size_t>(i)];
    const geometry::RigidTransform ref_from_body =
        body_ref_from_global * p.measured_global_from_body;
    measured.push_back(s_ref * ref_from_body.translation);
    measured_rotation.push_back(s_ref * ref_from_body.rotation);
    nominal.push_back(p.nominal_floor_from_body.translation -
                      ref.nominal_floor_from_body.translation);
    index.push_back(i);
  }

  // Gauss-Newton on (z, y): e_i = A(z, y) m_i - d_i. The Jacobian columns are the axes crossed
  // with the rotated point (Z in the floor frame, Y after the Z turn).
  double z = 0.0;
  double y = 0.0;
  for (int iteration = 0; iteration < 10; ++iteration) {
    const Eigen::Matrix3d a = Adjustment(z, y);
    const Eigen::Vector3d z_axis = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d y_axis = geometry::RotationZ(z) * Eigen::Vector3d::UnitY();
    Eigen::Matrix2d jtj = Eigen::Matrix2d::Zero();
    Eigen::Vector2d jte = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < measured.size(); ++i) {
      const Eigen::Vector3d rotated = a * measured[i];
      Eigen::Matrix<double, 3, 2> j;
      j.col(0) = z_axis.cross(rotated);
      j.col(1) = y_axis.cross(rotated);
      const Eigen::Vector3d e = rotated - nominal[i];
      jtj += j.transpose() * j;
      jte += j.transpose() * e;
    }
    // Placements all in a line along one axis leave a direction undetermined.
    if (std::abs(jtj.determinant()) < 1e-12 * (1.0 + jtj.squaredNorm())) return score;
    const Eigen::Vector2d step = -jtj.ldlt().solve(jte);
    z += step(0);
    y += step(1);
    if (step.norm() < 1e-12) break;
  }
  score.adjustment_z_rad = z;
  score.adjustment_y_rad = y;
  const Eigen::Matrix3d a = Adjustment(z, y);
  for (std::size_t i = 0; i < measured.size(); ++i) {
    score.position_error_m.push_back(a * measured[i] - nominal[i]);
    const Eigen::Matrix3d& s =
        placements[static_cast<std::size_t>(index[i])].nominal_floor_from_body.rotation;
    // The measured orientation in floor axes against the nominal one. The adjustment is not
    // applied here: a misorientation common to every placement (the thesis' finding) cancels
    // in the orientation relative to the reference, while it turns the relative positions.
    const Eigen::Matrix3d floor_error = measured_rotation[i] * s.transpose();
    score.orientation_error_rad.push_back(geometry::VectorFromRotation(floor_error));
    score.orientation_error_angle_rad.push_back(score.orientation_error_rad.back().norm());
  }
  score.usable = true;
  return score;
}

}  // namespace lvt::evaluation
