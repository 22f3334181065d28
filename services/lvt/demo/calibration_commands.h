// The live demo's calibration, with the tool's own commands as a researcher would type them
// (docs/demo.md, "Live scenarios", step 1): `lvt sim calibration-data` (the virtual lab's
// plotter and structure runs, the truth file beside them), `lvt calib internal`, `lvt calib
// lvt`. Each is a child process of this executable; their output goes to
// logs/calibration.log.
#pragma once

#include <string>

#include "config/lab_config.h"
#include "demo/demo.h"
#include "demo/run_config.h"
#include "runtime/subprocess.h"

namespace lvt::demo {

// Runs the three commands into `folder`; false with `error` (the command, its exit code and
// the log) at the first that fails.
bool RunCalibrationCommands(const DemoOptions& options,
                            const config::LabConfig& lab,
                            const RunFolder& folder,
                            std::string& error);

// The calibration through the services: `lvt calibrate` for the lab (the virtual lab, gateways,
// controllers and the calibrator over DDS) into <run folder>/calibrator/; the published
// version's folder in `made`. False with `error` when it did not publish.
bool RunCalibrator(const DemoOptions& options,
                   const RunFolder& folder,
                   std::filesystem::path& made,
                   std::string& error);

// The unit files (and the LVT report, for the floor) of a calibration folder into the run's
// calibration folder, where the run's config points the units; false with `error` naming a
// missing unit's file.
bool TakeCalibration(const std::filesystem::path& from,
                     const config::LabConfig& lab,
                     const RunFolder& folder,
                     std::string& error);

// A child's stdout and stderr appended to `log` (the demo's per-step log files).
runtime::SubprocessOptions AppendingTo(const std::filesystem::path& log);

}  // namespace lvt::demo
