// `lvt sim calibration-data --lab LAB.toml --out FILE`: runs the calibration protocol in the
// virtual lab (plotter grid of 4.2.1; structure placements x table angles x mirror angles of
// 6.2.2, averaged frames) and writes the observations in the calibration-data format
// (docs/calibration-data.md), with the truth beside them in FILE.truth.json.
#include <toml++/toml.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "calibration/lvt_problem_builder.h"
#include "command_registry.h"
#include "effect_option.h"
#include "io/calibration_data.h"
#include "io/calibration_truth.h"
#include "runtime/number_option.h"
#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "sim/scene.h"
#include "sim/spec_toml.h"

#ifndef LVT_VERSION
#define LVT_VERSION "0.1.0"
#endif

namespace {

using lvt::sim::Lab;

// The averaged image of a sim record into a calibration-data row ([plotter], [plotter_filter]
// and [lvt] share these fields).
template <typename Row>
void CopyMeasurement(const lvt::sim::AveragedImage& image, Row& row) {
  row.image_su = image.mean_su;
  row.image_std_su = image.std_su;
  row.intensity = image.intensity;
  row.sample_count = image.samples;
}

lvt::io::CalibrationData ToObservations(const lvt::sim::LabSpec& spec,
                                        const lvt::sim::CalibrationRun& run) {
  lvt::io::CalibrationData data;
  data.metadata.lab_name = spec.lab_name;
  data.metadata.generator = std::string("lvt sim calibration-data ") + LVT_VERSION;
  data.metadata.seed = spec.seed;
  data.metadata.table_steps_per_rev = spec.structure.table_steps_per_rev;
  data.metadata.frames_per_observation = run.frames_per_observation;
  data.metadata.structure_reference = "thesis table 4.2 nominal";
  data.metadata.extra["plotter_grid_nodes"] = std::to_string(spec.plotter.grid_nodes);
  for (const lvt::sim::UnitSpec& u : spec.units) {
    data.units.push_back({u.id, u.camera, u.encoder.counts_per_rev, u.frame_rate_hz});
  }
  const auto nominal = lvt::sim::NominalStructureMarkers();
  for (std::size_t i = 0; i < nominal.size(); ++i) {
    data.structure.push_back({static_cast<int>(i) + 1, nominal[i]});
  }
  for (const lvt::sim::DistanceRecord& d : run.distances) {
    data.structure_distances.push_back({d.marker_a, d.marker_b, d.distance_m, d.std_m});
  }
  for (const lvt::sim::PlotterRecord& r : run.plotter) {
    lvt::io::PlotterObservation row;
    row.unit_id = r.unit_id;
    row.distance_index = r.distance_index;
    row.nominal_distance_m = r.nominal_distance_m;
    row.node_i = r.node_i;
    row.node_j = r.node_j;
    row.target_m = r.target_m;
    CopyMeasurement(r.image, row);
    data.plotter.push_back(row);
  }
  for (const lvt::sim::PlotterFilterRecord& r : run.plotter_filter) {
    lvt::io::PlotterFilterObservation row;
    row.unit_id = r.unit_id;
    row.node_i = r.node_i;
    row.node_j = r.node_j;
    row.target_m = r.target_m;
    row.filter_index = r.filter_index;
    row.transmission = r.transmission;
    CopyMeasurement(r.image, row);
    data.plotter_filter.push_back(row);
  }
  for (const lvt::sim::LvtRecord& r : run.lvt) {
    lvt::io::LvtObservation row;
    row.unit_id = r.unit_id;
    row.placement = r.placement;
    row.table_step = r.table_step;
    row.table_angle_rad =
        lvt::calibration::TableAngleFromStep(r.table_step, spec.structure.table_steps_per_rev);
    row.encoder_count = r.encoder_count;
    std::int64_t counts = lvt::calibration::kThesisEncoderCountsPerRev;
    for (const lvt::sim::UnitSpec& u : spec.units) {
      if (u.id == r.unit_id) counts = u.encoder.counts_per_rev;
    }
    row.mirror_angle_rad = lvt::calibration::MirrorAngleFromCount(r.encoder_count, counts);
    row.marker_id = r.marker_index;
    CopyMeasurement(r.image, row);
    data.lvt.push_back(row);
  }
  return data;
}

lvt::io::CalibrationTruth ToTruth(const Lab& lab, const lvt::sim::CalibrationRun& run) {
  const lvt::sim::LabSpec& spec = lab.spec();
  lvt::io::CalibrationTruth truth;
  truth.lab_name = spec.lab_name;
  truth.seed = spec.seed;
  for (int id : lab.unit_ids()) {
    const lvt::sim::MirrorUnit& unit = lab.unit(id);
    lvt::io::UnitTruth u;
    u.unit_id = id;
    u.camera_from_global = unit.camera_from_global();
    u.camera_centre_m = unit.camera_centre_m();
    u.principal_distance_su = unit.sensor().spec().principal_distance_su;
    u.principal_point_su = unit.sensor().spec().principal_point_su;
    u.axis_point_m = unit.axis_point_m();
    u.axis_direction = unit.axis_direction();
    const lvt::sim::Plane plane = unit.MirrorPlaneAt(0.0);
    u.mirror_point_m = plane.point_m;
    u.mirror_normal = plane.normal;
    const lvt::sim::ThesisUnitParameters p = lab.TrueThesisParameters(id);
    u.M_cm = p.M_cm;
    u.x_cm = p.x_cm;
    u.M_om = p.M_om;
    u.x_om = p.x_om;
    u.gamma_rad = p.gamma_rad;
    const lvt::sim::EncoderSpec& e = unit.spec().encoder;
    u.encoder_periodic_amplitude_rad = e.periodic_amplitude_rad;
    u.encoder_periodic_cycles_per_rev = e.periodic_cycles_per_rev;
    u.encoder_periodic_phase_rad = e.periodic_phase_rad;
    u.encoder_noise_std_rad = e.noise_std_rad;
    for (std::size_t d = 0; d < spec.plotter.distances_m.size(); ++d) {
      u.camera_from_plotter_rotation.push_back(lab.PlotterRotation(id, static_cast<int>(d)));
      u.camera_from_plotter_translation_m.push_back(
          lab.PlotterTranslation(id, static_cast<int>(d)));
    }
    // The true distortion on the correction table's grid, so the two compare node by node.
    constexpr int n = lvt::photogrammetry::InternalCorrectionTable::kNodesPerAxis;
    constexpr double max_su = lvt::photogrammetry::kSelspotMaxSu;
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d ideal(max_su * i / (n - 1), max_su * j / (n - 1));
        u.distortion.push_back({ideal, unit.sensor().Distortion(ideal)});
      }
    }
    truth.units.push_back(u);
  }
  const auto& centres = lab.structure().emission_centres();
  for (std::size_t i = 0; i < centres.size(); ++i) {
    truth.structure_true.push_back({static_cast<int>(i) + 1, centres[i]});
  }
  for (const lvt::sim::PlacementRecord& p : run.placements) {
    truth.placements.push_back({p.placement,
                                p.global_from_structure_rotation,
                                p.global_from_structure_translation_m,
                                p.table_axis_direction});
  }
  return truth;
}

std::function<int()> SetupSim(CLI::App& app) {
  app.description("the virtual lab, offline (no DDS)");
  app.require_subcommand(1);
  CLI::App* data = app.add_subcommand(
      "calibration-data",
      "write the observations a calibration run would collect, and the truth beside them");
  struct Options {
    std::string lab;
    std::string out;
    std::string truth;
    std::optional<std::uint64_t> seed;
    std::optional<int> frames;
    bool no_plotter = false;
    bool no_filter = false;
    bool no_lvt = false;
    std::vector<std::string> without;
  };
  auto options = std::make_shared<Options>();
  data->add_option("--lab", options->lab, "lab config (TOML), e.g. deploy/labs/virtual-lab-2.toml")
      ->required()
      ->check(CLI::ExistingFile);
  data->add_option("--out", options->out, "calibration-data file to write")->required();
  data->add_option("--truth", options->truth, "truth file (default: OUT.truth.json)");
  data->add_option("--seed", options->seed, "override [sim].seed")
      ->check(lvt::runtime::IntegerIn(0, INT64_MAX, "give a seed as [sim].seed takes it"));
  data->add_option("--frames", options->frames, "override frames averaged per observation")
      ->check(lvt::runtime::IntegerIn(1, 100000, "give the frames to average, e.g. 100 (4.2.1)"));
  data->add_flag("--no-plotter", options->no_plotter, "skip the internal (plotter) run");
  data->add_flag("--no-filter",
                 options->no_filter,
                 "skip the intensity run through the variable-density filter (3.3.1)");
  data->add_flag("--no-lvt", options->no_lvt, "skip the LVT (structure) run");
  lvt::AddWithoutEffectsOption(*data, options->without, "");
  return [options, data]() -> int {
    if (!data->parsed()) return 1;
    const lvt::config::ConfigResult config = lvt::config::LoadLabConfig(options->lab);
    if (!config.usable()) {
      std::cerr << config.ErrorText() << "\nlvt sim: the lab config has errors\n";
      return 2;
    }
    lvt::sim::SpecOverrides overrides;
    if (options->seed) overrides.seed = *options->seed;
    lvt::sim::LabSpecResult spec = lvt::sim::LabSpecFromConfig(*config.config, overrides);
    if (!spec.usable()) {
      std::cerr << spec.ErrorText() << "\nlvt sim: the lab config's [sim] has errors\n";
      return 2;
    }
    if (options->frames) spec.spec.calibration.frames_per_observation = *options->frames;
    for (const std::string& effect : options->without) {
      lvt::sim::SwitchOffEffect(spec.spec, effect);  // names checked by the option
    }
    Lab lab(spec.spec);
    lvt::sim::CalibrationRunOptions run_options;
    run_options.plotter = !options->no_plotter;
    run_options.plotter_filter = !options->no_filter;
    run_options.lvt = !options->no_lvt;
    const lvt::sim::CalibrationRun run = lvt::sim::RunCalibration(lab, run_options);
    const lvt::io::IoStatus written =
        lvt::io::WriteCalibrationData(ToObservations(lab.spec(), run), options->out);
    if (!written.usable()) {
      std::cerr << "lvt sim: " << written.ToString() << "\n";
      return 1;
    }
    const std::string truth_path =
        options->truth.empty() ? options->out + ".truth.json" : options->truth;
    lvt::io::CalibrationTruth truth = ToTruth(lab, run);
    truth.effects_switched_off = options->without;
    const lvt::io::IoStatus truth_written = lvt::io::WriteCalibrationTruth(truth, truth_path);
    if (!truth_written.usable()) {
      std::cerr << "lvt sim: " << truth_written.ToString() << "\n";
      return 1;
    }
    std::cout << "wrote " << options->out << " (" << run.plotter.size() << " plotter rows, "
              << run.lvt.size() << " lvt rows) and " << truth_path << "\n";
    return 0;
  };
}

}  // namespace

LVT_REGISTER_COMMAND(sim, SetupSim);
