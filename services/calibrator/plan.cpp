#include "plan.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "config/toml_reader.h"

namespace lvt::calibrator {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void ReadAcquire(config::TableReader table, AcquirePlan& a) {
  double scan_step_deg = a.scan_step_rad / kDeg;
  double margin_deg = a.scan_margin_rad / kDeg;
  double probe_deg = a.probe_rad / kDeg;
  // The field is about 30 deg wide (thesis 6.1.1): a wider step could pass over the structure.
  table.Number("scan_step_deg", scan_step_deg, config::Range::Closed(1.0, 25.0));
  table.Number("scan_margin_deg", margin_deg, config::Range::Closed(0.0, 30.0));
  table.Int("min_markers", a.min_markers, 1, 128);
  table.Int("frames", a.frames, 1, 1000);
  table.Number("probe_deg", probe_deg, config::Range::Closed(0.1, 10.0));
  table.Number("centred_su", a.centred_su, config::Range::Closed(1.0, 2000.0));
  table.Int("max_centring_steps", a.max_centring_steps, 0, 20);
  table.RejectUnknownKeys();
  a.scan_step_rad = scan_step_deg * kDeg;
  a.scan_margin_rad = margin_deg * kDeg;
  a.probe_rad = probe_deg * kDeg;
}

void ReadDistances(config::TableReader& root, CalibrationPlan& plan) {
  for (config::TableReader& d : root.TableArray("structure_distance", 1000)) {
    MeasuredDistance m;
    std::vector<std::int64_t> markers;
    d.IntList("markers", markers, 0, 127, 2, true);
    d.Number("distance_m", m.distance_m, config::Range::AboveZero(100.0), true);
    d.Number("std_m", m.std_m, config::Range::Closed(0.0, 1.0), true);
    d.RejectUnknownKeys();
    if (markers.size() != 2 || markers[0] == markers[1]) {
      d.Error("markers", "give two different LED ids, e.g. [101, 105]");
      continue;
    }
    m.marker_a = static_cast<int>(markers[0]);
    m.marker_b = static_cast<int>(markers[1]);
    plan.distances.push_back(m);
  }
}

}  // namespace

std::string PlanResult::ErrorText() const {
  std::ostringstream out;
  for (const config::ConfigError& e : errors) out << e.ToString() << "\n";
  return out.str();
}

PlanResult ParsePlan(const std::string& text, const std::filesystem::path& source_name) {
  PlanResult result;
  result.plan.path = source_name;
  const std::string file = source_name.string();
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    result.errors.push_back(
        {file, "", std::string(e.description()), static_cast<int>(e.source().begin.line)});
    return result;
  }
  config::ErrorSink sink{file, &result.errors};
  config::TableReader top(&root, "", sink);
  config::TableReader p = top.Table("plan", true);
  CalibrationPlan& plan = result.plan;
  p.String("name", plan.name, true);
  p.OneOf("kind", plan.kind, {"lvt", "internal", "fixed-mirror", "verify"}, true);
  p.String("description", plan.description, false, true);
  p.Int("frames_per_step", plan.frames_per_step, 1, 100000);
  p.Number("min_detected_fraction", plan.min_detected_fraction, config::Range::AboveZero(1.0));
  p.Number("settle_s", plan.settle_s, config::Range::Closed(0.0, 60.0));
  p.Number("step_timeout_s", plan.step_timeout_s, config::Range::AboveZero(3600.0));
  p.String("structure_body", plan.structure_body);
  p.Int("table_steps_per_rev", plan.table_steps_per_rev, 1, 1000000000);
  std::vector<std::int64_t> placements;
  p.IntList("placements", placements, 0, 65534, 1000, true);
  for (std::int64_t i : placements) plan.placements.push_back(static_cast<int>(i));
  p.NumberList(
      "table_angles_deg", plan.table_angles_rad, config::Range::Closed(-360, 360), 100, kDeg);
  p.NumberList(
      "mirror_offsets_deg", plan.mirror_offsets_rad, config::Range::Closed(-20, 20), 100, kDeg);
  p.StringList("publish_verdicts", plan.publish_verdicts, 2);
  double rotation_mrad = plan.max_rotation_sigma_rad * 1e3;
  double position_mm = plan.max_position_sigma_m * 1e3;
  double gamma_mrad = plan.max_gamma_sigma_rad * 1e3;
  p.Number("max_rotation_sigma_mrad", rotation_mrad, config::Range::AboveZero(1000.0));
  p.Number("max_position_sigma_mm", position_mm, config::Range::AboveZero(10000.0));
  p.Number("max_gamma_sigma_mrad", gamma_mrad, config::Range::AboveZero(1000.0));
  plan.max_rotation_sigma_rad = rotation_mrad * 1e-3;
  plan.max_position_sigma_m = position_mm * 1e-3;
  plan.max_gamma_sigma_rad = gamma_mrad * 1e-3;
  p.OneOf("harmonic", plan.harmonic, {"auto", "on", "off"});
  p.Int("harmonic_cycles", plan.harmonic_cycles, 1, 64);
  p.RejectUnknownKeys();
  for (const std::string& v : plan.publish_verdicts) {
    if (v != "good" && v != "marginal")
      p.Error("publish_verdicts", "\"" + v + "\" is no verdict: give \"good\" and/or \"marginal\"");
  }
  if (plan.kind != "lvt" && plan.kind != "verify") {
    p.Error("kind",
            "this version runs \"lvt\" and \"verify\" plans; for the internal calibration use "
            "`lvt sim calibration-data` (virtual lab) or the rig's program, then `lvt calib "
            "internal`");
  }
  if (plan.kind == "verify" &&
      (plan.table_angles_rad.size() > 1 || plan.mirror_offsets_rad.size() > 1))
    p.Error("table_angles_deg",
            "a verify plan measures the structure as placed: no table angles or mirror offsets");
  if (placements.empty()) p.Error("placements", "give at least one rig placement, e.g. [0, 1, 2]");
  // Two angles that round to one table step (or two equal offsets) would repeat observations,
  // which the calibration-data file refuses, after the whole run.
  const auto repeats = [](std::vector<double> v, double resolution) {
    for (double& x : v) x = std::round(x / resolution);
    std::sort(v.begin(), v.end());
    return std::adjacent_find(v.begin(), v.end()) != v.end();
  };
  if (repeats(plan.table_angles_rad,
              2.0 * std::numbers::pi / static_cast<double>(plan.table_steps_per_rev)))
    p.Error("table_angles_deg", "two angles fall on one table step; give each once");
  if (repeats(plan.mirror_offsets_rad, 1e-4))
    p.Error("mirror_offsets_deg", "an offset is given twice (to 0.1 mrad); give each once");
  if (plan.table_angles_rad.empty()) plan.table_angles_rad = {0.0};
  if (plan.mirror_offsets_rad.empty()) plan.mirror_offsets_rad = {0.0};
  ReadAcquire(top.Table("acquire"), plan.acquire);
  ReadDistances(top, plan);
  top.RejectUnknownKeys();
  return result;
}

PlanResult LoadPlan(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    PlanResult result;
    result.plan.path = path;
    result.errors.push_back({path.string(), "", "cannot read the plan file", 0});
    return result;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return ParsePlan(text.str(), path);
}

}  // namespace lvt::calibrator
