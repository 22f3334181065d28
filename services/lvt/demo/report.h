// What the demo hands back (docs/demo.md, "Report"): the JSON report, written to a file,
// and a short summary on the terminal: the headline figures beside their true-calibration
// floor and the thesis' own figures, and where the report and the logs are.
#pragma once

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "evaluation/statistics.h"

namespace lvt::demo {

struct LiveScores;
struct StaticCalibration;
struct StaticMapResult;
struct UnitParameterErrors;
struct LatencySamples;

// `x` with `digits` decimals.
std::string Fixed(double x, int digits);

// Time since the demo started, as the progress lines show it ("12.3 s").
class Stopwatch {
 public:
  std::string Elapsed() const;

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// {n, mean, median, p50, p95, p99, max}; a figure of an empty set is null.
nlohmann::json StatsJson(const evaluation::Stats& s);

// The static map's report. `map` is null when the calibration was rejected (the report then
// says why and has no map).
struct StaticReportFacts {
  std::string lab_name;
  std::uint64_t seed = 0;
  int frames_per_position = 0;
  bool floor_mat = false;
  bool thesis_calibration = false;
  std::vector<std::string> without_effects = {};
};
nlohmann::json StaticReport(const StaticReportFacts& facts,
                            const StaticCalibration& calibration,
                            const std::vector<UnitParameterErrors>& unit_errors,
                            const StaticMapResult* map);

struct LiveReportFacts {
  std::string lab_name;
  std::string scenario;
  std::string run_folder;
  std::uint64_t camera_frames = 0;
  std::size_t units = 0;
  std::uint64_t deadline_missed = 0;  // the demo's own CameraFrame reader
  int lvt_up_exit = 0;
  std::vector<std::string> not_built = {};
  // The recorder's file ("" when the recorder did not run) and the summary it wrote when it
  // stopped (docs/recording.md "Summary"; null when it wrote none).
  std::string recording = {};
  nlohmann::json recording_summary = nullptr;
};
nlohmann::json LiveReport(const LiveReportFacts& facts,
                          const LiveScores& scores,
                          const LatencySamples& latency);

// Writes `report` to `path`; false with `error` when it cannot.
bool WriteReport(const nlohmann::json& report,
                 const std::filesystem::path& path,
                 std::string& error);

// The terminal summaries: a table of the headline figures, then where things are.
void PrintStaticSummary(const StaticMapResult& map,
                        const StaticCalibration& calibration,
                        const std::filesystem::path& report);
void PrintLiveSummary(const LiveScores& scores,
                      const LatencySamples& latency,
                      const LiveReportFacts& facts,
                      const std::filesystem::path& report,
                      const std::filesystem::path& logs);

}  // namespace lvt::demo
