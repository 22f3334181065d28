// `lvt calib resect|dlt|internal|lvt`: offline calibration from files (docs/calibration.md).
// The mathematics is lvt::calibration; this file only reads CSV / calibration-data / unit
// calibration files (lvt::io) and writes JSON, so the library stays free of I/O.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "calibration/dlt.h"
#include "calibration/internal_calibration.h"
#include "calibration/lvt_calibration.h"
#include "calibration/lvt_problem_builder.h"
#include "calibration/resection.h"
#include "command_registry.h"
#include "io/calibration_data.h"
#include "io/csv.h"
#include "io/eigen_json.h"
#include "io/text_fields.h"
#include "io/unit_calibration.h"
#include "photogrammetry/lut_correction.h"
#include "runtime/number_option.h"

namespace {

using nlohmann::json;

using lvt::io::MatrixJson;
using lvt::io::VectorJson;

void WriteJson(const std::string& path, const json& j) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

// Control points of `lvt calib resect|dlt`: columns x,y,z (global) and u,v of a CSV file, each
// in its documented range (docs/calibration.md "Ranges"). A control point given twice is
// refused: two rows for one point would weigh it double, and two different image points for it
// cannot both be right. On a bad file prints the error (naming file, line and column) and
// returns false.
bool ReadControlPoints(const std::string& command,
                       const std::string& input,
                       const std::vector<lvt::io::CsvColumn>& columns,
                       std::vector<Eigen::Vector3d>* pts,
                       std::vector<Eigen::Vector2d>* uv) {
  const lvt::io::CsvColumnsResult csv = lvt::io::ReadCsvColumns(input, columns);
  if (!csv.usable()) {
    std::cerr << "lvt calib " << command << ": " << csv.status.ToString() << "\n";
    return false;
  }
  std::map<std::tuple<double, double, double>, int> line_of_point;
  for (size_t i = 0; i < csv.rows.size(); ++i) {
    const auto& r = csv.rows[i];
    const auto [it, inserted] =
        line_of_point.emplace(std::make_tuple(r[0], r[1], r[2]), csv.lines[i]);
    if (!inserted) {
      std::cerr << "lvt calib " << command << ": " << input << ":" << csv.lines[i]
                << ": control point (x,y,z) repeats line " << it->second
                << ": give each control point once\n";
      return false;
    }
    pts->emplace_back(r[0], r[1], r[2]);
    uv->emplace_back(r[3], r[4]);
  }
  return true;
}

int RunResect(const std::string& input, const std::string& output, const std::string& handedness) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  // Metres as the cameras of lvt triangulate (|x_oc| <= 1000 m); u' = ubar / d at most 10
  // (84 deg off the axis).
  if (!ReadControlPoints("resect",
                         input,
                         {{"x", -1000.0, 1000.0},
                          {"y", -1000.0, 1000.0},
                          {"z", -1000.0, 1000.0},
                          {"u", -10.0, 10.0},
                          {"v", -10.0, 10.0}},
                         &pts,
                         &uv)) {
    return 2;
  }
  lvt::calibration::ResectionOptions options;
  if (handedness == "proper") options.handedness = lvt::calibration::Handedness::kProper;
  if (handedness == "improper") options.handedness = lvt::calibration::Handedness::kImproper;
  const lvt::calibration::ResectionResult r = lvt::calibration::Resect(pts, uv, options);
  if (!r.usable()) {
    std::cerr << "lvt calib resect: " << input << ": no usable solution: " << r.reason << "\n";
    return 2;
  }
  json j;
  j["M"] = MatrixJson(r.pose.M);
  j["x_oc"] = VectorJson(r.pose.x_oc);
  j["rms_residual"] = r.rms_residual;
  j["num_points"] = r.num_points;
  j["planar"] = r.planar;
  j["det_M"] = r.pose.M.determinant();
  j["covariance_rotation_vector_then_x_oc"] = MatrixJson(r.covariance);
  WriteJson(output, j);
  std::cout << "resected " << r.num_points << " points: rms " << r.rms_residual
            << " (normalised units), det M " << r.pose.M.determinant() << " -> " << output << "\n";
  return 0;
}

int RunDlt(const std::string& input, const std::string& output) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  // Any consistent units: bounds far beyond a real field, well inside double precision for
  // the DLT's products (eq. 4.3).
  if (!ReadControlPoints("dlt",
                         input,
                         {{"x", -1e6, 1e6},
                          {"y", -1e6, 1e6},
                          {"z", -1e6, 1e6},
                          {"u", -1e7, 1e7},
                          {"v", -1e7, 1e7}},
                         &pts,
                         &uv)) {
    return 2;
  }
  const lvt::calibration::DltResult r = lvt::calibration::CalibrateDlt(pts, uv);
  if (!r.usable()) {
    std::cerr << "lvt calib dlt: " << input << ": no usable solution: " << r.reason << "\n";
    return 2;
  }
  json j;
  j["L"] = VectorJson(r.L);
  j["rms_residual"] = r.rms_residual;
  j["num_points"] = r.num_points;
  WriteJson(output, j);
  std::cout << "DLT from " << r.num_points << " points: rms " << r.rms_residual << " -> " << output
            << "\n";
  return 0;
}

// ---------------------------------------------------------------------------------------------
// lvt calib internal

struct InternalArgs {
  std::string input;
  int unit = 0;  // 0: every unit with plotter rows
  std::string output;
  std::string output_dir;
  std::vector<double> principal_point_su = {lvt::photogrammetry::kSelspotCentreSu,
                                            lvt::photogrammetry::kSelspotCentreSu};
};

std::vector<lvt::calibration::PlotterSample> PlotterSamples(const lvt::io::CalibrationData& data,
                                                            int unit_id) {
  std::vector<lvt::calibration::PlotterSample> samples;
  for (const auto& o : data.plotter) {
    if (o.unit_id != unit_id) continue;
    samples.push_back({o.distance_index, o.nominal_distance_m, o.target_m, o.image_su});
  }
  return samples;
}

lvt::io::ResidualStatistics Statistics(const lvt::calibration::InternalValidation& v) {
  return {v.used, v.rms_su, v.max_su, v.std_su};
}

// The thesis validated its table on plotter positions it had not been built from (4.2.1:
// random positions, averaged samples). The data file has only the grid, so the same idea is
// applied as a hold-out: a table built from the nodes with (i + j) even is validated on the
// nodes with (i + j) odd, which lie between the fitted ones in the image.
lvt::io::ResidualStatistics HoldOutValidation(
    const std::vector<lvt::io::PlotterObservation>& rows,
    int unit_id,
    const lvt::calibration::InternalCalibrationOptions& options) {
  std::vector<lvt::calibration::PlotterSample> fit;
  std::vector<Eigen::Vector3d> check_points_m;
  std::vector<Eigen::Vector2d> check_raw_su;
  for (const auto& o : rows) {
    if (o.unit_id != unit_id) continue;
    if ((o.node_i + o.node_j) % 2 == 0) {
      fit.push_back({o.distance_index, o.nominal_distance_m, o.target_m, o.image_su});
    } else {
      check_points_m.emplace_back(o.target_m.x(), o.target_m.y(), o.nominal_distance_m);
      check_raw_su.push_back(o.image_su);
    }
  }
  const lvt::calibration::InternalCalibrationResult half =
      lvt::calibration::CalibrateInternal(fit, options);
  if (!half.usable()) return {};
  return Statistics(lvt::calibration::ValidateInternal(half, check_points_m, check_raw_su));
}

void PrintStatistics(const char* what, const lvt::io::ResidualStatistics& s) {
  std::cout << "    " << what << ": rms " << s.rms_su << " SU, max " << s.max_su << " SU, std "
            << s.std_su << " SU over " << s.used << " points\n";
}

int RunInternal(const InternalArgs& args) {
  const lvt::io::CalibrationDataResult read = lvt::io::ReadCalibrationData(args.input);
  if (!read.usable()) {
    std::cerr << "lvt calib internal: " << read.status.ToString() << "\n";
    return 2;
  }
  const lvt::io::CalibrationData& data = read.data;
  if (data.plotter.empty()) {
    std::cerr << "lvt calib internal: " << args.input << ": no [plotter] observations\n";
    return 2;
  }
  if (args.output.empty() == args.output_dir.empty()) {
    std::cerr << "lvt calib internal: give exactly one of --output FILE (one unit) or "
                 "--output-dir DIR (unit<ID>-internal.json per unit)\n";
    return 2;
  }
  std::vector<const lvt::io::UnitInfo*> units;
  for (const auto& u : data.units) {
    if (args.unit != 0 && u.unit_id != args.unit) continue;
    const bool has_rows = std::any_of(data.plotter.begin(), data.plotter.end(), [&](const auto& o) {
      return o.unit_id == u.unit_id;
    });
    if (has_rows) units.push_back(&u);
  }
  if (units.empty()) {
    std::cerr << "lvt calib internal: " << args.input << ": no [plotter] rows for "
              << (args.unit != 0 ? "unit " + std::to_string(args.unit) : std::string("any unit"))
              << "\n";
    return 2;
  }
  if (!args.output.empty() && units.size() != 1) {
    std::cerr << "lvt calib internal: " << args.input << " has plotter rows of " << units.size()
              << " units: choose one with --unit N or use --output-dir\n";
    return 2;
  }
  lvt::calibration::InternalCalibrationOptions options;
  options.principal_point_su =
      Eigen::Vector2d(args.principal_point_su[0], args.principal_point_su[1]);
  if (!args.output_dir.empty()) std::filesystem::create_directories(args.output_dir);
  int failures = 0;
  for (const lvt::io::UnitInfo* u : units) {
    const auto samples = PlotterSamples(data, u->unit_id);
    const lvt::calibration::InternalCalibrationResult r =
        lvt::calibration::CalibrateInternal(samples, options);
    if (!r.usable()) {
      std::cerr << "lvt calib internal: " << args.input << ": unit " << u->unit_id
                << ": no usable calibration: " << r.reason << "\n";
      ++failures;
      continue;
    }
    lvt::io::InternalCalibrationFile file;
    file.unit_id = u->unit_id;
    file.camera = u->camera;
    file.source = args.input;
    file.principal_distance_su = r.principal_distance_su;
    file.principal_point_su = r.principal_point_su;
    file.centre_in_plotter_m = r.centre_in_plotter_m;
    file.ray_convergence_rms_m = r.ray_convergence_rms_m;
    file.rays = r.rays;
    file.table = r.table;
    std::vector<Eigen::Vector3d> points_m;
    std::vector<Eigen::Vector2d> raw_su;
    for (const auto& s : samples) {
      points_m.emplace_back(s.target_m.x(), s.target_m.y(), s.distance_m);
      raw_su.push_back(s.raw_su);
    }
    file.fit = Statistics(lvt::calibration::ValidateInternal(r, points_m, raw_su));
    file.validation = HoldOutValidation(data.plotter, u->unit_id, options);
    const std::filesystem::path path =
        args.output.empty() ? std::filesystem::path(args.output_dir) /
                                  ("unit" + std::to_string(u->unit_id) + "-internal.json")
                            : std::filesystem::path(args.output);
    const lvt::io::IoStatus written = lvt::io::WriteInternalCalibration(file, path);
    if (!written.ok) {
      std::cerr << "lvt calib internal: " << written.ToString() << "\n";
      return 2;
    }
    std::cout << "unit " << u->unit_id << ": d " << r.principal_distance_su << " SU, centre ("
              << r.centre_in_plotter_m.transpose() << ") m in the plotter frame, " << r.rays
              << " rays meeting to " << r.ray_convergence_rms_m * 1e3 << " mm rms, "
              << r.valid_nodes << " valid nodes -> " << path.string() << "\n";
    PrintStatistics("fit (all plotter samples)", file.fit);
    PrintStatistics("validation (hold-out: odd nodes vs table from even)", file.validation);
  }
  return failures == 0 ? 0 : 2;
}

// ---------------------------------------------------------------------------------------------
// lvt calib lvt

struct LvtArgs {
  std::string input;
  std::string output_dir = ".";
  std::vector<std::string> internal;
  double principal_distance_su = 0.0;
  std::vector<double> principal_point_su = {lvt::photogrammetry::kSelspotCentreSu,
                                            lvt::photogrammetry::kSelspotCentreSu};
  int reference_placement = 0;
  double image_sigma_su = 0.0;
  std::string harmonic = "auto";
  bool no_refine_structure = false;
  int harmonic_cycles = 1;
  std::vector<std::string> structure_distances;  // "A,B,D": marker ids A, B, distance D in m
};

// How one unit's raw SU become normalised image coordinates before the solve.
struct UnitImageModel {
  lvt::photogrammetry::CameraIntrinsics intrinsics;
  const lvt::photogrammetry::InternalCorrectionTable* table = nullptr;  // null: uncorrected
  std::string internal_file;
  std::map<lvt::photogrammetry::CorrectionStatus, int> rejected;
  int rejected_total = 0;
};

int RunLvt(const LvtArgs& args) {
  const bool corrected = !args.internal.empty();
  if (corrected == (args.principal_distance_su != 0.0)) {
    std::cerr << "lvt calib lvt: give either --internal FILE... (each unit's internal "
                 "calibration) or --principal-distance-su D (no correction), not both or none\n";
    return 2;
  }
  if (!corrected && !(args.principal_distance_su > 0.0)) {
    std::cerr << "lvt calib lvt: --principal-distance-su must be positive\n";
    return 2;
  }
  std::map<int, lvt::io::InternalCalibrationFile> internal_by_unit;
  std::map<int, std::string> internal_path;
  for (const std::string& path : args.internal) {
    lvt::io::InternalCalibrationFileResult r = lvt::io::ReadInternalCalibration(path);
    if (!r.usable()) {
      std::cerr << "lvt calib lvt: " << r.status.ToString() << "\n";
      return 2;
    }
    const int id = r.data.unit_id;
    if (internal_by_unit.count(id) != 0) {
      std::cerr << "lvt calib lvt: " << path << ": unit " << id << " already given by "
                << internal_path[id] << "\n";
      return 2;
    }
    internal_path[id] = path;
    internal_by_unit.emplace(id, std::move(r.data));
  }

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
  // Imaging model per unit with [lvt] rows; the rows themselves go through the one mapping
  // to the solver's problem (calibration/lvt_problem_builder.h).
  lvt::calibration::LvtProblemInput input;
  for (const auto& m : data.structure) input.structure_m[m.marker_id] = m.position_m;
  input.table_steps_per_rev = data.metadata.table_steps_per_rev;
  input.reference_placement = args.reference_placement;
  std::map<int, UnitImageModel> model_by_unit;
  for (const auto& u : data.units) {
    const bool observed = std::any_of(
        data.lvt.begin(), data.lvt.end(), [&](const auto& o) { return o.unit_id == u.unit_id; });
    if (!observed) continue;
    UnitImageModel model;
    if (corrected) {
      const auto it = internal_by_unit.find(u.unit_id);
      if (it == internal_by_unit.end()) {
        std::cerr << "lvt calib lvt: " << args.input << ": unit " << u.unit_id
                  << " has [lvt] rows but no --internal file for it\n";
        return 2;
      }
      model.intrinsics = it->second.Intrinsics();
      model.table = &it->second.table;
      model.internal_file = internal_path[u.unit_id];
    } else {
      model.intrinsics = {args.principal_distance_su,
                          Eigen::Vector2d(args.principal_point_su[0], args.principal_point_su[1])};
    }
    input.units.push_back({u.unit_id, u.encoder_counts_per_rev, model.intrinsics, model.table});
    model_by_unit.emplace(u.unit_id, std::move(model));
  }
  for (const auto& [id, path] : internal_path) {
    if (model_by_unit.count(id) == 0) {
      std::cerr << "lvt calib lvt: warning: " << path << ": unit " << id << " has no [lvt] rows in "
                << args.input << "; ignored\n";
    }
  }
  std::vector<lvt::calibration::LvtImageRow> rows;
  rows.reserve(data.lvt.size());
  for (const auto& o : data.lvt) {
    rows.push_back(
        {o.unit_id, o.placement, o.table_step, o.encoder_count, o.marker_id, o.image_su});
  }
  // Measured distances: the file's [structure_distances], then --structure-distance.
  for (const lvt::io::StructureDistance& d : data.structure_distances)
    input.measured_distances.push_back({d.marker_a, d.marker_b, d.distance_m, d.std_m});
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
      return 2;
    }
    input.measured_distances.push_back({a, b, d});
  }
  lvt::calibration::LvtProblemBuild build = lvt::calibration::BuildLvtProblem(input, rows);
  if (!build.usable()) {
    std::cerr << "lvt calib lvt: " << args.input << ": " << build.error << "\n";
    return 2;
  }
  const lvt::calibration::LvtProblem& problem = build.problem;
  std::vector<UnitImageModel> models;
  for (int id : build.unit_ids) {
    UnitImageModel m = std::move(model_by_unit.at(id));
    m.rejected = build.rejected[id];
    m.rejected_total = build.rejected_total[id];
    models.push_back(std::move(m));
  }
  std::map<int, int> unit_index;
  for (size_t i = 0; i < build.unit_ids.size(); ++i)
    unit_index[build.unit_ids[i]] = static_cast<int>(i);

  for (size_t i = 0; i < models.size(); ++i) {
    const UnitImageModel& m = models[i];
    std::cout << "unit " << problem.units[i].unit_id << ": d " << m.intrinsics.principal_distance_su
              << " SU, u_p (" << m.intrinsics.principal_point_su.transpose() << ") SU, "
              << (m.table != nullptr ? "correction table " + m.internal_file
                                     : std::string("no internal correction"));
    if (m.table != nullptr) {
      std::cout << ", " << m.rejected_total << " observations rejected by the table";
      for (const auto& [status, count] : m.rejected)
        std::cout << " (" << lvt::photogrammetry::ToString(status) << ": " << count << ")";
    }
    std::cout << "\n";
  }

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
  const lvt::calibration::LvtCalibrationResult r = lvt::calibration::CalibrateLvt(problem, options);

  std::filesystem::create_directories(args.output_dir);
  json report;
  report["input"] = args.input;
  report["internal_correction"] = corrected;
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
  // The structure as the solve used it: refined from the camera data (4.2.2) unless switched
  // off, in the frame where the given markers fit it best (docs/calibration.md).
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
  report["structure"] = {{"refined", r.structure.refined},
                         {"scale_from_measured_distances", r.structure.scale_from_distances},
                         {"measured_distances", distances},
                         {"markers", structure},
                         {"max_change_m", r.structure.max_change_m},
                         {"rms_change_m", r.structure.rms_change_m},
                         {"table_axis_direction", VectorJson(r.structure.table_axis.direction)},
                         {"table_axis_point_m", VectorJson(r.structure.table_axis.point_m)}};
  WriteJson((std::filesystem::path(args.output_dir) / "lvt-calibration-report.json").string(),
            report);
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
  if (!r.usable()) {
    std::cerr << "lvt calib lvt: calibration rejected: " << r.reason << "\n";
    return 2;
  }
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
      return 2;
    }
    std::cout << "  unit " << u.unit_id << ": rms " << u.rms_su << " SU, gamma "
              << u.model.gamma_rad << " rad -> " << path.string() << "\n";
  }
  return 0;
}

using lvt::runtime::IntegerIn;
using lvt::runtime::NumberIn;

// u_p, v_p of a SELSPOT unit: on the 12-bit detector (4.2.1 holds it at the centre, 2048).
CLI::Validator PixelOnDetector() {
  return NumberIn(0.0, 4095.0, "give u_p v_p in SU on the detector, e.g. 2048 2048");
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

std::function<int()> SetupCalib(CLI::App& app) {
  app.description("offline calibration: 6-DOF resection, DLT, internal, LVT (docs/calibration.md)");
  app.require_subcommand(1);
  struct Args {
    std::string input;
    std::string output;
    std::string handedness = "auto";
    InternalArgs internal;
    LvtArgs lvt;
  };
  auto args = std::make_shared<Args>();
  CLI::App* resect = app.add_subcommand("resect", "6-DOF camera pose from control points (4.2.2)");
  resect
      ->add_option("--input", args->input, "CSV with header x,y,z,u,v (m; normalised u' = ubar/d)")
      ->required();
  resect->add_option("--output", args->output, "JSON out: M, x_oc, rms_residual")->required();
  resect
      ->add_option("--handedness", args->handedness, "auto | proper | improper (through a mirror)")
      ->check(CLI::IsMember({"auto", "proper", "improper"}));
  CLI::App* dlt = app.add_subcommand("dlt", "11-parameter DLT (4.1)");
  dlt->add_option("--input", args->input, "CSV with header x,y,z,u,v (image units)")->required();
  dlt->add_option("--output", args->output, "JSON out: L (L1..L11, L12 = 1), rms_residual")
      ->required();
  CLI::App* internal = app.add_subcommand(
      "internal", "principal distance and 51 x 51 correction table from the X-Y plotter (4.2.1)");
  internal
      ->add_option(
          "--input", args->internal.input, "calibration-data file with a [plotter] section")
      ->required();
  internal->add_option("--unit", args->internal.unit, "unit id (default: every unit)")
      ->check(IntegerIn(1, 65535, "give a unit_id of the file's [units]"));
  internal->add_option("--output", args->internal.output, "unit<ID>-internal.json (one unit)");
  internal->add_option(
      "--output-dir", args->internal.output_dir, "folder for unit<ID>-internal.json per unit");
  internal->add_option("--principal-point-su", args->internal.principal_point_su, "u_p v_p in SU")
      ->expected(2)
      ->check(PixelOnDetector());
  CLI::App* lvt_cmd =
      app.add_subcommand("lvt", "camera-to-mirror and global-to-mirror transforms (5.3)");
  lvt_cmd
      ->add_option("--input", args->lvt.input, "calibration-data file (docs/calibration-data.md)")
      ->required();
  lvt_cmd->add_option(
      "--output-dir", args->lvt.output_dir, "where unit<ID>-lvt.json and the report go");
  lvt_cmd->add_option("--internal",
                      args->lvt.internal,
                      "unit<ID>-internal.json of every unit (correction table, d, u_p)");
  lvt_cmd
      ->add_option("--principal-distance-su",
                   args->lvt.principal_distance_su,
                   "instead of --internal: one d in SU for all units, no correction")
      ->check(NumberIn(0.0,
                       1e7,
                       "give the principal distance in SU, e.g. 7643 for SELSPOT, or use "
                       "--internal",
                       true));
  lvt_cmd
      ->add_option("--principal-point-su",
                   args->lvt.principal_point_su,
                   "with --principal-distance-su: u_p v_p in SU")
      ->expected(2)
      ->check(PixelOnDetector());
  lvt_cmd
      ->add_option("--reference-placement",
                   args->lvt.reference_placement,
                   "placement whose structure frame is the global frame")
      ->check(IntegerIn(0, 9999, "give a placement of the file's [lvt] rows"));
  lvt_cmd
      ->add_option("--image-sigma-su",
                   args->lvt.image_sigma_su,
                   "image noise for the covariance (default: from the residuals)")
      ->check(NumberIn(0.0,
                       4096.0,
                       "give the image noise in SU, e.g. 0.5, or 0 to take it from the "
                       "residuals"));
  lvt_cmd->add_option("--harmonic", args->lvt.harmonic, "encoder harmonic: auto | on | off")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  lvt_cmd
      ->add_option("--harmonic-cycles",
                   args->lvt.harmonic_cycles,
                   "cycles per revolution of the encoder error harmonic (default 1)")
      ->check(IntegerIn(1, 64, "give the cycles per revolution, e.g. 2 for the virtual lab"));
  lvt_cmd->add_flag("--no-refine-structure",
                    args->lvt.no_refine_structure,
                    "hold the structure at the file's [structure] geometry (default: refine it)");
  lvt_cmd
      ->add_option("--structure-distance",
                   args->lvt.structure_distances,
                   "A,B,D: measured distance D (m) between markers A and B; repeat; fixes "
                   "the scale of the refined structure instead of the nominal size")
      ->check(StructureDistanceOption());
  return [args, resect, dlt, internal, lvt_cmd] {
    if (resect->parsed()) return RunResect(args->input, args->output, args->handedness);
    if (dlt->parsed()) return RunDlt(args->input, args->output);
    if (internal->parsed()) return RunInternal(args->internal);
    if (lvt_cmd->parsed()) return RunLvt(args->lvt);
    return 1;
  };
}

}  // namespace

LVT_REGISTER_COMMAND(calib, SetupCalib);
