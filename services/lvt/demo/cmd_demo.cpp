// `lvt demo`: the options and the choice of mode (demo.h).
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <string>

#include "command_registry.h"
#include "demo/demo.h"
#include "effect_option.h"
#include "lab_session.h"
#include "runtime/number_option.h"

namespace {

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
  app.add_option("--calibration",
                 options->calibration,
                 "live: use this calibration folder (e.g. lvt calibrate's DIR/v2) instead of "
                 "calibrating");
  app.add_flag("--calibrate-with-services",
               options->calibrate_with_services,
               "live: calibrate through the services (lvt calibrate) instead of the offline "
               "commands");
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
    if (lab_option->count() == 0)
      options->lab = lvt::cli::ProjectFile("deploy/labs/virtual-lab-2.toml");
    if (options->scenario == "static" &&
        (!options->calibration.empty() || options->calibrate_with_services)) {
      std::cerr << "lvt demo: --calibration and --calibrate-with-services are for the live "
                   "scenarios; the static map through the services is `lvt verify`\n";
      return 2;
    }
    if (!options->calibration.empty() && options->calibrate_with_services) {
      std::cerr << "lvt demo: give --calibration DIR or --calibrate-with-services, not both\n";
      return 2;
    }
    return options->scenario == "static" ? lvt::demo::RunStaticDemo(*options)
                                         : lvt::demo::RunLiveDemo(*options);
  };
}

}  // namespace

LVT_REGISTER_COMMAND(demo, SetupDemo);
