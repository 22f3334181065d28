#include "calibration/lvt_calibration.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "calibration/resection.h"
#include "geometry/polar_decomposition.h"
#include "geometry/rotation.h"

namespace lvt::calibration {
namespace {

// The nearest proper rotation to a (cross-covariance) matrix, and its conditioning.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& h, double* conditioning) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  const Eigen::Vector3d s = svd.singularValues();
  // Two independent axis pairs determine the rotation: the middle singular value must be
  // non-zero (the smallest may vanish with exactly two pairs).
  if (conditioning) *conditioning = s(0) > 0.0 ? s(1) / s(0) : 0.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// M_Theta^-1 R M_Theta: reflection across the mirror plane at theta, reference mirror frame.
Eigen::Matrix3d MirrorReflection(double gamma_rad, double theta_rad) {
  const Eigen::Matrix3d m = MirrorRotationMatrix(gamma_rad, theta_rad);
  return m.transpose() * ReflectionMatrix() * m;
}

// The shortest arc of the circle holding every angle: 2 pi less the widest gap between
// neighbours. Readings of an absolute encoder (0 .. 2 pi) or in (-pi, pi] that straddle the
// wrap point would otherwise read, as last minus first, as nearly a full turn.
double SpanOnCircle(const std::set<double>& angles) {
  if (angles.size() < 2) return 0.0;
  constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
  std::vector<double> a;
  for (double x : angles) {
    const double r = std::fmod(x, kTwoPi);
    a.push_back(r < 0.0 ? r + kTwoPi : r);
  }
  std::sort(a.begin(), a.end());
  double widest_gap = a.front() + kTwoPi - a.back();
  for (size_t i = 1; i < a.size(); ++i) widest_gap = std::max(widest_gap, a[i] - a[i - 1]);
  return kTwoPi - widest_gap;
}

std::vector<bool> ObservedPlacements(const LvtProblem& problem) {
  std::vector<bool> observed(problem.num_placements, false);
  for (const LvtObservation& o : problem.observations) observed[o.placement] = true;
  return observed;
}

struct Group {
  int placement = 0;
  double encoder = 0.0;
  std::vector<int> obs;
  photogrammetry::CameraPose pose;  // virtual camera in the placement's structure frame
  bool resected = false;
};

}  // namespace

const char* ToString(LvtVerdict verdict) {
  switch (verdict) {
    case LvtVerdict::kGood:
      return "good";
    case LvtVerdict::kMarginal:
      return "marginal";
    case LvtVerdict::kRejected:
      return "rejected";
  }
  return "?";
}

const char* UnitParameterName(int index) {
  static const char* kNames[kUnitParameterCount] = {"M_cm.wx",
                                                    "M_cm.wy",
                                                    "M_cm.wz",
                                                    "x_cm.x",
                                                    "x_cm.y",
                                                    "x_cm.z",
                                                    "M_om.wx",
                                                    "M_om.wy",
                                                    "M_om.wz",
                                                    "x_om.x",
                                                    "x_om.y",
                                                    "x_om.z",
                                                    "gamma",
                                                    "encoder_harmonic_cos",
                                                    "encoder_harmonic_sin"};
  return index >= 0 && index < kUnitParameterCount ? kNames[index] : "?";
}

Eigen::Vector3d StructurePointAtTableAngle(const Eigen::Vector3d& marker, double table_angle_rad) {
  return geometry::RotationY(table_angle_rad) * marker;
}

Eigen::Vector3d StructurePointAtTableAngle(const Eigen::Vector3d& marker,
                                           double table_angle_rad,
                                           const TableAxis& axis) {
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(table_angle_rad, axis.direction.normalized()).toRotationMatrix();
  return axis.point_m + r * (marker - axis.point_m);
}

std::string ValidateLvtProblem(const LvtProblem& problem) {
  if (problem.units.empty()) return "no units";
  if (problem.structure_markers.size() < 3) return "the structure needs at least 3 markers";
  if (problem.num_placements < 1) return "no structure placements";
  if (problem.reference_placement < 0 || problem.reference_placement >= problem.num_placements) {
    return "reference placement out of range";
  }
  if (!geometry::IsRotation(problem.global_from_reference_structure.rotation, 1e-6)) {
    return "the reference placement's rotation is not a proper rotation";
  }
  for (const auto& m : problem.structure_markers) {
    if (!m.allFinite()) return "non-finite structure marker";
  }
  const int num_markers = static_cast<int>(problem.structure_markers.size());
  for (const StructureDistance& d : problem.structure_distances) {
    if (d.marker_a < 0 || d.marker_a >= num_markers || d.marker_b < 0 ||
        d.marker_b >= num_markers || d.marker_a == d.marker_b) {
      return "structure distance: marker index out of range or repeated";
    }
    if (!(d.distance_m > 0.0) || !std::isfinite(d.distance_m)) {
      return "structure distance: must be a positive length";
    }
    if (!(d.std_m >= 0.0) || !std::isfinite(d.std_m)) {
      return "structure distance: its standard deviation must be a finite number >= 0";
    }
  }
  for (const auto& u : problem.units) {
    if (!(u.principal_distance_su > 0.0) || !std::isfinite(u.principal_distance_su)) {
      return "unit " + std::to_string(u.unit_id) + ": principal distance must be positive";
    }
    if (!(u.encoder_sigma_rad >= 0.0) || !std::isfinite(u.encoder_sigma_rad)) {
      return "unit " + std::to_string(u.unit_id) +
             ": encoder reading sigma must be a finite number >= 0";
    }
  }
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const LvtObservation& o = problem.observations[i];
    const std::string where = "observation " + std::to_string(i) + ": ";
    if (o.unit < 0 || o.unit >= static_cast<int>(problem.units.size()))
      return where + "unit index out of range";
    if (o.placement < 0 || o.placement >= problem.num_placements)
      return where + "placement out of range";
    if (o.marker < 0 || o.marker >= static_cast<int>(problem.structure_markers.size())) {
      return where + "marker index out of range";
    }
    if (!std::isfinite(o.table_angle_rad) || !std::isfinite(o.encoder_angle_rad) ||
        !o.normalized.allFinite()) {
      return where + "non-finite value";
    }
  }
  return {};
}

namespace {

using MirrorFramesByPlacement = std::map<int, std::pair<Eigen::Matrix3d, Eigen::Vector3d>>;

// The mirror frame of one unit in each placement's structure frame, (M_om^(p), x_om^(p)),
// and its M_cm, x_cm (into out->units[u]), from resections at several mirror angles. Empty,
// with the problem written to `problems`, when the unit's data cannot give them.
MirrorFramesByPlacement ClosedFormUnit(const LvtProblem& problem,
                                       int u,
                                       const Eigen::Matrix3d& m_nominal,
                                       double g,
                                       double outlier_su,
                                       LvtClosedFormResult* out,
                                       std::ostringstream* problems) {
  std::map<std::pair<int, double>, Group> groups;
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const LvtObservation& o = problem.observations[i];
    if (o.unit != u) continue;
    Group& grp = groups[{o.placement, o.encoder_angle_rad}];
    grp.placement = o.placement;
    grp.encoder = o.encoder_angle_rad;
    grp.obs.push_back(static_cast<int>(i));
  }
  // Step 1: one resection per placement and mirror angle (virtual cameras are improper).
  std::map<int, std::vector<Group*>> by_placement;
  for (auto& [key, grp] : groups) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Vector2d> uv;
    for (int i : grp.obs) {
      const LvtObservation& o = problem.observations[i];
      pts.push_back(
          StructurePointAtTableAngle(problem.structure_markers[o.marker], o.table_angle_rad));
      uv.push_back(o.normalized);
    }
    ResectionOptions ropt;
    ropt.handedness = Handedness::kImproper;
    // The start must not inherit a reflection's pull (3.2): points beyond the bundle's own
    // outlier threshold are left out of it; the bundle then down-weights them by itself.
    const double gate = outlier_su / problem.units[u].principal_distance_su;
    const int min_points = std::max(6, static_cast<int>(pts.size() + 1) / 2);
    const ResectionResult r = ResectLeavingOutOutliers(pts, uv, gate, min_points, ropt).resection;
    if (!r.usable()) continue;
    grp.pose = r.pose;
    grp.resected = true;
    by_placement[grp.placement].push_back(&grp);
  }
  // Step 2: M_s from the rotation axes of all relative matrices (5.26-5.32, 6.2.1).
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  int pairs = 0;
  for (const auto& [p, list] : by_placement) {
    for (size_t a = 0; a < list.size(); ++a) {
      for (size_t b = a + 1; b < list.size(); ++b) {
        const Eigen::Matrix3d m_ab = list[a]->pose.M * list[b]->pose.M.transpose();
        const Eigen::Matrix3d k_ab = m_nominal.transpose() * MirrorReflection(g, list[a]->encoder) *
                                     MirrorReflection(g, list[b]->encoder) * m_nominal;
        const Eigen::AngleAxisd v(m_ab);
        const Eigen::AngleAxisd k(k_ab);
        if (k.angle() < 1e-6) continue;
        // M_s maps the axis of M_AB onto that of M_nom^T M_Theta_AB M_nom; weight by the
        // rotation angle, to which the axis accuracy is proportional.
        h += k.angle() * k.axis() * v.axis().transpose();
        ++pairs;
      }
    }
  }
  if (pairs == 0) {
    *problems << "unit " << problem.units[u].unit_id
              << ": no placement was resected at two or more mirror angles; ";
    return {};
  }
  double conditioning = 0.0;
  const Eigen::Matrix3d m_s = NearestRotation(h, &conditioning);
  out->axis_conditioning[u] = conditioning;
  if (conditioning < 1e-6) {
    *problems << "unit " << problem.units[u].unit_id
              << ": the relative rotation axes are all parallel; ";
    return {};
  }
  out->ms_angle_rad[u] = Eigen::AngleAxisd(m_s).angle();
  const Eigen::Matrix3d m_cm = m_nominal * m_s;
  // Step 3: M_om^(p) = M_Theta^-1 R M_Theta M_cm M (5.39), averaged over mirror angles.
  std::map<int, Eigen::Matrix3d> m_om_local;
  for (const auto& [p, list] : by_placement) {
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (const Group* grp : list) sum += MirrorReflection(g, grp->encoder) * m_cm * grp->pose.M;
    m_om_local[p] = NearestRotation(sum, nullptr);
  }
  // Step 4: x_cm and x_om^(p) from the resected centres, x_oc = x_om - G x_cm (5.22).
  std::vector<int> placements;
  for (const auto& [p, list] : by_placement) placements.push_back(p);
  const int n_unknowns = 3 + 3 * static_cast<int>(placements.size());
  int n_rows = 0;
  for (const auto& [p, list] : by_placement) n_rows += 3 * static_cast<int>(list.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n_rows, n_unknowns);
  Eigen::VectorXd rhs(n_rows);
  int row = 0;
  for (size_t pi = 0; pi < placements.size(); ++pi) {
    const int p = placements[pi];
    for (const Group* grp : by_placement[p]) {
      const Eigen::Matrix3d gm =
          m_om_local[p].transpose() * MirrorReflection(g, grp->encoder) * m_cm;
      a.block<3, 3>(row, 0) = -gm;
      a.block<3, 3>(row, 3 + 3 * static_cast<int>(pi)) = Eigen::Matrix3d::Identity();
      rhs.segment<3>(row) = grp->pose.x_oc;
      row += 3;
    }
  }
  const Eigen::VectorXd sol = a.colPivHouseholderQr().solve(rhs);
  out->units[u].M_cm = m_cm;
  out->units[u].x_cm = sol.head<3>();
  out->units[u].gamma_rad = g;
  MirrorFramesByPlacement local;
  for (size_t pi = 0; pi < placements.size(); ++pi) {
    local[placements[pi]] = {m_om_local[placements[pi]], sol.segment<3>(3 + 3 * pi)};
  }
  return local;
}

// Global assembly: the reference placement fixes the frame; every unit that saw a placement of
// known pose gets M_om, x_om, and then gives the poses of the other placements it saw.
void AssembleGlobal(const LvtProblem& problem,
                    const std::vector<MirrorFramesByPlacement>& local,
                    LvtClosedFormResult* out,
                    std::vector<bool>* placement_known_out,
                    std::vector<bool>* unit_known_out) {
  const int num_units = static_cast<int>(problem.units.size());
  std::vector<bool> placement_known(problem.num_placements, false);
  std::vector<bool> unit_known(num_units, false);
  out->global_from_placement.assign(problem.num_placements, geometry::RigidTransform::Identity());
  out->global_from_placement[problem.reference_placement] = problem.global_from_reference_structure;
  placement_known[problem.reference_placement] = true;
  for (bool progress = true; progress;) {
    progress = false;
    for (int u = 0; u < num_units; ++u) {
      if (unit_known[u]) continue;
      for (const auto& [p, frame] : local[u]) {
        if (!placement_known[p]) continue;
        // x_m = M_om^(p) (x_s - x_om^(p)) and x_s = R_p^T (x_g - t_p).
        const geometry::RigidTransform& gp = out->global_from_placement[p];
        out->units[u].M_om = frame.first * gp.rotation.transpose();
        out->units[u].x_om = gp.Apply(frame.second);
        unit_known[u] = true;
        progress = true;
        break;
      }
      if (!unit_known[u]) continue;
      for (const auto& [p, frame] : local[u]) {
        if (placement_known[p]) continue;
        geometry::RigidTransform gp;
        gp.rotation = out->units[u].M_om.transpose() * frame.first;
        gp.translation = out->units[u].x_om - gp.rotation * frame.second;
        out->global_from_placement[p] = gp;
        placement_known[p] = true;
      }
    }
  }
  *placement_known_out = std::move(placement_known);
  *unit_known_out = std::move(unit_known);
}

}  // namespace

LvtClosedFormResult LvtClosedForm(const LvtProblem& problem, const LvtOptions& options) {
  LvtClosedFormResult out;
  if (const std::string why = ValidateLvtProblem(problem); !why.empty()) {
    out.reason = why;
    return out;
  }
  const int num_units = static_cast<int>(problem.units.size());
  const double g = options.nominal_gamma_rad;
  Eigen::Matrix3d m_nominal = options.nominal_M_cm;
  if (m_nominal.isZero()) {
    m_nominal << -1, 0, 0, 0, std::sin(g), std::cos(g), 0, std::cos(g), -std::sin(g);
  }
  out.units.resize(num_units);
  out.ms_angle_rad.assign(num_units, 0.0);
  out.axis_conditioning.assign(num_units, 0.0);
  // Placements without observations (ids need not be contiguous) are simply not part of the
  // problem; the reference placement must be, as it defines the global frame.
  const std::vector<bool> observed = ObservedPlacements(problem);
  if (!observed[problem.reference_placement]) {
    out.reason = "reference placement " + std::to_string(problem.reference_placement) +
                 " has no observations: it defines the global frame";
    return out;
  }

  std::vector<MirrorFramesByPlacement> local(num_units);
  std::ostringstream problems;
  for (int u = 0; u < num_units; ++u) {
    local[u] = ClosedFormUnit(problem,
                              u,
                              m_nominal,
                              g,
                              options.outlier_scales * options.robust_scale_su,
                              &out,
                              &problems);
  }
  std::vector<bool> placement_known;
  std::vector<bool> unit_known;
  AssembleGlobal(problem, local, &out, &placement_known, &unit_known);
  for (int u = 0; u < num_units; ++u) {
    if (!unit_known[u] && !local[u].empty()) {
      problems << "unit " << problem.units[u].unit_id
               << " is not connected to the reference placement through shared placements; ";
    }
  }
  for (int p = 0; p < problem.num_placements; ++p) {
    if (observed[p] && !placement_known[p]) problems << "placement " << p << " is not determined; ";
  }
  out.reason = problems.str();
  out.ok = out.reason.empty();
  return out;
}

namespace {

// A unit parameter's determination limit (LvtOptions) and the unit it is reported in.
struct DeterminationLimit {
  double limit = 0.0;
  double unit = 1.0;
  const char* unit_name = "";
};
DeterminationLimit LimitOf(int parameter, const LvtOptions& options) {
  if (parameter < 3 || (parameter >= 6 && parameter < 9))
    return {options.max_rotation_sigma_rad, 1e-3, "mrad"};
  if (parameter < 12) return {options.max_position_sigma_m, 1e-3, "mm"};
  if (parameter == 12) return {options.max_gamma_sigma_rad, 1e-3, "mrad"};
  return {options.max_harmonic_sigma_rad, 1.0 / 206264.806, "arcsec"};
}

// Shortest distance between two lines.
double RayDistance(const photogrammetry::Ray& a, const photogrammetry::Ray& b) {
  const Eigen::Vector3d n = a.direction.cross(b.direction);
  const Eigen::Vector3d d = b.origin - a.origin;
  if (n.norm() < 1e-12) return (d - d.dot(a.direction) * a.direction).norm();
  return std::abs(d.dot(n)) / n.norm();
}

// Which optional parameters each unit's data can carry; a unit seen at fewer than two mirror
// angles is a reason to reject (appended to result->reason).
void ChooseUnitParameters(const LvtProblem& problem,
                          const LvtOptions& options,
                          LvtCalibrationResult* result) {
  const int num_units = static_cast<int>(problem.units.size());
  for (int u = 0; u < num_units; ++u) {
    LvtUnitResult& ur = result->units[u];
    ur.unit_id = problem.units[u].unit_id;
    std::set<double> angles;
    for (const auto& o : problem.observations) {
      if (o.unit == u) {
        angles.insert(o.encoder_angle_rad);
        ++ur.num_observations;
      }
    }
    ur.num_mirror_angles = static_cast<int>(angles.size());
    ur.encoder_span_rad = SpanOnCircle(angles);
    ur.gamma_estimated = options.estimate_gamma;
    ur.harmonic_estimated = options.harmonic == HarmonicMode::kOn ||
                            (options.harmonic == HarmonicMode::kAuto &&
                             ur.encoder_span_rad >= options.min_harmonic_span_rad);
    if (options.harmonic == HarmonicMode::kAuto && !ur.harmonic_estimated) {
      std::ostringstream w;
      w << "unit " << ur.unit_id << ": encoder harmonic not estimated (mirror angles span "
        << ur.encoder_span_rad * 180.0 / 3.14159265358979323846 << " deg, less than "
        << options.min_harmonic_span_rad * 180.0 / 3.14159265358979323846 << ")";
      result->warnings.push_back(w.str());
    }
    if (ur.num_mirror_angles < 2) {
      result->reason += "unit " + std::to_string(ur.unit_id) + " was seen at " +
                        std::to_string(ur.num_mirror_angles) +
                        " mirror angle(s): M_cm and M_om cannot be separated (need >= 2, "
                        "better 3 per placement); ";
    }
  }
}

// Admissibility (6.2.2, 6.3): what makes the solution geometrically impossible, or empty.
std::string AdmissibilityProblems(const LvtProblem& problem,
                                  const LvtOptions& options,
                                  const LvtCalibrationResult& result) {
  const int num_units = static_cast<int>(problem.units.size());
  std::ostringstream bad;
  for (int u = 0; u < num_units; ++u) {
    const UnitModel& m = result.units[u].model;
    const photogrammetry::CameraPose real = RealCamera(m);
    // The mirror origin is in front of the real camera (positive range along its axis).
    if (!(m.x_cm.z() > 0.0)) {
      bad << "unit " << result.units[u].unit_id
          << ": mirror is behind the camera (x_cm.z = " << m.x_cm.z() << " m); ";
    }
    // The camera is below its mirror along the (upward, 5.2.3) rotation axis.
    if (!((m.x_om - real.x_oc).dot(MirrorAxisInGlobal(m)) > 0.0)) {
      bad << "unit " << result.units[u].unit_id << ": camera is not below its mirror; ";
    }
    if (std::abs(m.gamma_rad - options.nominal_gamma_rad) > options.gamma_tolerance_rad) {
      bad << "unit " << result.units[u].unit_id << ": mirror tilt " << m.gamma_rad
          << " rad is implausible; ";
    }
  }
  int behind = 0;
  int wrong_side = 0;
  for (const auto& o : problem.observations) {
    const UnitModel& m = result.units[o.unit].model;
    const double theta = MirrorAngleFromEncoder(m, o.encoder_angle_rad);
    const Eigen::Vector3d x =
        result.global_from_placement[o.placement].Apply(StructurePointAtTableAngle(
            result.structure.markers_m[o.marker], o.table_angle_rad, result.structure.table_axis));
    const photogrammetry::CameraPose virt = VirtualCameraAtAngle(m, theta);
    if (!((virt.M * (x - virt.x_oc)).z() > 0.0)) ++behind;
    const Eigen::Vector3d n = MirrorNormalInGlobal(m, theta);
    if (!((x - m.x_om).dot(n) > 0.0) || !((RealCamera(m).x_oc - m.x_om).dot(n) > 0.0)) ++wrong_side;
  }
  if (behind > 0) bad << behind << " observed markers are behind their virtual camera; ";
  if (wrong_side > 0) {
    bad << wrong_side << " observations put the marker or the camera behind the mirror; ";
  }

  return bad.str();
}

// Skew between rays of the same marker instant from different units (2.2.2).
void MeasureSkew(const LvtProblem& problem, LvtCalibrationResult* result) {
  std::map<std::tuple<int, double, int>, std::vector<std::pair<int, photogrammetry::Ray>>> rays;
  for (const auto& o : problem.observations) {
    const UnitModel& m = result->units[o.unit].model;
    const photogrammetry::CameraPose virt = VirtualCamera(m, o.encoder_angle_rad);
    rays[{o.placement, o.table_angle_rad, o.marker}].push_back(
        {o.unit, photogrammetry::RayThroughNormalized(virt, o.normalized)});
  }
  double sum = 0.0;
  double sum_sq = 0.0;
  for (const auto& [key, list] : rays) {
    for (size_t a = 0; a < list.size(); ++a) {
      for (size_t b = a + 1; b < list.size(); ++b) {
        if (list[a].first == list[b].first) continue;
        const double d = RayDistance(list[a].second, list[b].second);
        ++result->skew.pairs;
        sum += d;
        sum_sq += d * d;
        result->skew.max_m = std::max(result->skew.max_m, d);
      }
    }
  }
  if (result->skew.pairs > 0) {
    result->skew.mean_m = sum / result->skew.pairs;
    result->skew.rms_m = std::sqrt(sum_sq / result->skew.pairs);
  }
}

// The verdict of an admissible solution: rejected when its residuals are too large, marginal
// with every reason (residuals against the stated noise, outliers, parameters whose sigma is
// above its limit), else good.
void Judge(const LvtOptions& options, LvtCalibrationResult* result) {
  if (result->rms_su > options.max_rms_su) {
    std::ostringstream w;
    w << "RMS image residual " << result->rms_su << " SU exceeds " << options.max_rms_su << " SU";
    result->verdict = LvtVerdict::kRejected;
    result->reason = w.str();
    return;
  }
  const double outlier_fraction =
      result->num_observations > 0
          ? static_cast<double>(result->num_outliers) / result->num_observations
          : 0.0;
  std::ostringstream marginal;
  marginal << std::setprecision(3);
  if (result->rms_su > options.marginal_rms_su) {
    marginal << "RMS image residual " << result->rms_su << " SU above " << options.marginal_rms_su
             << " SU; ";
  }
  if (outlier_fraction > options.max_outlier_fraction) {
    marginal << result->num_outliers << " of " << result->num_observations
             << " observations down-weighted as outliers (reflections?); ";
  }
  if (options.image_sigma_su > 0.0 &&
      result->rms_su > options.max_rms_over_image_sigma * options.image_sigma_su) {
    marginal << "RMS image residual " << result->rms_su << " SU is "
             << result->rms_su / options.image_sigma_su << " times the stated image noise "
             << options.image_sigma_su
             << " SU: the images carry an error the model does not (centroid bias, distortion, "
                "structure), so parameters can be off by more than their sigmas; ";
  }
  // Determination: each estimated unit parameter's sigma against its limit.
  for (const LvtUnitResult& ur : result->units) {
    for (int i = 0; i < kUnitParameterCount; ++i) {
      if ((i == 12 && !ur.gamma_estimated) || (i >= 13 && !ur.harmonic_estimated)) continue;
      const DeterminationLimit limit = LimitOf(i, options);
      const double sigma = std::sqrt(std::max(0.0, ur.covariance(i, i)));
      if (!(sigma > limit.limit)) continue;
      marginal << "unit " << ur.unit_id << " " << UnitParameterName(i) << ": sigma "
               << sigma / limit.unit << " " << limit.unit_name << " above "
               << limit.limit / limit.unit << " " << limit.unit_name << ", poorly determined"
               << (i >= 13 ? " (hold the harmonic at zero, or span more mirror angles)" : "")
               << "; ";
    }
  }
  result->reason = marginal.str();
  result->verdict = result->reason.empty() ? LvtVerdict::kGood : LvtVerdict::kMarginal;
}

}  // namespace

LvtCalibrationResult CalibrateLvt(const LvtProblem& problem, const LvtOptions& options) {
  LvtCalibrationResult result;
  if (const std::string why = ValidateLvtProblem(problem); !why.empty()) {
    result.reason = "invalid problem: " + why;
    return result;
  }
  const int num_units = static_cast<int>(problem.units.size());
  result.num_observations = static_cast<int>(problem.observations.size());
  result.units.resize(num_units);
  result.placement_observed = ObservedPlacements(problem);
  for (int p = 0; p < problem.num_placements; ++p) {
    if (!result.placement_observed[p]) {
      result.warnings.push_back("placement " + std::to_string(p) +
                                " has no observations: left out, its pose is not determined");
    }
  }

  ChooseUnitParameters(problem, options, &result);
  if (!result.reason.empty()) {
    result.verdict = LvtVerdict::kRejected;
    return result;
  }

  const LvtClosedFormResult start = LvtClosedForm(problem, options);
  result.closed_form_ok = start.ok;
  result.closed_form_reason = start.reason;
  if (!start.ok) {
    result.verdict = LvtVerdict::kRejected;
    result.reason = "closed-form start failed: " + start.reason;
    return result;
  }
  for (int u = 0; u < num_units; ++u) {
    result.units[u].closed_form_ms_angle_rad = start.ms_angle_rad[u];
    result.units[u].closed_form_axis_conditioning = start.axis_conditioning[u];
  }

  const internal::BundleOutcome bundle = internal::RunLvtBundle(problem, options, start, &result);
  result.iterations = bundle.iterations;
  if (!bundle.solved) {
    result.verdict = LvtVerdict::kRejected;
    result.reason = "bundle adjustment did not converge (" + bundle.solver_report + ")";
    return result;
  }
  if (!bundle.full_rank) {
    result.verdict = LvtVerdict::kRejected;
    result.reason = "the data do not determine the calibration: " + bundle.rank_report;
    return result;
  }

  MeasureSkew(problem, &result);

  const std::string inadmissible = AdmissibilityProblems(problem, options, result);
  if (!inadmissible.empty()) {
    result.verdict = LvtVerdict::kRejected;
    result.reason = "inadmissible solution: " + inadmissible;
    return result;
  }
  Judge(options, &result);
  return result;
}

}  // namespace lvt::calibration
