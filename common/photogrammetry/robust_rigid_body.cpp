#include "photogrammetry/robust_rigid_body.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "geometry/rotation.h"
#include "geometry/small_solve.h"

namespace lvt::photogrammetry {
namespace {

struct Judged {
  std::vector<double> chi2;
  std::vector<bool> within;
  int count = 0;
  double sum = 0.0;  // over the markers within the gate
};

Judged Judge(const geometry::RigidTransform& pose,
             const std::vector<Eigen::Vector3d>& body,
             const std::vector<Eigen::Vector3d>& global,
             const std::vector<Eigen::Matrix3d>& information,
             double gate) {
  Judged j;
  j.chi2.resize(body.size());
  j.within.assign(body.size(), false);
  for (std::size_t i = 0; i < body.size(); ++i) {
    const Eigen::Vector3d e = global[i] - pose.Apply(body[i]);
    const double m = e.dot(information[i] * e);
    j.chi2[i] = m;
    if (m <= gate) {
      j.within[i] = true;
      ++j.count;
      j.sum += m;
    }
  }
  return j;
}

// Gauss-Newton on sum_i e_i^T C_i^-1 e_i from the Kabsch pose. A two-ray point is known ~10x
// worse along the rays' bisector than across it; the unweighted fit lets those large errors
// turn the body and so puts residuals into the well-known directions, where the gate then
// sees them (a 4-marker body at 5 m: chi-square 25-40 for 6 degrees of freedom). With
// e = p - (R a + t), R <- Exp(w) R: de/dw = [R a]x, de/dt = -I. Three steps: the start is
// within the noise of the minimum, and each step converges quadratically from there.
void RefineUnderCovariance(const std::vector<Eigen::Vector3d>& body,
                           const std::vector<Eigen::Vector3d>& global,
                           const std::vector<Eigen::Matrix3d>& information,
                           const std::vector<bool>& use,
                           geometry::RigidTransform& pose) {
  for (int step = 0; step < 3; ++step) {
    Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> gradient = Eigen::Matrix<double, 6, 1>::Zero();
    // With J = [S, -I] (S = [R a]x) and W the information, J^T W J = [S^T W S, -S^T W;
    // -W S, W] and J^T W e = [S^T W e; -W e]: written by blocks, since the 3 x 6 products
    // through Eigen's temporaries were a tenth of the tracker's solve (issue 17).
    for (std::size_t i = 0; i < body.size(); ++i) {
      if (!use[i]) continue;
      const Eigen::Vector3d ra = pose.rotation * body[i];
      const Eigen::Vector3d e = global[i] - (ra + pose.translation);
      const Eigen::Matrix3d& w = information[i];
      const Eigen::Matrix3d st_w = geometry::Skew(ra).transpose() * w;  // S^T W
      const Eigen::Vector3d w_e = w * e;
      normal.topLeftCorner<3, 3>().noalias() += st_w * geometry::Skew(ra);
      normal.topRightCorner<3, 3>() -= st_w;
      normal.bottomRightCorner<3, 3>() += w;
      gradient.head<3>().noalias() += st_w * e;
      gradient.tail<3>() -= w_e;
    }
    normal.bottomLeftCorner<3, 3>() = normal.topRightCorner<3, 3>().transpose();
    const Eigen::Matrix<double, 6, 1> delta = -geometry::SolveSymmetric6(normal, gradient);
    if (!delta.allFinite()) return;
    pose.rotation = geometry::RotationFromVector(delta.head<3>()) * pose.rotation;
    pose.translation += delta.tail<3>();
  }
}

// SolveKabsch on the used markers (its checks: count, conditioning), then the covariance-
// weighted refinement; the rms residual is of the refined pose.
RigidBodyResult FitSubset(const std::vector<Eigen::Vector3d>& body,
                          const std::vector<Eigen::Vector3d>& global,
                          const std::vector<Eigen::Matrix3d>& information,
                          const std::vector<bool>& use,
                          const RigidBodyOptions& options) {
  std::vector<Eigen::Vector3d> a, p;
  for (std::size_t i = 0; i < body.size(); ++i) {
    if (!use[i]) continue;
    a.push_back(body[i]);
    p.push_back(global[i]);
  }
  RigidBodyResult fit = SolveKabsch(a, p, options);
  if (!fit.usable()) return fit;
  RefineUnderCovariance(body, global, information, use, fit.global_from_body);
  double sq = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k)
    sq += (p[k] - fit.global_from_body.Apply(a[k])).squaredNorm();
  fit.rms_residual_m = std::sqrt(sq / static_cast<double>(a.size()));
  return fit;
}

// An orthonormal frame on a triangle: its first edge, the normal, their cross product. Nothing
// when the three points are (nearly) colinear.
std::optional<Eigen::Matrix3d> TriangleFrame(const Eigen::Vector3d& a,
                                             const Eigen::Vector3d& b,
                                             const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d normal = ab.cross(c - a);
  // sin of the angle at a below 1e-2: a sliver, its frame is noise.
  if (!(normal.norm() > 1e-2 * ab.norm() * (c - a).norm())) return std::nullopt;
  Eigen::Matrix3d f;
  f.col(0) = ab.normalized();
  f.col(2) = normal.normalized();
  f.col(1) = f.col(2).cross(f.col(0));
  return f;
}

// A minimal set's pose, as a hypothesis only: the rotation that maps the body triangle's
// frame onto the measured one, the translation that maps the centroids (exact for exact
// points; cheaper than SolveKabsch's SVD and conditioning, which the refit then does).
std::optional<geometry::RigidTransform> TripletPose(const std::vector<Eigen::Vector3d>& body,
                                                    const std::vector<Eigen::Vector3d>& global,
                                                    std::size_t i,
                                                    std::size_t j,
                                                    std::size_t k) {
  const std::optional<Eigen::Matrix3d> fa = TriangleFrame(body[i], body[j], body[k]);
  const std::optional<Eigen::Matrix3d> fp = TriangleFrame(global[i], global[j], global[k]);
  if (!fa || !fp) return std::nullopt;
  geometry::RigidTransform pose;
  pose.rotation = *fp * fa->transpose();
  pose.translation = (global[i] + global[j] + global[k]) / 3.0 -
                     pose.rotation * ((body[i] + body[j] + body[k]) / 3.0);
  return pose;
}

// Step 2: the kept set of the best minimal-set pose, or empty when no triplet gave a pose.
std::vector<bool> Consensus(const std::vector<Eigen::Vector3d>& body,
                            const std::vector<Eigen::Vector3d>& global,
                            const std::vector<Eigen::Matrix3d>& information,
                            const RobustFitOptions& options) {
  const std::size_t n = body.size();
  const double gate = options.marker_gate_chi2 * options.consensus_inflation;
  std::vector<bool> best;
  int best_count = 0;
  double best_sum = 0.0;
  int tried = 0;
  for (std::size_t i = 0; i < n && tried < options.max_triplets; ++i) {
    for (std::size_t j = i + 1; j < n && tried < options.max_triplets; ++j) {
      for (std::size_t k = j + 1; k < n && tried < options.max_triplets; ++k) {
        ++tried;
        const std::optional<geometry::RigidTransform> pose = TripletPose(body, global, i, j, k);
        if (!pose) continue;
        const Judged judged = Judge(*pose, body, global, information, gate);
        if (judged.count > best_count || (judged.count == best_count && judged.sum < best_sum)) {
          best = judged.within;
          best_count = judged.count;
          best_sum = judged.sum;
        }
      }
    }
  }
  return best;
}

// First-order covariance of the pose from the kept markers' covariances: for a small rotation
// d_theta (global frame, about the origin of the body frame's image) and translation d_r, the
// residual of marker i moves by J_i [d_theta; d_r], J_i = [[R a_i]_x, -I]; the information is
// sum_i J_i^T C_i^-1 J_i. NaN when it is singular (fewer than three non-colinear markers).
Eigen::Matrix<double, 6, 6> PoseCovariance(const geometry::RigidTransform& pose,
                                           const std::vector<Eigen::Vector3d>& body,
                                           const std::vector<Eigen::Matrix3d>& information,
                                           const std::vector<bool>& kept) {
  Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i = 0; i < body.size(); ++i) {
    if (!kept[i]) continue;
    const Eigen::Vector3d a = pose.rotation * body[i];
    Eigen::Matrix<double, 3, 6> j;
    j.leftCols<3>() = geometry::Skew(a);
    j.rightCols<3>() = -Eigen::Matrix3d::Identity();
    info += j.transpose() * information[i] * j;
  }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(info);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) {
    return Eigen::Matrix<double, 6, 6>::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
}

}  // namespace

double RobustRigidBodyResult::position_std_m() const {
  if (!covariance.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance.bottomRightCorner<3, 3>());
  return std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
}

double RobustRigidBodyResult::rotation_std_rad() const {
  if (!covariance.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance.topLeftCorner<3, 3>());
  return std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
}

double ChiSquareQuantile(int dof, double sigmas) {
  if (dof <= 0) return 0.0;
  const double k = static_cast<double>(dof);
  const double c = 2.0 / (9.0 * k);
  const double base = 1.0 - c + sigmas * std::sqrt(c);
  return k * base * base * base;
}

RobustRigidBodyResult SolveRigidBodyRobust(const std::vector<Eigen::Vector3d>& body_points,
                                           const std::vector<Eigen::Vector3d>& global_points,
                                           const std::vector<Eigen::Matrix3d>& covariances,
                                           const RobustFitOptions& options) {
  RobustRigidBodyResult out;
  const std::size_t n = body_points.size();
  out.kept.assign(n, false);
  out.chi2.assign(n, std::numeric_limits<double>::quiet_NaN());
  if (global_points.size() != n || covariances.size() != n) {
    out.fit.status = RigidBodyStatus::kInvalidInput;
    return out;
  }
  std::vector<Eigen::Matrix3d> information;  // C_i^-1
  information.reserve(n);
  for (const Eigen::Matrix3d& c : covariances) {
    const Eigen::LLT<Eigen::Matrix3d> llt(c);
    if (!c.allFinite() || llt.info() != Eigen::Success) {
      out.fit.status = RigidBodyStatus::kInvalidInput;
      return out;
    }
    information.push_back(llt.solve(Eigen::Matrix3d::Identity()));
  }
  std::vector<bool> use(n, true);
  out.fit = FitSubset(body_points, global_points, information, use, options.rigid);
  if (!out.fit.usable()) return out;
  Judged judged = Judge(
      out.fit.global_from_body, body_points, global_points, information, options.marker_gate_chi2);
  if (judged.count < static_cast<int>(n)) {
    if (static_cast<int>(n) > options.min_points) {
      const std::vector<bool> consensus =
          Consensus(body_points, global_points, information, options);
      if (!consensus.empty()) {
        use = consensus;
        out.consensus_used = true;
      }
    }
    // Step 3: refit on the kept set, re-judge all; stop when the set is stable.
    for (int pass = 0; pass < 4; ++pass) {
      if (std::count(use.begin(), use.end(), true) < options.min_points) break;
      const RigidBodyResult refit =
          FitSubset(body_points, global_points, information, use, options.rigid);
      if (!refit.usable()) break;
      out.fit = refit;
      judged = Judge(refit.global_from_body,
                     body_points,
                     global_points,
                     information,
                     options.marker_gate_chi2);
      if (judged.within == use) break;
      use = judged.within;
    }
  }
  // `judged` is of out.fit's pose: the two change together above.
  out.chi2 = judged.chi2;
  int kept = 0;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    out.kept[i] = use[i] && judged.within[i];
    if (!out.kept[i]) continue;
    ++kept;
    sum += judged.chi2[i];
  }
  out.num_left_out = static_cast<int>(n) - kept;
  out.total_chi2 = sum;
  out.dof = 3 * kept - 6;
  out.chi2_limit = ChiSquareQuantile(out.dof, options.consistency_sigmas);
  out.consistent = kept >= options.min_points && out.dof > 0 && sum <= out.chi2_limit;
  out.covariance = PoseCovariance(out.fit.global_from_body, body_points, information, out.kept);
  return out;
}

}  // namespace lvt::photogrammetry
