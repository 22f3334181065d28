#include "demo/static_map.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <optional>
#include <set>

#include "demo/run_config.h"
#include "evaluation/truth_fit.h"
#include "photogrammetry/camera_model.h"
#include "photogrammetry/lut_correction.h"
#include "photogrammetry/reflections.h"
#include "photogrammetry/robust_rigid_body.h"
#include "photogrammetry/triangulation.h"
#include "tracker_options.h"

namespace lvt::demo {
namespace {

using evaluation::AngleDeg;
using evaluation::DistanceMm;
constexpr double kPi = std::numbers::pi;

struct Averaged {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double intensity_sum = 0.0;
  int n = 0;
  Eigen::Vector2d mean() const { return sum / static_cast<double>(n); }
};

// What the lab recorded at one position: per unit the images averaged per marker and the
// encoder counts summed over the frames; truth side: the true mirror angles, the markers an
// extra light path reached, and the true marker positions at mid-capture.
struct PositionCapture {
  std::map<int, std::map<int, Averaged>> images;  // unit -> marker -> average
  std::map<int, double> encoder_sum, true_angle_sum;
  std::set<int> reflected;
  std::map<int, Eigen::Vector3d> truth_sim;
};

// Set-up as 6.2.2: square to the floor coordinates, facing the units' side (-y), as the lab's
// own static-structure scenario places it, at table step 0. The mirrors are set at rest
// pointing at the structure by the rig (sim::AimAngle, a set-up shortcut: the live scenarios
// point them with the mirror controllers).
PositionCapture CapturePosition(sim::Lab& lab, const Eigen::Vector2d& position, int frames) {
  lab.PlaceStructure(position, -0.5 * kPi);
  lab.SetTableStep(0);
  const Eigen::Vector3d aim(position.x(), position.y(), lab.structure().Origin().z());
  for (int id : lab.unit_ids()) lab.SetMirrorAngle(id, sim::AimAngle(lab.unit(id), aim));
  lab.Step(lab.now_ns() + 50'000'000);

  PositionCapture c;
  const std::int64_t period = lab.frame_period_ns(lab.unit_ids().front());
  const std::int64_t start = lab.now_ns();
  for (int f = 0; f < frames; ++f) {
    const std::int64_t t = start + f * period;
    lab.Step(t + period);
    for (int id : lab.unit_ids()) {
      c.encoder_sum[id] += static_cast<double>(lab.ReadEncoder(id, t).count);
      c.true_angle_sum[id] += lab.TrueMirrorAngle(id, t);
      std::vector<sim::SampleTruth> samples;
      for (const sim::RawPoint& point : lab.CaptureFrame(id, t, &samples).points) {
        Averaged& a = c.images[id][point.marker_id];
        a.sum += Eigen::Vector2d(point.u_su, point.v_su);
        a.intensity_sum += point.intensity;
        ++a.n;
      }
      for (const sim::SampleTruth& sample : samples) {
        if (sample.detected && sample.reflections > 0) c.reflected.insert(sample.marker_id);
      }
    }
  }
  for (const auto& mt : lab.Truth(start + (frames / 2) * period).markers)
    c.truth_sim[mt.marker_id] = mt.position_m;
  return c;
}

// The markers of one position triangulated both ways, with the points each pose solve needs.
struct Triangulated {
  std::vector<Eigen::Vector3d> body_points, estimated_points;
  std::vector<Eigen::Vector3d> body_points_true, true_points;
  // Per point: the triangulation's covariance per unit image variance (normalised units).
  std::vector<Eigen::Matrix3d> estimated_covariance, true_covariance;
  std::vector<int> marker_ids, marker_ids_true;
};

// The image error the map's points carry, per axis in normalised units for a ray of weight 1:
// what the LVT calibration left in its own images (its rms residual: everything its model does
// not carry, systematic, so averaging does not remove it) and the detector noise of a
// full-intensity image averaged over the frames (photogrammetry::IntensityNoiseModel). Part of
// the calibration's error moves every marker of a pose alike, which a rigid fit's residuals
// cannot see: at far positions, where the structure spans little of the field, the fit's
// chi-square is then a fraction of its degrees of freedom (docs/tracker.md, "Robust rigid
// bodies"). The internal table's residual alone (0.75 SU) refused good poses near the units.
double MapImageSigma(const StaticCalibration& calibration, int frames) {
  double d = 0.0;
  for (const auto& [id, unit] : calibration.units) d += unit.internal.principal_distance_su;
  d /= static_cast<double>(std::max<std::size_t>(1, calibration.units.size()));
  const double noise_su = photogrammetry::IntensityNoiseModel{}.sigma_full_su;
  const double su = std::sqrt(calibration.lvt.rms_su * calibration.lvt.rms_su +
                              noise_su * noise_su / static_cast<double>(frames));
  return su / d;
}

// What the map knows of the room's reflections (docs/tracker.md, "Reflections"): the lab's
// [[surface]] survey in the estimated global frame ([lab.floor_frame]) and in the virtual
// lab's frame, which is the survey's floor frame, for the true-calibration rays; without the
// floor when a mat covers it. The structure's LED axes come from its [[body]] model.
struct MapReflections {
  photogrammetry::ReflectionModel estimated, sim_frame;
  std::map<int, Eigen::Vector3d> led_axis_in_body;  // marker id -> axis, structure frame
  photogrammetry::ReflectionCorrectionOptions correction;
};

MapReflections ReflectionsOf(const StaticLab& static_lab, bool floor_mat, double image_sigma) {
  MapReflections out;
  config::LabConfig lab = static_lab.config;
  // The survey describes the room: a floor under a mat, or a reflector an experiment switched
  // off (--without floor-reflections, walls, panel), is not in it. Surfaces are matched to
  // the virtual lab's by name, as the deploy labs name them; baffles stay (they hide light).
  const sim::LabSpec& room = static_lab.spec;
  const bool floor_reflects = !floor_mat && room.floor.gloss > 0.0;
  std::erase_if(lab.surfaces, [&](const config::SurfaceConfig& s) {
    if (s.baffle) return false;
    if (s.name == "floor") return !floor_reflects;
    return std::none_of(room.reflectors.begin(),
                        room.reflectors.end(),
                        [&](const sim::ReflectorSpec& r) { return r.name == s.name; });
  });
  out.estimated = tracker::ReflectionModelOf(lab);
  lab.floor_frame.reset();
  out.sim_frame = tracker::ReflectionModelOf(lab);
  for (const config::BodyConfig& body : static_lab.config.bodies) {
    if (body.name != "structure" || body.led_axes.size() != body.marker_ids.size()) continue;
    for (std::size_t i = 0; i < body.marker_ids.size(); ++i)
      out.led_axis_in_body[body.marker_ids[i]] = body.led_axes[i];
  }
  out.correction.image_sigma_normalized = image_sigma;
  return out;
}

// The structure's pose from a first pass, which turns its LEDs' axes into the global frame.
struct StructurePoses {
  std::optional<geometry::RigidTransform> estimated, true_calibration;
};

std::optional<Eigen::Vector3d> LedAxis(const MapReflections& reflections,
                                       const std::optional<geometry::RigidTransform>& pose,
                                       int marker_id) {
  const auto axis = reflections.led_axis_in_body.find(marker_id);
  if (!pose || axis == reflections.led_axis_in_body.end()) return std::nullopt;
  return pose->rotation * axis->second;
}

// Every marker of the structure triangulated both ways, the centroid bias the reflector
// survey predicts removed from each ray (photogrammetry/reflections.h). `map` null: a first
// pass, not counted.
Triangulated TriangulateMarkers(const sim::Lab& lab,
                                const StaticLab& static_lab,
                                const StaticCalibration& calibration,
                                const geometry::RigidTransform& estimated_from_sim,
                                const PositionCapture& c,
                                int frames,
                                const MapReflections& reflections,
                                const StructurePoses& poses,
                                StaticMapResult* map_or_null) {
  StaticMapResult unused;
  StaticMapResult& map = map_or_null ? *map_or_null : unused;
  std::map<int, photogrammetry::CameraPose> estimated_pose, true_pose;
  for (int id : lab.unit_ids()) {
    const MeasuredUnit& m = calibration.units.at(id);
    const double encoder_rad = 2.0 * kPi * (c.encoder_sum.at(id) / frames) / m.counts_per_rev;
    estimated_pose[id] = calibration::VirtualCamera(m.model, encoder_rad);
    const sim::VirtualCameraTruth v = lab.TrueVirtualCamera(id, c.true_angle_sum.at(id) / frames);
    true_pose[id] = {v.M, v.x_oc};
  }
  Triangulated out;
  for (const auto& [marker_id, nominal] : static_lab.structure_nominal) {
    ++map.markers_expected;
    std::vector<photogrammetry::RayObservation> rays, rays_true;
    for (int id : lab.unit_ids()) {
      const auto unit_images = c.images.find(id);
      if (unit_images == c.images.end()) continue;
      const auto it = unit_images->second.find(marker_id);
      // As the calibration run: a marker seen in under half the frames is flickering.
      if (it == unit_images->second.end() || 2 * it->second.n < frames) continue;
      const Averaged& a = it->second;
      const double weight =
          photogrammetry::WeightFromIntensity(static_cast<int>(std::lround(a.intensity_sum / a.n)));
      const MeasuredUnit& m = calibration.units.at(id);
      const photogrammetry::IntensityCorrectionTable* intensity = m.IntensityTable();
      const Eigen::Vector2d raw =
          intensity ? Eigen::Vector2d(a.mean() - intensity->Shift(a.mean(), a.intensity_sum / a.n))
                    : a.mean();
      const photogrammetry::NormalizedResult n = photogrammetry::NormalizedFromRaw(
          {m.internal.principal_distance_su, m.internal.principal_point_su}, m.internal.table, raw);
      if (n.usable()) {
        rays.push_back({estimated_pose[id], n.normalized, weight, id});
      } else {
        ++map.ray_failures;
      }
      rays_true.push_back(
          {true_pose[id], lab.unit(id).sensor().TrueNormalized(a.mean()), weight, id});
    }
    const auto truth = c.truth_sim.find(marker_id);
    if (truth == c.truth_sim.end()) continue;
    const bool clean = !c.reflected.contains(marker_id);
    // As the tracker: leave-one-out may end on two rays (tracker_solve.cpp).
    photogrammetry::TriangulationOptions triangulation;
    triangulation.min_rays_after_rejection = 2;
    const auto correct = [&](const std::vector<photogrammetry::RayObservation>& r,
                             const photogrammetry::ReflectionModel& model,
                             const std::optional<geometry::RigidTransform>& pose) {
      return photogrammetry::TriangulateCorrectingReflections(
          r, model, triangulation, reflections.correction, LedAxis(reflections, pose, marker_id));
    };
    const photogrammetry::ReflectionCorrectedPoint est_corrected =
        correct(rays, reflections.estimated, poses.estimated);
    const photogrammetry::ReflectionCorrectedPoint true_corrected =
        correct(rays_true, reflections.sim_frame, poses.true_calibration);
    if (est_corrected.corrected) ++map.markers_reflection_corrected;
    const photogrammetry::TriangulatedPoint& est = est_corrected.point;
    const photogrammetry::TriangulatedPoint& tru = true_corrected.point;
    if (est.usable()) {
      ++map.markers_triangulated;
      map.error_mm.push_back(DistanceMm(est.x_o, estimated_from_sim.Apply(truth->second)));
      if (clean) map.error_clean_mm.push_back(map.error_mm.back());
      out.body_points.push_back(nominal);
      out.estimated_points.push_back(est.x_o);
      out.estimated_covariance.push_back(est.covariance_per_image_variance);
      out.marker_ids.push_back(marker_id);
    }
    if (tru.usable()) {
      ++map.markers_triangulated_true;
      map.error_true_mm.push_back(DistanceMm(tru.x_o, truth->second));
      if (clean) map.error_true_clean_mm.push_back(map.error_true_mm.back());
      out.body_points_true.push_back(nominal);
      out.true_points.push_back(tru.x_o);
      out.true_covariance.push_back(tru.covariance_per_image_variance);
      out.marker_ids_true.push_back(marker_id);
    }
  }
  return out;
}

// The structure poses both ways with the placement's floor pose, for the thesis' scoring.
struct FloorPoses {
  std::vector<evaluation::FloorPlacement> estimated, true_calibration, clean;
  std::vector<Eigen::Vector2d> position_estimated, position_true, position_clean;
};

// A robust fit (photogrammetry/robust_rigid_body.h) of the structure to its triangulated
// markers, their covariances scaled by the image variance.
photogrammetry::RobustRigidBodyResult FitStructure(const std::vector<Eigen::Vector3d>& body,
                                                   const std::vector<Eigen::Vector3d>& points,
                                                   const std::vector<Eigen::Matrix3d>& per_variance,
                                                   double image_sigma) {
  std::vector<Eigen::Matrix3d> covariance;
  for (const Eigen::Matrix3d& c : per_variance) covariance.push_back(image_sigma * image_sigma * c);
  return photogrammetry::SolveRigidBodyRobust(body, points, covariance);
}

// A structure pose is valid when its fit is consistent with the noise and it is determined:
// its stated standard deviations (the fit's covariance, worst direction) within the map's
// limits (StaticMapOptions: a pose known to worse than 1 cm or 1 degree at one sigma is not a
// measurement of the structure; corrected reflections and two-ray points at 8 m give such
// poses). A valid pose's error
// against the truth, in its own stated sigmas (Mahalanobis length of the position error and of
// the rotation error vector), says whether the uncertainty the map reports is honest.
bool JudgePose(const photogrammetry::RobustRigidBodyResult& fit,
               const geometry::RigidTransform& truth,
               const StaticMapOptions& options,
               PoseCounts& counts) {
  if (!fit.fit.usable()) {
    ++counts.no_pose;
    return false;
  }
  if (!fit.consistent) {
    ++counts.inconsistent;
    return false;
  }
  if (!(fit.position_std_m() <= options.max_pose_position_std_m) ||
      !(fit.rotation_std_rad() <= options.max_pose_rotation_std_rad)) {
    ++counts.not_determined;
    return false;
  }
  ++counts.valid;
  const Eigen::Vector3d position_error = fit.fit.global_from_body.translation - truth.translation;
  const Eigen::AngleAxisd rotation_error(fit.fit.global_from_body.rotation *
                                         truth.rotation.transpose());
  const Eigen::Vector3d rotation_vector = rotation_error.angle() * rotation_error.axis();
  const Eigen::Matrix3d c_r = fit.covariance.topLeftCorner<3, 3>();
  const Eigen::Matrix3d c_t = fit.covariance.bottomRightCorner<3, 3>();
  const double position_sigmas = std::sqrt(position_error.dot(c_t.ldlt().solve(position_error)));
  const double rotation_sigmas = std::sqrt(rotation_vector.dot(c_r.ldlt().solve(rotation_vector)));
  counts.position_sigmas.push_back(position_sigmas);
  if (position_sigmas > 3.0 || rotation_sigmas > 3.0) ++counts.beyond_3_sigma;
  return true;
}

// The structure's pose (2.3) both ways, markers its own geometry contradicts left out and a
// pose whose residuals do not fit the noise marked invalid, against the true pose of the body
// as its nominal marker model defines it (evaluation/truth_fit.h), and kept with the floor
// placement for the thesis' scoring.
void ScoreStructurePose(const StaticLab& static_lab,
                        const geometry::RigidTransform& estimated_from_sim,
                        const PositionCapture& c,
                        const Triangulated& t,
                        double image_sigma,
                        const geometry::RigidTransform& floor_nominal,
                        const Eigen::Vector2d& position,
                        const StaticMapOptions& options,
                        StaticMapResult& map,
                        FloorPoses& floor) {
  const auto sim_from_body = evaluation::FitModelToTruth(static_lab.structure_nominal, c.truth_sim);
  if (!sim_from_body) return;
  const geometry::RigidTransform estimated_from_body = estimated_from_sim * *sim_from_body;
  const photogrammetry::RobustRigidBodyResult est =
      FitStructure(t.body_points, t.estimated_points, t.estimated_covariance, image_sigma);
  for (std::size_t i = 0; i < est.kept.size(); ++i) {
    if (est.kept[i]) continue;
    ++map.markers_left_out_by_body;
    if (c.reflected.contains(t.marker_ids[i])) ++map.markers_left_out_reflected;
  }
  if (JudgePose(est, estimated_from_body, options, map.estimated_poses)) {
    floor.estimated.push_back({floor_nominal, est.fit.global_from_body});
    floor.position_estimated.push_back(position);
    if (c.reflected.empty()) {
      floor.clean.push_back(floor.estimated.back());
      floor.position_clean.push_back(position);
    }
    map.body_position_mm.push_back(
        DistanceMm(est.fit.global_from_body.translation, estimated_from_body.translation));
    map.body_orientation_deg.push_back(
        AngleDeg(est.fit.global_from_body.rotation, estimated_from_body.rotation));
    if (c.reflected.empty()) {
      map.body_position_clean_mm.push_back(map.body_position_mm.back());
      map.body_orientation_clean_deg.push_back(map.body_orientation_deg.back());
    }
  }
  const photogrammetry::RobustRigidBodyResult tru =
      FitStructure(t.body_points_true, t.true_points, t.true_covariance, image_sigma);
  if (JudgePose(tru, *sim_from_body, options, map.true_poses)) {
    floor.true_calibration.push_back({floor_nominal, tru.fit.global_from_body});
    floor.position_true.push_back(position);
    map.body_position_true_mm.push_back(
        DistanceMm(tru.fit.global_from_body.translation, sim_from_body->translation));
    map.body_orientation_true_deg.push_back(
        AngleDeg(tru.fit.global_from_body.rotation, sim_from_body->rotation));
  }
}

// The thesis referenced every placement to the structure at location 11 (figure 6.4; the
// 11th of the lab's 42 positions); with a subset of positions, the one nearest to it.
int NearestTo(const std::vector<Eigen::Vector2d>& positions, const Eigen::Vector2d& target) {
  int best = -1;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (best < 0 || (positions[i] - target).norm() <
                        (positions[static_cast<std::size_t>(best)] - target).norm()) {
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace

std::vector<Eigen::Vector2d> ChoosePositions(const std::vector<Eigen::Vector2d>& all, int count) {
  if (count <= 0 || static_cast<std::size_t>(count) >= all.size()) return all;
  std::vector<Eigen::Vector2d> subset;
  const double stride = static_cast<double>(all.size()) / static_cast<double>(count);
  for (int i = 0; i < count; ++i)
    subset.push_back(all[static_cast<std::size_t>(std::floor(i * stride))]);
  return subset;
}

StaticMapResult MapStaticPositions(sim::Lab& lab,
                                   const StaticLab& static_lab,
                                   const StaticCalibration& calibration,
                                   const geometry::RigidTransform& sim_from_estimated,
                                   const std::vector<Eigen::Vector2d>& positions,
                                   const StaticMapOptions& options,
                                   const Stopwatch& clock) {
  const geometry::RigidTransform estimated_from_sim = sim_from_estimated.Inverse();
  const int frames = options.frames_per_position;
  const double image_sigma = MapImageSigma(calibration, frames);
  const MapReflections reflections = ReflectionsOf(static_lab, options.floor_mat, image_sigma);
  StaticMapResult map;
  map.positions = static_cast<int>(positions.size());
  lab.EnableSubject(false);
  // 3.2: an absorbing mat removes floor reflections; without it they bias some centroids.
  lab.CoverFloor(options.floor_mat);
  FloorPoses floor;
  for (std::size_t p = 0; p < positions.size(); ++p) {
    const PositionCapture capture = CapturePosition(lab, positions[p], frames);
    map.frames_per_unit += frames;
    // As placed: square to the floor and at the floor height a laser level gives (6.2.2).
    const geometry::RigidTransform floor_nominal = {lab.structure().SquareRotationAtZero(),
                                                    lab.structure().Origin()};
    // Two passes: the LED axes first from the placement as the lab made it (facing the units,
    // square to the floor: the survey's floor frame is the virtual lab's, and
    // [lab.floor_frame] takes it into the estimated frame), then from the fitted pose. Axes
    // guessed along each line of sight miss a panel beside the structure that its LEDs do
    // light, and the first pose was then 20 cm off at x = 7.3 m.
    StructurePoses placed;
    placed.true_calibration = floor_nominal;
    placed.estimated = tracker::FloorFromGlobal(static_lab.config).Inverse() * floor_nominal;
    const auto triangulate = [&](const StructurePoses& axes_from, StaticMapResult* counted) {
      return TriangulateMarkers(lab,
                                static_lab,
                                calibration,
                                estimated_from_sim,
                                capture,
                                frames,
                                reflections,
                                axes_from,
                                counted);
    };
    const Triangulated first = triangulate(placed, nullptr);
    StructurePoses poses = placed;
    if (const auto est = FitStructure(
            first.body_points, first.estimated_points, first.estimated_covariance, image_sigma);
        est.fit.usable()) {
      poses.estimated = est.fit.global_from_body;
    }
    if (const auto tru = FitStructure(
            first.body_points_true, first.true_points, first.true_covariance, image_sigma);
        tru.fit.usable()) {
      poses.true_calibration = tru.fit.global_from_body;
    }
    const Triangulated points = triangulate(poses, &map);
    ScoreStructurePose(static_lab,
                       estimated_from_sim,
                       capture,
                       points,
                       image_sigma,
                       floor_nominal,
                       positions[p],
                       options,
                       map,
                       floor);
    if ((p + 1) % 6 == 0 || p + 1 == positions.size()) {
      std::cout << "      " << (p + 1) << "/" << positions.size() << " positions, "
                << map.markers_triangulated << " markers triangulated (" << clock.Elapsed() << ")"
                << std::endl;
    }
  }
  lab.RemoveStructure();
  constexpr std::size_t kThesisReference = 10;  // location 11 of figure 6.4
  const std::vector<Eigen::Vector2d>& all = static_lab.spec.static_positions_m;
  if (all.size() > kThesisReference) {
    map.floor_reference_m = all[kThesisReference];
  } else if (!positions.empty()) {
    map.floor_reference_m = positions.front();
  }
  map.floor_score = evaluation::ScoreAgainstFloor(
      floor.estimated, NearestTo(floor.position_estimated, map.floor_reference_m));
  map.floor_score_true = evaluation::ScoreAgainstFloor(
      floor.true_calibration, NearestTo(floor.position_true, map.floor_reference_m));
  map.floor_score_clean = evaluation::ScoreAgainstFloor(
      floor.clean, NearestTo(floor.position_clean, map.floor_reference_m));
  return map;
}

}  // namespace lvt::demo

namespace lvt::demo {

int RunStaticDemo(const DemoOptions& options) {
  const Stopwatch clock;
  std::cout << "[1/4] lab config " << options.lab << std::endl;
  std::string error;
  const std::optional<StaticLab> static_lab = LoadStaticLab(options, error);
  if (!static_lab) {
    std::cerr << "lvt demo: " << error << "\n";
    return 2;
  }
  sim::Lab lab(static_lab->spec);
  std::cout << "      lab '" << static_lab->config.name << "': " << lab.unit_ids().size()
            << " units, seed " << static_lab->spec.seed << ", "
            << static_lab->spec.static_positions_m.size() << " static positions" << std::endl;
  // The map writes nothing but its report: a run folder only when the report goes there.
  const std::filesystem::path report_path =
      options.report.empty() ? MakeRunFolder(options.workdir).report(options.report)
                             : std::filesystem::path(options.report);
  const StaticReportFacts facts = {static_lab->config.name,
                                   static_lab->spec.seed,
                                   options.static_map.frames_per_position,
                                   options.static_map.floor_mat,
                                   options.static_map.thesis_calibration,
                                   options.static_map.without_effects};

  StaticCalibration calibration;
  calibration.intensity_correction = options.static_map.intensity_correction;
  if (!CalibrateInProcess(
          lab, *static_lab, options.static_map.thesis_calibration, clock, calibration, error)) {
    std::cerr << "lvt demo: " << error << "\n";
    return 1;
  }
  if (!calibration.lvt.usable()) {
    std::cerr << "lvt demo: LVT calibration rejected: " << calibration.lvt.reason << "\n";
    if (WriteReport(StaticReport(facts, calibration, {}, nullptr), report_path, error))
      std::cerr << "lvt demo: report -> " << report_path.string() << "\n";
    return 1;
  }
  const sim::PlacementRecord& reference = calibration.run.placements.at(0);
  const std::optional<geometry::RigidTransform> datum = evaluation::ScoringDatum(
      static_lab->structure_nominal,
      lab.structure().emission_centres(),
      sim::Lab::kStructureFirstId,
      {reference.global_from_structure_rotation, reference.global_from_structure_translation_m});
  if (!datum) {
    std::cerr << "lvt demo: scoring datum: the structure's nominal markers do not fit the truth\n";
    return 1;
  }
  const std::vector<UnitParameterErrors> unit_errors = CompareWithTruth(lab, calibration, *datum);

  const std::vector<Eigen::Vector2d> positions =
      ChoosePositions(static_lab->spec.static_positions_m, options.static_map.positions);
  std::cout << "[3/4] static accuracy map: structure at " << positions.size()
            << " floor positions, " << options.static_map.frames_per_position
            << " frames averaged each" << std::endl;
  const StaticMapResult map = MapStaticPositions(
      lab, *static_lab, calibration, *datum, positions, options.static_map, clock);

  std::cout << "[4/4] report (" << clock.Elapsed() << ")\n"
            << "      the map ran in this process, the mirrors set by the rig; the same map "
               "through\n      the live services is `lvt calibrate` then `lvt verify` "
               "(docs/calibrator.md)\n"
            << std::endl;
  if (!WriteReport(StaticReport(facts, calibration, unit_errors, &map), report_path, error)) {
    std::cerr << "lvt demo: " << error << "\n";
    return 1;
  }
  PrintStaticSummary(map, calibration, report_path);
  return 0;
}

}  // namespace lvt::demo
