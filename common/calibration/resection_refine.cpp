// Ceres part of the 6-DOF resection (step 4 in resection.h). Kept in its own translation unit:
// auto-diff templates are costly to compile.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>

#include "calibration/resection.h"

namespace lvt::calibration::internal {
namespace {

// Image residual of one control point for M = Rot(w) M0 and centre c: the left perturbation
// keeps det M0 (a proper or an improper start stays so), which a rotation-vector
// parameterisation of M itself could not.
struct ResectionResidual {
  ResectionResidual(const Eigen::Vector3d& m0_times_point,
                    const Eigen::Matrix3d& m0_in,
                    const Eigen::Vector2d& uv_in)
      : m0_x(m0_times_point), m0(m0_in), uv(uv_in) {}

  template <typename T>
  bool operator()(const T* w, const T* c, T* residual) const {
    // M0 (x - c) = M0 x - M0 c.
    T local[3];
    for (int r = 0; r < 3; ++r) {
      local[r] = T(m0_x(r)) - (T(m0(r, 0)) * c[0] + T(m0(r, 1)) * c[1] + T(m0(r, 2)) * c[2]);
    }
    T xc[3];
    ceres::AngleAxisRotatePoint(w, local, xc);
    residual[0] = xc[0] / xc[2] - T(uv.x());
    residual[1] = xc[1] / xc[2] - T(uv.y());
    return true;
  }

  Eigen::Vector3d m0_x;
  Eigen::Matrix3d m0;
  Eigen::Vector2d uv;
};

}  // namespace

bool RefineResection(const std::vector<Eigen::Vector3d>& points_global,
                     const std::vector<Eigen::Vector2d>& normalized,
                     double image_sigma,
                     int max_iterations,
                     photogrammetry::CameraPose* pose,
                     Eigen::Matrix<double, 6, 6>* covariance,
                     std::string* why_not) {
  const Eigen::Matrix3d m0 = pose->M;
  double w[3] = {0.0, 0.0, 0.0};
  double c[3] = {pose->x_oc.x(), pose->x_oc.y(), pose->x_oc.z()};
  ceres::Problem problem;
  for (size_t i = 0; i < points_global.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<ResectionResidual, 2, 3, 3>(
        new ResectionResidual(m0 * points_global[i], m0, normalized[i]));
    problem.AddResidualBlock(cost, nullptr, w, c);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.gradient_tolerance = 1e-16;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  // Only a converged solution is the minimum the covariance below describes; Ceres calls
  // NO_CONVERGENCE (iteration or time limit reached) "usable", but the pose is then wherever
  // the iterations stopped.
  if (summary.termination_type != ceres::CONVERGENCE || !std::isfinite(summary.final_cost)) {
    *why_not = std::string(ceres::TerminationTypeToString(summary.termination_type)) + " after " +
               std::to_string(summary.iterations.size() - 1) + " iterations: " + summary.message;
    return false;
  }
  const Eigen::Map<const Eigen::Vector3d> w_vec(w);
  const double angle = w_vec.norm();
  const Eigen::Matrix3d rot = angle > 0.0
                                  ? Eigen::AngleAxisd(angle, w_vec / angle).toRotationMatrix()
                                  : Eigen::Matrix3d::Identity();
  pose->M = rot * m0;
  pose->x_oc = Eigen::Vector3d(c[0], c[1], c[2]);

  covariance->setZero();
  const int dof = 2 * static_cast<int>(points_global.size()) - 6;
  const double sigma2 = image_sigma > 0.0 ? image_sigma * image_sigma
                                          : (dof > 0 ? 2.0 * summary.final_cost / dof : 0.0);
  ceres::Covariance::Options cov_options;
  ceres::Covariance cov(cov_options);
  std::vector<std::pair<const double*, const double*>> blocks = {{w, w}, {w, c}, {c, c}};
  if (cov.Compute(blocks, &problem)) {
    double ww[9], wc[9], cc[9];
    cov.GetCovarianceBlock(w, w, ww);
    cov.GetCovarianceBlock(w, c, wc);
    cov.GetCovarianceBlock(c, c, cc);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> mww(ww), mwc(wc), mcc(cc);
    covariance->block<3, 3>(0, 0) = mww;
    covariance->block<3, 3>(0, 3) = mwc;
    covariance->block<3, 3>(3, 0) = mwc.transpose();
    covariance->block<3, 3>(3, 3) = mcc;
    *covariance *= sigma2;
  }
  return true;
}

}  // namespace lvt::calibration::internal
