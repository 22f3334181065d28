#include "demo/calibration_commands.h"

#include <iostream>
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

}  // namespace lvt::demo
