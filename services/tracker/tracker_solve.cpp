// TrackerCore's solve of one instant (tracker_core.h): rays at each marker's own mirror angle,
// points with the reflection correction and the skew gate, rigid bodies from points or rays.
// The grouping of frames into instants is in tracker_core.cpp.
#include <algorithm>
#include <cmath>
#include <set>

#include "photogrammetry/camera_model.h"
#include "photogrammetry/rigid_body.h"
#include "photogrammetry/robust_rigid_body.h"
#include "tracker_core.h"

namespace lvt::tracker {
namespace {

double DistanceToRay(const photogrammetry::CameraPose& pose,
                     const Eigen::Vector2d& normalized,
                     const Eigen::Vector3d& x_o) {
  const photogrammetry::Ray ray = photogrammetry::RayThroughNormalized(pose, normalized);
  const Eigen::Vector3d d = x_o - ray.origin;
  return (d - d.dot(ray.direction) * ray.direction).norm();
}

}  // namespace

// The LED's axis in the global frame from its body's recent pose, if it has one.
std::optional<Eigen::Vector3d> TrackerCore::LedAxis(int marker_id, std::int64_t t_ns) const {
  if (marker_id < 0 || marker_id > kMaxMarkerId) return std::nullopt;
  const auto [b, k] = body_of_marker_[static_cast<std::size_t>(marker_id)];
  if (b < 0) return std::nullopt;
  const BodyTrack& track = tracks_[static_cast<std::size_t>(b)];
  // Only a valid pose: an inconsistent fit's orientation was tried (its points pulled by the
  // reflections being corrected) and made the walk's worst corrected markers worse.
  if (!track.pose || std::llabs(t_ns - track.pose_t_ns) > options_.led_axis_max_age_ns)
    return std::nullopt;
  return track.pose->rotation *
         bodies_[static_cast<std::size_t>(b)].led_axes[static_cast<std::size_t>(k)];
}

// Rays of every marker of every unit, each at the mirror angle of its own LED pulse (markers
// are pulsed ~100 us apart while the mirror turns; thesis 6.1.2). Fills the units used and
// their mean mid-exposure time.
std::vector<TrackerCore::UnitRay> TrackerCore::CollectRays(const Instant& instant,
                                                           Solution& solution,
                                                           double* t_sum) const {
  std::vector<UnitRay> rays;
  std::size_t markers = 0;
  for (const auto& [id, frame] : instant.frames) markers += frame.markers.size();
  rays.reserve(markers);
  for (const auto& [id, frame] : instant.frames) {
    auto unit_it = units_.find(id);
    if (unit_it == units_.end() || !unit_it->second.model) continue;
    const UnitState& unit = unit_it->second;
    solution.units_used.push_back(id);
    *t_sum += static_cast<double>(MidExposure(frame));
    for (const MarkerObservation& m : frame.markers) {
      const AngleEstimate angle =
          InterpolateAngle(unit.mirror, m.t_sample_ns, options_.max_extrapolation_ns);
      if (!angle.available) {
        ++solution.stats.rays_no_mirror_angle;
        continue;
      }
      UnitRay r;
      r.unit_id = id;
      r.marker_id = m.marker_id;
      r.t_sample_ns = m.t_sample_ns;
      r.extrapolated = angle.extrapolated;
      r.ray.pose = calibration::VirtualCamera(*unit.model, angle.encoder_angle_rad);
      r.ray.normalized = m.normalized;
      // Intensity 0 would give weight 0, which Triangulate refuses; a detection the gateway
      // called usable carries at least the weight of the faintest level.
      r.ray.weight = options_.intensity_weights
                         ? photogrammetry::WeightFromIntensity(std::clamp(m.intensity, 1, 15))
                         : 1.0;
      r.ray.camera_id = id;
      if (r.extrapolated) ++solution.stats.rays_extrapolated;
      rays.push_back(std::move(r));
    }
  }
  return rays;
}

// One marker's point. With a reflector survey, each ray's predicted centroid bias is removed
// (3.2, photogrammetry/reflections.h) and the point's covariance includes what the correction
// leaves; the correction is dropped for the plain point when it finds no fixed point near the
// measurement, or when the rays contradict it (they meet within the skew gate as measured and
// outside it corrected: the reflection it predicts is not in the image). A point whose
// predicted reflection could not be removed is the plain one, with *uncorrected set: its
// error is the reflection's, up to half a metre on the walk, and it must not be published as
// good.
photogrammetry::TriangulatedPoint TrackerCore::TriangulateMarker(
    const std::vector<photogrammetry::RayObservation>& rays,
    int marker_id,
    std::int64_t t_ns,
    const photogrammetry::TriangulationOptions& triangulation,
    SolutionStats& stats,
    bool* uncorrected) const {
  *uncorrected = false;
  if (!options_.reflection_correction || reflections_.empty())
    return photogrammetry::Triangulate(rays, triangulation);
  photogrammetry::ReflectionCorrectionOptions correction;
  correction.image_sigma_normalized = options_.image_noise_normalized;
  const photogrammetry::ReflectionCorrectedPoint c =
      photogrammetry::TriangulateCorrectingReflections(
          rays, reflections_, triangulation, correction, LedAxis(marker_id, t_ns));
  const photogrammetry::TriangulatedPoint& plain = c.plain;
  if (!c.corrected) return plain;
  if (!c.converged || !plain.x_o.allFinite() ||
      (c.point.x_o - plain.x_o).norm() > options_.max_reflection_shift_m) {
    ++stats.markers_reflection_uncorrected;
    *uncorrected = true;
    return plain;
  }
  const double margin =
      options_.reflection_skew_margin_sigmas * options_.image_noise_normalized * std::sqrt(2.0);
  if (plain.usable() && !c.point.usable() &&
      c.point.skew_normalized > plain.skew_normalized + margin) {
    ++stats.markers_reflection_contradicted;
    return plain;
  }
  ++stats.markers_reflection_corrected;
  return c.point;
}

// One point per marker seen by at least min_rays rays (eqs. 2.20-2.27, leave-one-out); the
// rays not to trust (a high-skew marker's, a rejected ray) go to `excluded` for the direct
// pose.
void TrackerCore::TriangulateMarkers(const std::vector<UnitRay>& rays,
                                     const Instant& instant,
                                     std::map<int, std::vector<int>>& excluded,
                                     Solution& solution) {
  // The rays grouped by marker id, ascending, each group in ray order (a stable sort).
  std::vector<std::pair<int, int>>& by_marker = scratch_by_marker_;
  by_marker.clear();
  for (std::size_t i = 0; i < rays.size(); ++i)
    by_marker.emplace_back(rays[i].marker_id, static_cast<int>(i));
  std::stable_sort(by_marker.begin(), by_marker.end(), [](const auto& a, const auto& b) {
    return a.first < b.first;
  });

  photogrammetry::TriangulationOptions tri;
  tri.max_skew_normalized = options_.max_skew_normalized;
  tri.leave_one_out = options_.leave_one_out;
  // Leave-one-out may end on two rays: a two-ray point is then judged by the reflection
  // evidence and flagged (docs/tracker.md), rather than lost to the whole lab.
  tri.min_rays_after_rejection = 2;
  std::vector<int>& indices = scratch_indices_;
  std::vector<photogrammetry::RayObservation>& obs = scratch_obs_;
  for (std::size_t g = 0; g < by_marker.size();) {
    const int marker_id = by_marker[g].first;
    indices.clear();
    for (; g < by_marker.size() && by_marker[g].first == marker_id; ++g)
      indices.push_back(by_marker[g].second);
    if (static_cast<int>(indices.size()) < options_.min_rays) {
      if (indices.size() == 1) ++solution.stats.markers_single_ray;
      continue;
    }
    if (indices.size() >= 3) ++solution.stats.markers_three_rays;
    obs.clear();
    for (int i : indices) obs.push_back(rays[static_cast<std::size_t>(i)].ray);
    bool reflection_uncorrected = false;
    const photogrammetry::TriangulatedPoint p = TriangulateMarker(
        obs, marker_id, instant.t_ref_ns, tri, solution.stats, &reflection_uncorrected);
    const bool high_skew = p.status == photogrammetry::PointStatus::kSkewTooLarge;
    if (!p.usable() && !high_skew) continue;  // degenerate, behind a camera, bad input
    if (!p.x_o.allFinite()) continue;
    MarkerSolution m;
    m.marker_id = marker_id;
    m.position_m = p.x_o;
    m.skew_normalized = p.skew_normalized;
    std::vector<int>& used = scratch_used_;
    used.assign(p.rays_used.begin(), p.rays_used.end());
    if (high_skew && used.empty())
      for (std::size_t k = 0; k < obs.size(); ++k) used.push_back(static_cast<int>(k));
    double sq = 0.0;
    // Mean sample time as an offset from the first ray's: lab-clock ns (~1.8e18) in a double
    // keep only ~256 ns, which would move a marker off its own LED pulse.
    const std::int64_t t_first =
        used.empty()
            ? 0
            : rays[static_cast<std::size_t>(indices[static_cast<std::size_t>(used.front())])]
                  .t_sample_ns;
    double t = 0.0;
    bool extrapolated = false;
    for (int k : used) {
      const UnitRay& r = rays[static_cast<std::size_t>(indices[static_cast<std::size_t>(k)])];
      const double d = DistanceToRay(r.ray.pose, r.ray.normalized, p.x_o);
      sq += d * d;
      t += static_cast<double>(r.t_sample_ns - t_first);
      extrapolated = extrapolated || r.extrapolated;
      m.unit_ids.push_back(r.unit_id);
    }
    m.rms_ray_distance_m = used.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(used.size()));
    if (p.covariance_per_image_variance.allFinite()) {
      m.covariance_m2 = options_.image_noise_normalized * options_.image_noise_normalized *
                        p.covariance_per_image_variance;
    }
    m.t_sample_ns = used.empty() ? instant.t_ref_ns
                                 : t_first + static_cast<std::int64_t>(std::llround(
                                                 t / static_cast<double>(used.size())));
    if (high_skew) {
      m.quality = kPointHighSkew;
      ++solution.stats.markers_high_skew;
      // Which ray is wrong is unknown with two: neither may feed a direct pose.
      excluded[marker_id] = indices;
    } else if (reflection_uncorrected) {
      m.quality = kPointReflectionUncorrected;
      excluded[marker_id] = indices;
    } else {
      m.quality = extrapolated ? kPointExtrapolated : kPointOk;
      // Only rays leave-one-out rejected (section 3.2: a reflection moves the centroid); rays
      // refused as invalid input never reach here.
      m.rays_rejected = static_cast<int>(p.rays_rejected.size());
      solution.stats.rays_rejected += m.rays_rejected;
      for (int k : p.rays_rejected)
        excluded[marker_id].push_back(indices[static_cast<std::size_t>(k)]);
    }
    std::sort(m.unit_ids.begin(), m.unit_ids.end());
    solution.markers.push_back(std::move(m));
  }
}

Solution TrackerCore::Solve(const Instant& instant, bool forced) {
  Solution solution;
  solution.seq = next_seq_++;
  solution.stats.forced = forced;

  double t_sum = 0.0;
  const std::vector<UnitRay> rays = CollectRays(instant, solution, &t_sum);
  solution.stats.rays = static_cast<int>(rays.size());
  solution.t_ns = solution.units_used.empty()
                      ? instant.t_ref_ns
                      : static_cast<std::int64_t>(
                            std::llround(t_sum / static_cast<double>(solution.units_used.size())));

  for (const auto& [id, unit] : units_) {
    const bool used = std::find(solution.units_used.begin(), solution.units_used.end(), id) !=
                      solution.units_used.end();
    if (used) continue;
    if (unit.stale || (unit.seen && !unit.model)) {
      solution.units_stale.push_back(id);
    } else if (UnitLive(id, unit)) {
      solution.units_missing.push_back(id);
    }
  }

  const SolutionStats stats_before_markers = solution.stats;
  std::map<int, std::vector<int>> excluded;  // marker id -> ray indices not to trust
  TriangulateMarkers(rays, instant, excluded, solution);
  SolveBodies(rays, excluded, solution);
  // A reflection's predicted pull depends on where the LED points (the emission lobe, 3.2),
  // which the body's pose gives: the first pass took the axes from each body's previous valid
  // pose (or along the rays); with this instant's valid poses the markers and bodies are
  // solved again. Against the virtual lab the model is exact with the true poses
  // (tracker/reflection_model); with the axes guessed along the rays it is not.
  bool axes_from_this_instant = false;
  if (options_.reflection_correction && !reflections_.empty()) {
    for (std::size_t b = 0; b < bodies_.size(); ++b)  // solution.bodies: in definition order
      axes_from_this_instant |= solution.bodies[b].valid && !bodies_[b].led_axes.empty();
  }
  if (!axes_from_this_instant) return solution;
  solution.markers.clear();
  solution.bodies.clear();
  solution.stats = stats_before_markers;
  excluded.clear();
  TriangulateMarkers(rays, instant, excluded, solution);
  SolveBodies(rays, excluded, solution);
  return solution;
}

// 2.3: absolute orientation from three or more triangulated markers, robustly
// (photogrammetry/robust_rigid_body.h): markers the body's geometry contradicts are left out
// and flagged kPointRejectedByBody, and the pose is valid only when the kept markers' residuals
// fit their noise. False, with the reason in out.reason, if the points give no valid pose.
bool TrackerCore::FitBodyToPoints(std::size_t b,
                                  const std::vector<MarkerSolution*>& points_by_id,
                                  BodySolution& out,
                                  SolutionStats& stats) {
  const BodyDefinition& body = bodies_[b];
  std::vector<Eigen::Vector3d>& body_pts = scratch_body_pts_;
  std::vector<Eigen::Vector3d>& global_pts = scratch_global_pts_;
  std::vector<Eigen::Matrix3d>& covariances = scratch_covariances_;
  std::vector<MarkerSolution*>& markers = scratch_markers_;
  body_pts.clear();
  global_pts.clear();
  covariances.clear();
  markers.clear();
  for (std::size_t k = 0; k < body.marker_ids.size() && k < body.markers_m.size(); ++k) {
    const int id = body.marker_ids[k];
    if (id < 0 || id >= static_cast<int>(points_by_id.size())) continue;
    MarkerSolution* point = points_by_id[static_cast<std::size_t>(id)];
    if (point == nullptr) continue;
    body_pts.push_back(body.markers_m[k]);
    global_pts.push_back(point->position_m);
    covariances.push_back(point->covariance_m2);
    markers.push_back(point);
  }
  if (static_cast<int>(markers.size()) < options_.min_points_for_fit) return false;
  photogrammetry::RobustFitOptions robust;
  robust.marker_gate_chi2 = options_.body_marker_gate_chi2;
  robust.consistency_sigmas = options_.body_consistency_sigmas;
  robust.min_points = options_.min_points_for_fit;
  const photogrammetry::RobustRigidBodyResult fit =
      photogrammetry::SolveRigidBodyRobust(body_pts, global_pts, covariances, robust);
  if (!fit.fit.usable()) {
    out.reason = std::string("point fit: ") + std::string(photogrammetry::ToString(fit.fit.status));
    return false;
  }
  std::vector<int> ids;
  for (std::size_t k = 0; k < markers.size(); ++k) {
    if (fit.kept[k]) {
      ids.push_back(markers[k]->marker_id);
    } else if (fit.consistent) {
      // Only a consistent fit can say which markers are wrong.
      markers[k]->quality = kPointRejectedByBody;
      ++stats.markers_rejected_by_body;
    }
  }
  if (!fit.consistent) {
    out.reason = "point fit: residuals do not fit the image noise (chi-square " +
                 std::to_string(fit.total_chi2) + " for " + std::to_string(fit.dof) +
                 " degrees of freedom)";
    return false;
  }
  if (fit.fit.rms_residual_m > options_.max_point_fit_rms_m) {
    out.reason = "point fit residual above max_point_fit_rms_m";
    return false;
  }
  out.valid = true;
  out.from_rays = false;
  out.global_from_body = fit.fit.global_from_body;
  out.rms_residual_m = fit.fit.rms_residual_m;
  out.marker_ids = ids;
  tracks_[b].pose = fit.fit.global_from_body;
  return true;
}

// Appendix B: the pose directly from the image rays, which also uses markers one unit saw
// (the rays in `excluded` left out). Sets out.valid, or adds its reason to out.reason.
void TrackerCore::FitBodyToRays(std::size_t b,
                                std::int64_t t_ns,
                                const std::vector<UnitRay>& rays,
                                const std::map<int, std::vector<int>>& excluded,
                                BodySolution& out) {
  const BodyDefinition& body = bodies_[b];
  std::vector<photogrammetry::CameraPose> cameras;
  std::vector<photogrammetry::PoseObservation> obs;
  std::vector<const UnitRay*> obs_rays;
  std::set<int> marker_set;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const UnitRay& r = rays[i];
    const auto k = std::find(body.marker_ids.begin(), body.marker_ids.end(), r.marker_id);
    if (k == body.marker_ids.end()) continue;
    const auto idx = static_cast<std::size_t>(k - body.marker_ids.begin());
    if (idx >= body.markers_m.size()) continue;
    auto ex = excluded.find(r.marker_id);
    if (ex != excluded.end() &&
        std::find(ex->second.begin(), ex->second.end(), static_cast<int>(i)) != ex->second.end())
      continue;
    photogrammetry::PoseObservation o;
    o.camera = static_cast<int>(cameras.size());
    o.marker = static_cast<int>(idx);
    o.normalized = r.ray.normalized;
    o.weight = r.ray.weight;
    cameras.push_back(r.ray.pose);
    obs.push_back(o);
    obs_rays.push_back(&r);
    marker_set.insert(r.marker_id);
  }
  if (static_cast<int>(obs.size()) < options_.min_direct_observations) {
    if (out.reason.empty()) out.reason = "too few rays for a direct pose";
    return;
  }
  photogrammetry::DirectPoseOptions dp;
  dp.min_observations = options_.min_direct_observations;
  dp.image_noise_normalized = options_.image_noise_normalized;
  dp.max_rotation_std_rad = options_.max_rotation_std_rad;
  dp.max_translation_std_m = options_.max_translation_std_m;
  BodyTrack& track = tracks_[b];
  const bool tracked = track.pose && t_ns - track.pose_t_ns <= options_.global_search_after_ns;
  const bool retry_due = !track.refused_search_t_ns ||
                         t_ns - *track.refused_search_t_ns >= options_.global_search_retry_ns;
  dp.global_search_fallback = !tracked && retry_due;
  const photogrammetry::DirectPoseResult pose =
      photogrammetry::SolveDirectPose(cameras, body.markers_m, obs, track.pose, dp);
  // A refused point fit keeps its reason beside the direct pose's: "point fit: markers nearly
  // colinear; direct pose: not determined" says what a user can change (markers, cameras).
  auto add_reason = [&out](const std::string& why) {
    out.reason = out.reason.empty() ? why : out.reason + "; " + why;
  };
  if (dp.global_search_fallback && !pose.usable()) track.refused_search_t_ns = t_ns;
  if (!pose.usable()) {
    add_reason(std::string("direct pose: ") + std::string(photogrammetry::ToString(pose.status)));
    return;
  }
  double sq = 0.0;
  for (std::size_t k = 0; k < obs.size(); ++k) {
    const Eigen::Vector3d x =
        pose.global_from_body.Apply(body.markers_m[static_cast<std::size_t>(obs[k].marker)]);
    const double d = DistanceToRay(cameras[k], obs[k].normalized, x);
    sq += d * d;
  }
  const double rms = std::sqrt(sq / static_cast<double>(obs.size()));
  if (rms > options_.max_direct_rms_m) {
    add_reason("direct pose residual above max_direct_rms_m");
    return;
  }
  out.valid = true;
  out.from_rays = true;
  out.reason.clear();
  out.global_from_body = pose.global_from_body;
  out.rms_residual_m = rms;
  out.marker_ids.assign(marker_set.begin(), marker_set.end());
  tracks_[b].pose = pose.global_from_body;
}

void TrackerCore::SolveBodies(const std::vector<UnitRay>& rays,
                              const std::map<int, std::vector<int>>& excluded,
                              Solution& solution) {
  std::vector<MarkerSolution*>& points = scratch_points_by_id_;
  points.assign(kMaxMarkerId + 1, nullptr);
  for (MarkerSolution& m : solution.markers)
    if (m.quality != kPointHighSkew && m.quality != kPointReflectionUncorrected &&
        m.marker_id >= 0 && m.marker_id <= kMaxMarkerId)
      points[static_cast<std::size_t>(m.marker_id)] = &m;

  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    BodySolution out;
    out.name = bodies_[b].name;
    if (!FitBodyToPoints(b, points, out, solution.stats)) {
      if (options_.direct_pose) {
        FitBodyToRays(b, solution.t_ns, rays, excluded, out);
      } else if (out.reason.empty()) {
        out.reason = "too few triangulated markers";
      }
    }
    if (out.valid) tracks_[b].pose_t_ns = solution.t_ns;
    solution.bodies.push_back(std::move(out));
  }
}

}  // namespace lvt::tracker
