// lvt-calibrator: runs a calibration plan over DDS and serves the calibration in force
// (docs/calibrator.md). All logic is in Calibrator / LabLink; this only runs it under
// lvt::runtime.
#include <CLI/CLI.hpp>

#include "calibrator.h"
#include "calibrator_options.h"
#include "runtime/service.h"
#include "runtime/subprocess.h"

namespace {

// Exit code of a run whose result was not published (refused, failed or stopped early):
// `lvt calibrate` and a unit file can tell it from a crash.
constexpr int kExitNotPublished = 2;

}  // namespace

int main(int argc, char** argv) {
  lvt::runtime::ServiceInfo info;
  info.name = "calibrator";
  info.description = "runs calibration plans over DDS and publishes the calibration in force";
  lvt::calibrator::CalibratorConfig config;
  std::string plan, output;
  return lvt::runtime::RunService(
      argc,
      argv,
      info,
      [&](CLI::App& app) {
        app.add_option(
            "--plan", plan, "calibration plan (TOML, deploy/plans/); overrides the config");
        app.add_option(
            "--out", output, "folder of the versioned calibrations; overrides the config");
        app.add_flag(
            "--exit-when-done", config.exit_when_done, "stop once the plan's result is written");
      },
      [&](lvt::runtime::ServiceContext& ctx) {
        if (!plan.empty()) config.plan = plan;
        if (!output.empty()) config.output_dir = output;
        const bool exit_flag = config.exit_when_done;
        const std::vector<lvt::config::ConfigError> errors =
            lvt::calibrator::ReadCalibratorConfig(ctx.lab(), ctx.name(), config);
        config.exit_when_done = config.exit_when_done || exit_flag;
        if (!errors.empty()) {
          for (const auto& e : errors) ctx.log().error("{}", e.ToString());
          return lvt::runtime::kExitConfig;
        }
        lvt::calibrator::CalibratorOptions options;
        if (!config.plan.empty()) options.plan = lvt::calibrator::LoadPlan(config.plan).plan;
        options.output_dir = config.output_dir;
        options.lvt_tool = lvt::runtime::SelfExecutable().parent_path() / "lvt";
        std::error_code ec;
        std::filesystem::create_directories(options.output_dir, ec);
        lvt::calibrator::Calibrator calibrator(ctx, options);
        if (config.republish_latest) calibrator.RepublishLatest();
        int code = lvt::runtime::kExitOk;
        if (!config.plan.empty()) {
          if (const std::string why = calibrator.CheckLab(); !why.empty()) {
            ctx.log().error("{}", why);
            return lvt::runtime::kExitConfig;
          }
          std::string done;
          if (options.plan.kind == "verify") {
            const std::string error = calibrator.RunVerify();
            done = error.empty() ? "verification written" : "verification failed: " + error;
            if (!error.empty()) code = kExitNotPublished;
          } else {
            const lvt::calibrator::RunOutcome outcome = calibrator.Run();
            if (!outcome.collected || !outcome.result.published || !outcome.error.empty())
              code = kExitNotPublished;
            done = !outcome.collected || !outcome.error.empty()
                       ? "calibration run failed: " + outcome.error
                   : outcome.result.published
                       ? "serving calibration v" + std::to_string(outcome.result.version)
                       : "calibration v" + std::to_string(outcome.result.version) +
                             " not published: " + outcome.result.not_published;
          }
          if (code == lvt::runtime::kExitOk)
            ctx.SetRunning(done);
          else
            ctx.SetDegraded(done);
          if (config.exit_when_done) return code;
        } else {
          ctx.SetRunning("serving the latest published calibration");
        }
        while (!ctx.WaitFor(std::chrono::milliseconds(200))) {
        }
        return code;
      });
}
