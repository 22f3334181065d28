#include "demo/run_config.h"

#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "lab_session.h"
#include "runtime/subprocess.h"
#include "tracker_options.h"

namespace lvt::demo {
namespace {

namespace fs = std::filesystem;

void PointUnitsAtCalibration(toml::table& root, const RunFolder& folder) {
  toml::array* units = root["unit"].as_array();
  if (units == nullptr) return;
  for (toml::node& node : *units) {
    toml::table* unit = node.as_table();
    if (unit == nullptr) continue;
    const int id = static_cast<int>((*unit)["id"].value_or<std::int64_t>(0));
    unit->insert_or_assign("internal_calibration", folder.UnitCalibration(id, "internal").string());
    unit->insert_or_assign("lvt_calibration", folder.UnitCalibration(id, "lvt").string());
  }
}

// Every [services.*] section: enabled when it is a live service and built, with its own
// metrics port when the run asks for a port range.
void EnableLiveServices(toml::table& root,
                        const LiveOptions& options,
                        const RunFolder& folder,
                        std::vector<std::string>& not_built) {
  if (root["services"].as_table() == nullptr) root.insert_or_assign("services", toml::table{});
  toml::table& services = *root["services"].as_table();
  // The demo always records: a lab file without a recorder section gets one.
  if (services["recorder"].as_table() == nullptr)
    services.insert_or_assign("recorder", toml::table{});
  toml::table& recorder = *services["recorder"].as_table();
  recorder.erase("folder");
  recorder.insert_or_assign("file", folder.recording().string());
  const fs::path bin_dir = runtime::SelfExecutable().parent_path();
  int offset = 0;
  for (auto& [name, node] : services) {
    toml::table* section = node.as_table();
    if (section == nullptr) continue;
    const std::string service(name.str());
    const bool live =
        std::find(LiveServices().begin(), LiveServices().end(), service) != LiveServices().end();
    std::string executable = "lvt-" + service;
    std::replace(executable.begin(), executable.end(), '_', '-');
    const bool built = fs::exists(bin_dir / executable);
    section->insert_or_assign("enabled", live && built);
    if (!built) not_built.push_back(service);
    if (options.metrics_base_port > 0) {
      section->insert_or_assign("metrics_port", options.metrics_base_port + offset);
      offset += 10;
    }
  }
}

// Issue 6's sprint case: the path passes 3 m from the units' row (they stand at the lab's
// smallest y), with 8 m of run-up and run-out beyond the area so that the subject's turn at
// each end of its back-and-forth path (instant, in the virtual lab) happens where no mirror
// is asked to follow it.
void MoveSprintPath(toml::table& root, toml::table& subject) {
  double units_y = 1e9;
  if (const toml::array* sim_units = root["sim"]["unit"].as_array()) {
    for (const toml::node& u : *sim_units) {
      const toml::table* t = u.as_table();
      const toml::array* c = t ? (*t)["camera_centre_m"].as_array() : nullptr;
      if (c && c->size() == 3) units_y = std::min(units_y, c->get(1)->value_or(1e9));
    }
  }
  if (units_y < 1e8) {
    subject.insert_or_assign("start_m", toml::array{-8.0, units_y + 3.0});
    subject.insert_or_assign("path_length_m", 7.3 + 16.0);
  }
}

void SetScenario(toml::table& root, const DemoOptions& options) {
  const std::string scenario = SimScenario(options.scenario);
  if (toml::table* labsim = root["services"]["labsim"].as_table()) {
    labsim->insert_or_assign("scenario", scenario);
    labsim->insert_or_assign("realtime", true);
    if (options.seed) labsim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
  }
  if (toml::table* subject = root["sim"]["subject"].as_table()) {
    subject->insert_or_assign("scenario", scenario);
    if (options.scenario == "sprint") MoveSprintPath(root, *subject);
  }
  if (options.seed) {
    if (toml::table* sim = root["sim"].as_table())
      sim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
  }
}

}  // namespace

fs::path RunFolder::UnitCalibration(int unit_id, const std::string& kind) const {
  return calibration() / ("unit" + std::to_string(unit_id) + "-" + kind + ".json");
}

RunFolder MakeRunFolder(const std::string& requested) {
  RunFolder folder;
  if (!requested.empty()) {
    folder.root = fs::absolute(requested);
  } else {
    const char* tmp = std::getenv("TMPDIR");
    const fs::path base = tmp != nullptr && *tmp != '\0' ? fs::path(tmp) : fs::path("/tmp");
    const auto stamp = std::chrono::duration_cast<std::chrono::seconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
    folder.root = base / ("lvt-demo-" + std::to_string(stamp) + "-" + std::to_string(::getpid()));
  }
  fs::create_directories(folder.root);
  return folder;
}

const std::vector<std::string>& LiveServices() {
  static const std::vector<std::string> services = {
      "labsim", "camera_gateway", "mirror_controller", "tracker", "recorder"};
  return services;
}

std::string SimScenario(const std::string& scenario) {
  if (scenario == "walk") return "walker";
  if (scenario == "run") return "runner";
  if (scenario == "sprint") return "sprinter";
  if (scenario == "blind-walk") return "blind-walk";
  return {};
}

bool WriteRunConfig(const config::LabConfig& lab,
                    const DemoOptions& options,
                    const RunFolder& folder,
                    std::vector<std::string>& not_built,
                    std::string& error) {
  toml::table root;
  if (!cli::ReadLabFile(lab, root, error)) return false;
  toml::table* lab_table = root["lab"].as_table();
  if (options.live.domain >= 0) lab_table->insert_or_assign("dds_domain", options.live.domain);
  PointUnitsAtCalibration(root, folder);
  cli::ApplyMeasuredFloor(*lab_table, lab, folder.calibration() / "lvt-calibration-report.json");
  EnableLiveServices(root, options.live, folder, not_built);
  SetScenario(root, options);
  std::ofstream file(folder.lab_config());
  file << "# Written by `lvt demo` for one run; the lab it came from is " << lab.path.string()
       << "\n"
       << root << "\n";
  if (!file) {
    error = folder.lab_config().string() + ": cannot write";
    return false;
  }
  return true;
}

}  // namespace lvt::demo
