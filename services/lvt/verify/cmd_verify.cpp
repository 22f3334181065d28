// `lvt verify [--lab FILE] [--calibration DIR] [--positions N] [--frames N] --report FILE
// [--svg DIR]` (docs/calibrator.md, "Verification"): the test of a calibration of thesis 6.2.2
// through the live system. lvt-calibrator runs a verify plan (the structure at the positions of
// figure 6.4, the mirrors aimed and held, the live tracker's poses averaged); this command
// compares each position with the virtual lab's truth and with the same frames solved with
// the true calibration, and draws the maps of figures 6.6-6.11.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include "calibration_datum.h"
#include "command_registry.h"
#include "config/lab_config.h"
#include "evaluation/truth_fit.h"
#include "lab_session.h"
#include "observation.h"
#include "plan.h"
#include "runtime/number_option.h"
#include "sim/spec_toml.h"
#include "true_tracker.h"
#include "verify/verify_monitor.h"
#include "verify/verify_report.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct VerifyArgs {
  std::string lab;
  std::string plan;
  std::string calibration;
  int positions = 0;
  int frames = 0;
  std::string report;
  std::string svg;
  std::string workdir;
  int domain = -1;
  int metrics_base_port = -1;
  std::optional<std::uint64_t> seed;
};

int Fail(const std::string& message) {
  std::cerr << "lvt verify: " << message << "\n";
  return 2;
}

// `count` of the plan's placements spread over its list (all of them for 0 or more).
std::vector<int> Spread(const std::vector<int>& all, int count) {
  if (count <= 0 || static_cast<std::size_t>(count) >= all.size()) return all;
  std::vector<int> subset;
  const double stride = static_cast<double>(all.size()) / count;
  for (int i = 0; i < count; ++i) subset.push_back(all[static_cast<std::size_t>(i * stride)]);
  return subset;
}

geometry::RigidTransform Compose(const geometry::RigidTransform& a,
                                 const geometry::RigidTransform& b) {
  return {a.rotation * b.rotation, a.rotation * b.translation + a.translation};
}

Eigen::Vector3d RotationError(const Eigen::Matrix3d& measured, const Eigen::Matrix3d& truth) {
  const Eigen::AngleAxisd e(measured * truth.transpose());
  return e.angle() * e.axis();
}

int RunVerify(VerifyArgs args) {
  if (args.report.empty()) return Fail("give --report FILE for the JSON summary");
  if (args.lab.empty()) args.lab = ProjectFile("deploy/labs/virtual-lab-2.toml");
  if (args.plan.empty()) args.plan = ProjectFile("deploy/plans/verify-virtual-lab.toml");
  const config::ConfigResult loaded = config::LoadLabConfig(args.lab);
  if (!loaded.usable()) return Fail(loaded.ErrorText() + "the lab config has errors");
  const config::LabConfig& lab = *loaded.config;
  calibrator::PlanResult plan = calibrator::LoadPlan(args.plan);
  if (!plan.usable()) return Fail(plan.ErrorText() + "the plan has errors");
  if (plan.plan.kind != "verify")
    return Fail(args.plan + " is a \"" + plan.plan.kind +
                "\" plan; give a verify plan, e.g. "
                "deploy/plans/verify-virtual-lab.toml");
  const std::vector<int> placements = Spread(plan.plan.placements, args.positions);
  const int frames = args.frames > 0 ? args.frames : plan.plan.frames_per_step;

  const fs::path folder = fs::absolute(
      args.workdir.empty() ? fs::absolute(args.report).parent_path() / ("verify-" + SessionStamp())
                           : fs::path(args.workdir));
  fs::create_directories(folder / "logs");
  std::error_code ec;
  fs::remove(folder / "verification.json", ec);  // a reused --workdir's earlier run
  // The plan as run: the chosen positions and frame count.
  toml::table plan_table = toml::parse_file(args.plan);
  toml::array chosen;
  for (int p : placements) chosen.push_back(p);
  plan_table["plan"].as_table()->insert_or_assign("placements", chosen);
  plan_table["plan"].as_table()->insert_or_assign("frames_per_step", frames);
  std::ofstream(folder / "plan.toml") << "# " << args.plan << " as lvt verify ran it\n"
                                      << plan_table << "\n";

  // The calibration under test: a calibrator's v<N>/ folder (or any folder of unit files), else
  // the lab config's own files.
  std::map<int, std::pair<fs::path, fs::path>> files;
  fs::path calibration_dir;
  if (!args.calibration.empty()) {
    calibration_dir = fs::absolute(args.calibration);
    for (const config::UnitConfig& u : lab.units) {
      const fs::path internal =
          calibration_dir / ("unit" + std::to_string(u.id) + "-internal.json");
      const fs::path lvt = calibration_dir / ("unit" + std::to_string(u.id) + "-lvt.json");
      if (!fs::exists(internal) || !fs::exists(lvt))
        return Fail(calibration_dir.string() + " has no " + internal.filename().string() + " and " +
                    lvt.filename().string() + " for unit " + std::to_string(u.id) +
                    " (a folder `lvt calibrate` wrote, e.g. DIR/v2)");
      files[u.id] = {internal, lvt};
    }
  } else {
    for (const config::UnitConfig& u : lab.units) {
      if (u.lvt_calibration.empty() || !fs::exists(u.lvt_calibration))
        return Fail("unit " + std::to_string(u.id) +
                    " has no LVT calibration in the lab config; "
                    "give --calibration DIR (from `lvt calibrate`)");
      calibration_dir = u.lvt_calibration.parent_path();
    }
  }

  SessionOptions options;
  options.folder = folder;
  options.services = {"labsim", "camera_gateway", "mirror_controller", "tracker", "calibrator"};
  options.domain = args.domain;
  options.metrics_base_port = args.metrics_base_port;
  options.seed = args.seed;
  options.scenario = "none";
  options.edit = [&](toml::table& root) {
    toml::table& c = *root["services"]["calibrator"].as_table();
    c.insert_or_assign("plan", (folder / "plan.toml").string());
    c.insert_or_assign("output_dir", folder.string());
    c.insert_or_assign("exit_when_done", true);
    c.insert_or_assign("republish_latest", false);
    c.insert_or_assign("restart", "no");
    if (toml::array* units = root["unit"].as_array()) {
      for (toml::node& node : *units) {
        toml::table* unit = node.as_table();
        const int id = unit ? static_cast<int>((*unit)["id"].value_or<std::int64_t>(0)) : 0;
        if (!files.count(id)) continue;
        unit->insert_or_assign("internal_calibration", files[id].first.string());
        unit->insert_or_assign("lvt_calibration", files[id].second.string());
      }
    }
    if (toml::table* lab_table = root["lab"].as_table())
      ApplyMeasuredFloor(*lab_table, lab, calibration_dir / "lvt-calibration-report.json");
  };
  std::string error;
  if (!WriteSessionConfig(lab, options, error)) return Fail(error);
  const config::ConfigResult run_lab = config::LoadLabConfig(folder / "lab.toml");
  if (!run_lab.usable()) return Fail(run_lab.ErrorText());
  const sim::LabSpecResult spec = sim::LabSpecFromConfig(*run_lab.config);
  if (!spec.usable())
    return Fail("lvt verify needs the virtual lab's [sim] (the truth): " + spec.ErrorText());
  const sim::Lab truth_lab(spec.spec);
  const std::unique_ptr<tracker::TrackerCore> true_tracker =
      MakeTrueTracker(*run_lab.config, truth_lab, error);
  if (!true_tracker) return Fail(error);
  const config::BodyConfig* body = nullptr;
  for (const config::BodyConfig& b : lab.bodies)
    if (b.name == plan.plan.structure_body) body = &b;
  if (body == nullptr)
    return Fail("the lab config has no [[body]] \"" + plan.plan.structure_body + "\"");
  std::map<int, Eigen::Vector3d> nominal;
  for (std::size_t i = 0; i < body->marker_ids.size(); ++i)
    nominal[body->marker_ids[i]] = body->markers_m[i];

  std::cout << "lvt verify: lab " << lab.name << ", calibration " << calibration_dir.string()
            << ", " << placements.size() << " positions x " << frames << " frames; folder "
            << folder.string() << std::endl;
  const auto start = Clock::now();
  VerifyMonitor monitor(run_lab.config->dds_domain,
                        run_lab.config->cyclonedds_profile.string(),
                        truth_lab,
                        *true_tracker,
                        body->name,
                        std::set<int>(body->marker_ids.begin(), body->marker_ids.end()));
  LabSession session(folder / "lab.toml");
  if (!session.ok()) return Fail(session.error());
  const double rate_hz = lab.units.empty() ? 200.0 : lab.units.front().frame_rate_hz;
  const double budget_s = 120.0 + placements.size() * (30.0 + 2.0 * frames / rate_hz);
  bool seen = false;
  const bool done = session.FollowCalibrator(
      folder / "verification.json",
      std::chrono::duration<double>(budget_s),
      [&] { monitor.Poll(); },
      seen);
  // What is still in the readers may belong to the last position's window.
  for (const auto until = Clock::now() + std::chrono::milliseconds(500); Clock::now() < until;) {
    monitor.Poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  session.Stop();
  monitor.Flush();
  if (!done)
    return Fail("the calibrator stopped without a verification; see " +
                (folder / "logs" / "lvt-up.log").string());

  std::ifstream in(folder / "verification.json");
  const json measured = json::parse(in, nullptr, false);
  if (measured.is_discarded())
    return Fail((folder / "verification.json").string() + ": unreadable");

  // The datum: the calibration's global frame is its reference placement's structure frame
  // at table angle 0, as the structure's nominal geometry defines it (evaluation/truth_fit.h).
  const std::optional<geometry::RigidTransform> datum =
      DatumOfCalibration(spec.spec, nominal, calibration_dir, error);
  if (!datum) return Fail(error);

  std::vector<PositionScore> scores;
  for (const json& p : measured["positions"]) {
    PositionScore s;
    s.placement = p.value("placement", -1);
    s.poses_valid = p.value("poses_valid", 0);
    s.poses_invalid = p.value("poses_invalid", 0);
    const std::int64_t t0 = p.value("t_start_ns", std::int64_t{0}),
                       t1 = p.value("t_end_ns", std::int64_t{0});
    const TruthSpan* truth = monitor.TruthDuring(t0, t1);
    const std::optional<geometry::RigidTransform> true_pose =
        truth ? evaluation::FitModelToTruth(nominal, truth->markers) : std::nullopt;
    if (!true_pose) {
      s.why_invalid = "no truth for its window";
      scores.push_back(s);
      continue;
    }
    s.floor_m = true_pose->translation.head<2>();
    if (s.poses_valid * 2 < frames || !p.contains("translation_m")) {
      s.why_invalid = std::to_string(s.poses_valid) + " of " +
                      std::to_string(s.poses_valid + s.poses_invalid) + " poses valid";
    } else {
      geometry::RigidTransform est;
      for (int r = 0; r < 3; ++r) {
        est.translation[r] = p["translation_m"][r].get<double>();
        for (int c = 0; c < 3; ++c) est.rotation(r, c) = p["rotation"][3 * r + c].get<double>();
      }
      const geometry::RigidTransform in_sim = Compose(*datum, est);
      s.valid = true;
      s.position_error_m = in_sim.translation - true_pose->translation;
      s.orientation_error_rad = RotationError(in_sim.rotation, true_pose->rotation);
    }
    std::vector<Eigen::Matrix3d> rotations;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const PoseAt& q : monitor.true_poses()) {
      if (q.t_ns < t0 || q.t_ns > t1) continue;
      rotations.push_back(q.global_from_body.rotation);
      sum += q.global_from_body.translation;
    }
    if (rotations.size() * 2 >= static_cast<std::size_t>(frames)) {
      s.true_valid = true;
      s.true_position_error_m =
          sum / static_cast<double>(rotations.size()) - true_pose->translation;
      s.true_orientation_error_rad =
          RotationError(calibrator::MeanRotation(rotations), true_pose->rotation);
    }
    scores.push_back(s);
  }

  VerifyFacts facts;
  facts.lab = lab.name;
  facts.plan = plan.plan.name;
  facts.calibration = calibration_dir.string();
  facts.frames_per_position = frames;
  facts.seed = spec.spec.seed;
  facts.duration_s = std::chrono::duration<double>(Clock::now() - start).count();
  for (const sim::UnitSpec& u : spec.spec.units)
    facts.units_m.push_back(u.camera_centre_m.head<2>());
  json report = VerifyReport(facts, scores);
  if (!args.svg.empty()) {
    json maps = json::array();
    for (const fs::path& f : WriteVerifyMaps(facts, scores, args.svg)) maps.push_back(f.string());
    report["maps"] = maps;
  }
  std::ofstream out(args.report);
  out << report.dump(2) << "\n";
  if (!out) return Fail(args.report + ": cannot write");

  const auto figure = [&](const json& side, const char* key) {
    return side.contains(key) ? side[key].get<double>() : std::nan("");
  };
  std::cout << "\nverified " << scores.size() << " positions (" << report["invalid_positions"]
            << " invalid) in " << std::lround(facts.duration_s) << " s\n"
            << "  position error mean " << figure(report, "mean_abs_error_mm") << " mm, max "
            << figure(report, "max_abs_error_mm") << " mm; orientation mean "
            << figure(report, "orientation_mean_error_angle_deg") << " deg\n"
            << "  true calibration, same frames: mean "
            << figure(report["true_calibration"], "mean_abs_error_mm") << " mm, orientation "
            << figure(report["true_calibration"], "orientation_mean_error_angle_deg") << " deg\n"
            << "  report -> " << args.report << "\n";
  if (!args.svg.empty()) std::cout << "  maps (figures 6.6-6.11) -> " << args.svg << "\n";
  return 0;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(verify, [](CLI::App& app) {
  app.description(
      "the calibration's accuracy map over the floor through the live system (docs/calibrator.md)");
  auto args = std::make_shared<lvt::cli::VerifyArgs>();
  app.add_option("--lab", args->lab, "lab config (default deploy/labs/virtual-lab-2.toml)");
  app.add_option(
      "--plan", args->plan, "verify plan (default deploy/plans/verify-virtual-lab.toml)");
  app.add_option(
      "--calibration",
      args->calibration,
      "folder of unit files to verify, e.g. DIR/v2 from lvt calibrate (default: the lab config's)");
  app.add_option("--positions",
                 args->positions,
                 "use this many of the plan's positions, spread over it (default: all)")
      ->check(lvt::runtime::IntegerIn(1, 1000, "give a number of positions, e.g. 42"));
  app.add_option("--frames", args->frames, "poses averaged per position (default: the plan's)")
      ->check(lvt::runtime::IntegerIn(1, 100000, "give frames per position, e.g. 100"));
  app.add_option("--report", args->report, "JSON summary")->required();
  app.add_option("--svg", args->svg, "folder for the maps of figures 6.6-6.11");
  app.add_option("--workdir",
                 args->workdir,
                 "folder for the run's config, logs and data (default: beside the report)");
  app.add_option("--domain", args->domain, "DDS domain (default: the lab's)")
      ->check(lvt::runtime::IntegerIn(0, 232, "give a DDS domain id 0..232"));
  app.add_option("--metrics-base-port",
                 args->metrics_base_port,
                 "metrics ports N, N+10, ... (0: any free port)")
      ->check(lvt::runtime::IntegerIn(0, 65000, "give a port, e.g. 19300, or 0"));
  app.add_option("--seed",
                 args->seed,
                 "virtual lab seed: the one the calibration was made with (default: the lab's)");
  return [args] { return lvt::cli::RunVerify(*args); };
});
