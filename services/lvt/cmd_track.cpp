// `lvt track FILE [--calibration DIR] [--lab LAB.toml] --output OUT.mcap [--summary S.json]`:
// re-runs the tracker on a recording, without DDS (docs/recording.md "Re-tracking a
// recording"): how a lab re-analyses a session after recalibrating.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "command_registry.h"
#include "offline_tracking.h"

namespace {

int RunTrack(const lvt::tracker::OfflineTrackingOptions& options, const std::string& summary) {
  std::error_code ec;  // equivalent() fails, harmlessly, when the output does not exist yet
  if (std::filesystem::equivalent(options.input, options.output, ec)) {
    std::cerr << "lvt track: --output must not be the input\n";
    return 2;
  }
  const lvt::tracker::OfflineTrackingResult r =
      lvt::tracker::TrackRecording(options, [](double fraction) {
        std::cerr << "lvt track: " << static_cast<int>(100 * fraction) << " % read\n";
      });
  for (const std::string& w : r.warnings) std::cerr << "lvt track: warning: " << w << "\n";
  if (!r.ok()) {
    std::cerr << "lvt track: " << r.error << "\n";
    return 2;
  }
  std::cout << "lvt track: " << r.frames << " camera frames, " << r.mirror_states
            << " mirror states -> " << r.instants << " instants, " << r.poses << " poses in "
            << options.output.string() << "\n"
            << "  calibration: " << r.calibration_source << " (" << r.calibrations
            << " taken); bad input " << r.bad_input << "\n";
  if (!summary.empty()) {
    nlohmann::ordered_json j = {{"input", options.input.string()},
                                {"output", options.output.string()},
                                {"calibration", r.calibration_source},
                                {"calibrations", r.calibrations},
                                {"frames", r.frames},
                                {"mirror_states", r.mirror_states},
                                {"instants", r.instants},
                                {"poses", r.poses},
                                {"bad_input", r.bad_input},
                                {"warnings", r.warnings}};
    std::ofstream out(summary);
    out << j.dump(2) << "\n";
    if (!out) {
      std::cerr << "lvt track: " << summary << ": cannot write\n";
      return 2;
    }
  }
  return 0;
}

}  // namespace

LVT_REGISTER_COMMAND(track, [](CLI::App& app) {
  app.description(
      "re-run the tracker offline on a recording, writing Markers3D and "
      "RigidBodyPose to a new recording");
  auto options = std::make_shared<lvt::tracker::OfflineTrackingOptions>();
  auto summary = std::make_shared<std::string>();
  app.add_option("FILE", options->input, "recording (.mcap) with CameraFrame and MirrorState")
      ->required();
  app.add_option("--output", options->output, "new recording (.mcap)")->required();
  app.add_option("--calibration",
                 options->calibration_dir,
                 "folder of unit<N>-lvt.json files (default: the recording's UnitCalibration, "
                 "else the lab config's files)");
  app.add_option("--lab", options->lab, "lab config (default: the one in the recording)");
  app.add_option("--summary", *summary, "also write the counts as JSON");
  return [=] { return RunTrack(*options, *summary); };
});
