// `lvt demo --scenario walk|run|sprint|blind-walk` (demo.h): calibrate with the tool's own
// commands, write the run's lab config, start every service with `lvt up` on it, watch and
// score the run, stop everything and report.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <thread>

#include "calibration_datum.h"
#include "demo/calibration_commands.h"
#include "demo/demo.h"
#include "demo/live_monitor.h"
#include "demo/report.h"
#include "demo/run_config.h"
#include "demo/scoring.h"
#include "evaluation/true_unit_model.h"
#include "evaluation/truth_fit.h"
#include "io/calibration_truth.h"
#include "runtime/subprocess.h"
#include "sim/spec_toml.h"
#include "tracker_options.h"
#include "true_tracker.h"

namespace lvt::demo {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int Fail(const std::string& message) {
  std::cerr << "lvt demo: " << message << "\n";
  return 1;
}

// The truth side of a run: the virtual lab (the sensors' true normalisation, the true unit
// models, the measurement area), the scoring datum, and the bodies as the lab config defines
// them.
struct TruthSide {
  std::unique_ptr<sim::Lab> lab;
  geometry::RigidTransform sim_from_estimated;
  std::map<std::string, BodyModel> bodies;
  std::set<int> tracked_markers;  // of --track-bodies (empty: every marker)
};

// The datum is fitted on the true marker centres of placement 0 of the calibration run, from
// the truth file `lvt sim calibration-data` wrote beside the data; for a calibration made
// elsewhere (`calibration_from`), on the virtual lab's own placement of its reference
// (calibration_datum.h).
bool PrepareTruth(const config::LabConfig& run_lab,
                  const DemoOptions& options,
                  const RunFolder& folder,
                  const fs::path& calibration_from,
                  TruthSide& out,
                  std::string& error) {
  const sim::LabSpecResult spec = sim::LabSpecFromConfig(run_lab);
  if (!spec.usable()) {
    error = spec.ErrorText();
    return false;
  }
  out.lab = std::make_unique<sim::Lab>(spec.spec);
  for (const config::BodyConfig& b : run_lab.bodies) {
    BodyModel& model = out.bodies[b.name];
    for (std::size_t i = 0; i < b.marker_ids.size(); ++i) model[b.marker_ids[i]] = b.markers_m[i];
  }
  if (!out.bodies.contains("structure")) {
    error = "the lab needs a [[body]] \"structure\" for the datum";
    return false;
  }
  std::optional<geometry::RigidTransform> datum;
  if (!calibration_from.empty()) {
    datum = cli::DatumOfCalibration(spec.spec, out.bodies.at("structure"), calibration_from, error);
    if (!datum) return false;
  } else {
    const fs::path truth_path = folder.calibration_data().string() + ".truth.json";
    const io::CalibrationTruthResult truth_file = io::ReadCalibrationTruth(truth_path);
    if (!truth_file.status.ok) {
      error = truth_file.status.ToString();
      return false;
    }
    const io::CalibrationTruth& truth = truth_file.truth;
    if (truth.placements.empty()) {
      error = truth_path.string() + ": no placement 0 for the datum";
      return false;
    }
    std::vector<Eigen::Vector3d> structure_true(truth.structure_true.size());
    for (const io::StructureMarker& m : truth.structure_true) {
      if (m.marker_id >= 1 && static_cast<std::size_t>(m.marker_id) <= structure_true.size())
        structure_true[m.marker_id - 1] = m.position_m;
    }
    const io::PlacementTruth& reference = truth.placements[0];
    datum = evaluation::ScoringDatum(
        out.bodies.at("structure"),
        structure_true,
        sim::Lab::kStructureFirstId,
        {reference.global_from_structure_rotation, reference.global_from_structure_translation_m});
    if (!datum) {
      error = "scoring datum: structure markers do not match";
      return false;
    }
  }
  out.sim_from_estimated = *datum;
  for (const std::string& name : options.live.track_bodies) {
    const auto b = out.bodies.find(name);
    if (b == out.bodies.end()) {
      error = "--track-bodies: no [[body]] named \"" + name + "\"";
      return false;
    }
    for (const auto& [id, position] : b->second) out.tracked_markers.insert(id);
  }
  return true;
}

// By default one whole back-and-forth of the subject's path.
double ScoredDuration(const DemoOptions& options, const sim::SubjectSpec& subject) {
  if (options.live.duration_s > 0.0) return options.live.duration_s;
  const std::string scenario = SimScenario(options.scenario);
  const double speed = subject.speed_m_s > 0.0  ? subject.speed_m_s
                       : scenario == "walker"   ? 1.4
                       : scenario == "runner"   ? 4.0
                       : scenario == "sprinter" ? 10.0
                                                : 0.8;
  return std::clamp(2.0 * subject.path_length_m / speed, 4.0, 60.0);
}

// Polls the monitor every 5 ms until the scored span has passed (or a minute beyond it, if
// the run never gets there), with a status line once a second.
void WatchRun(LiveMonitor& monitor,
              const LiveScore& score,
              double duration_s,
              const Stopwatch& clock) {
  auto last_status = Clock::now();
  const auto hard_stop = Clock::now() + std::chrono::duration<double>(duration_s + 60.0);
  bool announced = false;
  while (!monitor.scoring_done() && Clock::now() < hard_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    monitor.Poll();
    if (!announced && monitor.scoring_started()) {
      announced = true;
      std::cout << "[live] every unit's rays in the solution after " << clock.Elapsed()
                << "; scoring " << duration_s << " s from one second later" << std::endl;
    }
    if (Clock::now() - last_status > std::chrono::seconds(1)) {
      last_status = Clock::now();
      const evaluation::Stats l = evaluation::Summarise(monitor.latency().total);
      const double error = score.running_error_mean_mm();
      std::cout << "[live] " << clock.Elapsed() << ": truth frames " << score.truths()
                << ", camera frames " << monitor.camera_frames() << ", 3D markers "
                << monitor.markers_received() << ", mean 3D error "
                << (std::isfinite(error) ? Fixed(error, 1) + " mm" : std::string("-"))
                << ", latency p50 " << (l.n > 0 ? Fixed(l.median, 0) + " us" : std::string("-"))
                << std::endl;
    }
  }
}

// The recorder's summary (docs/recording.md "Summary"), or null when it wrote none or an
// unreadable one (the report then says recording_ok false, and the log says why).
nlohmann::json ReadRecordingSummary(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  nlohmann::json summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return summary.is_discarded() ? nlohmann::json(nullptr) : summary;
}

}  // namespace

int RunLiveDemo(const DemoOptions& options) {
  const Stopwatch clock;
  if (SimScenario(options.scenario).empty()) {
    std::cerr << "lvt demo: --scenario " << options.scenario
              << ": expected static, walk, run, sprint or blind-walk\n";
    return 2;
  }
  const config::ConfigResult config = config::LoadLabConfig(options.lab);
  if (!config.usable()) {
    std::cerr << "lvt demo: " << config.ErrorText() << "\n";
    return 2;
  }
  const config::LabConfig& lab = *config.config;
  const RunFolder folder = MakeRunFolder(options.workdir);
  fs::create_directories(folder.calibration());
  fs::create_directories(folder.logs());
  const fs::path report_path = folder.report(options.report);
  std::cout << "lvt demo --scenario " << options.scenario << ": run folder " << folder.root.string()
            << std::endl;

  // 1-2. Calibration with the tool's own commands (or through the services, or one made
  // elsewhere), then the run's lab config.
  std::string error;
  fs::path calibration_from;  // a calibration made elsewhere: its datum from the virtual lab
  if (!options.calibration.empty()) {
    calibration_from = fs::absolute(options.calibration);
  } else if (options.calibrate_with_services) {
    if (!RunCalibrator(options, folder, calibration_from, error)) return Fail(error);
  } else if (!RunCalibrationCommands(options, lab, folder, error)) {
    return Fail(error);
  }
  if (!calibration_from.empty() && !TakeCalibration(calibration_from, lab, folder, error))
    return Fail(error);
  std::cout << "[calibrate] unit calibration files in " << folder.calibration().string() << " ("
            << clock.Elapsed() << ")" << std::endl;
  std::vector<std::string> not_built;
  if (!WriteRunConfig(lab, options, folder, not_built, error)) return Fail(error);
  const config::ConfigResult run_lab = config::LoadLabConfig(folder.lab_config());
  if (!run_lab.usable()) return Fail(run_lab.ErrorText());

  // 3. The truth side, and the true-calibration tracker with the tracker service's own
  // [services.tracker] options: only the calibration differs.
  TruthSide truth;
  if (!PrepareTruth(*run_lab.config, options, folder, calibration_from, truth, error))
    return Fail(error);
  const std::unique_ptr<tracker::TrackerCore> true_tracker =
      cli::MakeTrueTracker(*run_lab.config, *truth.lab, error);
  if (!true_tracker) return Fail(error);
  MonitorSetup setup;
  for (int id : truth.lab->unit_ids()) setup.unit_ids.push_back(id);
  LiveScore score(truth.sim_from_estimated, truth.tracked_markers, truth.bodies);

  // 4. The monitor, then the live system.
  setup.domain = run_lab.config->dds_domain;
  setup.cyclonedds_profile = run_lab.config->cyclonedds_profile.string();
  setup.frame_rate_hz = lab.units.empty() ? 0.0 : lab.units.front().frame_rate_hz;
  setup.track_marker_ids.assign(truth.tracked_markers.begin(), truth.tracked_markers.end());
  setup.duration_s = ScoredDuration(options, truth.lab->spec().subject);
  LiveMonitor monitor(setup, *truth.lab, *true_tracker, score);
  std::cout << "[live] lvt up " << folder.lab_config().string() << " (services: ";
  for (const std::string& s : LiveServices()) {
    if (std::find(not_built.begin(), not_built.end(), s) == not_built.end()) std::cout << s << " ";
  }
  std::cout << "), logs in " << folder.logs().string() << std::endl;
  // lvt up stops its services on SIGTERM; it gets one if the demo dies without stopping it
  // (killed, or a signal the demo does not handle), so no lab is left running unowned.
  runtime::SubprocessOptions up_options = AppendingTo(folder.logs() / "lvt-up.log");
  up_options.terminate_with_parent = true;
  runtime::Subprocess up({runtime::SelfExecutable().string(), "up", folder.lab_config().string()},
                         up_options);
  if (!up.started()) return Fail("lvt up: " + up.error());
  WatchRun(monitor, score, setup.duration_s, clock);
  // Counted while the lab runs: a deadline keeps firing for every unit after its writer stops
  // (Cyclone), so counting through the shutdown added one miss per unit per 1.5 periods of it
  // (the walk's 20 s run: 49-70 counted that way, 1-4 while the lab ran).
  const std::uint64_t deadline_missed = monitor.deadline_missed();
  std::cout << "[live] stopping the services" << std::endl;
  const int up_code = up.Stop(std::chrono::milliseconds(5000));
  monitor.Flush();

  // 5. Report.
  const LiveScores scores = score.Score(setup.unit_ids);
  LiveReportFacts facts{lab.name,
                        options.scenario,
                        folder.root.string(),
                        monitor.camera_frames(),
                        setup.unit_ids.size(),
                        deadline_missed,
                        up_code,
                        not_built};
  if (std::find(not_built.begin(), not_built.end(), "recorder") == not_built.end()) {
    facts.recording = folder.recording().string();
    facts.recording_summary = ReadRecordingSummary(folder.recording_summary());
  }
  const nlohmann::json report = LiveReport(facts, scores, monitor.latency());
  if (!WriteReport(report, report_path, error)) return Fail(error);
  std::cout << "\ndone in " << clock.Elapsed() << "\n";
  PrintLiveSummary(scores, monitor.latency(), facts, report_path, folder.logs());
  return 0;
}

}  // namespace lvt::demo
