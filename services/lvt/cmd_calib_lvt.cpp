// `lvt calib lvt`: the camera-to-mirror and global-to-mirror transforms (5.3) from a
// calibration-data file, each unit's image model from its internal calibration file or one
// principal distance (docs/calibration.md). Stages: read the internal files and the data, build
// the solver's problem, solve, write the report and the unit files.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calibration/floor_plane.h"
#include "calibration/lvt_calibration.h"
#include "calibration/lvt_problem_builder.h"
#include "cmd_calib.h"
#include "io/calibration_data.h"
#include "io/eigen_json.h"
#include "io/text_fields.h"
#include "io/unit_calibration.h"
#include "photogrammetry/lut_correction.h"
#include "runtime/number_option.h"

namespace lvt::cli::calib {
namespace {

using nlohmann::json;

using lvt::io::MatrixJson;
using lvt::io::VectorJson;
using lvt::runtime::IntegerIn;
using lvt::runtime::NumberIn;

// How one unit's raw SU become normalised image coordinates before the solve.
struct UnitImageModel {
  lvt::photogrammetry::CameraIntrinsics intrinsics;
  const lvt::photogrammetry::InternalCorrectionTable* table = nullptr;  // null: uncorrected
  const lvt::photogrammetry::IntensityCorrectionTable* intensity_table = nullptr;  // 3.3.1
  std::string internal_file;
  std::map<lvt::photogrammetry::CorrectionStatus, int> rejected;
  int rejected_total = 0;
};

// The --internal files by unit id; the image models point into `by_unit`.
struct InternalFiles {
  std::map<int, lvt::io::InternalCalibrationFile> by_unit;
  std::map<int, std::string> path;
};

// Either every unit's internal calibration or one principal distance for all, never both.
bool CheckImageModelChoice(const LvtArgs& args) {
  const bool corrected = !args.internal.empty();
  if (corrected == (args.principal_distance_su != 0.0)) {
    std::cerr << "lvt calib lvt: give either --internal FILE... (each unit's internal "
                 "calibration) or --principal-distance-su D (no correction), not both or none\n";
    return false;
  }
  if (!corrected && !(args.principal_distance_su > 0.0)) {
    std::cerr << "lvt calib lvt: --principal-distance-su must be positive\n";
    return false;
  }
  return true;
}

// One file per unit: a second file for a unit is refused rather than silently preferred.
bool ReadInternalFiles(const std::vector<std::string>& paths, InternalFiles* files) {
  for (const std::string& path : paths) {
    lvt::io::InternalCalibrationFileResult r = lvt::io::ReadInternalCalibration(path);
    if (!r.usable()) {
      std::cerr << "lvt calib lvt: " << r.status.ToString() << "\n";
      return false;
    }
    const int id = r.data.unit_id;
    if (files->by_unit.count(id) != 0) {
      std::cerr << "lvt calib lvt: " << path << ": unit " << id << " already given by "
                << files->path[id] << "\n";
      return false;
    }
    files->path[id] = path;
    files->by_unit.emplace(id, std::move(r.data));
  }
  return true;
}

// Imaging model per unit with [lvt] rows, each also entered in `input`; the rows themselves
// go through the one mapping to the solver's problem (calibration/lvt_problem_builder.h).
bool BuildImageModels(const LvtArgs& args,
                      const lvt::io::CalibrationData& data,
                      InternalFiles& internal,
                      lvt::calibration::LvtProblemInput* input,
                      std::map<int, UnitImageModel>* model_by_unit) {
  const bool corrected = !args.internal.empty();
  for (const auto& u : data.units) {
    const bool observed = std::any_of(
        data.lvt.begin(), data.lvt.end(), [&](const auto& o) { return o.unit_id == u.unit_id; });
    if (!observed) continue;
    UnitImageModel model;
    if (corrected) {
      const auto it = internal.by_unit.find(u.unit_id);
      if (it == internal.by_unit.end()) {
        std::cerr << "lvt calib lvt: " << args.input << ": unit " << u.unit_id
                  << " has [lvt] rows but no --internal file for it\n";
        return false;
      }
      model.intrinsics = it->second.Intrinsics();
      model.table = &it->second.table;
      if (it->second.intensity_table && args.intensity_correction)
        model.intensity_table = &*it->second.intensity_table;
      model.internal_file = internal.path[u.unit_id];
    } else {
      model.intrinsics = {args.principal_distance_su,
                          Eigen::Vector2d(args.principal_point_su[0], args.principal_point_su[1])};
    }
    input->units.push_back({u.unit_id,
                            u.encoder_counts_per_rev,
                            model.intrinsics,
                            model.table,
                            model.intensity_table});
    model_by_unit->emplace(u.unit_id, std::move(model));
  }
  for (const auto& [id, path] : internal.path) {
    if (model_by_unit->count(id) == 0) {
      std::cerr << "lvt calib lvt: warning: " << path << ": unit " << id << " has no [lvt] rows in "
                << args.input << "; ignored\n";
    }
  }
  return true;
}

std::vector<lvt::calibration::LvtImageRow> ImageRows(const lvt::io::CalibrationData& data) {
  std::vector<lvt::calibration::LvtImageRow> rows;
  rows.reserve(data.lvt.size());
  for (const auto& o : data.lvt) {
    rows.push_back({o.unit_id,
                    o.placement,
                    o.table_step,
                    o.encoder_count,
                    o.marker_id,
                    o.image_su,
                    o.intensity});
  }
  return rows;
}

// Measured distances: the file's [structure_distances], then --structure-distance.
bool AddMeasuredDistances(const LvtArgs& args,
                          const lvt::io::CalibrationData& data,
                          lvt::calibration::LvtProblemInput* input) {
  for (const lvt::io::StructureDistance& d : data.structure_distances)
    input->measured_distances.push_back({d.marker_a, d.marker_b, d.distance_m, d.std_m});
  for (const std::string& text : args.structure_distances) {
    // "A,B,D": the distance D (m) between the markers with ids A and B, measured on the
    // real structure; the measured distances then fix the scale (docs/calibration.md).
    int a = 0;
    int b = 0;
    double d = 0.0;
    char extra = 0;
    if (std::sscanf(text.c_str(), "%d,%d,%lf%c", &a, &b, &d, &extra) != 3) {
      std::cerr << "lvt calib lvt: --structure-distance '" << text
                << "': expected A,B,D (marker ids and metres)\n";
      return false;
    }
    input->measured_distances.push_back({a, b, d});
  }
  return true;
}

// The image models in the order of the problem's units, with what the table rejected.
std::vector<UnitImageModel> ModelsInSolveOrder(lvt::calibration::LvtProblemBuild& build,
                                               std::map<int, UnitImageModel>& model_by_unit) {
  std::vector<UnitImageModel> models;
  for (int id : build.unit_ids) {
    UnitImageModel m = std::move(model_by_unit.at(id));
    m.rejected = build.rejected[id];
    m.rejected_total = build.rejected_total[id];
    models.push_back(std::move(m));
  }
  return models;
}

void PrintImageModels(const lvt::calibration::LvtProblem& problem,
                      const std::vector<UnitImageModel>& models) {
  for (size_t i = 0; i < models.size(); ++i) {
    const UnitImageModel& m = models[i];
    std::cout << "unit " << problem.units[i].unit_id << ": d " << m.intrinsics.principal_distance_su
              << " SU, u_p (" << m.intrinsics.principal_point_su.transpose() << ") SU, "
              << (m.table != nullptr ? "correction table " + m.internal_file
                                     : std::string("no internal correction"))
              << (m.intensity_table != nullptr ? ", intensity bias corrected (3.3.1)" : "");
    if (m.table != nullptr) {
      std::cout << ", " << m.rejected_total << " observations rejected by the table";
      for (const auto& [status, count] : m.rejected)
        std::cout << " (" << lvt::photogrammetry::ToString(status) << ": " << count << ")";
    }
    std::cout << "\n";
  }
}

lvt::calibration::LvtOptions SolveOptions(const LvtArgs& args,
                                          const lvt::calibration::LvtProblem& problem) {
  lvt::calibration::LvtOptions options;
  options.image_sigma_su = args.image_sigma_su;
  if (args.harmonic == "off") options.harmonic = lvt::calibration::HarmonicMode::kOff;
  if (args.harmonic == "on") options.harmonic = lvt::calibration::HarmonicMode::kOn;
  options.refine_structure = !args.no_refine_structure;
  if (args.no_refine_structure && !problem.structure_distances.empty()) {
    std::cerr << "lvt calib lvt: warning: --no-refine-structure holds the structure at its "
                 "given geometry, so the "
              << problem.structure_distances.size() << " measured distances are not used\n";
  }
  options.harmonic_cycles_per_rev = args.harmonic_cycles;
  return options;
}

// The structure as the solve used it: refined from the camera data (4.2.2) unless switched
// off, in the frame where the given markers fit it best (docs/calibration.md).
json StructureReport(const lvt::calibration::LvtCalibrationResult& r,
                     const lvt::calibration::LvtProblem& problem,
                     const lvt::calibration::LvtProblemBuild& build) {
  json structure = json::array();
  for (size_t k = 0; k < r.structure.markers_m.size(); ++k) {
    structure.push_back({{"marker_id", build.marker_ids[k]},
                         {"given_m", VectorJson(problem.structure_markers[k])},
                         {"position_m", VectorJson(r.structure.markers_m[k])},
                         {"sigma_m", r.structure.marker_sigma_m[k]}});
  }
  // Each measured distance beside the refined structure's: their sum is met (the
  // scale constraint); the spread of the differences shows how well they agree with the data.
  json distances = json::array();
  for (const lvt::calibration::StructureDistance& d : problem.structure_distances) {
    json row = {{"marker_a", build.marker_ids[static_cast<size_t>(d.marker_a)]},
                {"marker_b", build.marker_ids[static_cast<size_t>(d.marker_b)]},
                {"measured_m", d.distance_m}};
    if (r.structure.markers_m.size() == problem.structure_markers.size()) {
      row["refined_m"] = (r.structure.markers_m[static_cast<size_t>(d.marker_a)] -
                          r.structure.markers_m[static_cast<size_t>(d.marker_b)])
                             .norm();
    }
    distances.push_back(row);
  }
  return {{"refined", r.structure.refined},
          {"scale_from_measured_distances", r.structure.scale_from_distances},
          {"measured_distances", distances},
          {"markers", structure},
          {"max_change_m", r.structure.max_change_m},
          {"rms_change_m", r.structure.rms_change_m},
          {"table_axis_direction", VectorJson(r.structure.table_axis.direction)},
          {"table_axis_point_m", VectorJson(r.structure.table_axis.point_m)}};
}

// lvt-calibration-report.json: the solve's verdict and figures, whatever the verdict.
json Report(const LvtArgs& args,
            const lvt::calibration::LvtCalibrationResult& r,
            const lvt::calibration::LvtProblem& problem,
            const lvt::calibration::LvtProblemBuild& build,
            const std::vector<UnitImageModel>& models) {
  json report;
  report["input"] = args.input;
  report["internal_correction"] = !args.internal.empty();
  bool intensity = false;
  for (const UnitImageModel& m : models) intensity = intensity || m.intensity_table != nullptr;
  report["intensity_correction"] = intensity;
  report["verdict"] = lvt::calibration::ToString(r.verdict);
  report["reason"] = r.reason;
  report["warnings"] = r.warnings;
  report["closed_form_ok"] = r.closed_form_ok;
  report["closed_form_reason"] = r.closed_form_reason;
  report["closed_form_rms_su"] = r.closed_form_rms_su;
  report["rms_su"] = r.rms_su;
  report["sigma_su"] = r.sigma_su;
  report["num_observations"] = r.num_observations;
  report["num_outliers"] = r.num_outliers;
  report["iterations"] = r.iterations;
  report["skew_m"] = {{"pairs", r.skew.pairs},
                      {"mean", r.skew.mean_m},
                      {"rms", r.skew.rms_m},
                      {"max", r.skew.max_m}};
  json rejected = json::object();
  for (size_t i = 0; i < models.size(); ++i)
    rejected[std::to_string(problem.units[i].unit_id)] = models[i].rejected_total;
  report["num_rejected_by_table"] = rejected;
  json placements = json::array();
  for (const auto& p : r.global_from_placement) {
    placements.push_back(
        {{"rotation", MatrixJson(p.rotation)}, {"translation", VectorJson(p.translation)}});
  }
  report["global_from_placement"] = placements;
  // The floor's tilt in the global frame, for [lab.floor_frame] up_in_global (floor_plane.h).
  const lvt::calibration::FloorPlaneFit floor = lvt::calibration::FitFloorFromPlacements(
      r.global_from_placement, r.placement_observed, r.structure.table_axis.direction);
  report["floor"] = {{"ok", floor.ok},
                     {"reason", floor.reason},
                     {"up_in_global", VectorJson(floor.up_in_global)},
                     {"origin_above_plane_m", floor.origin_above_plane_m},
                     {"rms_m", floor.rms_m},
                     {"placements", floor.placements}};
  report["structure"] = StructureReport(r, problem, build);
  return report;
}

void PrintSummary(const lvt::calibration::LvtCalibrationResult& r) {
  std::cout << "LVT calibration: " << lvt::calibration::ToString(r.verdict) << ", rms " << r.rms_su
            << " SU over " << r.num_observations << " observations (" << r.num_outliers
            << " outliers)" << (r.reason.empty() ? "" : ": " + r.reason) << "\n";
  for (const auto& w : r.warnings) std::cout << "  warning: " << w << "\n";
  if (r.structure.refined) {
    std::cout << "  structure refined from the camera data: markers moved by " << std::fixed
              << std::setprecision(2) << r.structure.rms_change_m * 1e3 << " mm rms, "
              << r.structure.max_change_m * 1e3 << " mm max from the given geometry\n"
              << std::defaultfloat << std::setprecision(6);
  }
}

// unit<ID>-lvt.json of every unit of a usable calibration; false at the first that cannot be
// written.
bool WriteUnitFiles(const LvtArgs& args,
                    const lvt::calibration::LvtCalibrationResult& r,
                    const std::vector<UnitImageModel>& models,
                    const std::vector<int>& unit_ids) {
  std::map<int, int> unit_index;
  for (size_t i = 0; i < unit_ids.size(); ++i) unit_index[unit_ids[i]] = static_cast<int>(i);
  for (const auto& u : r.units) {
    const UnitImageModel& m = models[static_cast<size_t>(unit_index.at(u.unit_id))];
    lvt::io::LvtUnitCalibrationFile f;
    f.unit_id = u.unit_id;
    f.model = u.model;
    f.harmonic_estimated = u.harmonic_estimated;
    for (int i = 0; i < lvt::calibration::kUnitParameterCount; ++i)
      f.covariance_parameters.emplace_back(lvt::calibration::UnitParameterName(i));
    f.covariance = u.covariance;
    f.rms_su = u.rms_su;
    f.num_observations = u.num_observations;
    f.num_outliers = u.num_outliers;
    f.verdict = lvt::calibration::ToString(r.verdict);
    f.principal_distance_su = m.intrinsics.principal_distance_su;
    f.principal_point_su = m.intrinsics.principal_point_su;
    f.internal_calibration = m.internal_file;
    f.num_rejected_by_table = m.rejected_total;
    const auto path =
        std::filesystem::path(args.output_dir) / ("unit" + std::to_string(u.unit_id) + "-lvt.json");
    const lvt::io::IoStatus written = lvt::io::WriteLvtUnitCalibration(f, path);
    if (!written.ok) {
      std::cerr << "lvt calib lvt: " << written.ToString() << "\n";
      return false;
    }
    std::cout << "  unit " << u.unit_id << ": rms " << u.rms_su << " SU, gamma "
              << u.model.gamma_rad << " rad -> " << path.string() << "\n";
  }
  return true;
}

// --structure-distance A,B,D in the ranges of the calibration-data file's
// [structure_distances] (docs/calibration-data.md "Ranges"): marker ids 0..127, D in (0, 100] m.
// The text is rewritten as plain "A,B,D" for RunLvt to read.
CLI::Validator StructureDistanceOption() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const std::string wrong =
            "'" + text.substr(0, 40) +
            "' is not A,B,D with marker ids A != B in 0..127 and a distance D in (0, 100] m; "
            "give e.g. 1,5,0.3";
        const auto comma1 = text.find(',');
        const auto comma2 = comma1 == std::string::npos ? comma1 : text.find(',', comma1 + 1);
        if (comma2 == std::string::npos) return wrong;
        std::int64_t a = 0;
        std::int64_t b = 0;
        double d = 0.0;
        if (!lvt::io::ParseInt(std::string_view(text).substr(0, comma1), a) ||
            !lvt::io::ParseInt(std::string_view(text).substr(comma1 + 1, comma2 - comma1 - 1), b) ||
            !lvt::io::ParseDouble(std::string_view(text).substr(comma2 + 1), d) || a < 0 ||
            a > 127 || b < 0 || b > 127 || a == b || !(d > 0.0) || d > 100.0) {
          return wrong;
        }
        text = std::to_string(a) + "," + std::to_string(b) + ",";
        lvt::io::AppendDouble(text, d);
        return {};
      },
      "A,B,D");
}

}  // namespace

int RunLvt(const LvtArgs& args) {
  if (!CheckImageModelChoice(args)) return 2;
  InternalFiles internal;
  if (!ReadInternalFiles(args.internal, &internal)) return 2;

  const lvt::io::CalibrationDataResult read = lvt::io::ReadCalibrationData(args.input);
  if (!read.usable()) {
    std::cerr << "lvt calib lvt: " << read.status.ToString() << "\n";
    return 2;
  }
  const lvt::io::CalibrationData& data = read.data;
  if (data.lvt.empty()) {
    std::cerr << "lvt calib lvt: " << args.input << ": no [lvt] observations\n";
    return 2;
  }
  lvt::calibration::LvtProblemInput input;
  for (const auto& m : data.structure) input.structure_m[m.marker_id] = m.position_m;
  input.table_steps_per_rev = data.metadata.table_steps_per_rev;
  input.reference_placement = args.reference_placement;
  std::map<int, UnitImageModel> model_by_unit;
  if (!BuildImageModels(args, data, internal, &input, &model_by_unit)) return 2;
  const std::vector<lvt::calibration::LvtImageRow> rows = ImageRows(data);
  if (!AddMeasuredDistances(args, data, &input)) return 2;
  lvt::calibration::LvtProblemBuild build = lvt::calibration::BuildLvtProblem(input, rows);
  if (!build.usable()) {
    std::cerr << "lvt calib lvt: " << args.input << ": " << build.error << "\n";
    return 2;
  }
  const lvt::calibration::LvtProblem& problem = build.problem;
  const std::vector<UnitImageModel> models = ModelsInSolveOrder(build, model_by_unit);
  PrintImageModels(problem, models);

  const lvt::calibration::LvtCalibrationResult r =
      lvt::calibration::CalibrateLvt(problem, SolveOptions(args, problem));

  std::filesystem::create_directories(args.output_dir);
  WriteJson((std::filesystem::path(args.output_dir) / "lvt-calibration-report.json").string(),
            Report(args, r, problem, build, models));
  PrintSummary(r);
  if (!r.usable()) {
    std::cerr << "lvt calib lvt: calibration rejected: " << r.reason << "\n";
    return 2;
  }
  return WriteUnitFiles(args, r, models, build.unit_ids) ? 0 : 2;
}

CLI::App* AddLvtCommand(CLI::App& calib, LvtArgs& args) {
  CLI::App* lvt_cmd =
      calib.add_subcommand("lvt", "camera-to-mirror and global-to-mirror transforms (5.3)");
  lvt_cmd->add_option("--input", args.input, "calibration-data file (docs/calibration-data.md)")
      ->required();
  lvt_cmd->add_option("--output-dir", args.output_dir, "where unit<ID>-lvt.json and the report go");
  lvt_cmd->add_option("--internal",
                      args.internal,
                      "unit<ID>-internal.json of every unit (correction table, d, u_p)");
  lvt_cmd->add_flag("--intensity-correction",
                    args.intensity_correction,
                    "remove the intensity bias (3.3.1) with the internal files' tables (the live "
                    "gateway does not yet)");
  lvt_cmd
      ->add_option("--principal-distance-su",
                   args.principal_distance_su,
                   "instead of --internal: one d in SU for all units, no correction")
      ->check(NumberIn(0.0,
                       1e7,
                       "give the principal distance in SU, e.g. 7643 for SELSPOT, or use "
                       "--internal",
                       true));
  lvt_cmd
      ->add_option("--principal-point-su",
                   args.principal_point_su,
                   "with --principal-distance-su: u_p v_p in SU")
      ->expected(2)
      ->check(PixelOnDetector());
  lvt_cmd
      ->add_option("--reference-placement",
                   args.reference_placement,
                   "placement whose structure frame is the global frame")
      ->check(IntegerIn(0, 9999, "give a placement of the file's [lvt] rows"));
  lvt_cmd
      ->add_option("--image-sigma-su",
                   args.image_sigma_su,
                   "image noise for the covariance (default: from the residuals)")
      ->check(NumberIn(0.0,
                       4096.0,
                       "give the image noise in SU, e.g. 0.5, or 0 to take it from the "
                       "residuals"));
  lvt_cmd->add_option("--harmonic", args.harmonic, "encoder harmonic: auto | on | off")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  lvt_cmd
      ->add_option("--harmonic-cycles",
                   args.harmonic_cycles,
                   "cycles per revolution of the encoder error harmonic (default 1)")
      ->check(IntegerIn(1, 64, "give the cycles per revolution, e.g. 2 for the virtual lab"));
  lvt_cmd->add_flag("--no-refine-structure",
                    args.no_refine_structure,
                    "hold the structure at the file's [structure] geometry (default: refine it)");
  lvt_cmd
      ->add_option("--structure-distance",
                   args.structure_distances,
                   "A,B,D: measured distance D (m) between markers A and B; repeat; fixes "
                   "the scale of the refined structure instead of the nominal size")
      ->check(StructureDistanceOption());
  return lvt_cmd;
}

}  // namespace lvt::cli::calib
