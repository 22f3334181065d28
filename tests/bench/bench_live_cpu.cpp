// bench_live_cpu: what the live lab costs, per service and per unit (issue 17's CPU goal;
// issue 16's security cost). Not a test: it prints figures and ratios, asserts nothing.
//
// It calibrates a lab with `lvt demo` once, then runs it under `lvt up` in each mode asked
// (plain, and secure with a PKI from `lvt pki init`) and reads every service's CPU time
// (utime + stime) and resident memory from /proc at both ends of a window after a warm-up.
// Per service: % of one core, MB resident, and CPU per frame (a per-unit service per frame of
// its unit; the tracker and recorder per frame set). Then the totals beside the goals of
// issue 17 (all services but the virtual lab <= 15 % of a core for 2 units at 200 Hz; <= 3 %
// per unit), and secure / plain side by side. The load average before each window is printed:
// on a shared machine the figures are only as good as the quiet. A JSON summary goes to the
// work folder. It signals only the processes it started, by PID.
//
//   build/bin/bench_live_cpu                       # virtual-lab-2, plain and secure, 20 s each
//   build/bin/bench_live_cpu --modes plain --seconds 30 --lab deploy/labs/virtual-lab-4.toml
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../runtime/process_util.h"
#include "config/lab_config.h"
#include "runtime/subprocess.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;

constexpr int kDomain = 122;             // docs/architecture.md: benchmarks 120-124
constexpr int kMetricsBasePort = 20100;  // 20100-20199

fs::path SelfDir() { return lvt::runtime::SelfExecutable().parent_path(); }
using lvt::test::ReadText;

int Run(const std::vector<std::string>& argv, const fs::path& log) {
  lvt::runtime::SubprocessOptions options;
  options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  lvt::runtime::Subprocess child(argv, options);
  return child.Wait(15min).value_or(-1);
}

struct Sample {
  std::string tag;  // service@instance
  std::string service;
  int instance = 0;
  double cpu_s = 0.0;  // utime + stime
  double rss_mb = 0.0;
};

// The services `lvt up` (pid) runs, read from /proc.
std::map<pid_t, Sample> Snapshot(pid_t up) {
  std::map<pid_t, Sample> out;
  std::istringstream children(
      ReadText("/proc/" + std::to_string(up) + "/task/" + std::to_string(up) + "/children"));
  for (pid_t pid; children >> pid;) {
    const std::string dir = "/proc/" + std::to_string(pid);
    std::string cmdline = ReadText(dir + "/cmdline");
    std::vector<std::string> args;
    for (std::size_t at = 0; at < cmdline.size();) {
      const std::size_t end = cmdline.find('\0', at);
      args.push_back(cmdline.substr(at, end - at));
      at = end == std::string::npos ? cmdline.size() : end + 1;
    }
    Sample s;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] == "--name") s.service = args[i + 1];
      if (args[i] == "--instance") s.instance = std::stoi(args[i + 1]);
    }
    if (s.service.empty()) continue;
    s.tag = s.service + "@" + std::to_string(s.instance);
    const std::optional<double> cpu = lvt::test::ProcessCpuSeconds(pid);
    if (!cpu) continue;
    s.cpu_s = *cpu;
    std::smatch m;
    const std::string status = ReadText(dir + "/status");
    if (std::regex_search(status, m, std::regex(R"(VmRSS:\s+(\d+) kB)")))
      s.rss_mb = std::stod(m[1]) / 1024.0;
    out[pid] = s;
  }
  return out;
}

// The 1-minute load average.
std::string LoadAverage() {
  std::istringstream in(lvt::test::LoadAverages());
  std::string one;
  in >> one;
  return one;
}

// One mode's window: per service CPU % of a core, MB, us per frame.
json Measure(const fs::path& lab,
             const fs::path& log,
             double warmup_s,
             double seconds,
             double frame_rate_hz) {
  lvt::runtime::SubprocessOptions options;
  options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  lvt::runtime::Subprocess up({(SelfDir() / "lvt").string(), "up", lab.string()}, options);
  std::this_thread::sleep_for(std::chrono::duration<double>(warmup_s));
  const std::string load = LoadAverage();
  const auto before = Snapshot(up.pid());
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const auto after = Snapshot(up.pid());
  const double window =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  up.Signal(SIGTERM);
  up.Wait(60s);
  json services = json::object();
  const double frames = frame_rate_hz * window;
  for (const auto& [pid, a] : after) {
    const auto b = before.find(pid);
    if (b == before.end()) continue;  // restarted meanwhile: not comparable
    const double cpu = a.cpu_s - b->second.cpu_s;
    services[a.tag] = {{"service", a.service},
                       {"cpu_percent", 100.0 * cpu / window},
                       {"rss_mb", a.rss_mb},
                       {"cpu_us_per_frame", 1e6 * cpu / frames}};
  }
  return {{"window_s", window}, {"load_average_before", load}, {"services", services}};
}

// What DDS itself costs here, measured in the same run with Cyclone's own ddsperf: one writer
// at the encoder rate with two readers, which is a unit's servo loop (EncoderSample in to the
// controller, ServoCommand out to the virtual lab and the recorder). A controller carries one
// such stream in and one out, so their sum is the least a unit can cost with its servo loop
// on DDS, whatever the services do.
json MeasureDdsFloor(double rate_hz, double seconds, const fs::path& log) {
  const std::string ddsperf = "/usr/bin/ddsperf";
  if (!fs::exists(ddsperf)) return {{"skipped", "no " + ddsperf + " (package cyclonedds-tools)"}};
  lvt::runtime::SubprocessOptions options;
  options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  const std::string domain = std::to_string(kDomain);
  const std::string duration = std::to_string(static_cast<int>(seconds + 4.0));
  std::vector<std::unique_ptr<lvt::runtime::Subprocess>> readers;
  for (int i = 0; i < 2; ++i)
    readers.push_back(std::make_unique<lvt::runtime::Subprocess>(
        std::vector<std::string>{ddsperf, "-D", duration, "-i", domain, "sub"}, options));
  lvt::runtime::Subprocess writer({ddsperf,
                                   "-D",
                                   duration,
                                   "-i",
                                   domain,
                                   "pub",
                                   std::to_string(static_cast<int>(rate_hz)) + "Hz",
                                   "size",
                                   "64"},
                                  options);
  std::this_thread::sleep_for(2s);  // discovery and matching
  const auto cpu = [&] {
    std::vector<double> v{lvt::test::ProcessCpuSeconds(writer.pid()).value_or(0.0)};
    for (const auto& r : readers) v.push_back(lvt::test::ProcessCpuSeconds(r->pid()).value_or(0.0));
    return v;
  };
  const std::vector<double> before = cpu();
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const std::vector<double> after = cpu();
  const double window =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  writer.Signal(SIGTERM);
  writer.Wait(10s);
  for (auto& r : readers) {
    r->Signal(SIGTERM);
    r->Wait(10s);
  }
  const double writer_pct = 100.0 * (after[0] - before[0]) / window;
  const double reader_pct =
      100.0 * ((after[1] - before[1]) + (after[2] - before[2])) / 2.0 / window;
  return {{"rate_hz", rate_hz},
          {"writer_two_readers_percent", writer_pct},
          {"reader_percent", reader_pct},
          {"servo_loop_floor_percent", writer_pct + reader_pct},
          {"window_s", window}};
}

struct Totals {
  double all = 0, without_labsim = 0, per_unit = 0;
  int units = 0;
};

Totals Sum(const json& mode) {
  Totals t;
  double unit_services = 0.0;
  for (const auto& [tag, s] : mode["services"].items()) {
    const double cpu = s["cpu_percent"].get<double>();
    const std::string service = s["service"].get<std::string>();
    t.all += cpu;
    if (service != "labsim") t.without_labsim += cpu;
    if (service == "camera_gateway") ++t.units;
    if (service == "camera_gateway" || service == "mirror_controller") unit_services += cpu;
  }
  t.per_unit = t.units > 0 ? unit_services / t.units : 0.0;
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path lab = fs::path(LVT_SOURCE_DIR) / "deploy" / "labs" / "virtual-lab-2.toml";
  std::vector<std::string> modes = {"plain", "secure"};
  double seconds = 20.0, warmup_s = 6.0;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--lab" && has_value) {
      lab = argv[++i];
    } else if (a == "--seconds" && has_value) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--warmup" && has_value) {
      warmup_s = std::stod(argv[++i]);
    } else if (a == "--modes" && has_value) {
      modes.clear();
      std::stringstream list(argv[++i]);
      for (std::string m; std::getline(list, m, ',');) modes.push_back(m);
    } else if (a == "--keep") {
      keep = true;
    } else {
      std::cerr << "usage: bench_live_cpu [--lab LAB.toml] [--modes plain,secure] [--seconds S]"
                   " [--warmup S] [--keep]\n";
      return 2;
    }
  }
  const fs::path work = lvt::test::MakeTempFolder("lvt-bench-cpu");
  const std::string lvt = (SelfDir() / "lvt").string();
  std::cout << "calibrating " << lab.string() << " with lvt demo (a minute or two) ..."
            << std::endl;
  const auto [demo_code, demo_output] =
      lvt::test::CalibrateLab(work, lab, kDomain, kMetricsBasePort, lvt);
  std::ofstream(work / "demo.log") << demo_output;
  if (demo_code != 0) {
    std::cerr << "lvt demo failed; log: " << (work / "demo.log").string() << "\n";
    return 1;
  }
  const fs::path plain_lab = work / "run" / "lab.toml";
  const lvt::config::ConfigResult config = lvt::config::LoadLabConfig(plain_lab);
  if (!config.usable()) {
    std::cerr << config.ErrorText() << "\n";
    return 1;
  }
  double rate_hz = 0.0;
  for (const auto& u : config.config->units) rate_hz = std::max(rate_hz, u.frame_rate_hz);

  json summary = {{"lab", lab.string()}, {"frame_rate_hz", rate_hz}, {"modes", json::object()}};
  for (const std::string& mode : modes) {
    fs::path run_lab = plain_lab;
    if (mode == "secure") {
      run_lab = work / "run" / "lab-secure.toml";
      fs::copy_file(plain_lab, run_lab, fs::copy_options::overwrite_existing);
      std::ofstream(run_lab, std::ios::app)
          << "\n[lab.security]\nmode = \"secure\"\npki_dir = \"pki\"\n";
      if (Run({lvt, "pki", "init", "--lab", run_lab.string(), "--force"}, work / "pki.log") != 0) {
        std::cerr << "lvt pki init failed; log: " << (work / "pki.log").string() << "\n";
        return 1;
      }
    } else if (mode != "plain") {
      std::cerr << "unknown mode " << mode << " (plain, secure)\n";
      return 2;
    }
    std::cout << mode << ": " << warmup_s << " s warm-up, then " << seconds << " s measured ..."
              << std::endl;
    summary["modes"][mode] =
        Measure(run_lab, work / ("up-" + mode + ".log"), warmup_s, seconds, rate_hz);
  }

  // The table: services as rows, modes as columns, then totals and ratios.
  std::printf("\n%-22s", "service");
  for (const std::string& mode : modes) std::printf(" | %-8s %% core  MB   us/frame", mode.c_str());
  std::printf("\n");
  for (const auto& [tag, s] : summary["modes"][modes.front()]["services"].items()) {
    std::printf("%-22s", tag.c_str());
    for (const std::string& mode : modes) {
      const json& m = summary["modes"][mode]["services"];
      if (!m.contains(tag)) {
        std::printf(" | %-30s", "(restarted)");
        continue;
      }
      std::printf(" | %15.1f %5.0f %9.1f",
                  m[tag]["cpu_percent"].get<double>(),
                  m[tag]["rss_mb"].get<double>(),
                  m[tag]["cpu_us_per_frame"].get<double>());
    }
    std::printf("\n");
  }
  std::map<std::string, Totals> totals;
  for (const std::string& mode : modes) totals[mode] = Sum(summary["modes"][mode]);
  const auto row = [&](const char* name, double Totals::*field, double goal) {
    std::printf("%-22s", name);
    for (const std::string& mode : modes) std::printf(" | %15.1f %15s", totals[mode].*field, "");
    if (goal > 0)
      std::printf(" | goal <= %.0f %%: %.1fx over", goal, totals[modes[0]].*field / goal);
    std::printf("\n");
  };
  row("all services", &Totals::all, 0);
  row("all but labsim", &Totals::without_labsim, totals[modes[0]].units == 2 ? 15.0 : 0.0);
  row("per unit (gw + ctrl)", &Totals::per_unit, 3.0);
  std::printf("load average before each window:");
  for (const std::string& mode : modes)
    std::printf(" %s %s",
                mode.c_str(),
                summary["modes"][mode]["load_average_before"].get<std::string>().c_str());
  std::printf("\n");
  if (totals.count("plain") && totals.count("secure") && totals["plain"].all > 0) {
    std::printf("secure / plain: all %.2fx, all but labsim %.2fx, per unit %.2fx\n",
                totals["secure"].all / totals["plain"].all,
                totals["secure"].without_labsim / totals["plain"].without_labsim,
                totals["secure"].per_unit / totals["plain"].per_unit);
  }
  double encoder_rate_hz = 0.0;
  for (const auto& u : config.config->units)
    encoder_rate_hz = std::max(encoder_rate_hz, u.encoder_rate_hz);
  std::cout << "DDS floor: ddsperf, one " << encoder_rate_hz << " Hz writer, two readers, "
            << seconds / 2.0 << " s ..." << std::endl;
  summary["dds_floor"] = MeasureDdsFloor(encoder_rate_hz, seconds / 2.0, work / "ddsperf.log");
  if (summary["dds_floor"].contains("servo_loop_floor_percent")) {
    const json& f = summary["dds_floor"];
    const double floor = f["servo_loop_floor_percent"].get<double>();
    std::printf(
        "DDS floor (same run): a %.0f Hz stream costs its writer %.1f %% (2 readers) and each "
        "reader %.1f %%;\n  a unit's servo loop on DDS (encoder in, servo command out) is at "
        "least %.1f %% of a core: %.1fx the per-unit goal of 3 %%; this run's units cost %.1fx "
        "that floor\n",
        encoder_rate_hz,
        f["writer_two_readers_percent"].get<double>(),
        f["reader_percent"].get<double>(),
        floor,
        floor / 3.0,
        floor > 0 ? totals[modes[0]].per_unit / floor : 0.0);
  } else {
    std::printf("DDS floor not measured: %s\n",
                summary["dds_floor"]["skipped"].get<std::string>().c_str());
  }
  for (const std::string& mode : modes) {
    summary["modes"][mode]["totals"] = {{"all_percent", totals[mode].all},
                                        {"without_labsim_percent", totals[mode].without_labsim},
                                        {"per_unit_percent", totals[mode].per_unit},
                                        {"units", totals[mode].units}};
  }
  const fs::path out = work / "bench_live_cpu.json";
  std::ofstream(out) << summary.dump(2) << "\n";
  std::printf("summary: %s\n", out.c_str());
  if (!keep) {
    // Keep only the summary: the run folder holds a recording and calibration data.
    std::error_code ec;
    fs::remove_all(work / "run", ec);
  }
  return 0;
}
