#include "demo/calibration_commands.h"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <vector>

namespace lvt::demo {
namespace {

std::vector<std::vector<std::string>> CalibrationCommands(const DemoOptions& options,
                                                          const config::LabConfig& lab,
                                                          const RunFolder& folder) {
  const std::string data = folder.calibration_data().string();
  const std::string calib_dir = folder.calibration().string();
  std::vector<std::string> collect = {
      "sim", "calibration-data", "--lab", options.lab, "--out", data};
  if (options.seed) collect.insert(collect.end(), {"--seed", std::to_string(*options.seed)});
  if (options.calibration_frames)
    collect.insert(collect.end(), {"--frames", std::to_string(*options.calibration_frames)});
  std::vector<std::string> internal = {
      "calib", "internal", "--input", data, "--output-dir", calib_dir};
  std::vector<std::string> lvt = {
      "calib", "lvt", "--input", data, "--output-dir", calib_dir, "--internal"};
  for (const config::UnitConfig& u : lab.units)
    lvt.push_back(folder.UnitCalibration(u.id, "internal").string());
  return {collect, internal, lvt};
}

}  // namespace

runtime::SubprocessOptions AppendingTo(const std::filesystem::path& log) {
  runtime::SubprocessOptions options;
  options.output = runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  return options;
}

bool RunCalibrationCommands(const DemoOptions& options,
                            const config::LabConfig& lab,
                            const RunFolder& folder,
                            std::string& error) {
  const std::filesystem::path log = folder.logs() / "calibration.log";
  for (const std::vector<std::string>& step : CalibrationCommands(options, lab, folder)) {
    std::string command = "lvt";
    for (const std::string& a : step) command += " " + a;
    std::cout << "[calibrate] " << command << std::endl;
    std::vector<std::string> argv = {runtime::SelfExecutable().string()};
    argv.insert(argv.end(), step.begin(), step.end());
    runtime::Subprocess child(argv, AppendingTo(log));
    const int code = child.started() ? child.WaitToEnd() : -1;
    if (code != 0) {
      error = "`" + command + "` failed (exit " + std::to_string(code) + ")" +
              (child.error().empty() ? "" : ": " + child.error()) + "; see " + log.string();
      return false;
    }
  }
  return true;
}

bool RunCalibrator(const DemoOptions& options,
                   const RunFolder& folder,
                   std::filesystem::path& made,
                   std::string& error) {
  const std::filesystem::path out = folder.root / "calibrator";
  std::vector<std::string> argv = {runtime::SelfExecutable().string(),
                                   "calibrate",
                                   "--lab",
                                   options.lab,
                                   "--out",
                                   out.string(),
                                   "--metrics-base-port",
                                   std::to_string(std::max(0, options.live.metrics_base_port))};
  if (options.live.domain >= 0)
    argv.insert(argv.end(), {"--domain", std::to_string(options.live.domain)});
  if (options.seed) argv.insert(argv.end(), {"--seed", std::to_string(*options.seed)});
  if (options.calibration_frames)
    argv.insert(argv.end(), {"--frames", std::to_string(*options.calibration_frames)});
  const std::filesystem::path log = folder.logs() / "calibration.log";
  std::cout << "[calibrate] lvt calibrate --out " << out.string() << " (the services over DDS; log "
            << log.string() << ")" << std::endl;
  runtime::Subprocess child(argv, AppendingTo(log));
  const int code = child.started() ? child.WaitToEnd() : -1;
  std::ifstream in(out / "last-run.json");
  const nlohmann::json summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (code != 0 || summary.is_discarded() || !summary.value("published", false)) {
    error = "`lvt calibrate` did not publish a calibration (exit " + std::to_string(code) +
            "); see " + log.string();
    return false;
  }
  made = summary.value("folder", std::string());
  return true;
}

bool TakeCalibration(const std::filesystem::path& from,
                     const config::LabConfig& lab,
                     const RunFolder& folder,
                     std::string& error) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const config::UnitConfig& u : lab.units) {
    for (const std::string kind : {"internal", "lvt"}) {
      const fs::path file = from / ("unit" + std::to_string(u.id) + "-" + kind + ".json");
      fs::copy_file(
          file, folder.UnitCalibration(u.id, kind), fs::copy_options::overwrite_existing, ec);
      if (ec) {
        error = file.string() + ": " + ec.message() +
                " (give a folder with every unit's files, e.g. " + "lvt calibrate's DIR/v2)";
        return false;
      }
    }
  }
  // The floor the calibration's placements measured ([lab.floor_frame] up_in_global).
  fs::copy_file(from / "lvt-calibration-report.json",
                folder.calibration() / "lvt-calibration-report.json",
                fs::copy_options::overwrite_existing,
                ec);
  return true;
}

}  // namespace lvt::demo
