// `lvt calib resect|dlt|internal|lvt`: offline calibration from files (docs/calibration.md).
// The mathematics is lvt::calibration; these files only read CSV / calibration-data / unit
// calibration files (lvt::io) and write JSON, so the library stays free of I/O. This one
// registers the command and runs resect, dlt and internal; `lvt calib lvt` is
// cmd_calib_lvt.cpp.
#include "cmd_calib.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "calibration/dlt.h"
#include "calibration/intensity_calibration.h"
#include "calibration/internal_calibration.h"
#include "calibration/resection.h"
#include "command_registry.h"
#include "io/calibration_data.h"
#include "io/csv.h"
#include "io/eigen_json.h"
#include "io/unit_calibration.h"
#include "photogrammetry/camera_model.h"
#include "runtime/number_option.h"

namespace lvt::cli::calib {

using lvt::runtime::IntegerIn;
using lvt::runtime::NumberIn;

void WriteJson(const std::string& path, const nlohmann::json& j) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

CLI::Validator PixelOnDetector() {
  return NumberIn(0.0, 4095.0, "give u_p v_p in SU on the detector, e.g. 2048 2048");
}

namespace {

using nlohmann::json;

using lvt::io::MatrixJson;
using lvt::io::VectorJson;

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

// A validation over the whole field beside the same restricted to the interior: points whose
// raw image is at least 250 SU from every detector edge, as 4.2.1 reports its figures
// ("aside from a field of view border of 250 camera units").
struct FieldValidation {
  lvt::calibration::InternalValidation whole;
  lvt::calibration::InternalValidation interior;
};

FieldValidation Validate(const lvt::calibration::InternalCalibrationResult& calibration,
                         const std::vector<Eigen::Vector3d>& points_m,
                         const std::vector<Eigen::Vector2d>& raw_su) {
  return {lvt::calibration::ValidateInternal(calibration, points_m, raw_su),
          lvt::calibration::ValidateInternal(
              calibration, points_m, raw_su, lvt::calibration::kThesisValidationBorderSu)};
}

// The thesis validated its table on plotter positions it had not been built from (4.2.1:
// random positions, averaged samples). The data file has only the grid, so the same idea is
// applied as a hold-out: a table built from the nodes with (i + j) even is validated on the
// nodes with (i + j) odd, which lie between the fitted ones in the image.
FieldValidation HoldOutValidation(const std::vector<lvt::io::PlotterObservation>& rows,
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
  return Validate(half, check_points_m, check_raw_su);
}

// Statistics of the norm of the 2D difference; "per axis" is rms / sqrt(2), the standard
// deviation of one coordinate's difference when the mean difference is near zero (the table
// removes the mean). docs/calibration.md says how they compare with the thesis' figures.
void PrintStatistics(const char* what, const lvt::calibration::InternalValidation& s) {
  std::cout << "    " << what << ": rms " << s.rms_su << " SU, mean " << s.mean_su << " SU, max "
            << s.max_su << " SU, std " << s.std_su << " SU, per axis " << s.rms_su / std::sqrt(2.0)
            << " SU over " << s.used << " points\n";
}

void PrintStatistics(const char* what, const FieldValidation& v) {
  PrintStatistics(what, v.whole);
  PrintStatistics("  interior (>= 250 SU from every edge, as 4.2.1)", v.interior);
}

// The unit's intensity run ([plotter_filter], 3.3.1) as the table's readings: one position per
// grid node.
std::vector<lvt::calibration::IntensityRunReading> IntensityReadings(
    const lvt::io::CalibrationData& data, int unit_id) {
  std::vector<lvt::calibration::IntensityRunReading> readings;
  for (const auto& o : data.plotter_filter) {
    if (o.unit_id != unit_id) continue;
    readings.push_back({lvt::calibration::IntensityRunPosition(o.node_i, o.node_j),
                        o.transmission,
                        o.image_su,
                        o.intensity});
  }
  return readings;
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
    const FieldValidation fit = Validate(r, points_m, raw_su);
    const FieldValidation validation = HoldOutValidation(data.plotter, u->unit_id, options);
    file.fit = Statistics(fit.whole);
    file.validation = Statistics(validation.whole);
    const auto readings = IntensityReadings(data, u->unit_id);
    std::optional<lvt::calibration::IntensityCalibrationResult> intensity;
    if (!readings.empty()) {
      intensity = lvt::calibration::CalibrateIntensityBias(readings);
      if (intensity->ok) {
        file.intensity_table = intensity->table;
        file.intensity_fit = {intensity->positions,
                              intensity->readings,
                              intensity->shift_rms_su,
                              intensity->residual_rms_su};
      } else {
        std::cerr << "lvt calib internal: " << args.input << ": unit " << u->unit_id
                  << ": no intensity correction: " << intensity->reason << "\n";
      }
    }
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
    PrintStatistics("fit (all plotter samples)", fit);
    PrintStatistics("validation (hold-out: odd nodes vs table from even)", validation);
    if (intensity && intensity->ok) {
      std::cout << "    intensity bias (3.3.1): " << intensity->positions << " positions, "
                << intensity->readings << " filtered readings: shift rms "
                << intensity->shift_rms_su << " SU (max " << intensity->shift_max_su
                << "), after the table " << intensity->residual_rms_su << " SU (max "
                << intensity->residual_max_su << ")\n";
    } else if (readings.empty()) {
      std::cout << "    intensity bias (3.3.1): no [plotter_filter] rows, not corrected\n";
    }
  }
  return failures == 0 ? 0 : 2;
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
  CLI::App* lvt_cmd = AddLvtCommand(app, args->lvt);
  return [args, resect, dlt, internal, lvt_cmd] {
    if (resect->parsed()) return RunResect(args->input, args->output, args->handedness);
    if (dlt->parsed()) return RunDlt(args->input, args->output);
    if (internal->parsed()) return RunInternal(args->internal);
    if (lvt_cmd->parsed()) return RunLvt(args->lvt);
    return 1;
  };
}

}  // namespace
}  // namespace lvt::cli::calib

LVT_REGISTER_COMMAND(calib, lvt::cli::calib::SetupCalib);
