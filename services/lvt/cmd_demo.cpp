// `lvt demo` (docs/demo.md). `--scenario static` is the virtual lab's offline pipeline end to
// end, in process and in lockstep sim time: calibration data collection in the virtual lab,
// the internal (4.2.1) and LVT (5.3, 6.2) calibrations, and the static accuracy map of 6.2.2 /
// figure 6.4 (the structure at the 42 floor positions, triangulated with the estimated and
// with the true calibration). The live scenarios (walk, run, sprint, blind-walk) run every
// service over DDS: demo_live.h.
//
// The [sim] truth builds the virtual lab and scores the results; the measuring side sees only
// what a real lab has: raw SELSPOT points, encoder counts, the lab config (runtime) and the
// nominal structure geometry of its [[body]] "structure".
#include <toml++/toml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "calibration/internal_calibration.h"
#include "calibration/lvt_calibration.h"
#include "calibration/lvt_problem_builder.h"
#include "calibration/mirror_model.h"
#include "command_registry.h"
#include "config/lab_config.h"
#include "demo_live.h"
#include "demo_stats.h"
#include "geometry/rigid_transform.h"
#include "geometry/rotation.h"
#include "number_option.h"
#include "photogrammetry/camera_model.h"
#include "photogrammetry/lut_correction.h"
#include "photogrammetry/rigid_body.h"
#include "photogrammetry/triangulation.h"
#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"

namespace {

using lvt::cli::Stats;
using lvt::cli::StatsJson;
using lvt::cli::Summarise;
using nlohmann::json;
constexpr double kPi = std::numbers::pi;
constexpr double kDegPerRad = 180.0 / kPi;

struct DemoOptions {
  std::string lab = "deploy/labs/virtual-lab-2.toml";
  std::string scenario = "walk";
  std::string report;
  std::optional<std::uint64_t> seed;
  std::optional<int> calibration_frames;  // frames averaged per calibration observation
  int static_frames = 10;                 // frames averaged per static-map position
  int positions = 0;                      // 0: all of the lab's static positions
  bool floor_mat = false;
  bool lab_given = false;          // absorbing mat on the floor during the map
  lvt::cli::LiveDemoOptions live;  // the live scenarios' own options
};

std::string Fixed(double x, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << x;
  return out.str();
}

double RotationAngleRad(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return lvt::geometry::VectorFromRotation(a * b.transpose()).norm();
}

// A unit as the measuring side knows it after calibration: internal table and principal
// distance (4.2.1) and the LVT unit model (5.3).
struct MeasuredUnit {
  int unit_id = 0;
  double counts_per_rev = 0.0;  // from the lab config (runtime), not the [sim] truth
  lvt::calibration::InternalCalibrationResult internal;
  lvt::calibration::UnitModel model;
};

lvt::photogrammetry::CameraIntrinsics IntrinsicsOf(
    const lvt::calibration::InternalCalibrationResult& internal) {
  return {internal.principal_distance_su, internal.principal_point_su};
}

struct Averaged {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double intensity_sum = 0.0;
  int n = 0;
  Eigen::Vector2d mean() const { return sum / static_cast<double>(n); }
};

struct StaticMapResult {
  int positions = 0;
  int frames_per_unit = 0;
  int markers_expected = 0;
  int markers_triangulated = 0;
  int markers_triangulated_true = 0;
  int ray_failures = 0;  // observations the internal table refused (border, invalid squares)
  std::vector<double> error_mm, error_true_mm;
  std::vector<double> error_clean_mm, error_true_clean_mm;  // markers no reflection reached
  std::vector<double> body_position_mm, body_orientation_deg;
  std::vector<double> body_position_true_mm, body_orientation_true_deg;
  // Positions where no reflection reached any marker's image (truth-side split).
  std::vector<double> body_position_clean_mm, body_orientation_clean_deg;
};

// The default lab, from the working directory (the repository root, as ./lvt is used) or
// else beside the build tree this binary lives in (build*/bin/lvt -> ../../deploy/labs).
std::string DefaultLabPath(const std::string& relative) {
  if (std::filesystem::exists(relative)) return relative;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return relative;
  const std::filesystem::path beside = exe.parent_path().parent_path().parent_path() / relative;
  return std::filesystem::exists(beside) ? beside.string() : relative;
}

int RunDemo(DemoOptions options) {
  if (!options.lab_given) options.lab = DefaultLabPath(options.lab);
  const auto t_start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return Fixed(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(),
                 1) +
           " s";
  };
  if (options.scenario != "static") {
    options.live.lab = options.lab;
    options.live.scenario = options.scenario;
    options.live.report = options.report;
    options.live.seed = options.seed;
    options.live.calibration_frames = options.calibration_frames;
    return lvt::cli::RunLiveDemo(options.live);
  }

  // 1. The lab: the runtime's view (what every service reads) and the [sim] truth.
  std::cout << "[1/4] lab config " << options.lab << std::endl;
  const lvt::config::ConfigResult config = lvt::config::LoadLabConfig(options.lab);
  if (!config.usable()) {
    std::cerr << "lvt demo: " << config.ErrorText() << "\n";
    return 2;
  }
  const lvt::config::LabConfig& lab_config = *config.config;
  lvt::sim::SpecOverrides overrides;
  if (options.seed) overrides.seed = *options.seed;
  lvt::sim::LabSpecResult spec = lvt::sim::LabSpecFromConfig(lab_config, overrides);
  if (!spec.usable()) {
    std::cerr << spec.ErrorText() << "\nlvt demo: the lab config's [sim] has errors\n";
    return 2;
  }
  if (options.calibration_frames) {
    spec.spec.calibration.frames_per_observation = *options.calibration_frames;
  }
  if (spec.spec.static_positions_m.empty()) {
    std::cerr << "lvt demo: " << options.lab << ": the lab has no static positions\n";
    return 2;
  }
  const lvt::config::BodyConfig* structure_body = nullptr;
  for (const auto& b : lab_config.bodies) {
    if (b.name == "structure") structure_body = &b;
  }
  if (structure_body == nullptr || structure_body->markers_m.size() < 3) {
    std::cerr << "lvt demo: " << options.lab
              << ": body: no [[body]] named \"structure\" with at least 3 markers (the "
                 "calibration structure's nominal geometry)\n";
    return 2;
  }
  std::map<int, Eigen::Vector3d> structure_nominal;  // marker id -> structure frame, m
  for (std::size_t i = 0; i < structure_body->marker_ids.size(); ++i) {
    structure_nominal[structure_body->marker_ids[i]] = structure_body->markers_m[i];
  }
  lvt::sim::Lab lab(spec.spec);
  std::cout << "      lab '" << lab_config.name << "': " << lab.unit_ids().size() << " units, seed "
            << spec.spec.seed << ", " << spec.spec.static_positions_m.size() << " static positions"
            << std::endl;

  // 2. Calibration data, internal calibration, LVT calibration.
  std::cout << "[2/4] calibration run in the virtual lab (plotter 4.2.1, structure 6.2.2, "
            << spec.spec.calibration.frames_per_observation << " frames per observation)"
            << std::endl;
  const lvt::sim::CalibrationRun run = lvt::sim::RunCalibration(lab, {});
  std::cout << "      " << run.plotter.size() << " plotter and " << run.lvt.size()
            << " structure observations (" << elapsed() << ")" << std::endl;

  std::map<int, MeasuredUnit> units;
  for (int id : lab.unit_ids()) {
    const lvt::config::UnitConfig* uc = lab_config.FindUnit(id);
    if (uc == nullptr) {
      std::cerr << "lvt demo: unit " << id << " of [sim] is not a [[unit]] of the lab\n";
      return 2;
    }
    MeasuredUnit& m = units[id];
    m.unit_id = id;
    m.counts_per_rev = static_cast<double>(uc->mirror_drive.encoder_counts_per_rev);
    std::vector<lvt::calibration::PlotterSample> samples;
    for (const lvt::sim::PlotterRecord& r : run.plotter) {
      if (r.unit_id != id) continue;
      samples.push_back({r.distance_index, r.nominal_distance_m, r.target_m, r.image.mean_su});
    }
    m.internal = lvt::calibration::CalibrateInternal(samples);
    if (!m.internal.usable()) {
      std::cerr << "lvt demo: unit " << id << ": internal calibration failed: " << m.internal.reason
                << "\n";
      return 1;
    }
    std::cout << "      unit " << id
              << " internal: d = " << Fixed(m.internal.principal_distance_su, 1) << " SU (true "
              << Fixed(lab.unit(id).sensor().spec().principal_distance_su, 1) << "), residual rms "
              << Fixed(m.internal.residual_rms_su, 2) << " SU, " << m.internal.valid_nodes
              << " valid nodes" << std::endl;
  }

  // Structure records -> LVT problem, through the one mapping lvt calib lvt uses. The global
  // frame is the structure frame of placement 0 at table step 0 (the thesis referenced its
  // location 11 the same way, 6.2.2).
  lvt::calibration::LvtProblemInput input;
  input.structure_m = structure_nominal;
  input.table_steps_per_rev = spec.spec.structure.table_steps_per_rev;
  input.reference_placement = 0;
  for (const auto& [id, m] : units) {
    input.units.push_back({id,
                           static_cast<std::int64_t>(m.counts_per_rev),
                           IntrinsicsOf(m.internal),
                           &m.internal.table});
  }
  for (const lvt::sim::DistanceRecord& d : run.distances) {
    input.measured_distances.push_back({lvt::sim::Lab::kStructureFirstId + d.marker_a - 1,
                                        lvt::sim::Lab::kStructureFirstId + d.marker_b - 1,
                                        d.distance_m,
                                        d.std_m});
  }
  std::vector<lvt::calibration::LvtImageRow> rows;
  for (const lvt::sim::LvtRecord& r : run.lvt) {
    rows.push_back({r.unit_id,
                    r.placement,
                    r.table_step,
                    r.encoder_count,
                    lvt::sim::Lab::kStructureFirstId + r.marker_index - 1,
                    r.image.mean_su});
  }
  const lvt::calibration::LvtProblemBuild build = lvt::calibration::BuildLvtProblem(input, rows);
  if (!build.usable()) {
    std::cerr << "lvt demo: calibration records: " << build.error << "\n";
    return 1;
  }
  const lvt::calibration::LvtProblem& problem = build.problem;
  int refused = 0;
  for (const auto& [unit_id, n] : build.rejected_total) refused += n;
  std::cout << "      LVT calibration on " << problem.observations.size()
            << " internally corrected observations (" << refused
            << " refused by the correction table)" << std::endl;
  const lvt::calibration::LvtCalibrationResult calibration =
      lvt::calibration::CalibrateLvt(problem);
  std::cout << "      verdict " << lvt::calibration::ToString(calibration.verdict) << ", rms "
            << Fixed(calibration.rms_su, 3) << " SU, " << calibration.num_outliers << " outliers"
            << (calibration.reason.empty() ? "" : ": " + calibration.reason) << " (" << elapsed()
            << ")" << std::endl;
  for (const std::string& w : calibration.warnings)
    std::cout << "      warning: " << w << std::endl;

  json report;
  report["lab"] = lab_config.name;
  report["scenario"] = options.scenario;
  report["seed"] = spec.spec.seed;
  report["units"] = static_cast<int>(units.size());
  report["calibration"] = {{"verdict", lvt::calibration::ToString(calibration.verdict)},
                           {"usable", calibration.usable()},
                           {"rms_su", calibration.rms_su},
                           {"reason", calibration.reason},
                           {"observations", calibration.num_observations},
                           {"outliers", calibration.num_outliers},
                           {"internal_correction", true}};
  // The offline map runs in process; the live scenarios use the services (demo_live.cpp).
  report["not_built"] = json::array({"calibrator service", "recorder service"});

  auto write_report = [&]() -> bool {
    if (options.report.empty()) return true;
    std::ofstream out(options.report);
    out << report.dump(2) << "\n";
    if (!out) {
      std::cerr << "lvt demo: " << options.report << ": cannot write\n";
      return false;
    }
    std::cout << "report -> " << options.report << std::endl;
    return true;
  };
  if (!calibration.usable()) {
    std::cerr << "lvt demo: LVT calibration rejected: " << calibration.reason << "\n";
    write_report();
    return 1;
  }

  // Scoring datum (truth side only). The estimated global frame is placement 0's structure
  // as its NOMINAL geometry defines it; the as-built markers differ from nominal, so that frame
  // is the nominal markers' best fit to the true marker centres of placement 0, not the sim's
  // structure frame (the thesis met the same datum offset, 0.75 and 1.25 deg, in 6.2.2).
  std::vector<Eigen::Vector3d> datum_nominal, datum_true;
  const lvt::sim::PlacementRecord& reference = run.placements.at(0);
  const auto& centres = lab.structure().emission_centres();
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const auto it = structure_nominal.find(lvt::sim::Lab::kStructureFirstId + static_cast<int>(i));
    if (it == structure_nominal.end()) continue;
    datum_nominal.push_back(it->second);
    datum_true.push_back(reference.global_from_structure_rotation * centres[i] +
                         reference.global_from_structure_translation_m);
  }
  const lvt::photogrammetry::RigidBodyResult datum =
      lvt::photogrammetry::SolveKabsch(datum_nominal, datum_true);
  if (!datum.usable()) {
    std::cerr << "lvt demo: scoring datum: " << lvt::photogrammetry::ToString(datum.status) << "\n";
    return 1;
  }
  const lvt::geometry::RigidTransform sim_from_estimated = datum.global_from_body;
  const lvt::geometry::RigidTransform estimated_from_sim = sim_from_estimated.Inverse();

  json unit_errors = json::array();
  for (const lvt::calibration::LvtUnitResult& u : calibration.units) {
    MeasuredUnit& m = units.at(u.unit_id);
    m.model = u.model;
    // M_cm, x_cm, gamma are frame free; M_om, x_om expressed in the estimated global frame.
    const lvt::sim::ThesisUnitParameters t = lab.TrueThesisParameters(u.unit_id);
    const Eigen::Matrix3d true_M_om = t.M_om * sim_from_estimated.rotation;
    const Eigen::Vector3d true_x_om = estimated_from_sim.Apply(t.x_om);
    const double m_cm_deg = RotationAngleRad(u.model.M_cm, t.M_cm) * kDegPerRad;
    const double x_cm_mm = (u.model.x_cm - t.x_cm).norm() * 1e3;
    const double m_om_deg = RotationAngleRad(u.model.M_om, true_M_om) * kDegPerRad;
    const double x_om_mm = (u.model.x_om - true_x_om).norm() * 1e3;
    const double gamma_deg = (u.model.gamma_rad - t.gamma_rad) * kDegPerRad;
    std::cout << "      unit " << u.unit_id << ": rms " << Fixed(u.rms_su, 3)
              << " SU; errors vs truth: M_cm " << Fixed(m_cm_deg, 4) << " deg, x_cm "
              << Fixed(x_cm_mm, 2) << " mm, M_om " << Fixed(m_om_deg, 4) << " deg, x_om "
              << Fixed(x_om_mm, 2) << " mm, gamma " << Fixed(gamma_deg, 4) << " deg" << std::endl;
    unit_errors.push_back({{"unit_id", u.unit_id},
                           {"rms_su", u.rms_su},
                           {"principal_distance_su", m.internal.principal_distance_su},
                           {"internal_residual_rms_su", m.internal.residual_rms_su},
                           {"M_cm_error_deg", m_cm_deg},
                           {"x_cm_error_mm", x_cm_mm},
                           {"M_om_error_deg", m_om_deg},
                           {"x_om_error_mm", x_om_mm},
                           {"gamma_error_deg", gamma_deg}});
  }
  report["calibration"]["units"] = unit_errors;

  // 3. Static accuracy map (6.2.2, figure 6.4).
  std::vector<Eigen::Vector2d> positions = spec.spec.static_positions_m;
  if (options.positions > 0 && static_cast<std::size_t>(options.positions) < positions.size()) {
    // Spread the subset over the whole area rather than taking the first rows.
    std::vector<Eigen::Vector2d> subset;
    const double stride =
        static_cast<double>(positions.size()) / static_cast<double>(options.positions);
    for (int i = 0; i < options.positions; ++i) {
      subset.push_back(positions[static_cast<std::size_t>(std::floor(i * stride))]);
    }
    positions = subset;
  }
  std::cout << "[3/4] static accuracy map: structure at " << positions.size()
            << " floor positions, " << options.static_frames << " frames averaged each"
            << std::endl;
  StaticMapResult map;
  map.positions = static_cast<int>(positions.size());
  lab.EnableSubject(false);
  // 3.2: an absorbing mat removes floor reflections; without it they bias some centroids.
  lab.CoverFloor(options.floor_mat);
  for (std::size_t p = 0; p < positions.size(); ++p) {
    // Set-up as 6.2.2: square to the floor coordinates, facing the units' side (-y), as the
    // lab's own static-structure scenario places it. The mirrors are set at rest pointing at
    // the structure (rig set-up; the mirror controller of issue 6 does not exist yet).
    lab.PlaceStructure(positions[p], -0.5 * kPi);
    lab.SetTableStep(0);
    const Eigen::Vector3d aim(positions[p].x(), positions[p].y(), lab.structure().Origin().z());
    for (int id : lab.unit_ids()) lab.SetMirrorAngle(id, lvt::sim::AimAngle(lab.unit(id), aim));
    lab.Step(lab.now_ns() + 50'000'000);

    std::map<int, std::map<int, Averaged>> images;  // unit -> marker -> average
    std::map<int, double> encoder_sum, true_angle_sum;
    std::set<int> reflected;
    const std::int64_t period = lab.frame_period_ns(lab.unit_ids().front());
    const std::int64_t start = lab.now_ns();
    for (int f = 0; f < options.static_frames; ++f) {
      const std::int64_t t = start + f * period;
      lab.Step(t + period);
      for (int id : lab.unit_ids()) {
        encoder_sum[id] += static_cast<double>(lab.ReadEncoder(id, t).count);
        true_angle_sum[id] += lab.TrueMirrorAngle(id, t);
        std::vector<lvt::sim::SampleTruth> samples;
        for (const lvt::sim::RawPoint& point : lab.CaptureFrame(id, t, &samples).points) {
          Averaged& a = images[id][point.marker_id];
          a.sum += Eigen::Vector2d(point.u_su, point.v_su);
          a.intensity_sum += point.intensity;
          ++a.n;
        }
        // Truth side only: which markers' images an extra light path (floor, metal panel)
        // reached, so the scores can be split into clean and reflection-corrupted markers.
        for (const lvt::sim::SampleTruth& sample : samples) {
          if (sample.detected && sample.reflections > 0) reflected.insert(sample.marker_id);
        }
      }
    }
    map.frames_per_unit += options.static_frames;
    const std::int64_t t_mid = start + (options.static_frames / 2) * period;
    const lvt::sim::GroundTruth truth = lab.Truth(t_mid);
    std::map<int, Eigen::Vector3d> truth_sim;
    for (const auto& mt : truth.markers) truth_sim[mt.marker_id] = mt.position_m;

    std::map<int, lvt::photogrammetry::CameraPose> estimated_pose, true_pose;
    for (int id : lab.unit_ids()) {
      const MeasuredUnit& m = units.at(id);
      const double encoder_rad =
          2.0 * kPi * (encoder_sum[id] / options.static_frames) / m.counts_per_rev;
      estimated_pose[id] = lvt::calibration::VirtualCamera(m.model, encoder_rad);
      const lvt::sim::VirtualCameraTruth v =
          lab.TrueVirtualCamera(id, true_angle_sum[id] / options.static_frames);
      true_pose[id] = {v.M, v.x_oc};
    }

    std::vector<Eigen::Vector3d> body_points, estimated_points, true_points;
    std::vector<Eigen::Vector3d> body_points_true;
    for (const auto& [marker_id, nominal] : structure_nominal) {
      ++map.markers_expected;
      std::vector<lvt::photogrammetry::RayObservation> rays, rays_true;
      for (int id : lab.unit_ids()) {
        const auto it = images[id].find(marker_id);
        // As the calibration run: a marker seen in under half the frames is flickering.
        if (it == images[id].end() || 2 * it->second.n < options.static_frames) continue;
        const Averaged& a = it->second;
        const double weight = lvt::photogrammetry::WeightFromIntensity(
            static_cast<int>(std::lround(a.intensity_sum / a.n)));
        const MeasuredUnit& m = units.at(id);
        const lvt::photogrammetry::NormalizedResult n = lvt::photogrammetry::NormalizedFromRaw(
            IntrinsicsOf(m.internal), m.internal.table, a.mean());
        if (n.usable()) {
          rays.push_back({estimated_pose[id], n.normalized, weight, id});
        } else {
          ++map.ray_failures;
        }
        rays_true.push_back(
            {true_pose[id], lab.unit(id).sensor().TrueNormalized(a.mean()), weight, id});
      }
      const auto truth_it = truth_sim.find(marker_id);
      if (truth_it == truth_sim.end()) continue;
      const lvt::photogrammetry::TriangulatedPoint est = lvt::photogrammetry::Triangulate(rays);
      const lvt::photogrammetry::TriangulatedPoint tru =
          lvt::photogrammetry::Triangulate(rays_true);
      if (est.usable()) {
        ++map.markers_triangulated;
        map.error_mm.push_back((est.x_o - estimated_from_sim.Apply(truth_it->second)).norm() * 1e3);
        if (!reflected.contains(marker_id)) map.error_clean_mm.push_back(map.error_mm.back());
        body_points.push_back(nominal);
        estimated_points.push_back(est.x_o);
      }
      if (tru.usable()) {
        ++map.markers_triangulated_true;
        map.error_true_mm.push_back((tru.x_o - truth_it->second).norm() * 1e3);
        if (!reflected.contains(marker_id)) {
          map.error_true_clean_mm.push_back(map.error_true_mm.back());
        }
        body_points_true.push_back(nominal);
        true_points.push_back(tru.x_o);
      }
    }
    // Structure pose (2.3, TRACK's Schut solver) against the true pose of the body as its
    // nominal marker model defines it: the nominal markers fitted to the true marker centres
    // (truth side only), so as-built deviations and the LED standoff are not counted as error.
    std::vector<Eigen::Vector3d> pose_nominal, pose_true_points;
    for (const auto& [marker_id, nominal] : structure_nominal) {
      const auto it = truth_sim.find(marker_id);
      if (it == truth_sim.end()) continue;
      pose_nominal.push_back(nominal);
      pose_true_points.push_back(it->second);
    }
    const lvt::photogrammetry::RigidBodyResult pose_truth =
        lvt::photogrammetry::SolveKabsch(pose_nominal, pose_true_points);
    if (pose_truth.usable()) {
      const lvt::geometry::RigidTransform& sim_from_body = pose_truth.global_from_body;
      const lvt::geometry::RigidTransform estimated_from_body = estimated_from_sim * sim_from_body;
      const lvt::photogrammetry::RigidBodyResult est =
          lvt::photogrammetry::SolveSchut(body_points, estimated_points);
      if (est.usable()) {
        map.body_position_mm.push_back(
            (est.global_from_body.translation - estimated_from_body.translation).norm() * 1e3);
        map.body_orientation_deg.push_back(
            RotationAngleRad(est.global_from_body.rotation, estimated_from_body.rotation) *
            kDegPerRad);
        if (reflected.empty()) {
          map.body_position_clean_mm.push_back(map.body_position_mm.back());
          map.body_orientation_clean_deg.push_back(map.body_orientation_deg.back());
        }
      }
      const lvt::photogrammetry::RigidBodyResult tru =
          lvt::photogrammetry::SolveSchut(body_points_true, true_points);
      if (tru.usable()) {
        map.body_position_true_mm.push_back(
            (tru.global_from_body.translation - sim_from_body.translation).norm() * 1e3);
        map.body_orientation_true_deg.push_back(
            RotationAngleRad(tru.global_from_body.rotation, sim_from_body.rotation) * kDegPerRad);
      }
    }
    if ((p + 1) % 6 == 0 || p + 1 == positions.size()) {
      std::cout << "      " << (p + 1) << "/" << positions.size() << " positions, "
                << map.markers_triangulated << " markers triangulated (" << elapsed() << ")"
                << std::endl;
    }
  }
  lab.RemoveStructure();

  const Stats error = Summarise(map.error_mm);
  const Stats error_true = Summarise(map.error_true_mm);
  const Stats error_clean = Summarise(map.error_clean_mm);
  const Stats error_true_clean = Summarise(map.error_true_clean_mm);
  const Stats body_pos = Summarise(map.body_position_mm);
  const Stats body_rot = Summarise(map.body_orientation_deg);
  const Stats body_pos_clean = Summarise(map.body_position_clean_mm);
  const Stats body_rot_clean = Summarise(map.body_orientation_clean_deg);
  const Stats body_pos_true = Summarise(map.body_position_true_mm);
  const Stats body_rot_true = Summarise(map.body_orientation_true_deg);
  std::cout << "      3D marker error, estimated calibration: mean " << Fixed(error.mean, 2)
            << " mm, median " << Fixed(error.median, 2) << " mm, p95 " << Fixed(error.p95, 2)
            << " mm, max " << Fixed(error.max, 2) << " mm over " << error.n << " markers"
            << std::endl;
  std::cout << "      3D marker error, true calibration:      mean " << Fixed(error_true.mean, 2)
            << " mm, median " << Fixed(error_true.median, 2) << " mm, p95 "
            << Fixed(error_true.p95, 2) << " mm, max " << Fixed(error_true.max, 2) << " mm over "
            << error_true.n << " markers" << std::endl;
  std::cout << "      markers no reflection reached (" << error_clean.n << "): mean "
            << Fixed(error_clean.mean, 2) << " mm estimated, " << Fixed(error_true_clean.mean, 2)
            << " mm true calibration; p95 " << Fixed(error_clean.p95, 2) << " / "
            << Fixed(error_true_clean.p95, 2) << " mm" << std::endl;
  std::cout << "      structure pose error, estimated: position mean " << Fixed(body_pos.mean, 2)
            << " mm (p95 " << Fixed(body_pos.p95, 2) << "), orientation mean "
            << Fixed(body_rot.mean, 3) << " deg (p95 " << Fixed(body_rot.p95, 3) << ")"
            << std::endl;
  std::cout << "      structure pose error at the " << body_pos_clean.n
            << " positions no reflection reached: position mean " << Fixed(body_pos_clean.mean, 2)
            << " mm, orientation mean " << Fixed(body_rot_clean.mean, 3) << " deg" << std::endl;
  std::cout << "      structure pose error, true:      position mean "
            << Fixed(body_pos_true.mean, 2) << " mm, orientation mean "
            << Fixed(body_rot_true.mean, 3) << " deg" << std::endl;
  std::cout << "      (thesis 6.2.2 on the real lab: ~10 mm mean position, ~0.6 deg orientation)"
            << std::endl;

  report["frames"] = map.frames_per_unit;
  report["static_positions"] = map.positions;
  report["frames_per_position"] = options.static_frames;
  report["floor_mat"] = options.floor_mat;
  report["markers_expected"] = map.markers_expected;
  report["markers_triangulated"] = map.markers_triangulated;
  report["markers_triangulated_fraction"] =
      map.markers_expected > 0
          ? static_cast<double>(map.markers_triangulated) / map.markers_expected
          : 0.0;
  report["rays_refused_by_correction_table"] = map.ray_failures;
  report["error_mm"] = StatsJson(error);
  report["error_mm_true_calibration"] = StatsJson(error_true);
  report["error_mm_no_reflection"] = StatsJson(error_clean);
  report["error_mm_no_reflection_true_calibration"] = StatsJson(error_true_clean);
  report["body_position_error_mm"] = StatsJson(body_pos);
  report["body_orientation_error_deg"] = StatsJson(body_rot);
  report["body_position_error_mm_no_reflection"] = StatsJson(body_pos_clean);
  report["body_orientation_error_deg_no_reflection"] = StatsJson(body_rot_clean);
  report["body_position_error_mm_true_calibration"] = StatsJson(body_pos_true);
  report["body_orientation_error_deg_true_calibration"] = StatsJson(body_rot_true);

  // 4. What is not built yet.
  std::cout << "[4/4] not built yet (live tracking: lvt demo --scenario walk):" << std::endl;
  for (const auto& item : report["not_built"]) {
    std::cout << "      - " << item.get<std::string>() << std::endl;
  }
  std::cout << "done in " << elapsed() << std::endl;
  return write_report() ? 0 : 1;
}

std::function<int()> SetupDemo(CLI::App& app) {
  app.description(
      "the virtual lab end to end, offline: calibration, static accuracy map (docs/demo.md)");
  auto options = std::make_shared<DemoOptions>();
  app.add_option("--lab", options->lab, "lab config (TOML) with a [sim] section")
      ->check(CLI::ExistingFile);
  app.add_option("--scenario",
                 options->scenario,
                 "static (offline 6.2.2 accuracy map) | walk | run | sprint | blind-walk (live, "
                 "every service started with lvt up)")
      ->check(CLI::IsMember({"static", "walk", "run", "sprint", "blind-walk"}));
  app.add_option(
         "--duration", options->live.duration_s, "live: seconds of lab time (0: the whole pass)")
      ->check(lvt::cli::NumberIn(0.0, 3600.0, "give seconds of lab time, or 0 for one pass"));
  app.add_option("--track-bodies",
                 options->live.track_bodies,
                 "live: bodies whose markers the mirrors track and are judged on (default: all)")
      ->delimiter(',');
  app.add_option(
      "--workdir", options->live.workdir, "live: run folder (default: new one under $TMPDIR)");
  app.add_option("--domain", options->live.domain, "live: DDS domain (default: the lab's)")
      ->check(lvt::cli::IntegerIn(0, 230, "give a free DDS domain id"));
  app.add_option("--metrics-base-port",
                 options->live.metrics_base_port,
                 "live: services' metrics ports from here, 10 apart (default: the lab's)")
      ->check(lvt::cli::IntegerIn(1024, 65000, "give a free port; the services use 10 from it"));
  app.add_option("--report", options->report, "write the JSON report here");
  app.add_option("--seed", options->seed, "override [sim].seed")
      ->check(lvt::cli::IntegerIn(0, INT64_MAX, "give a seed as [sim].seed takes it"));
  app.add_option("--calibration-frames",
                 options->calibration_frames,
                 "frames averaged per calibration observation (default: the lab's)")
      ->check(lvt::cli::IntegerIn(1, 100000, "give the frames to average, e.g. 100"));
  app.add_option(
         "--static-frames", options->static_frames, "frames averaged per static-map position")
      ->check(lvt::cli::IntegerIn(1, 100000, "give the frames to average, e.g. 10"));
  app.add_flag("--floor-mat",
               options->floor_mat,
               "cover the floor with an absorbing mat during the static map (3.2)");
  app.add_option("--positions",
                 options->positions,
                 "use this many of the static positions, spread over the area (0: all)")
      ->check(lvt::cli::IntegerIn(0, 1000, "give the number of positions, or 0 for all"));
  CLI::Option* lab_option = app.get_option("--lab");
  return [options, lab_option] {
    options->lab_given = lab_option->count() > 0;
    return RunDemo(*options);
  };
}

}  // namespace

LVT_REGISTER_COMMAND(demo, SetupDemo);
