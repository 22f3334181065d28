#include "demo/static_calibration.h"

#include <iostream>
#include <numbers>

#include "calibration/lvt_problem_builder.h"
#include "evaluation/truth_fit.h"
#include "photogrammetry/camera_model.h"
#include "sim/effects.h"
#include "sim/spec_toml.h"

namespace lvt::demo {
namespace {

photogrammetry::CameraIntrinsics IntrinsicsOf(const calibration::InternalCalibrationResult& r) {
  return {r.principal_distance_su, r.principal_point_su};
}

// 4.2.1 per unit, from the plotter records of the calibration run.
bool CalibrateInternalPerUnit(const sim::Lab& lab,
                              const StaticLab& static_lab,
                              StaticCalibration& out,
                              std::string& error) {
  for (int id : lab.unit_ids()) {
    const config::UnitConfig* uc = static_lab.config.FindUnit(id);
    if (uc == nullptr) {
      error = "unit " + std::to_string(id) + " of [sim] is not a [[unit]] of the lab";
      return false;
    }
    MeasuredUnit& m = out.units[id];
    m.unit_id = id;
    m.counts_per_rev = static_cast<double>(uc->mirror_drive.encoder_counts_per_rev);
    std::vector<calibration::PlotterSample> samples;
    for (const sim::PlotterRecord& r : out.run.plotter) {
      if (r.unit_id != id) continue;
      samples.push_back({r.distance_index, r.nominal_distance_m, r.target_m, r.image.mean_su});
    }
    m.internal = calibration::CalibrateInternal(samples);
    if (!m.internal.usable()) {
      error = "unit " + std::to_string(id) + ": internal calibration failed: " + m.internal.reason;
      return false;
    }
    std::vector<calibration::IntensityRunReading> readings;
    for (const sim::PlotterFilterRecord& r : out.run.plotter_filter) {
      if (r.unit_id != id) continue;
      readings.push_back({calibration::IntensityRunPosition(r.node_i, r.node_j),
                          r.transmission,
                          r.image.mean_su,
                          r.image.intensity});
    }
    if (!readings.empty()) m.intensity = calibration::CalibrateIntensityBias(readings);
    m.use_intensity = out.intensity_correction;
    if (m.intensity.ok) {
      std::cout << "      unit " << id << " intensity bias (3.3.1): shift rms "
                << Fixed(m.intensity.shift_rms_su, 2) << " SU, after the table "
                << Fixed(m.intensity.residual_rms_su, 2) << " SU"
                << (m.use_intensity ? " (applied)" : " (not applied; --intensity-correction)")
                << std::endl;
    }
    std::cout << "      unit " << id
              << " internal: d = " << Fixed(m.internal.principal_distance_su, 1) << " SU (true "
              << Fixed(lab.unit(id).sensor().spec().principal_distance_su, 1) << "), residual rms "
              << Fixed(m.internal.residual_rms_su, 2) << " SU, " << m.internal.valid_nodes
              << " valid nodes" << std::endl;
  }
  return true;
}

// The structure records as `lvt calib lvt` maps them. The global frame is the structure frame
// of placement 0 at table step 0 (the thesis referenced its location 11 the same way, 6.2.2).
calibration::LvtProblemBuild BuildProblem(const StaticLab& static_lab,
                                          const StaticCalibration& calibration,
                                          bool with_measured_distances) {
  calibration::LvtProblemInput input;
  input.structure_m = static_lab.structure_nominal;
  input.table_steps_per_rev = static_lab.spec.structure.table_steps_per_rev;
  input.reference_placement = 0;
  for (const auto& [id, m] : calibration.units) {
    input.units.push_back({id,
                           static_cast<std::int64_t>(m.counts_per_rev),
                           IntrinsicsOf(m.internal),
                           &m.internal.table,
                           m.IntensityTable()});
  }
  for (const sim::DistanceRecord& d : calibration.run.distances) {
    if (!with_measured_distances) break;
    input.measured_distances.push_back({sim::Lab::kStructureFirstId + d.marker_a - 1,
                                        sim::Lab::kStructureFirstId + d.marker_b - 1,
                                        d.distance_m,
                                        d.std_m});
  }
  std::vector<calibration::LvtImageRow> rows;
  for (const sim::LvtRecord& r : calibration.run.lvt) {
    rows.push_back({r.unit_id,
                    r.placement,
                    r.table_step,
                    r.encoder_count,
                    sim::Lab::kStructureFirstId + r.marker_index - 1,
                    r.image.mean_su,
                    r.image.intensity});
  }
  return calibration::BuildLvtProblem(input, rows);
}

}  // namespace

std::optional<StaticLab> LoadStaticLab(const DemoOptions& options, std::string& error) {
  const config::ConfigResult config = config::LoadLabConfig(options.lab);
  if (!config.usable()) {
    error = config.ErrorText();
    return std::nullopt;
  }
  StaticLab lab;
  lab.config = *config.config;
  sim::SpecOverrides overrides;
  if (options.seed) overrides.seed = *options.seed;
  const sim::LabSpecResult spec = sim::LabSpecFromConfig(lab.config, overrides);
  if (!spec.usable()) {
    error = spec.ErrorText() + "\nthe lab config's [sim] has errors";
    return std::nullopt;
  }
  lab.spec = spec.spec;
  for (const std::string& effect : options.static_map.without_effects) {
    error = sim::UnknownEffectError(effect);
    if (!error.empty()) return std::nullopt;
    sim::SwitchOffEffect(lab.spec, effect);
  }
  if (options.calibration_frames) {
    lab.spec.calibration.frames_per_observation = *options.calibration_frames;
  }
  if (lab.spec.static_positions_m.empty()) {
    error = options.lab + ": the lab has no static positions";
    return std::nullopt;
  }
  for (const config::BodyConfig& b : lab.config.bodies) {
    if (b.name != "structure") continue;
    lab.structure_nominal.clear();
    for (std::size_t i = 0; i < b.marker_ids.size(); ++i)
      lab.structure_nominal[b.marker_ids[i]] = b.markers_m[i];
  }
  if (lab.structure_nominal.size() < 3) {
    error = options.lab +
            ": body: no [[body]] named \"structure\" with at least 3 markers (the calibration "
            "structure's nominal geometry)";
    return std::nullopt;
  }
  return lab;
}

bool CalibrateInProcess(sim::Lab& lab,
                        const StaticLab& static_lab,
                        bool thesis_method,
                        const Stopwatch& clock,
                        StaticCalibration& out,
                        std::string& error) {
  std::cout << "[2/4] calibration run in the virtual lab (plotter 4.2.1, structure 6.2.2, "
            << static_lab.spec.calibration.frames_per_observation << " frames per observation)"
            << std::endl;
  out.run = sim::RunCalibration(lab, {});
  std::cout << "      " << out.run.plotter.size() << " plotter and " << out.run.lvt.size()
            << " structure observations (" << clock.Elapsed() << ")" << std::endl;
  if (!CalibrateInternalPerUnit(lab, static_lab, out, error)) return false;

  const calibration::LvtProblemBuild build = BuildProblem(static_lab, out, !thesis_method);
  if (!build.usable()) {
    error = "calibration records: " + build.error;
    return false;
  }
  int refused = 0;
  for (const auto& [unit_id, n] : build.rejected_total) refused += n;
  std::cout << "      LVT calibration on " << build.problem.observations.size()
            << " internally corrected observations (" << refused
            << " refused by the correction table)" << std::endl;
  calibration::LvtOptions lvt_options;
  if (thesis_method) {
    lvt_options.refine_structure = false;
    lvt_options.harmonic = calibration::HarmonicMode::kOff;
  }
  std::cout << "      method: "
            << (thesis_method ? "the thesis' (nominal structure, no encoder harmonic, no "
                                "measured distances)"
                              : "full (structure refined, encoder harmonic, measured distances)")
            << std::endl;
  out.lvt = calibration::CalibrateLvt(build.problem, lvt_options);
  std::cout << "      verdict " << calibration::ToString(out.lvt.verdict) << ", rms "
            << Fixed(out.lvt.rms_su, 3) << " SU, " << out.lvt.num_outliers << " outliers"
            << (out.lvt.reason.empty() ? "" : ": " + out.lvt.reason) << " (" << clock.Elapsed()
            << ")" << std::endl;
  for (const std::string& w : out.lvt.warnings) std::cout << "      warning: " << w << std::endl;
  for (const calibration::LvtUnitResult& u : out.lvt.units) out.units.at(u.unit_id).model = u.model;
  return true;
}

std::vector<UnitParameterErrors> CompareWithTruth(
    const sim::Lab& lab,
    const StaticCalibration& calibration,
    const geometry::RigidTransform& sim_from_estimated) {
  constexpr double kDegPerRad = 180.0 / std::numbers::pi;
  const geometry::RigidTransform estimated_from_sim = sim_from_estimated.Inverse();
  std::vector<UnitParameterErrors> out;
  for (const calibration::LvtUnitResult& u : calibration.lvt.units) {
    const MeasuredUnit& m = calibration.units.at(u.unit_id);
    const sim::ThesisUnitParameters t = lab.TrueThesisParameters(u.unit_id);
    UnitParameterErrors e;
    e.unit_id = u.unit_id;
    e.rms_su = u.rms_su;
    e.principal_distance_su = m.internal.principal_distance_su;
    e.internal_residual_rms_su = m.internal.residual_rms_su;
    e.M_cm_error_deg = evaluation::AngleDeg(u.model.M_cm, t.M_cm);
    e.x_cm_error_mm = evaluation::DistanceMm(u.model.x_cm, t.x_cm);
    e.M_om_error_deg = evaluation::AngleDeg(u.model.M_om, t.M_om * sim_from_estimated.rotation);
    e.x_om_error_mm = evaluation::DistanceMm(u.model.x_om, estimated_from_sim.Apply(t.x_om));
    e.gamma_error_deg = (u.model.gamma_rad - t.gamma_rad) * kDegPerRad;
    std::cout << "      unit " << e.unit_id << ": rms " << Fixed(e.rms_su, 3)
              << " SU; errors vs truth: M_cm " << Fixed(e.M_cm_error_deg, 4) << " deg, x_cm "
              << Fixed(e.x_cm_error_mm, 2) << " mm, M_om " << Fixed(e.M_om_error_deg, 4)
              << " deg, x_om " << Fixed(e.x_om_error_mm, 2) << " mm, gamma "
              << Fixed(e.gamma_error_deg, 4) << " deg" << std::endl;
    out.push_back(e);
  }
  return out;
}

}  // namespace lvt::demo
