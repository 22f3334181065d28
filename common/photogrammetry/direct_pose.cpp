#include "photogrammetry/direct_pose.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "geometry/polar_decomposition.h"
#include "geometry/rotation.h"
#include "geometry/small_solve.h"
#include "photogrammetry/rigid_body.h"
#include "photogrammetry/triangulation.h"

namespace lvt::photogrammetry {
namespace {

using geometry::RigidTransform;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The two plane rows of eqs 2.10/2.11 (c, d, e) and (f, g, h) of B.3/B.4 for one pair, with
// right-hand sides (z_co u' - x_co), (z_co v' - y_co) = rows . x_oc.
struct PlaneRows {
  Eigen::Matrix<double, 2, 3> rows;
  Eigen::Vector2d rhs;
};

PlaneRows RowsFor(const CameraPose& cam, const Eigen::Vector2d& n) {
  PlaneRows p;
  p.rows.row(0) = cam.M.row(0) - n.x() * cam.M.row(2);
  p.rows.row(1) = cam.M.row(1) - n.y() * cam.M.row(2);
  p.rhs = p.rows * cam.x_oc;
  return p;
}

struct Cost {
  double value = std::numeric_limits<double>::infinity();
  bool in_front = false;
};

// Weighted image residual cost, +inf when a marker falls behind its camera.
Cost Evaluate(const std::vector<CameraPose>& cams,
              const std::vector<Eigen::Vector3d>& markers,
              const std::vector<PoseObservation>& obs,
              const RigidTransform& pose) {
  Cost c;
  double sum = 0.0;
  for (const PoseObservation& o : obs) {
    const Eigen::Vector3d x_c =
        cams[o.camera].M * (pose.Apply(markers[o.marker]) - cams[o.camera].x_oc);
    if (!(x_c.z() > 0.0)) return c;
    sum += o.weight * (o.normalized - x_c.head<2>() / x_c.z()).squaredNorm();
  }
  c.value = sum;
  c.in_front = std::isfinite(sum);
  return c;
}

// J^T W J and J^T W e for the perturbation p = Exp(w) R a + r + t (rotation about the body
// origin, so rotation and translation are nearly decoupled near the body).
//
// Per observation, with A = d(projection)/d(x_c) M (2 x 3, the image's derivative with respect
// to the marker's global position), d(x_c)/dw = -M [ra]x gives the rotation block -A [ra]x,
// whose row k is ra x A_k (since r^T [a]x = (r x a)^T). Only the upper triangle of J^T W J is
// accumulated and mirrored at the end: the multi-start search calls this thousands of times a
// second in the live tracker (issue 17), and the 2 x 6 products written as Eigen expressions
// spent most of it in temporaries.
void Linearise(const std::vector<CameraPose>& cams,
               const std::vector<Eigen::Vector3d>& markers,
               const std::vector<PoseObservation>& obs,
               const RigidTransform& pose,
               Matrix6d* jtj,
               Vector6d* jte) {
  Matrix6d h = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  for (const PoseObservation& o : obs) {
    const CameraPose& cam = cams[o.camera];
    const Eigen::Vector3d ra = pose.rotation * markers[o.marker];
    const Eigen::Vector3d x_c = cam.M * (ra + pose.translation - cam.x_oc);
    const double iz = 1.0 / x_c.z();
    const double u = x_c.x() * iz, v = x_c.y() * iz;
    // Rows of A: (M_0 - u M_2) / z and (M_1 - v M_2) / z.
    const Eigen::Vector3d a0 = (cam.M.row(0) - u * cam.M.row(2)).transpose() * iz;
    const Eigen::Vector3d a1 = (cam.M.row(1) - v * cam.M.row(2)).transpose() * iz;
    double j[2][6];
    const Eigen::Vector3d r0 = ra.cross(a0), r1 = ra.cross(a1);
    for (int k = 0; k < 3; ++k) {
      j[0][k] = r0(k);
      j[0][k + 3] = a0(k);
      j[1][k] = r1(k);
      j[1][k + 3] = a1(k);
    }
    const double e0 = o.normalized.x() - u, e1 = o.normalized.y() - v;
    const double w = o.weight;
    for (int r = 0; r < 6; ++r) {
      const double w0 = w * j[0][r], w1 = w * j[1][r];
      for (int c = r; c < 6; ++c) h(r, c) += w0 * j[0][c] + w1 * j[1][c];
      g(r) += w0 * e0 + w1 * e1;
    }
  }
  for (int r = 1; r < 6; ++r)
    for (int c = 0; c < r; ++c) h(r, c) = h(c, r);
  *jtj = h;
  *jte = g;
}

RigidTransform Perturb(const RigidTransform& pose, const Vector6d& delta) {
  RigidTransform out;
  out.rotation = geometry::RotationFromVector(delta.head<3>()) * pose.rotation;
  out.translation = pose.translation + delta.tail<3>();
  return out;
}

// One Levenberg-Marquardt run; it can be paused after some iterations and resumed (lambda
// is kept), so the global search can look at every start briefly before finishing the best.
struct LmOutcome {
  RigidTransform pose;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
  bool finished = false;  // converged, stalled or failed; false: paused and resumable
  double lambda = 1e-3;
};

LmOutcome LmStart(const std::vector<CameraPose>& cams,
                  const std::vector<Eigen::Vector3d>& markers,
                  const std::vector<PoseObservation>& obs,
                  const RigidTransform& start) {
  LmOutcome out;
  out.pose = start;
  const Cost cost = Evaluate(cams, markers, obs, start);
  out.finished = !cost.in_front;
  if (cost.in_front) out.cost = cost.value;
  return out;
}

// Iterates until the run finishes or has made `until_iterations` iterations in all.
void LmIterate(const std::vector<CameraPose>& cams,
               const std::vector<Eigen::Vector3d>& markers,
               const std::vector<PoseObservation>& obs,
               LmOutcome& out,
               int until_iterations) {
  while (!out.finished && out.iterations < until_iterations) {
    ++out.iterations;
    Matrix6d jtj;
    Vector6d jte;
    Linearise(cams, markers, obs, out.pose, &jtj, &jte);
    bool improved = false;
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Matrix6d damped = jtj;
      damped.diagonal() += out.lambda * jtj.diagonal().cwiseMax(1e-12 * jtj.diagonal().maxCoeff());
      const Vector6d delta = geometry::SolveSymmetric6(damped, jte);
      if (!delta.allFinite()) break;
      const RigidTransform trial = Perturb(out.pose, delta);
      const Cost c = Evaluate(cams, markers, obs, trial);
      if (c.in_front && c.value <= out.cost) {
        const double gain = out.cost - c.value;
        out.pose = trial;
        out.cost = c.value;
        out.lambda = std::max(out.lambda / 10.0, 1e-12);
        improved = true;
        // Converged when the step or the gain is at rounding level.
        if (delta.norm() < 1e-12 || gain <= 1e-15 * (1.0 + out.cost)) {
          out.converged = true;
          out.finished = true;
        }
      } else {
        out.lambda *= 10.0;
      }
    }
    if (!improved) {
      // No downhill step at any damping: a minimum to working precision.
      out.converged = std::isfinite(out.cost);
      out.finished = true;
    }
  }
}

// Ran out of iterations while still improving: accept, the cost decides.
void LmFinish(LmOutcome& out) {
  if (out.finished) return;
  out.converged = true;
  out.finished = true;
}

LmOutcome LevenbergMarquardt(const std::vector<CameraPose>& cams,
                             const std::vector<Eigen::Vector3d>& markers,
                             const std::vector<PoseObservation>& obs,
                             const RigidTransform& start,
                             int max_iterations) {
  LmOutcome out = LmStart(cams, markers, obs, start);
  LmIterate(cams, markers, obs, out, max_iterations);
  LmFinish(out);
  return out;
}

// Step 1 (B.3, B.4): 12 unknowns (r11..r33 row-major, rx, ry, rz).
std::optional<RigidTransform> LinearEstimate(const std::vector<CameraPose>& cams,
                                             const std::vector<Eigen::Vector3d>& markers,
                                             const std::vector<PoseObservation>& obs) {
  if (obs.size() < 6) return std::nullopt;
  Eigen::MatrixXd a(2 * obs.size(), 12);
  Eigen::VectorXd b(2 * obs.size());
  for (size_t k = 0; k < obs.size(); ++k) {
    const PlaneRows pr = RowsFor(cams[obs[k].camera], obs[k].normalized);
    const Eigen::Vector3d& m = markers[obs[k].marker];
    const double sw = std::sqrt(obs[k].weight);
    for (int e = 0; e < 2; ++e) {
      const Eigen::Index row = static_cast<Eigen::Index>(2 * k + e);
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) a(row, 3 * i + j) = sw * pr.rows(e, i) * m(j);
        a(row, 9 + i) = sw * pr.rows(e, i);
      }
      b(row) = sw * pr.rhs(e);
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-9);
  if (qr.rank() < 12) return std::nullopt;  // e.g. coplanar markers
  const Eigen::VectorXd x = qr.solve(b);
  Eigen::Matrix3d r;
  r << x(0), x(1), x(2), x(3), x(4), x(5), x(6), x(7), x(8);
  // Step 2: the orthogonal factor (appendix A); the thesis found it may come out improper.
  const geometry::PolarDecomposition pd = geometry::PolarDecomposeIterative(r);
  Eigen::Matrix3d rot = pd.converged ? pd.orthogonal : r;
  if (!pd.converged || rot.determinant() < 0.0) rot = ProperRotationNearest(r);
  return RigidTransform{rot, x.segment<3>(9)};
}

// Step 3 (B.5, B.6) once: p_i <- B p_i + b with B of eq. 4.15. Returns false if singular.
bool SmallAngleStep(const std::vector<CameraPose>& cams,
                    const std::vector<Eigen::Vector3d>& markers,
                    const std::vector<PoseObservation>& obs,
                    RigidTransform* pose) {
  Eigen::MatrixXd a(2 * obs.size(), 6);
  Eigen::VectorXd rhs(2 * obs.size());
  for (size_t k = 0; k < obs.size(); ++k) {
    const PlaneRows pr = RowsFor(cams[obs[k].camera], obs[k].normalized);
    const Eigen::Vector3d p = pose->Apply(markers[obs[k].marker]);  // (x~, y~, z~)
    const double sw = std::sqrt(obs[k].weight);
    // B p = p - w x p = p + [p]x w, so row . (B p + b) = row . p + (row [p]x) w + row . b.
    const Eigen::Matrix<double, 2, 3> dw = pr.rows * geometry::Skew(p);
    for (int e = 0; e < 2; ++e) {
      const Eigen::Index row = static_cast<Eigen::Index>(2 * k + e);
      a.block<1, 3>(row, 0) = sw * dw.row(e);
      a.block<1, 3>(row, 3) = sw * pr.rows.row(e);
      rhs(row) = sw * (pr.rhs(e) - pr.rows.row(e).dot(p));
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < 6) return false;
  const Vector6d x = qr.solve(rhs);
  // Eq. 4.15 is only first order; the thesis polar-decomposes B when it is visibly not
  // orthogonal. Doing so always costs nothing and keeps R exactly orthogonal.
  const Eigen::Matrix3d b_small = geometry::SmallAngleMatrix(x.head<3>());
  const geometry::PolarDecomposition pd = geometry::PolarDecomposeIterative(b_small);
  if (!pd.converged) return false;
  pose->rotation = pd.orthogonal * pose->rotation;
  pose->translation = pd.orthogonal * pose->translation + x.tail<3>();
  return pose->rotation.allFinite() && pose->translation.allFinite();
}

// RMS image residual per coordinate, with the weights normalised to a mean of one.
double RmsResidual(double weighted_cost, const std::vector<PoseObservation>& obs) {
  double wsum = 0.0;
  for (const PoseObservation& o : obs) wsum += o.weight;
  if (!(wsum > 0.0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(weighted_cost / (2.0 * wsum));
}

// The 24 proper rotations that map coordinate axes onto coordinate axes.
const std::vector<Eigen::Matrix3d>& CubeGroup() {
  static const std::vector<Eigen::Matrix3d> group = [] {
    std::vector<Eigen::Matrix3d> g;
    const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (const auto& p : perms) {
      for (int signs = 0; signs < 8; ++signs) {
        Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
        for (int i = 0; i < 3; ++i) m(i, p[i]) = (signs >> i) & 1 ? -1.0 : 1.0;
        if (m.determinant() > 0.0) g.push_back(m);
      }
    }
    return g;
  }();
  return group;
}

// A point where the body's observed markers could be: on the ray through their mean image in
// the camera that sees most of them, at depth (body spread) / (image spread).
Eigen::Vector3d CentreFromImageSize(const std::vector<CameraPose>& cams,
                                    const std::vector<Eigen::Vector3d>& markers,
                                    const std::vector<PoseObservation>& obs) {
  std::map<int, int> count;
  for (const PoseObservation& o : obs) ++count[o.camera];
  int cam = obs.front().camera;
  for (const auto& [c, n] : count) {
    if (n > count[cam]) cam = c;
  }
  Eigen::Vector2d mean_n = Eigen::Vector2d::Zero();
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero();
  const double n = count[cam];
  for (const PoseObservation& o : obs) {
    if (o.camera != cam) continue;
    mean_n += o.normalized / n;
    mean_a += markers[o.marker] / n;
  }
  double spread_n = 0.0, spread_a = 0.0;
  for (const PoseObservation& o : obs) {
    if (o.camera != cam) continue;
    spread_n += (o.normalized - mean_n).squaredNorm() / n;
    spread_a += (markers[o.marker] - mean_a).squaredNorm() / n;
  }
  // Image spread sees two of the three body dimensions: scale the body's by sqrt(2/3).
  const double depth = spread_n > 0.0 ? std::sqrt(2.0 / 3.0 * spread_a / spread_n) : 1.0;
  return cams[cam].x_oc +
         depth * (cams[cam].M.transpose() * Eigen::Vector3d(mean_n.x(), mean_n.y(), 1.0));
}

// With three or more markers seen by two cameras, triangulate them and fit by Kabsch:
// Schut's route of chapter 2, used here only as a starting point.
std::optional<RigidTransform> SharedMarkerStart(const std::vector<CameraPose>& cams,
                                                const std::vector<Eigen::Vector3d>& markers,
                                                const std::vector<PoseObservation>& obs) {
  std::map<int, std::vector<RayObservation>> rays;
  for (const PoseObservation& o : obs) {
    rays[o.marker].push_back({cams[o.camera], o.normalized, o.weight, o.camera});
  }
  std::vector<Eigen::Vector3d> a, p;
  TriangulationOptions starting;  // a starting point only: a two-ray point will do
  starting.min_rays_after_rejection = 2;
  for (const auto& [marker, list] : rays) {
    if (list.size() < 2) continue;
    const TriangulatedPoint tp = Triangulate(list, starting);
    if (!tp.usable()) continue;
    a.push_back(markers[marker]);
    p.push_back(tp.x_o);
  }
  const RigidBodyResult r = SolveKabsch(a, p);
  if (!r.usable()) return std::nullopt;
  return r.global_from_body;
}

}  // namespace

std::string_view ToString(DirectPoseStatus status) {
  switch (status) {
    case DirectPoseStatus::kOk:
      return "ok";
    case DirectPoseStatus::kNotDetermined:
      return "not determined";
    case DirectPoseStatus::kTooFewObservations:
      return "too few observations";
    case DirectPoseStatus::kInvalidInput:
      return "invalid input";
    case DirectPoseStatus::kNotConverged:
      return "not converged";
    case DirectPoseStatus::kResidualTooLarge:
      return "residual too large";
    case DirectPoseStatus::kIllConditioned:
      return "markers nearly colinear";
  }
  return "unknown";
}

std::optional<geometry::RigidTransform> DirectPoseThreeStep(
    const std::vector<CameraPose>& cameras,
    const std::vector<Eigen::Vector3d>& body_markers,
    const std::vector<PoseObservation>& observations,
    int small_angle_iterations) {
  std::optional<RigidTransform> pose = LinearEstimate(cameras, body_markers, observations);
  if (!pose) return std::nullopt;
  for (int i = 0; i < small_angle_iterations; ++i) {
    if (!SmallAngleStep(cameras, body_markers, observations, &*pose)) return std::nullopt;
  }
  return pose;
}

namespace {

// A paused global-search start this close to the accepted residual is finished at once.
constexpr double kPromisingFactor = 4.0;

// Starts are tried cheapest-first and the search stops at the first fit consistent with the
// stated noise (RMS within `residual_limit`): tracking warm-starts every frame, and that start
// nearly always wins. The best converged fit, and whether it came from the linear start.
LmOutcome SearchStarts(const std::vector<CameraPose>& cameras,
                       const std::vector<Eigen::Vector3d>& body_markers,
                       const std::vector<PoseObservation>& obs,
                       const std::optional<geometry::RigidTransform>& warm_start,
                       const DirectPoseOptions& options,
                       double residual_limit,
                       bool* best_linear_out) {
  LmOutcome best;
  bool best_linear = false;
  bool tried = false;
  auto consider = [&](const LmOutcome& lm, bool linear) {
    if (lm.converged && lm.cost < best.cost) {
      best = lm;
      best_linear = linear;
    }
  };
  auto try_start = [&](const RigidTransform& start, bool linear) {
    tried = true;
    consider(LevenbergMarquardt(cameras, body_markers, obs, start, options.max_iterations), linear);
  };
  auto good = [&] {
    return std::isfinite(best.cost) && RmsResidual(best.cost, obs) <= residual_limit;
  };
  if (warm_start) {
    try_start(RigidTransform{ProperRotationNearest(warm_start->rotation), warm_start->translation},
              false);
  }
  if (!good() && options.use_linear_start) {
    if (auto lin =
            DirectPoseThreeStep(cameras, body_markers, obs, options.small_angle_iterations)) {
      try_start(*lin, true);
    }
  }
  if (!good()) {
    if (auto k = SharedMarkerStart(cameras, body_markers, obs)) try_start(*k, false);
  }
  if (!tried) try_start(RigidTransform::Identity(), false);
  if (options.global_search_fallback && !good()) {
    // The body centre is placed on a ray of its best-seen camera at the depth its image size
    // suggests; only the rotation is searched. Every start gets a few iterations first; only
    // the `global_search_keep` lowest that have not finished by then are run to the end (a
    // start whose cost is still high after them is in a wrong basin: the full run of every
    // start was most of the live tracker's CPU, for poses refused anyway; issue 17).
    const Eigen::Vector3d centre = CentreFromImageSize(cameras, body_markers, obs);
    Eigen::Vector3d mean_marker = Eigen::Vector3d::Zero();
    for (const PoseObservation& o : obs) mean_marker += body_markers[o.marker] / obs.size();
    const int probe = std::min(options.global_search_probe_iterations, options.max_iterations);
    std::vector<LmOutcome> paused;
    for (const Eigen::Matrix3d& r : CubeGroup()) {
      tried = true;
      LmOutcome lm = LmStart(cameras, body_markers, obs, {r, centre - r * mean_marker});
      LmIterate(cameras, body_markers, obs, lm, probe);
      // Already within a few times the accepted residual: most likely the right basin, so
      // finish it now (acquiring a body then costs what it cost before the probing).
      if (!lm.finished && RmsResidual(lm.cost, obs) <= kPromisingFactor * residual_limit) {
        LmIterate(cameras, body_markers, obs, lm, options.max_iterations);
        LmFinish(lm);
      }
      if (!lm.finished) {
        paused.push_back(lm);
        continue;
      }
      consider(lm, false);
      if (good()) break;
    }
    if (!good()) {
      const std::size_t keep =
          std::min(paused.size(), static_cast<std::size_t>(options.global_search_keep));
      std::stable_sort(paused.begin(), paused.end(), [](const LmOutcome& a, const LmOutcome& b) {
        return a.cost < b.cost;
      });
      for (std::size_t k = 0; k < keep && !good(); ++k) {
        LmIterate(cameras, body_markers, obs, paused[k], options.max_iterations);
        LmFinish(paused[k]);
        consider(paused[k], false);
      }
    }
  }
  *best_linear_out = best_linear;
  return best;
}

// The predicted covariance for the a priori noise, sigma^2 (J^T W J)^-1, and the verdict on
// whether it determines the pose.
void FillPoseCovariance(const std::vector<CameraPose>& cameras,
                        const std::vector<Eigen::Vector3d>& body_markers,
                        const std::vector<PoseObservation>& obs,
                        const DirectPoseOptions& options,
                        DirectPoseResult& out) {
  Matrix6d jtj;
  Vector6d jte;
  Linearise(cameras, body_markers, obs, out.global_from_body, &jtj, &jte);
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(jtj);
  const double min_ev = eig.eigenvalues()(0);
  if (!(min_ev > 1e-14 * eig.eigenvalues()(5))) {
    out.status = DirectPoseStatus::kNotDetermined;
    return;
  }
  const Matrix6d cov = options.image_noise_normalized * options.image_noise_normalized *
                       eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                       eig.eigenvectors().transpose();
  out.covariance = cov;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> rot_eig(cov.topLeftCorner<3, 3>());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> tr_eig(cov.bottomRightCorner<3, 3>());
  out.rotation_std_rad = std::sqrt(std::max(0.0, rot_eig.eigenvalues()(2)));
  out.translation_std_m = std::sqrt(std::max(0.0, tr_eig.eigenvalues()(2)));
  const bool determined = out.rotation_std_rad <= options.max_rotation_std_rad &&
                          out.translation_std_m <= options.max_translation_std_m;
  out.status = determined ? DirectPoseStatus::kOk : DirectPoseStatus::kNotDetermined;
}

}  // namespace

DirectPoseResult SolveDirectPose(const std::vector<CameraPose>& cameras,
                                 const std::vector<Eigen::Vector3d>& body_markers,
                                 const std::vector<PoseObservation>& observations,
                                 const std::optional<geometry::RigidTransform>& warm_start,
                                 const DirectPoseOptions& options) {
  DirectPoseResult out;
  for (const CameraPose& c : cameras) {
    if (!c.M.allFinite() || !c.x_oc.allFinite() || !geometry::IsOrthogonal(c.M, 1e-6)) {
      return out;  // kInvalidInput: a broken calibration must not yield a pose
    }
  }
  for (const Eigen::Vector3d& m : body_markers) {
    if (!m.allFinite()) return out;
  }
  std::vector<PoseObservation> obs;
  std::map<int, std::set<int>> cameras_of_marker;
  for (const PoseObservation& o : observations) {
    const bool ok = o.camera >= 0 && o.camera < static_cast<int>(cameras.size()) && o.marker >= 0 &&
                    o.marker < static_cast<int>(body_markers.size()) && o.normalized.allFinite() &&
                    std::isfinite(o.weight) && o.weight > 0.0;
    if (!ok) {
      ++out.n_rejected;
      continue;
    }
    obs.push_back(o);
    cameras_of_marker[o.marker].insert(o.camera);
  }
  for (const auto& [marker, cams] : cameras_of_marker) {
    if (cams.size() >= 2) ++out.n_shared_markers;
  }
  out.n_observations = static_cast<int>(obs.size());
  if (obs.empty()) return out;
  if (out.n_observations < std::max(3, options.min_observations)) {
    out.status = DirectPoseStatus::kTooFewObservations;
    return out;
  }
  if (warm_start && (!warm_start->rotation.allFinite() || !warm_start->translation.allFinite())) {
    out.status = DirectPoseStatus::kInvalidInput;
    return out;
  }
  std::vector<Eigen::Vector3d> observed_markers;
  for (const auto& [marker, cams] : cameras_of_marker)
    observed_markers.push_back(body_markers[marker]);
  out.marker_conditioning = AnalyseMarkers(observed_markers).conditioning;
  if (!(out.marker_conditioning >= options.min_marker_conditioning)) {
    out.status = DirectPoseStatus::kIllConditioned;
    return out;
  }

  const double residual_limit = options.max_residual_factor * options.image_noise_normalized;
  bool best_linear = false;
  const LmOutcome best =
      SearchStarts(cameras, body_markers, obs, warm_start, options, residual_limit, &best_linear);
  if (!best.converged || !std::isfinite(best.cost)) {
    out.status = DirectPoseStatus::kNotConverged;
    return out;
  }
  out.global_from_body = best.pose;
  out.iterations = best.iterations;
  out.linear_start_used = best_linear;
  out.rms_residual_normalized = RmsResidual(best.cost, obs);
  if (out.rms_residual_normalized > residual_limit) {
    out.status = DirectPoseStatus::kResidualTooLarge;
    return out;
  }

  FillPoseCovariance(cameras, body_markers, obs, options, out);
  return out;
}

}  // namespace lvt::photogrammetry
