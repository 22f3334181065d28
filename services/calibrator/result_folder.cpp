#include "result_folder.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "runtime/subprocess.h"

namespace lvt::calibrator {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// "v12" -> 12; 0 for anything else.
unsigned VersionOf(const std::string& name) {
  if (name.size() < 2 || name[0] != 'v') return 0;
  const std::string digits = name.substr(1);
  unsigned v = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  return ec == std::errc() && end == digits.data() + digits.size() ? v : 0;
}

json ToJson(const ResultSummary& s) {
  return {{"version", s.version},
          {"folder", s.folder.string()},
          {"plan", s.plan_name},
          {"lab", s.lab_name},
          {"software_version", s.software_version},
          {"input_digest", s.input_digest},
          {"verdict", s.verdict},
          {"reason", s.reason},
          {"rms_su", s.rms_su},
          {"observations", s.observations},
          {"outliers", s.outliers},
          {"units", s.units},
          {"published", s.published},
          {"not_published", s.not_published},
          {"poorly_determined", s.poorly_determined},
          {"steps", s.steps},
          {"observations_collected", s.observations_collected},
          {"collect_s", s.collect_s},
          {"solve_s", s.solve_s},
          {"frames", s.frames},
          {"window_restarts", s.window_restarts},
          {"samples_rejected", s.samples_rejected}};
}

}  // namespace

unsigned NextVersion(const fs::path& root) {
  unsigned highest = 1;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(root, ec))
    highest = std::max(highest, VersionOf(e.path().filename().string()));
  return highest + 1;
}

fs::path VersionFolder(const fs::path& root, unsigned version) {
  return root / ("v" + std::to_string(version));
}

std::optional<ResultSummary> ReadSummary(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  const json j = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  try {
    ResultSummary s;
    s.version = j.at("version").get<unsigned>();
    s.folder = j.at("folder").get<std::string>();
    s.plan_name = j.value("plan", "");
    s.lab_name = j.value("lab", "");
    s.verdict = j.value("verdict", "");
    s.reason = j.value("reason", "");
    s.published = j.value("published", false);
    s.units = j.value("units", std::vector<int>{});
    s.rms_su = j.value("rms_su", 0.0);
    return s;
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

std::optional<ResultSummary> LatestPublished(const fs::path& root) {
  std::optional<ResultSummary> best;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(root, ec)) {
    const std::string name = e.path().filename().string();
    const unsigned v = VersionOf(name);
    if (v == 0) continue;
    // An interrupted run has no calibration.json.
    std::optional<ResultSummary> s = ReadSummary(e.path() / "calibration.json");
    if (!s || !s->published || s->version != v) continue;
    s->folder = e.path();
    if (!best || s->version > best->version) best = s;
  }
  return best;
}

std::string WriteSummary(const ResultSummary& summary, const fs::path& root, bool last_run) {
  const std::string text = ToJson(summary).dump(2) + "\n";
  std::vector<fs::path> files = {summary.folder / "calibration.json"};
  if (last_run) files.push_back(root / "last-run.json");
  for (const fs::path& file : files) {
    const fs::path tmp = file.string() + ".tmp";
    {
      std::ofstream out(tmp);
      out << text;
      if (!out) return tmp.string() + ": cannot write";
    }
    std::error_code ec;
    fs::rename(tmp, file, ec);
    if (ec) return file.string() + ": " + ec.message();
  }
  return {};
}

bool Solve(const SolveRequest& request, ResultSummary& summary) {
  std::vector<std::string> argv = {request.lvt_tool.string(),
                                   "calib",
                                   "lvt",
                                   "--input",
                                   (request.folder / "calibration-data.txt").string(),
                                   "--output-dir",
                                   request.folder.string(),
                                   "--harmonic",
                                   request.harmonic,
                                   "--harmonic-cycles",
                                   std::to_string(request.harmonic_cycles),
                                   "--internal"};
  for (const fs::path& f : request.internal_files) argv.push_back(f.string());
  runtime::SubprocessOptions options;
  options.output = runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = request.folder / "solve.log";
  options.terminate_with_parent = true;
  const auto start = std::chrono::steady_clock::now();
  runtime::Subprocess child(argv, options);
  const int code = child.started() ? child.WaitToEnd() : -1;
  summary.solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ifstream in(request.folder / "lvt-calibration-report.json");
  const json report = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!report.is_discarded() && report.is_object()) {
    summary.verdict = report.value("verdict", "");
    summary.reason = report.value("reason", "");
    summary.rms_su = report.value("rms_su", 0.0);
    summary.observations = report.value("num_observations", 0);
    summary.outliers = report.value("num_outliers", 0);
  }
  if (code == 0) return true;
  if (summary.verdict.empty()) summary.verdict = "not-solved";
  if (summary.reason.empty())
    summary.reason = "`lvt calib lvt` " +
                     (child.started() ? "exited with " + std::to_string(code)
                                      : "did not start: " + child.error()) +
                     "; see " + (request.folder / "solve.log").string();
  return false;
}

std::vector<std::string> PoorlyDetermined(const fs::path& folder,
                                          const std::vector<int>& units,
                                          const DeterminationLimits& limits) {
  std::vector<std::string> found;
  for (int id : units) {
    const fs::path file = folder / ("unit" + std::to_string(id) + "-lvt.json");
    std::ifstream in(file);
    const json unit = json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (unit.is_discarded() || !unit.contains("covariance") ||
        !unit.contains("covariance_parameters")) {
      found.push_back("unit " + std::to_string(id) + ": " + file.string() +
                      " has no covariance to judge it by");
      continue;
    }
    const json& names = unit["covariance_parameters"];
    const json& cov = unit["covariance"];
    const std::string who = "unit " + std::to_string(id) + " ";
    if (!names.is_array() || !cov.is_array() || cov.size() != names.size()) {
      found.push_back(who + "covariance: not a square matrix over covariance_parameters");
      continue;
    }
    for (std::size_t i = 0; i < names.size(); ++i) {
      const std::string name = names[i].is_string() ? names[i].get<std::string>() : "?";
      // Rotation vectors (M_cm.w*, M_om.w*), positions (x_cm.*, x_om.*) and the mirror tilt;
      // the encoder harmonic has no limit here.
      const bool rotation = name.rfind("M_", 0) == 0;
      const bool position = name.rfind("x_", 0) == 0;
      const bool gamma = name == "gamma";
      if (!rotation && !position && !gamma) continue;
      // A singular information matrix gives inf, which the file holds as null: undetermined.
      const json& row = cov[i];
      const bool finite = row.is_array() && row.size() == names.size() && row[i].is_number() &&
                          std::isfinite(row[i].get<double>());
      const double sigma = finite ? std::sqrt(std::max(0.0, row[i].get<double>())) : INFINITY;
      const double limit = rotation   ? limits.rotation_rad
                           : position ? limits.position_m
                                      : limits.gamma_rad;
      if (sigma <= limit) continue;
      const char* unit_text = position ? " mm" : " mrad";
      std::ostringstream text;
      text.precision(3);
      text << who << name << ": sigma " << sigma * 1e3 << unit_text << " above " << limit * 1e3
           << unit_text;
      found.push_back(text.str());
    }
  }
  return found;
}

}  // namespace lvt::calibrator
