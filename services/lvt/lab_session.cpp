#include "lab_session.h"

#include <ctime>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "calibration/floor_plane.h"
#include "lab_participant.h"
#include "tracker_options.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;

void ResolveUnitFiles(toml::table& root, const config::LabConfig& lab) {
  toml::array* units = root["unit"].as_array();
  if (units == nullptr) return;
  for (toml::node& node : *units) {
    toml::table* unit = node.as_table();
    if (unit == nullptr) continue;
    const int id = static_cast<int>((*unit)["id"].value_or<std::int64_t>(0));
    const config::UnitConfig* u = lab.FindUnit(id);
    if (u == nullptr) continue;
    for (const auto& [key, path] : {std::pair{"internal_calibration", u->internal_calibration},
                                    std::pair{"lvt_calibration", u->lvt_calibration}}) {
      if (path.empty())
        unit->erase(key);
      else
        unit->insert_or_assign(key, fs::absolute(path).string());
    }
  }
}

void ChooseServices(toml::table& root, const SessionOptions& options) {
  if (root["services"].as_table() == nullptr) root.insert_or_assign("services", toml::table{});
  toml::table& services = *root["services"].as_table();
  for (const std::string& name : options.services)
    if (services[name].as_table() == nullptr) services.insert_or_assign(name, toml::table{});
  int offset = 0;
  for (auto& [name, node] : services) {
    toml::table* section = node.as_table();
    if (section == nullptr) continue;
    const bool wanted =
        std::find(options.services.begin(), options.services.end(), std::string(name.str())) !=
        options.services.end();
    section->insert_or_assign("enabled", wanted);
    if (options.metrics_base_port == 0) {
      section->insert_or_assign("metrics_port", 0);
    } else if (options.metrics_base_port > 0) {
      section->insert_or_assign("metrics_port", options.metrics_base_port + offset);
      offset += 10;
    }
  }
}

void ChooseSimulation(toml::table& root, const SessionOptions& options) {
  toml::table* labsim = root["services"]["labsim"].as_table();
  if (labsim != nullptr) {
    labsim->insert_or_assign("realtime", true);
    if (!options.scenario.empty()) labsim->insert_or_assign("scenario", options.scenario);
    if (options.seed) labsim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
  }
  if (toml::table* sim = root["sim"].as_table()) {
    if (options.seed) sim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
    if (toml::table* subject = (*sim)["subject"].as_table(); subject && !options.scenario.empty())
      subject->insert_or_assign("scenario", options.scenario);
  }
}

}  // namespace

void ApplyMeasuredFloor(toml::table& lab_table,
                        const config::LabConfig& lab,
                        const fs::path& lvt_report) {
  toml::table* frame = lab_table["floor_frame"].as_table();
  if (frame == nullptr || !lab.floor_frame) return;
  std::ifstream in(lvt_report);
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (report.is_discarded() || !report.contains("floor")) return;
  const nlohmann::json& floor = report["floor"];
  calibration::FloorPlaneFit fit;
  fit.ok = floor.value("ok", false) && floor["up_in_global"].is_array() &&
           floor["up_in_global"].size() == 3;
  if (!fit.ok) return;
  for (int k = 0; k < 3; ++k) fit.up_in_global[k] = floor["up_in_global"][k].get<double>();
  fit.origin_above_plane_m = floor.value("origin_above_plane_m", 0.0);
  const config::FloorFrameConfig measured = tracker::WithMeasuredFloor(*lab.floor_frame, fit);
  frame->insert_or_assign(
      "up_in_global",
      toml::array{
          measured.up_in_global->x(), measured.up_in_global->y(), measured.up_in_global->z()});
  frame->insert_or_assign("reference_height_m", measured.reference_height_m);
}

std::string SessionStamp() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char text[32];
  std::strftime(text, sizeof(text), "%Y%m%dT%H%M%SZ", std::gmtime(&now));
  return text;
}

std::string ProjectFile(const std::string& relative) {
  if (fs::exists(relative)) return relative;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return relative;
  const fs::path beside = exe.parent_path().parent_path().parent_path() / relative;
  return fs::exists(beside) ? beside.string() : relative;
}

bool ReadLabFile(const config::LabConfig& lab, toml::table& root, std::string& error) {
  try {
    root = toml::parse_file(lab.path.string());
  } catch (const toml::parse_error& e) {
    error = lab.path.string() + ":" + std::to_string(e.source().begin.line) + ": " +
            std::string(e.description());
    return false;
  }
  toml::table* lab_table = root["lab"].as_table();
  if (lab_table == nullptr) {
    error = lab.path.string() + ": no [lab] table";
    return false;
  }
  if (!lab.cyclonedds_profile.empty())
    lab_table->insert_or_assign("cyclonedds_profile",
                                fs::absolute(lab.cyclonedds_profile).string());
  return true;
}

bool WriteSessionConfig(const config::LabConfig& lab,
                        const SessionOptions& options,
                        std::string& error) {
  toml::table root;
  if (!ReadLabFile(lab, root, error)) return false;
  toml::table* lab_table = root["lab"].as_table();
  if (options.domain >= 0) lab_table->insert_or_assign("dds_domain", options.domain);
  ResolveUnitFiles(root, lab);
  ChooseServices(root, options);
  ChooseSimulation(root, options);
  if (options.edit) options.edit(root);
  std::error_code ec;
  fs::create_directories(options.folder / "logs", ec);
  std::ofstream file(options.folder / "lab.toml");
  file << "# Written by `lvt` for one job; the lab it came from is " << lab.path.string() << "\n"
       << root << "\n";
  if (!file) {
    error = (options.folder / "lab.toml").string() + ": cannot write";
    return false;
  }
  return true;
}

LabSession::LabSession(fs::path config_path) : config_path_(std::move(config_path)) {
  const config::ConfigResult written = config::LoadLabConfig(config_path_);
  if (!written.usable()) {
    error_ = written.ErrorText();
    return;
  }
  const int domain = written.config->dds_domain;
  participant_ = OperatorParticipant(*written.config, domain, error_);
  if (!participant_) return;
  monitor_ = std::make_unique<dds::ServiceStatusMonitor>(*participant_);
  runtime::SubprocessOptions up;
  up.output = runtime::SubprocessOptions::Output::kAppendToFile;
  up.output_file = logs() / "lvt-up.log";
  // lvt up stops its services on SIGTERM; it gets one if this command dies without stopping
  // it, so no lab is left running unowned.
  up.terminate_with_parent = true;
  up_ = std::make_unique<runtime::Subprocess>(
      std::vector<std::string>{runtime::SelfExecutable().string(), "up", config_path_.string()},
      up);
  if (!up_->started()) error_ = "lvt up: " + up_->error();
}

LabSession::~LabSession() { Stop(); }

bool LabSession::FollowCalibrator(const fs::path& result,
                                  std::chrono::duration<double> budget,
                                  const std::function<void()>& each_pass,
                                  bool& calibrator_seen) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::string last_message;
  calibrator_seen = false;
  Clock::time_point gone_since = Clock::time_point::min();
  auto next_log_check = Clock::now();
  while (Clock::now() - start < budget) {
    // A calibrator that refuses its config may exit before its ServiceStatus is ever seen:
    // `lvt up` says so in its log, with the calibrator's own last words before it.
    if (Clock::now() >= next_log_check) {
      next_log_check = Clock::now() + std::chrono::milliseconds(500);
      std::ifstream in(logs() / "lvt-up.log");
      std::vector<std::string> errors;
      bool exited = false;
      for (std::string line; std::getline(in, line);) {
        if (line.rfind("[calibrator@", 0) == 0 && line.find(" error ") != std::string::npos)
          errors.push_back(line);
        if (line.rfind("[lvt-up] calibrator@", 0) == 0 &&
            (line.find(") exited with code") != std::string::npos ||
             line.find(") killed by signal") != std::string::npos))
          exited = true;
      }
      if (exited && !fs::exists(result)) {
        for (std::size_t i = errors.size() > 5 ? errors.size() - 5 : 0; i < errors.size(); ++i)
          std::cout << errors[i] << "\n";
        return false;
      }
    }
    if (each_pass) each_pass();
    monitor_->Poll();
    bool alive = false;
    for (const dds::ServiceStatusEntry& e : monitor_->Entries()) {
      if (e.service != "calibrator") continue;
      alive = e.alive;
      if (e.message != last_message) {
        last_message = e.message;
        std::cout << "[calibrator] " << e.message << std::endl;
      }
    }
    calibrator_seen = calibrator_seen || alive;
    if (fs::exists(result)) return true;
    // Gone without a result: the result file, written last, would be there if it had
    // finished; its last words are in the log.
    if (calibrator_seen && !alive) {
      if (gone_since == Clock::time_point::min()) gone_since = Clock::now();
      if (Clock::now() - gone_since > std::chrono::seconds(3)) return fs::exists(result);
    } else {
      gone_since = Clock::time_point::min();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return fs::exists(result);
}

int LabSession::Stop() {
  if (stopped_ || !up_ || !up_->started()) return 0;
  stopped_ = true;
  return up_->Stop(std::chrono::milliseconds(8000));
}

}  // namespace lvt::cli
