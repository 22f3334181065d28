// `lvt status [--config LAB.toml] [--domain N] [--wait S]`: the live services and units of a
// lab, as an operator checks them, from ServiceStatus (TRANSIENT_LOCAL: every live instance
// answers a newly started monitor at once) and liveliness (a killed service's instance turns
// NOT_ALIVE within its lease and is shown as gone).
#include <toml++/toml.h>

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
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/service_status.h"
#include "number_option.h"

namespace {

struct StatusOptions {
  std::string config_path;
  std::optional<int> domain;
  double wait_s = 2.0;
};

// Only what `lvt status` needs of the lab config: the domain, the DDS profile and the unit
// ids. Full validation belongs to common/runtime; here a wrong type is still named by key.
struct LabView {
  int domain = 0;
  std::string profile_uri;
  std::vector<int64_t> unit_ids;
  std::string name;
};

LabView ReadLab(const std::string& path) {
  LabView lab;
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ": " << e.description() << " (line " << e.source().begin.line << ")";
    throw std::runtime_error(os.str());
  }
  if (auto name = root["lab"]["name"].value<std::string>()) lab.name = *name;
  if (auto node = root["lab"]["dds_domain"]; node) {
    auto d = node.value<int64_t>();
    if (!d || *d < 0 || *d > 232)
      throw std::runtime_error(path + ": [lab] dds_domain must be an integer 0..232");
    lab.domain = static_cast<int>(*d);
  }
  if (auto node = root["lab"]["cyclonedds_profile"]; node) {
    auto p = node.value<std::string>();
    if (!p) throw std::runtime_error(path + ": [lab] cyclonedds_profile must be a string");
    std::filesystem::path profile(*p);
    if (profile.is_relative()) profile = std::filesystem::path(path).parent_path() / profile;
    lab.profile_uri = "file://" + std::filesystem::absolute(profile).lexically_normal().string();
  }
  if (auto units = root["unit"].as_array()) {
    for (size_t i = 0; i < units->size(); ++i) {
      auto id =
          (*units)[i].as_table() ? (*(*units)[i].as_table())["id"].value<int64_t>() : std::nullopt;
      if (!id || *id < 1) {
        throw std::runtime_error(path + ": unit[" + std::to_string(i) +
                                 "].id must be an integer >= 1");
      }
      lab.unit_ids.push_back(*id);
    }
  }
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
  if (!opt.config_path.empty()) lab = ReadLab(opt.config_path);
  const int domain = opt.domain.value_or(lab.domain);
  // Profile: CYCLONEDDS_URI wins, then the lab's, then the project's loopback profile, so
  // the tool never talks to a real network by accident.
  lvt::dds::Participant participant(domain, lvt::dds::ChooseProfile(lab.profile_uri));
  lvt::dds::ServiceStatusMonitor monitor(participant);
  // Durable statuses of live writers arrive right after discovery; waiting the full time
  // also lets a writer that dies meanwhile be seen gone.
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                             std::chrono::duration<double>(opt.wait_s));
  while (std::chrono::steady_clock::now() < until) {
    monitor.Poll();
    monitor.reader().WaitForData(std::chrono::milliseconds(50));
  }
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
      ->check(lvt::cli::IntegerIn(0, 232, "give a DDS domain id"));
  app.add_option("--wait", opt->wait_s, "seconds to listen before printing")
      ->check(lvt::cli::NumberIn(0.0, 600.0, "give seconds, e.g. 2"));
  return [opt] { return RunStatus(*opt); };
});
