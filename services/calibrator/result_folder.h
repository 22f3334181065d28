// The calibrator's output folder (docs/calibrator.md, "Results"): one folder per calibration,
// v<N>/ with N the UnitCalibration version it is published as, holding everything needed to
// redo or audit it: the calibration-data file, the plan, the unit files, the solve's report and
// log, and calibration.json (verdict, checksums, software version, what was published).
// calibration.json is written last (atomically): a folder without it is an interrupted run,
// which nothing reads and whose version number is not reused. <root>/last-run.json is the
// summary of the newest run.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lvt::calibrator {

struct ResultSummary {
  unsigned version = 0;
  std::filesystem::path folder;
  std::string plan_name;
  std::string lab_name;
  std::string software_version;
  std::string input_digest;  // FNV-1a 64 hex of calibration-data.txt (config::ConfigHash)
  std::string verdict;       // "good", "marginal", "rejected", or "not-solved"
  std::string reason;        // the solve's reason, or why nothing was solved
  double rms_su = 0.0;
  int observations = 0;  // image points in the solve
  int outliers = 0;
  std::vector<int> units;
  bool published = false;
  std::string not_published;                   // why not, when not
  std::vector<std::string> poorly_determined;  // parameters above the plan's limits
  int steps = 0;
  int observations_collected = 0;  // [lvt] rows written
  double collect_s = 0.0;
  double solve_s = 0.0;
  std::uint64_t frames = 0;
  std::uint64_t window_restarts = 0;
  std::uint64_t samples_rejected = 0;
};

// Version 1 is what the services load from the lab config at start (wire::CalibrationFeed):
// the calibrator's first result is 2, then one more than the highest folder (complete or not).
unsigned NextVersion(const std::filesystem::path& root);
std::filesystem::path VersionFolder(const std::filesystem::path& root, unsigned version);
// The newest complete folder whose calibration.json says published, if any.
std::optional<ResultSummary> LatestPublished(const std::filesystem::path& root);

// Writes calibration.json into summary.folder, and with `last_run` <root>/last-run.json too
// (the run is over: `lvt calibrate` stops the lab when it appears); empty or the error.
std::string WriteSummary(const ResultSummary& summary,
                         const std::filesystem::path& root,
                         bool last_run);
std::optional<ResultSummary> ReadSummary(const std::filesystem::path& file);

// Runs `lvt calib lvt` on folder/calibration-data.txt with the units' internal files (already in
// the folder), output into the folder, its output into folder/solve.log. Fills verdict, reason,
// rms, observations and outliers from its report. False (with reason) when it could not run or
// refused the data.
struct SolveRequest {
  std::filesystem::path lvt_tool;
  std::filesystem::path folder;
  std::vector<std::filesystem::path> internal_files;
  std::string harmonic = "auto";
  int harmonic_cycles = 1;
};
bool Solve(const SolveRequest& request, ResultSummary& summary);

// Each parameter of each unit file whose standard deviation (the square root of its
// covariance diagonal) is above its limit, named with both ("unit 1 x_om.y: sigma 131 mm
// above 10 mm"); empty when all are within.
struct DeterminationLimits {
  double rotation_rad = 0.002;
  double position_m = 0.010;
  double gamma_rad = 0.001;
};
std::vector<std::string> PoorlyDetermined(const std::filesystem::path& folder,
                                          const std::vector<int>& units,
                                          const DeterminationLimits& limits);

}  // namespace lvt::calibrator
