// `lvt demo`: the options and the choice of mode (demo.h).
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "command_registry.h"
#include "demo/demo.h"
#include "effect_option.h"
#include "runtime/number_option.h"

namespace {

constexpr const char* kDefaultLab = "deploy/labs/virtual-lab-2.toml";

// The default lab, from the working directory (the repository root, as ./lvt is used) or
// else beside the build tree this binary lives in (build*/bin/lvt -> ../../deploy/labs).
std::string DefaultLabPath() {
  if (std::filesystem::exists(kDefaultLab)) return kDefaultLab;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return kDefaultLab;
  const std::filesystem::path beside = exe.parent_path().parent_path().parent_path() / kDefaultLab;
  return std::filesystem::exists(beside) ? beside.string() : kDefaultLab;
}

std::function<int()> SetupDemo(CLI::App& app) {
  app.description(
      "the virtual lab end to end: calibration, then the live system or the static accuracy map "
      "(docs/demo.md)");
  auto options = std::make_shared<lvt::demo::DemoOptions>();
  CLI::Option* lab_option =
      app.add_option("--lab", options->lab, "lab config (TOML) with a [sim] section")
          ->check(CLI::ExistingFile);
  app.add_option("--scenario",
                 options->scenario,
                 "static (offline 6.2.2 accuracy map) | walk | run | sprint | blind-walk (live, "
                 "every service started with lvt up)")
      ->check(CLI::IsMember({"static", "walk", "run", "sprint", "blind-walk"}));
  app.add_option(
      "--report", options->report, "JSON report (default: report.json in the run folder)");
  app.add_option("--workdir",
                 options->workdir,
                 "run folder: calibration, run config, logs, report (default: new one under "
                 "$TMPDIR)");
  app.add_option("--seed", options->seed, "override [sim].seed")
      ->check(lvt::runtime::IntegerIn(0, INT64_MAX, "give a seed as [sim].seed takes it"));
  app.add_option("--calibration-frames",
                 options->calibration_frames,
                 "frames averaged per calibration observation (default: the lab's)")
      ->check(lvt::runtime::IntegerIn(1, 100000, "give the frames to average, e.g. 100"));
  app.add_option(
         "--duration", options->live.duration_s, "live: seconds of lab time (0: the whole pass)")
      ->check(lvt::runtime::NumberIn(0.0, 3600.0, "give seconds of lab time, or 0 for one pass"));
  app.add_option("--track-bodies",
                 options->live.track_bodies,
                 "live: bodies whose markers the mirrors track and are judged on (default: all)")
      ->delimiter(',');
  app.add_option("--domain", options->live.domain, "live: DDS domain (default: the lab's)")
      ->check(lvt::runtime::IntegerIn(0, 230, "give a free DDS domain id"));
  app.add_option("--metrics-base-port",
                 options->live.metrics_base_port,
                 "live: services' metrics ports from here, 10 apart (default: the lab's)")
      ->check(
          lvt::runtime::IntegerIn(1024, 65000, "give a free port; the services use 10 from it"));
  app.add_option("--static-frames",
                 options->static_map.frames_per_position,
                 "static: frames averaged per static-map position")
      ->check(lvt::runtime::IntegerIn(1, 100000, "give the frames to average, e.g. 10"));
  app.add_flag("--floor-mat",
               options->static_map.floor_mat,
               "static: cover the floor with an absorbing mat during the map (3.2)");
  app.add_flag("--thesis-calibration",
               options->static_map.thesis_calibration,
               "static: calibrate as the thesis did (nominal structure, no encoder harmonic, no "
               "measured distances)");
  app.add_flag("--intensity-correction",
               options->static_map.intensity_correction,
               "static: remove the intensity bias (3.3.1) the calibration's filter run measured");
  lvt::AddWithoutEffectsOption(app, options->static_map.without_effects, "static: ");
  app.add_option("--positions",
                 options->static_map.positions,
                 "static: use this many of the static positions, spread over the area (0: all)")
      ->check(lvt::runtime::IntegerIn(0, 1000, "give the number of positions, or 0 for all"));
  return [options, lab_option] {
    if (lab_option->count() == 0) options->lab = DefaultLabPath();
    return options->scenario == "static" ? lvt::demo::RunStaticDemo(*options)
                                         : lvt::demo::RunLiveDemo(*options);
  };
}

}  // namespace

LVT_REGISTER_COMMAND(demo, SetupDemo);
