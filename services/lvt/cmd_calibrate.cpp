// `lvt calibrate [--lab FILE] [--plan FILE] --out DIR [--report FILE]` (docs/calibrator.md): the
// lab's calibration through its own services. Starts what the plan needs (the virtual lab when
// the lab config has a [sim] section, every unit's camera gateway and mirror controller, and
// lvt-calibrator), shows the calibrator's progress, and prints the verdict when its result is
// written into DIR/v<N>/.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "command_registry.h"
#include "config/lab_config.h"
#include "lab_session.h"
#include "plan.h"
#include "runtime/number_option.h"
#include "runtime/subprocess.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct CalibrateArgs {
  std::string lab;
  std::string plan;
  std::string out;
  std::string report;
  int domain = -1;
  int metrics_base_port = -1;
  std::optional<std::uint64_t> seed;
  int frames = 0;  // 0: the plan's frames_per_step
};

bool RunTool(const std::vector<std::string>& args, const fs::path& log, std::string& error) {
  std::string command = "lvt";
  for (const std::string& a : args) command += " " + a;
  std::cout << "[calibrate] " << command << std::endl;
  std::vector<std::string> argv = {runtime::SelfExecutable().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  runtime::SubprocessOptions options;
  options.output = runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  runtime::Subprocess child(argv, options);
  const int code = child.started() ? child.WaitToEnd() : -1;
  if (code == 0) return true;
  error = "`" + command + "` failed (exit " + std::to_string(code) + "); see " + log.string();
  return false;
}

// The virtual lab's units have no internal calibration until its bench run (the plotter of
// 4.2.1, camera by camera, without the mirrors): done offline, as a lab does it once per
// camera, into DIR/internal/. A real lab's missing file is an error the calibrator names.
bool BenchInternalCalibration(const CalibrateArgs& args,
                              const config::LabConfig& lab,
                              const fs::path& out,
                              const fs::path& session,
                              std::map<int, fs::path>& made,
                              std::string& error) {
  bool missing = false;
  for (const config::UnitConfig& u : lab.units)
    missing = missing || u.internal_calibration.empty() || !fs::exists(u.internal_calibration);
  if (!missing) return true;
  const fs::path data = session / "internal-calibration-data.txt";
  std::vector<std::string> collect = {
      "sim", "calibration-data", "--lab", args.lab, "--no-lvt", "--out", data.string()};
  if (args.seed) collect.insert(collect.end(), {"--seed", std::to_string(*args.seed)});
  const fs::path log = session / "logs" / "internal-calibration.log";
  if (!RunTool(collect, log, error)) return false;
  if (!RunTool({"calib",
                "internal",
                "--input",
                data.string(),
                "--output-dir",
                (out / "internal").string()},
               log,
               error))
    return false;
  for (const config::UnitConfig& u : lab.units)
    made[u.id] = out / "internal" / ("unit" + std::to_string(u.id) + "-internal.json");
  return true;
}

int Fail(const std::string& message) {
  std::cerr << "lvt calibrate: " << message << "\n";
  return 2;
}

int RunCalibrate(CalibrateArgs args) {
  if (args.lab.empty()) args.lab = ProjectFile("deploy/labs/virtual-lab-2.toml");
  if (args.plan.empty()) args.plan = ProjectFile("deploy/plans/lvt-virtual-lab.toml");
  const config::ConfigResult loaded = config::LoadLabConfig(args.lab);
  if (!loaded.usable()) return Fail(loaded.ErrorText() + "the lab config has errors");
  const config::LabConfig& lab = *loaded.config;
  calibrator::PlanResult plan = calibrator::LoadPlan(args.plan);
  if (!plan.usable()) return Fail(plan.ErrorText() + "the plan has errors");
  const fs::path out = fs::absolute(args.out);
  const fs::path session = out / "sessions" / SessionStamp();
  fs::create_directories(session / "logs");
  std::cout << "lvt calibrate: lab " << lab.name << ", plan " << plan.plan.name << " ("
            << plan.plan.steps() << " steps, "
            << (args.frames > 0 ? args.frames : plan.plan.frames_per_step)
            << " frames each), results in " << out.string() << ", logs in "
            << (session / "logs").string() << std::endl;

  // --frames: the plan as given with another frame count, kept beside the session's config.
  fs::path plan_path = fs::absolute(args.plan);
  if (args.frames > 0) {
    std::ifstream in(args.plan);
    std::ostringstream text;
    text << in.rdbuf();
    plan_path = session / "plan.toml";
    toml::table t = toml::parse(text.str());
    t["plan"].as_table()->insert_or_assign("frames_per_step", args.frames);
    std::ofstream(plan_path) << "# " << args.plan << " with lvt calibrate --frames " << args.frames
                             << "\n"
                             << t << "\n";
  }

  bool has_sim = false;
  try {
    has_sim = toml::parse_file(lab.path.string())["sim"].as_table() != nullptr;
  } catch (const toml::parse_error&) {
  }
  std::map<int, fs::path> internal;
  std::string error;
  if (has_sim && !BenchInternalCalibration(args, lab, out, session, internal, error))
    return Fail(error);

  std::error_code ec;
  fs::remove(out / "last-run.json", ec);
  SessionOptions options;
  options.folder = session;
  options.services = {"camera_gateway", "mirror_controller", "calibrator"};
  if (has_sim) options.services.push_back("labsim");
  options.domain = args.domain;
  options.metrics_base_port = args.metrics_base_port;
  options.seed = args.seed;
  options.scenario = has_sim ? "none" : "";
  options.edit = [&](toml::table& root) {
    toml::table& c = *root["services"]["calibrator"].as_table();
    c.insert_or_assign("plan", plan_path.string());
    c.insert_or_assign("output_dir", out.string());
    c.insert_or_assign("exit_when_done", true);
    c.insert_or_assign("restart", "no");
    if (toml::array* units = root["unit"].as_array()) {
      for (toml::node& node : *units) {
        toml::table* unit = node.as_table();
        const int id = unit ? static_cast<int>((*unit)["id"].value_or<std::int64_t>(0)) : 0;
        if (internal.count(id))
          unit->insert_or_assign("internal_calibration", internal[id].string());
      }
    }
  };
  const auto start = Clock::now();
  if (!WriteSessionConfig(lab, options, error)) return Fail(error);
  LabSession lab_session(session / "lab.toml");
  if (!lab_session.ok()) return Fail(lab_session.error());

  // Each unit's mirror moves and its frames are averaged per step; the bound is generous.
  const double rate = lab.units.empty() ? 200.0 : lab.units.front().frame_rate_hz;
  const int frames = args.frames > 0 ? args.frames : plan.plan.frames_per_step;
  const double budget_s =
      120.0 + plan.plan.steps() * (5.0 + 2.0 * frames / rate) + plan.plan.placements.size() * 40.0;
  bool calibrator_seen = false;
  const bool finished = lab_session.FollowCalibrator(
      out / "last-run.json", std::chrono::duration<double>(budget_s), nullptr, calibrator_seen);
  lab_session.Stop();
  if (!finished)
    return Fail(std::string(calibrator_seen ? "the calibrator stopped without a result"
                                            : "the calibrator did not start") +
                "; see " + (session / "logs" / "lvt-up.log").string());

  std::ifstream in(out / "last-run.json");
  const nlohmann::json summary = nlohmann::json::parse(in, nullptr, false);
  if (summary.is_discarded()) return Fail((out / "last-run.json").string() + ": unreadable");
  if (!args.report.empty()) {
    std::ofstream report(args.report);
    report << summary.dump(2) << "\n";
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::cout << "\ncalibration v" << summary.value("version", 0) << " in "
            << summary.value("folder", "") << " (" << std::lround(elapsed) << " s)\n"
            << "  verdict " << summary.value("verdict", "?") << ", rms "
            << summary.value("rms_su", 0.0) << " SU over " << summary.value("observations", 0)
            << " observations (" << summary.value("outliers", 0) << " outliers), solved in "
            << summary.value("solve_s", 0.0) << " s\n";
  if (!summary.value("reason", "").empty())
    std::cout << "  why not good: " << summary.value("reason", "") << "\n";
  for (int id : summary.value("units", std::vector<int>{})) {
    const fs::path file =
        fs::path(summary.value("folder", "")) / ("unit" + std::to_string(id) + "-lvt.json");
    if (fs::exists(file)) std::cout << "  unit " << id << ": " << file.string() << "\n";
  }
  const bool published = summary.value("published", false);
  std::cout << (published ? "  published as UnitCalibration (the running services switched to it)"
                          : "  NOT published: " + summary.value("not_published", std::string()))
            << "\n";
  if (!args.report.empty()) std::cout << "  report -> " << args.report << "\n";
  return published ? 0 : 2;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(calibrate, [](CLI::App& app) {
  app.description("run a calibration plan through the lab's services (docs/calibrator.md)");
  auto args = std::make_shared<lvt::cli::CalibrateArgs>();
  app.add_option("--lab", args->lab, "lab config (default deploy/labs/virtual-lab-2.toml)");
  app.add_option(
      "--plan", args->plan, "calibration plan (default deploy/plans/lvt-virtual-lab.toml)");
  app.add_option("--out", args->out, "folder of the versioned calibrations (v<N>/)")->required();
  app.add_option("--report", args->report, "JSON summary of the run (also DIR/last-run.json)");
  app.add_option("--domain", args->domain, "DDS domain (default: the lab's)")
      ->check(lvt::runtime::IntegerIn(0, 232, "give a DDS domain id 0..232"));
  app.add_option("--metrics-base-port",
                 args->metrics_base_port,
                 "metrics ports N, N+10, ... (0: any free port; default: the lab's)")
      ->check(lvt::runtime::IntegerIn(0, 65000, "give a port, e.g. 19300, or 0"));
  app.add_option("--seed", args->seed, "virtual lab: override [sim] seed");
  app.add_option("--frames", args->frames, "override the plan's frames_per_step")
      ->check(lvt::runtime::IntegerIn(1, 100000, "give frames per step, e.g. 30"));
  return [args] { return lvt::cli::RunCalibrate(*args); };
});
