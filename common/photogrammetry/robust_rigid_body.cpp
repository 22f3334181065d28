#include "photogrammetry/robust_rigid_body.h"

#include <algorithm>
#include <cmath>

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
             const std::vector<Eigen::LLT<Eigen::Matrix3d>>& information,
             double gate) {
  Judged j;
  j.chi2.resize(body.size());
  j.within.assign(body.size(), false);
  for (std::size_t i = 0; i < body.size(); ++i) {
    const Eigen::Vector3d e = global[i] - pose.Apply(body[i]);
    const double m = e.dot(information[i].solve(e));
    j.chi2[i] = m;
    if (m <= gate) {
      j.within[i] = true;
      ++j.count;
      j.sum += m;
    }
  }
  return j;
}

RigidBodyResult FitSubset(const std::vector<Eigen::Vector3d>& body,
                          const std::vector<Eigen::Vector3d>& global,
                          const std::vector<bool>& use,
                          const RigidBodyOptions& options) {
  std::vector<Eigen::Vector3d> a, p;
  for (std::size_t i = 0; i < body.size(); ++i) {
    if (!use[i]) continue;
    a.push_back(body[i]);
    p.push_back(global[i]);
  }
  return SolveKabsch(a, p, options);
}

// Step 2: the kept set of the best minimal-set pose, or empty when no triplet gave a pose.
std::vector<bool> Consensus(const std::vector<Eigen::Vector3d>& body,
                            const std::vector<Eigen::Vector3d>& global,
                            const std::vector<Eigen::LLT<Eigen::Matrix3d>>& information,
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
        const RigidBodyResult fit = SolveKabsch(
            {body[i], body[j], body[k]}, {global[i], global[j], global[k]}, options.rigid);
        if (!fit.usable()) continue;
        const Judged judged = Judge(fit.global_from_body, body, global, information, gate);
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

}  // namespace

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
  std::vector<Eigen::LLT<Eigen::Matrix3d>> information;
  information.reserve(n);
  for (const Eigen::Matrix3d& c : covariances) {
    information.emplace_back(c);
    if (!c.allFinite() || information.back().info() != Eigen::Success) {
      out.fit.status = RigidBodyStatus::kInvalidInput;
      return out;
    }
  }
  std::vector<bool> use(n, true);
  out.fit = FitSubset(body_points, global_points, use, options.rigid);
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
      const RigidBodyResult refit = FitSubset(body_points, global_points, use, options.rigid);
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
  // Report against the final pose, on the set it was fitted to.
  judged = Judge(
      out.fit.global_from_body, body_points, global_points, information, options.marker_gate_chi2);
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
  return out;
}

}  // namespace lvt::photogrammetry
