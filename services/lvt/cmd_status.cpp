// `lvt status [--config LAB.toml] [--domain N] [--wait S]`: the live services and units of a
// lab, as an operator checks them, from ServiceStatus (TRANSIENT_LOCAL: every live instance
// answers a newly started monitor at once) and liveliness (a killed service's instance turns
// NOT_ALIVE within its lease and is shown as gone).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "command_registry.h"
#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/service_status.h"
#include "dds/topics.h"
#include "lab_participant.h"
#include "runtime/number_option.h"

namespace {

struct StatusOptions {
  std::string config_path;
  std::optional<int> domain;
  double wait_s = 2.0;
};

// The lab config, checked as every service checks it (config::LoadLabConfig): `lvt status`
// on a file the services would refuse says so instead of guessing a domain.
struct LabView {
  int domain = 0;
  std::vector<int64_t> unit_ids;
  std::string name;
  std::optional<lvt::config::LabConfig> config;  // with --config
};

std::optional<LabView> ReadLab(const std::string& path) {
  const lvt::config::ConfigResult loaded = lvt::config::LoadLabConfig(path);
  if (!loaded.usable()) {
    for (const lvt::config::ConfigError& e : loaded.errors) std::cerr << e.ToString() << "\n";
    std::cerr << "lvt status: fix the lab config (or leave out --config)\n";
    return std::nullopt;
  }
  const lvt::config::LabConfig& config = *loaded.config;
  LabView lab;
  lab.name = config.name;
  lab.domain = config.dds_domain;
  for (const lvt::config::UnitConfig& unit : config.units) lab.unit_ids.push_back(unit.id);
  lab.config = config;
  return lab;
}

std::string Age(int64_t now_ns, int64_t t_ns) {
  if (t_ns <= 0) return "-";
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << static_cast<double>(now_ns - t_ns) * 1e-9 << "s";
  return os.str();
}

int RunStatus(const StatusOptions& opt) {
  LabView lab;
  if (!opt.config_path.empty()) {
    std::optional<LabView> read = ReadLab(opt.config_path);
    if (!read) return 1;
    lab = *read;
  }
  const int domain = opt.domain.value_or(lab.domain);
  // Profile: CYCLONEDDS_URI wins, then the lab's, then the project's loopback profile, so
  // the tool never talks to a real network by accident; a secure lab is seen as the operator.
  std::unique_ptr<lvt::dds::Participant> participant;
  if (lab.config) {
    std::string error;
    participant = lvt::cli::OperatorParticipant(*lab.config, domain, error);
    if (!participant) {
      std::cerr << "lvt status: " << error << "\n";
      return 1;
    }
  } else {
    participant = std::make_unique<lvt::dds::Participant>(domain, lvt::dds::ChooseProfile());
  }
  lvt::dds::ServiceStatusMonitor monitor(*participant);
  // The calibration in force per unit: the newest UnitCalibration its publisher (the
  // calibrator) still serves; none means the services run on their lab config's files.
  lvt::dds::Topic<lvt_UnitCalibration> calibration_topic(*participant);
  lvt::dds::Reader<lvt_UnitCalibration> calibrations(*participant, calibration_topic);
  struct Published {
    uint32_t version = 0;
    int64_t t_created_ns = 0;
    std::string lvt_file;
  };
  std::map<int32_t, Published> published;
  const auto take_calibrations = [&] {
    for (const auto& s : calibrations.Take(16)) {
      if (!s.valid() || s.data.version < published[s.data.unit_id].version) continue;
      published[s.data.unit_id] = {
          s.data.version, s.data.t_created_ns, s.data.lvt_calibration_file};
    }
  };
  // Durable statuses of live writers arrive right after discovery; waiting the full time
  // also lets a writer that dies meanwhile be seen gone.
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                             std::chrono::duration<double>(opt.wait_s));
  while (std::chrono::steady_clock::now() < until) {
    monitor.Poll();
    take_calibrations();
    monitor.reader().WaitForData(std::chrono::milliseconds(50));
  }
  take_calibrations();
  monitor.Poll();
  const auto entries = monitor.Entries();
  const int64_t now_ns = dds_time();

  size_t alive = 0;
  for (const auto& e : entries) alive += e.alive ? 1 : 0;
  std::cout << "lab " << (lab.name.empty() ? "-" : lab.name) << ", DDS domain " << domain << ": "
            << alive << " live service instance(s)\n";
  std::cout << std::left << std::setw(20) << "SERVICE" << std::setw(10) << "INSTANCE"
            << std::setw(10) << "STATE" << std::setw(8) << "PID" << std::setw(16) << "HOST"
            << std::setw(10) << "VERSION" << std::setw(8) << "AGE"
            << "MESSAGE\n";
  std::map<int32_t, std::vector<std::string>> services_of_unit;
  for (const auto& e : entries) {
    const std::string state = e.alive ? std::string(lvt::dds::ServiceStateName(e.state)) : "GONE";
    std::cout << std::left << std::setw(20) << e.service << std::setw(10) << e.instance_id
              << std::setw(10) << state << std::setw(8) << e.pid << std::setw(16) << e.host
              << std::setw(10) << e.version << std::setw(8) << Age(now_ns, e.t_ns) << e.message
              << "\n";
    if (e.alive && e.instance_id > 0) services_of_unit[e.instance_id].push_back(e.service);
  }
  std::set<int64_t> units(lab.unit_ids.begin(), lab.unit_ids.end());
  for (const auto& [unit, list] : services_of_unit) units.insert(unit);
  int missing = 0;
  if (!units.empty()) std::cout << "units:\n";
  for (int64_t unit : units) {
    auto it = services_of_unit.find(static_cast<int32_t>(unit));
    std::cout << "  unit " << unit << ": ";
    if (it == services_of_unit.end()) {
      std::cout << "no live service";
      ++missing;
    } else {
      for (size_t i = 0; i < it->second.size(); ++i) std::cout << (i ? ", " : "") << it->second[i];
    }
    const auto p = published.find(static_cast<int32_t>(unit));
    if (p != published.end() && p->second.version > 0)
      std::cout << "; calibration v" << p->second.version << " (made "
                << Age(now_ns, p->second.t_created_ns) << " ago, " << p->second.lvt_file << ")";
    else
      std::cout << "; calibration: none published (the lab config's files, version 1)";
    std::cout << "\n";
  }
  // Exit 2 when the lab config names a unit that has no live service: scripts can check.
  return missing > 0 && !lab.unit_ids.empty() ? 2 : 0;
}

}  // namespace

LVT_REGISTER_COMMAND(status, [](CLI::App& app) {
  app.description("list the live services and units of a lab (ServiceStatus + liveliness)");
  auto opt = std::make_shared<StatusOptions>();
  app.add_option("--config", opt->config_path, "lab config (TOML): domain, DDS profile, units")
      ->check(CLI::ExistingFile);
  app.add_option("--domain", opt->domain, "DDS domain id (default: [lab] dds_domain or 0)")
      ->check(lvt::runtime::IntegerIn(0, lvt::config::kMaxDomainId, "give a DDS domain id"));
  app.add_option("--wait", opt->wait_s, "seconds to listen before printing")
      ->check(lvt::runtime::NumberIn(0.0, 600.0, "give seconds, e.g. 2"));
  return [opt] { return RunStatus(*opt); };
});
