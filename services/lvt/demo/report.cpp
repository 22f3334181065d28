#include "demo/report.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>

#include "calibration/lvt_calibration.h"
#include "demo/live_monitor.h"
#include "demo/scoring.h"
#include "demo/static_map.h"

namespace lvt::demo {
namespace {

using evaluation::Stats;
using evaluation::Summarise;
using nlohmann::json;

// Thesis 6.2.2 ("Test of Calibration"), the structure at 42 floor positions over about
// 7.3 m x 3 m: "approximate mean static absolute position error of 10 millimeters" and
// orientation errors with "an approximate combined mean error over the tested range of
// 0.6 degrees". The thesis reports no tracking figures for moving subjects.
constexpr const char* kThesisPosition = "~10";
constexpr const char* kThesisOrientation = "~0.6";

json Fraction(int part, int whole) {
  return whole > 0 ? json(static_cast<double>(part) / whole) : json(0.0);
}

json RatioOfMeans(const Stats& a, const Stats& b) {
  return a.n > 0 && b.n > 0 && b.mean > 0 ? json(a.mean / b.mean) : json(nullptr);
}

// The 3.3.1 intensity tables: applied or not, and how well each reproduced its filter run.
json IntensityJson(const StaticCalibration& calibration) {
  json units = json::object();
  for (const auto& [id, m] : calibration.units) {
    if (!m.intensity.ok) continue;
    units[std::to_string(id)] = {{"positions", m.intensity.positions},
                                 {"readings", m.intensity.readings},
                                 {"shift_rms_su", m.intensity.shift_rms_su},
                                 {"residual_rms_su", m.intensity.residual_rms_su}};
  }
  return {{"applied", calibration.intensity_correction && !units.empty()}, {"units", units}};
}

json CalibrationJson(const StaticCalibration& calibration,
                     const std::vector<UnitParameterErrors>& unit_errors) {
  const calibration::LvtCalibrationResult& lvt = calibration.lvt;
  json units = json::array();
  for (const UnitParameterErrors& u : unit_errors) {
    units.push_back({{"unit_id", u.unit_id},
                     {"rms_su", u.rms_su},
                     {"principal_distance_su", u.principal_distance_su},
                     {"internal_residual_rms_su", u.internal_residual_rms_su},
                     {"M_cm_error_deg", u.M_cm_error_deg},
                     {"x_cm_error_mm", u.x_cm_error_mm},
                     {"M_om_error_deg", u.M_om_error_deg},
                     {"x_om_error_mm", u.x_om_error_mm},
                     {"gamma_error_deg", u.gamma_error_deg}});
  }
  return {{"verdict", calibration::ToString(lvt.verdict)},
          {"usable", lvt.usable()},
          {"rms_su", lvt.rms_su},
          {"reason", lvt.reason},
          {"observations", lvt.num_observations},
          {"outliers", lvt.num_outliers},
          {"internal_correction", true},
          {"intensity_correction", IntensityJson(calibration)},
          {"units", units}};
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// The figures the thesis gives for its floor-referenced map (6.2.2, figures 6.6-6.11).
struct FloorFigures {
  Stats position_mm, orientation_deg;
  Eigen::Vector3d mean_abs_axis_mm = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d mean_abs_axis_deg = Eigen::Vector3d::Constant(std::nan(""));
};

FloorFigures Figures(const evaluation::FloorScore& score) {
  FloorFigures f;
  if (!score.usable) return f;
  std::vector<double> position, orientation;
  Eigen::Vector3d sum_mm = Eigen::Vector3d::Zero(), sum_deg = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < score.position_error_m.size(); ++i) {
    position.push_back(1000.0 * score.position_error_m[i].norm());
    orientation.push_back(kRadToDeg * score.orientation_error_angle_rad[i]);
    sum_mm += 1000.0 * score.position_error_m[i].cwiseAbs();
    sum_deg += kRadToDeg * score.orientation_error_rad[i].cwiseAbs();
  }
  f.position_mm = Summarise(position);
  f.orientation_deg = Summarise(orientation);
  if (!position.empty()) {
    f.mean_abs_axis_mm = sum_mm / static_cast<double>(position.size());
    f.mean_abs_axis_deg = sum_deg / static_cast<double>(position.size());
  }
  return f;
}

json FloorScoreJson(const evaluation::FloorScore& score) {
  if (!score.usable) return nullptr;
  const FloorFigures f = Figures(score);
  const auto axes = [](const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  return {{"placements_scored", f.position_mm.n},
          {"reference_adjustment_deg",
           {{"about_z", kRadToDeg * score.adjustment_z_rad},
            {"about_y", kRadToDeg * score.adjustment_y_rad}}},
          {"position_error_mm", StatsJson(f.position_mm)},
          {"position_error_mean_abs_xyz_mm", axes(f.mean_abs_axis_mm)},
          {"orientation_error_deg", StatsJson(f.orientation_deg)},
          {"orientation_error_mean_abs_alpha_beta_gamma_deg", axes(f.mean_abs_axis_deg)}};
}

void AddStaticMap(const StaticMapResult& map, json& report) {
  report["frames"] = map.frames_per_unit;
  report["static_positions"] = map.positions;
  report["markers_expected"] = map.markers_expected;
  report["markers_triangulated"] = map.markers_triangulated;
  report["markers_triangulated_fraction"] =
      Fraction(map.markers_triangulated, map.markers_expected);
  report["rays_refused_by_correction_table"] = map.ray_failures;
  report["error_mm"] = StatsJson(Summarise(map.error_mm));
  report["error_mm_true_calibration"] = StatsJson(Summarise(map.error_true_mm));
  report["error_mm_no_reflection"] = StatsJson(Summarise(map.error_clean_mm));
  report["error_mm_no_reflection_true_calibration"] = StatsJson(Summarise(map.error_true_clean_mm));
  report["markers_left_out_by_body"] = map.markers_left_out_by_body;
  report["markers_left_out_by_body_reflected"] = map.markers_left_out_reflected;
  report["markers_reflection_corrected"] = map.markers_reflection_corrected;
  const auto pose_counts = [](const PoseCounts& p) {
    return nlohmann::json{
        {"valid", p.valid},
        {"invalid", p.invalid()},
        {"invalid_no_pose", p.no_pose},
        {"invalid_inconsistent", p.inconsistent},
        {"invalid_not_determined", p.not_determined},
        {"valid_beyond_3_sigma", p.beyond_3_sigma},
        {"position_error_in_stated_sigmas", StatsJson(Summarise(p.position_sigmas))}};
  };
  report["poses"] = pose_counts(map.estimated_poses);
  report["poses_true_calibration"] = pose_counts(map.true_poses);
  report["body_position_error_mm"] = StatsJson(Summarise(map.body_position_mm));
  report["body_orientation_error_deg"] = StatsJson(Summarise(map.body_orientation_deg));
  report["body_position_error_mm_no_reflection"] = StatsJson(Summarise(map.body_position_clean_mm));
  report["body_orientation_error_deg_no_reflection"] =
      StatsJson(Summarise(map.body_orientation_clean_deg));
  report["body_position_error_mm_true_calibration"] =
      StatsJson(Summarise(map.body_position_true_mm));
  report["body_orientation_error_deg_true_calibration"] =
      StatsJson(Summarise(map.body_orientation_true_deg));
  report["thesis_scoring"] = {
      {"method",
       "6.2.2: structure poses against their floor placements (square, levelled, floor height), "
       "relative to the position nearest figure 6.4's location 11, after a reference-orientation "
       "adjustment about global Z and Y; no simulator truth"},
      {"reference_position_m", {map.floor_reference_m.x(), map.floor_reference_m.y()}},
      {"estimated_calibration", FloorScoreJson(map.floor_score)},
      {"true_calibration", FloorScoreJson(map.floor_score_true)},
      {"estimated_calibration_positions_free_of_reflections",
       FloorScoreJson(map.floor_score_clean)}};
}

void AddMarkerCounts(const MarkerCounts& c, json& r) {
  r["markers_visible_to_two_units"] = c.visible_to_two;
  r["markers_tracked_of_those"] = c.tracked;
  r["markers_tracked_fraction"] = Fraction(c.tracked, c.visible_to_two);
  r["markers_visible_to_two_units_no_reflection"] = c.visible_to_two_no_reflection;
  r["markers_tracked_fraction_no_reflection"] =
      Fraction(c.tracked_no_reflection, c.visible_to_two_no_reflection);
  r["markers_tracked_fraction_no_reflection_true_calibration"] =
      Fraction(c.tracked_no_reflection_true_calibration, c.visible_to_two_no_reflection);
  r["markers_not_tracked"] = {{"no_solution_for_instant", c.missed_no_solution},
                              {"reflection_reached_them", c.missed_reflection_reached}};
  for (const auto& [why, n] : c.missed_by_verdict) r["markers_not_tracked"][why] = n;
}

json MirrorsJson(const std::vector<MirrorScore>& mirrors) {
  json out = json::array();
  for (const MirrorScore& m : mirrors) {
    out.push_back({{"unit_id", m.unit_id},
                   {"frames", m.frames},
                   {"frames_all_tracked_markers_in_view", m.frames_all_tracked_in_view},
                   {"frames_some_tracked_marker_seen", m.frames_some_tracked_seen},
                   {"in_view_fraction", Fraction(m.frames_all_tracked_in_view, m.frames)},
                   {"peak_speed_rad_s", m.peak_speed_rad_s},
                   {"peak_accel_rad_s2", m.peak_accel_rad_s2}});
  }
  return out;
}

// A figure for the table; "-" where there is none.
std::string Figure(double x, int digits) { return std::isfinite(x) ? Fixed(x, digits) : "-"; }

struct Row {
  std::string label;
  std::string estimated;
  std::string true_calibration = "-";
  std::string thesis = "-";
};

void PrintTable(const std::string& title, const std::vector<Row>& rows) {
  constexpr int kLabel = 50, kColumn = 13;
  std::cout << std::left << std::setw(kLabel) << title << std::right << std::setw(kColumn)
            << "estimated" << std::setw(kColumn) << "true calib." << std::setw(kColumn)
            << "thesis 6.2.2"
            << "\n";
  for (const Row& r : rows) {
    std::cout << "  " << std::left << std::setw(kLabel - 2) << r.label << std::right
              << std::setw(kColumn) << r.estimated << std::setw(kColumn) << r.true_calibration
              << std::setw(kColumn) << r.thesis << "\n";
  }
}

}  // namespace

std::string Fixed(double x, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << x;
  return out.str();
}

std::string Stopwatch::Elapsed() const {
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  return Fixed(s, 1) + " s";
}

json StatsJson(const Stats& s) {
  auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  return {{"n", s.n},
          {"mean", num(s.mean)},
          {"median", num(s.median)},
          {"p50", num(s.median)},
          {"p95", num(s.p95)},
          {"p99", num(s.p99)},
          {"max", num(s.max)}};
}

json StaticReport(const StaticReportFacts& facts,
                  const StaticCalibration& calibration,
                  const std::vector<UnitParameterErrors>& unit_errors,
                  const StaticMapResult* map) {
  json report;
  report["lab"] = facts.lab_name;
  report["scenario"] = "static";
  report["seed"] = facts.seed;
  report["units"] = static_cast<int>(calibration.units.size());
  report["calibration"] = CalibrationJson(calibration, unit_errors);
  // The map runs in process; through the services it is `lvt calibrate` + `lvt verify`.
  report["in_process"] = true;
  report["through_the_services"] = "lvt calibrate, then lvt verify (docs/calibrator.md)";
  report["frames_per_position"] = facts.frames_per_position;
  report["floor_mat"] = facts.floor_mat;
  report["calibration_method"] = facts.thesis_calibration ? "thesis" : "full";
  report["effects_switched_off"] = facts.without_effects;
  if (map != nullptr) AddStaticMap(*map, report);
  return report;
}

// recording, recording_messages and recording_lost (per topic), recording_ok: from the
// recorder's own summary, so the report says what the file holds, not what was published.
void AddRecording(const LiveReportFacts& facts, json& r) {
  r["recording"] = facts.recording.empty() ? json(nullptr) : json(facts.recording);
  json messages = json::object(), lost = json::object();
  const json& summary = facts.recording_summary;
  if (summary.is_object() && summary.contains("topics") && summary["topics"].is_object()) {
    for (const auto& [topic, t] : summary["topics"].items()) {
      messages[topic] = t.value("messages", 0);
      lost[topic] = t.value("lost", 0);
    }
  }
  r["recording_messages"] = messages;
  r["recording_lost"] = lost;
  r["recording_ok"] = summary.is_object() && summary.value("ok", false);
}

json LiveReport(const LiveReportFacts& facts,
                const LiveScores& scores,
                const LatencySamples& latency) {
  json r;
  r["lab"] = facts.lab_name;
  r["scenario"] = facts.scenario;
  r["run_folder"] = facts.run_folder;
  r["frames"] = scores.truth_frames;
  r["truth_frames"] = scores.truth_frames;
  r["solutions"] = scores.solutions;
  r["solutions_true_calibration"] = scores.solutions_true_calibration;
  r["camera_frames"] = facts.camera_frames;
  r["units"] = facts.units;
  AddMarkerCounts(scores.markers, r);
  r["poses_valid"] = scores.poses_valid;
  r["poses_withheld"] = scores.poses_withheld;
  r["error_mm"] = StatsJson(scores.error_mm);
  r["error_mm_true_calibration"] = StatsJson(scores.error_mm_true);
  r["error_mm_no_reflection"] = StatsJson(scores.error_mm_no_reflection);
  r["error_mm_no_reflection_true_calibration"] = StatsJson(scores.error_mm_no_reflection_true);
  r["error_mm_every_tracked_marker"] = StatsJson(scores.error_mm_every_tracked_marker);
  r["body_position_error_mm"] = StatsJson(scores.body_position_mm);
  r["body_position_error_mm_true_calibration"] = StatsJson(scores.body_position_mm_true);
  r["body_orientation_error_deg"] = StatsJson(scores.body_orientation_deg);
  r["body_orientation_error_deg_true_calibration"] = StatsJson(scores.body_orientation_deg_true);
  r["ratio_to_true_calibration"] = {
      {"error_mean", RatioOfMeans(scores.error_mm, scores.error_mm_true)},
      {"body_position_mean", RatioOfMeans(scores.body_position_mm, scores.body_position_mm_true)},
      {"body_orientation_mean",
       RatioOfMeans(scores.body_orientation_deg, scores.body_orientation_deg_true)}};
  r["mirrors"] = MirrorsJson(scores.mirrors);
  r["latency_us"] = StatsJson(Summarise(latency.total));
  r["latency_breakdown_us"] = {
      {"exposure_end_to_camera_frame", StatsJson(Summarise(latency.to_camera_frame))},
      {"camera_frame_to_markers3d", StatsJson(Summarise(latency.to_markers3d))},
      {"markers3d_to_demo", StatsJson(Summarise(latency.to_demo))}};
  r["deadline_missed"] = facts.deadline_missed;
  AddRecording(facts, r);
  r["lvt_up_exit"] = facts.lvt_up_exit;
  r["not_built"] = facts.not_built;
  return r;
}

bool WriteReport(const json& report, const std::filesystem::path& path, std::string& error) {
  std::ofstream out(path);
  out << report.dump(2) << "\n";
  if (!out) {
    error = path.string() + ": cannot write";
    return false;
  }
  return true;
}

void PrintStaticSummary(const StaticMapResult& map,
                        const StaticCalibration& calibration,
                        const std::filesystem::path& report) {
  const Stats error = Summarise(map.error_mm), error_true = Summarise(map.error_true_mm);
  const Stats clean = Summarise(map.error_clean_mm);
  const Stats clean_true = Summarise(map.error_true_clean_mm);
  const Stats pos = Summarise(map.body_position_mm),
              pos_true = Summarise(map.body_position_true_mm);
  const Stats rot = Summarise(map.body_orientation_deg);
  const Stats rot_true = Summarise(map.body_orientation_true_deg);
  const Stats pos_clean = Summarise(map.body_position_clean_mm);
  const Stats rot_clean = Summarise(map.body_orientation_clean_deg);
  const FloorFigures floor = Figures(map.floor_score), floor_true = Figures(map.floor_score_true);
  const FloorFigures floor_clean = Figures(map.floor_score_clean);
  PrintTable(
      "static map, " + std::to_string(map.positions) + " positions (" + std::to_string(pos.n) +
          " valid poses, " + std::to_string(map.estimated_poses.invalid()) + " invalid, " +
          std::to_string(map.estimated_poses.beyond_3_sigma) + " valid beyond 3 sigma; " +
          std::to_string(map.markers_left_out_by_body) + " markers left out by the body)",
      {{"structure position error, mean (mm)",
        Figure(pos.mean, 2),
        Figure(pos_true.mean, 2),
        kThesisPosition},
       {"structure orientation error, mean (deg)",
        Figure(rot.mean, 3),
        Figure(rot_true.mean, 3),
        kThesisOrientation},
       {"  at the " + std::to_string(pos_clean.n) + " positions free of reflections (mm)",
        Figure(pos_clean.mean, 2)},
       {"  at the " + std::to_string(rot_clean.n) + " positions free of reflections (deg)",
        Figure(rot_clean.mean, 3)},
       {"  floor-referenced, as 6.2.2 scored it (mm)",
        Figure(floor.position_mm.mean, 2),
        Figure(floor_true.position_mm.mean, 2),
        kThesisPosition},
       {"  floor-referenced, as 6.2.2 scored it (deg)",
        Figure(floor.orientation_deg.mean, 3),
        Figure(floor_true.orientation_deg.mean, 3),
        kThesisOrientation},
       {"    reflection-free, " +
            std::to_string(floor_clean.position_mm.n + (floor_clean.position_mm.n > 0 ? 1 : 0)) +
            " positions (mm)",
        Figure(floor_clean.position_mm.mean, 2)},
       {"    reflection-free (deg)", Figure(floor_clean.orientation_deg.mean, 3)},
       {"3D marker error, mean (mm)", Figure(error.mean, 2), Figure(error_true.mean, 2)},
       {"3D marker error, p95 (mm)", Figure(error.p95, 2), Figure(error_true.p95, 2)},
       {"3D marker error, no reflection, mean (mm)",
        Figure(clean.mean, 2),
        Figure(clean_true.mean, 2)},
       {"3D marker error, no reflection, p95 (mm)",
        Figure(clean.p95, 2),
        Figure(clean_true.p95, 2)},
       {"markers triangulated",
        std::to_string(map.markers_triangulated) + "/" + std::to_string(map.markers_expected),
        std::to_string(map.markers_triangulated_true) + "/" +
            std::to_string(map.markers_expected)}});
  std::cout << "calibration: " << calibration::ToString(calibration.lvt.verdict) << ", rms "
            << Fixed(calibration.lvt.rms_su, 3) << " SU; thesis: the structure at 42 positions "
            << "over 7.3 m x 3 m (6.2.2)\n"
            << "report: " << report.string() << std::endl;
}

// Where the recording is, what it holds, and how to look into it.
void PrintRecording(const LiveReportFacts& facts) {
  if (facts.recording.empty()) return;
  const json& summary = facts.recording_summary;
  if (!summary.is_object()) {
    std::cout << "recording: " << facts.recording
              << " (the recorder wrote no summary: see lvt-up.log)" << std::endl;
    return;
  }
  std::cout << "recording: " << facts.recording << " (" << summary.value("messages", 0)
            << " messages, " << summary.value("lost", 0) << " lost)\n"
            << "           inspect: lvt record info " << facts.recording << "\n"
            << "           replay:  lvt replay " << facts.recording
            << " --domain N --topics CameraFrame,MirrorState\n"
            << "           retrack: lvt track " << facts.recording << " --output retracked.mcap\n"
            << "           export:  lvt export " << facts.recording
            << " --c3d walk.c3d --trc walk.trc --bodies bodies.csv" << std::endl;
}

void PrintLiveSummary(const LiveScores& s,
                      const LatencySamples& latency,
                      const LiveReportFacts& facts,
                      const std::filesystem::path& report,
                      const std::filesystem::path& logs) {
  const MarkerCounts& c = s.markers;
  const auto percent = [](int part, int whole) {
    return whole > 0 ? Fixed(100.0 * part / whole, 1) : std::string("-");
  };
  const Stats l = Summarise(latency.total);
  std::vector<Row> rows = {
      {"markers tracked, no reflection (%)",
       percent(c.tracked_no_reflection, c.visible_to_two_no_reflection),
       percent(c.tracked_no_reflection_true_calibration, c.visible_to_two_no_reflection)},
      {"markers tracked, every two-unit marker (%)", percent(c.tracked, c.visible_to_two)},
      {"3D marker error, mean (mm)", Figure(s.error_mm.mean, 2), Figure(s.error_mm_true.mean, 2)},
      {"3D marker error, no reflection, mean (mm)",
       Figure(s.error_mm_no_reflection.mean, 2),
       Figure(s.error_mm_no_reflection_true.mean, 2)},
      {"body position error, mean (mm)",
       Figure(s.body_position_mm.mean, 2),
       Figure(s.body_position_mm_true.mean, 2),
       std::string(kThesisPosition) + " static"},
      {"body orientation error, mean (deg)",
       Figure(s.body_orientation_deg.mean, 3),
       Figure(s.body_orientation_deg_true.mean, 3),
       std::string(kThesisOrientation) + " static"},
      {"latency exposure end -> Markers3D, p50 (ms)", Figure(l.median * 1e-3, 2)},
      {"latency exposure end -> Markers3D, p99 (ms)", Figure(l.p99 * 1e-3, 2)}};
  int valid = 0, withheld = 0;
  for (const auto& [name, n] : s.poses_valid) valid += n;
  for (const auto& [name, n] : s.poses_withheld) withheld += n;
  rows.push_back({"body poses withheld (valid = false) (%)", percent(withheld, valid + withheld)});
  for (const MirrorScore& m : s.mirrors) {
    rows.push_back({"mirror " + std::to_string(m.unit_id) + ": tracked markers in view (%)",
                    percent(m.frames_all_tracked_in_view, m.frames)});
  }
  PrintTable("live, " + std::to_string(s.truth_frames) + " instants scored", rows);
  std::cout << "thesis: the calibration structure, static, at 42 positions over 7.3 m x 3 m "
               "(6.2.2);\n        it gives no figures for moving subjects\n"
            << "report: " << report.string() << "\n"
            << "logs:   " << logs.string() << " (calibration.log; lvt-up.log: every service)"
            << std::endl;
  PrintRecording(facts);
}

}  // namespace lvt::demo
