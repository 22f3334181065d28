// The run folder and the run's lab config (docs/demo.md, "Live scenarios", steps 2-3).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "config/lab_config.h"
#include "demo/demo.h"

namespace lvt::demo {

// Where a run keeps what it makes; every path the demo writes is named here.
struct RunFolder {
  std::filesystem::path root;
  std::filesystem::path calibration() const { return root / "calib"; }
  std::filesystem::path logs() const { return root / "logs"; }
  std::filesystem::path calibration_data() const { return root / "calibration-data.csv"; }
  std::filesystem::path lab_config() const { return root / "lab.toml"; }
  // The recorder's file, and the summary it writes when it stops (docs/recording.md).
  std::filesystem::path recording() const { return root / "recording.mcap"; }
  std::filesystem::path recording_summary() const { return root / "recording.summary.json"; }
  // The report: `given` (--report), by default report.json here.
  std::filesystem::path report(const std::string& given) const {
    return given.empty() ? root / "report.json" : std::filesystem::path(given);
  }
  // A unit's calibration file as `lvt calib internal|lvt` names it (`kind`: internal, lvt).
  std::filesystem::path UnitCalibration(int unit_id, const std::string& kind) const;
};

// `requested`, or a new folder under $TMPDIR; created.
RunFolder MakeRunFolder(const std::string& requested);

// The services the live system needs, in the order a reader of the report expects them.
const std::vector<std::string>& LiveServices();

// The virtual lab's name of a live scenario (walk -> walker); empty for an unknown one.
std::string SimScenario(const std::string& scenario);

// Writes folder.lab_config(): the lab as given (its file, [sim] included) with every unit
// pointed at this run's calibration files, the live services enabled (the recorder writing
// folder.recording(), whatever the lab file says about the recorder's file), the scenario chosen,
// and, for parallel runs, the domain and metrics ports of `options`. The services whose
// executable is not built are left disabled and listed in `not_built`.
bool WriteRunConfig(const config::LabConfig& lab,
                    const DemoOptions& options,
                    const RunFolder& folder,
                    std::vector<std::string>& not_built,
                    std::string& error);

}  // namespace lvt::demo
