// Two lab hosts (issue 16, docs/operations.md "Several hosts"): two network namespaces joined
// by a veth pair that this test makes and removes, each with the shipped LAN profile
// (deploy/cyclonedds/lan.xml) filled in for its interface and the two peers. Host A runs the
// hardware side (labsim, camera gateways and mirror controllers of units 1 and 2), host B the
// tracker, the recorder and a watching probe (tests/deploy/dds_probe.cpp); host B's lab file
// lists units 1 and 2 only. Checked: tracking works across the link; pulling the "cable" (the
// veth down) is seen as missed CameraFrame deadlines on host B and the tracker marks both
// units stale; putting it back recovers without restarting anything; a third unit started on
// host A, its calibration published with `lvt publish-calibration`, joins the running
// tracker, whose config does not list it.
//
// Needs root for `ip netns` (skipped, saying so, where it is not allowed). Domain 132,
// metrics ports 19800-19899 (docs/architecture.md). Times are printed as [measured] lines;
// what is asserted holds on a loaded machine.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using lvt::test::BinaryDir;
using lvt::test::Child;
using lvt::test::Clock;
using lvt::test::ReadText;
using lvt::test::RunToEnd;
using lvt::test::SourceDir;
using namespace std::chrono_literals;

constexpr int kDomain = 132;
constexpr double kFrameRateHz = 200.0;  // deploy/labs/virtual-lab-4.toml, every unit
const char* const kIp = "/usr/sbin/ip";

// Two namespaces and the veth between them, removed (with everything in them) at the end.
class Hosts {
 public:
  Hosts() {
    const std::string tag = std::to_string(getpid());
    ns_ = {"lvt-a-" + tag, "lvt-b-" + tag};
    veth_ = {"lvta" + tag, "lvtb" + tag};
    const std::vector<std::vector<std::string>> steps = {
        {"netns", "add", ns_[0]},
        {"netns", "add", ns_[1]},
        {"link", "add", veth_[0], "type", "veth", "peer", "name", veth_[1]},
        {"link", "set", veth_[0], "netns", ns_[0]},
        {"link", "set", veth_[1], "netns", ns_[1]},
        {"-n", ns_[0], "addr", "add", Address(0) + "/24", "dev", veth_[0]},
        {"-n", ns_[1], "addr", "add", Address(1) + "/24", "dev", veth_[1]},
        {"-n", ns_[0], "link", "set", "lo", "up"},
        {"-n", ns_[1], "link", "set", "lo", "up"},
        {"-n", ns_[0], "link", "set", veth_[0], "up"},
        {"-n", ns_[1], "link", "set", veth_[1], "up"},
    };
    for (const auto& step : steps) {
      if (const auto [code, out] = Ip(step); code != 0) {
        error_ = "ip " + step[0] + " " + step[1] + " " + step[2] + ": " + out;
        return;
      }
    }
  }
  ~Hosts() {
    for (const std::string& ns : ns_) Ip({"netns", "del", ns});
  }
  const std::string& error() const { return error_; }
  static std::string Address(int host) { return host == 0 ? "10.231.0.1" : "10.231.0.2"; }
  const std::string& ns(int host) const { return ns_[host]; }
  const std::string& veth(int host) const { return veth_[host]; }
  std::pair<int, std::string> Ip(const std::vector<std::string>& args) const {
    std::vector<std::string> argv = {kIp};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunToEnd(argv);
  }

 private:
  std::vector<std::string> ns_;
  std::vector<std::string> veth_;
  std::string error_;
};

// The probe's lines since the last call, as parsed events.
struct ProbeEvent {
  enum Kind { kMarkers, kDeadline } kind;
  std::int64_t mono_ns;
  std::vector<int> units;
  int markers = 0;
  std::int64_t since_last_frame_ns = -1;  // kDeadline
};

class ProbeLog {
 public:
  explicit ProbeLog(Child& probe) : probe_(probe) {}
  // Waits until `accept` holds for an event; the event, or nullopt after `timeout`.
  std::optional<ProbeEvent> WaitFor(const std::function<bool(const ProbeEvent&)>& accept,
                                    std::chrono::milliseconds timeout) {
    for (const auto end = Clock::now() + timeout; Clock::now() < end;) {
      probe_.Pump(50ms);
      const std::string& out = probe_.output();
      for (std::size_t nl; (nl = out.find('\n', pos_)) != std::string::npos; pos_ = nl + 1) {
        const std::optional<ProbeEvent> event = Parse(out.substr(pos_, nl - pos_));
        if (event && accept(*event)) {
          pos_ = nl + 1;
          return event;
        }
      }
      if (!probe_.running()) break;
    }
    return std::nullopt;
  }

 private:
  static std::optional<ProbeEvent> Parse(const std::string& line) {
    std::smatch m;
    static const std::regex markers(R"(MARKERS (\d+) units=([\d,]*) n=(\d+))");
    static const std::regex deadline(
        R"(DEADLINE (\d+) total=\d+ unit=\d+ since_last_frame_ns=(-?\d+))");
    if (std::regex_match(line, m, markers)) {
      ProbeEvent e{ProbeEvent::kMarkers, std::stoll(m[1]), {}, std::stoi(m[3])};
      std::stringstream units(m[2]);
      for (std::string u; std::getline(units, u, ',');) e.units.push_back(std::stoi(u));
      return e;
    }
    if (std::regex_match(line, m, deadline)) {
      return ProbeEvent{ProbeEvent::kDeadline, std::stoll(m[1]), {}, 0, std::stoll(m[2])};
    }
    return std::nullopt;
  }
  Child& probe_;
  std::size_t pos_ = 0;
};

std::int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

bool Uses(const ProbeEvent& e, std::initializer_list<int> units) {
  for (int u : units) {
    if (std::find(e.units.begin(), e.units.end(), u) == e.units.end()) return false;
  }
  return true;
}

// The demo's calibrated 4-unit lab (units 3 and 4 are started later or never).
fs::path CalibratedLab(const fs::path& dir) {
  const auto [code, out] = lvt::test::CalibrateLab(
      dir, SourceDir() / "deploy" / "labs" / "virtual-lab-4.toml", kDomain, 19800);
  EXPECT_EQ(code, 0) << out;
  return dir / "run" / "lab.toml";
}

// `lab` without the [[unit]] blocks of units not in `keep` (the demo writes them last).
fs::path LabWithUnits(const fs::path& lab, const std::vector<int>& keep, const fs::path& out) {
  const std::string text = ReadText(lab);
  const std::string header = "\n[[unit]]\n";
  std::size_t at = text.find(header);
  std::string kept = text.substr(0, at);
  while (at != std::string::npos) {
    const std::size_t next = text.find(header, at + header.size());
    const std::string block = text.substr(at, next == std::string::npos ? next : next - at);
    std::smatch id;
    if (std::regex_search(block, id, std::regex(R"(\nid = (\d+)\n)")) &&
        std::find(keep.begin(), keep.end(), std::stoi(id[1])) != keep.end()) {
      kept += block;
    }
    at = next;
  }
  std::ofstream(out) << kept;
  return out;
}

// The shipped LAN profile with this host's interface and both hosts as peers.
fs::path HostProfile(const Hosts& hosts, int host, const fs::path& dir) {
  std::string xml = ReadText(SourceDir() / "deploy" / "cyclonedds" / "lan.xml");
  const std::string interface = "name=\"LAB_INTERFACE\"";
  xml.replace(xml.find(interface), interface.size(), "name=\"" + hosts.veth(host) + "\"");
  const std::string peer = "<Peer address=\"LAB_PEER\"/>";
  xml.replace(
      xml.find(peer),
      peer.size(),
      "<Peer address=\"" + Hosts::Address(0) + "\"/><Peer address=\"" + Hosts::Address(1) + "\"/>");
  const fs::path path = dir / ("host-" + std::to_string(host) + ".xml");
  std::ofstream(path) << xml;
  return path;
}

TEST(TwoHosts, TrackingCrossesTheLinkSurvivesACutAndTakesANewUnit) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for ip netns (network namespaces)";
  Hosts hosts;
  if (!hosts.error().empty()) GTEST_SKIP() << "cannot make network namespaces: " << hosts.error();
  const fs::path dir = lvt::test::ScratchFolder("deploy-two-hosts", "lab");
  const fs::path lab = CalibratedLab(dir);
  ASSERT_TRUE(fs::exists(lab));
  const fs::path profiles[] = {HostProfile(hosts, 0, dir), HostProfile(hosts, 1, dir)};
  const fs::path labs[] = {lab, LabWithUnits(lab, {1, 2}, dir / "run" / "lab-host-b.toml")};

  std::vector<std::unique_ptr<Child>> services;
  const auto start = [&](int host, const std::string& program, int instance) -> Child& {
    lvt::runtime::SubprocessOptions options;
    options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
    options.output_file = dir / (program + "-" + std::to_string(instance) + ".log");
    options.set_env = {{"CYCLONEDDS_URI", "file://" + profiles[host].string()}};
    services.push_back(
        std::make_unique<Child>(std::vector<std::string>{kIp,
                                                         "netns",
                                                         "exec",
                                                         hosts.ns(host),
                                                         (BinaryDir() / "bin" / program).string(),
                                                         "--config",
                                                         labs[host].string(),
                                                         "--instance",
                                                         std::to_string(instance)},
                                options));
    return *services.back();
  };
  start(1, "lvt-tracker", 0);
  start(1, "lvt-recorder", 0);
  start(0, "lvt-labsim", 0);
  for (int unit : {1, 2}) {
    start(0, "lvt-camera-gateway", unit);
    start(0, "lvt-mirror-controller", unit);
  }
  lvt::runtime::SubprocessOptions probe_options;
  probe_options.set_env = {{"CYCLONEDDS_URI", "file://" + profiles[1].string()}};
  Child probe({kIp,
               "netns",
               "exec",
               hosts.ns(1),
               (BinaryDir() / "tests" / "lvt_dds_probe").string(),
               "domain=" + std::to_string(kDomain),
               "seconds=600",
               "watch=1",
               "frame_rate_hz=" + std::to_string(kFrameRateHz)},
              probe_options);
  ProbeLog log(probe);
  const auto logs = [&] {
    std::string text;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() == ".log") {
        const std::string body = ReadText(entry.path());
        text += "== " + entry.path().filename().string() + "\n" +
                body.substr(body.size() > 3000 ? body.size() - 3000 : 0) + "\n";
      }
    }
    return text;
  };

  // Across the link: host B's tracker solves with both of host A's units.
  const auto tracked = [](const ProbeEvent& e) {
    return e.kind == ProbeEvent::kMarkers && Uses(e, {1, 2}) && e.markers > 0;
  };
  ASSERT_TRUE(log.WaitFor(tracked, 180s)) << "no Markers3D from units 1 and 2 on host B\n"
                                          << logs();

  // The cable pulled: missed deadlines on host B, both units stale in the tracker.
  // The link goes down between t_cut_from and t_cut_to (the `ip` command's run).
  const std::int64_t t_cut_from = MonotonicNs();
  ASSERT_EQ(hosts.Ip({"-n", hosts.ns(0), "link", "set", hosts.veth(0), "down"}).first, 0);
  const std::int64_t t_cut_to = MonotonicNs();
  const auto missed = log.WaitFor(
      [&](const ProbeEvent& e) {
        return e.kind == ProbeEvent::kDeadline && e.mono_ns > t_cut_from;
      },
      30s);
  ASSERT_TRUE(missed) << "no CameraFrame deadline missed on host B after the cut";
  // The cut came after the newest frame host B got (the next one was lost) and at most about
  // a frame period after it, so the deadline fired at most since_last_frame after the cut.
  const double period_ms = 1000.0 / kFrameRateHz;
  const double after_frame_ms = static_cast<double>(missed->since_last_frame_ns) * 1e-6;
  std::cout << "[measured] link cut -> CameraFrame deadline missed on host B at most "
            << after_frame_ms << " ms after the cut (" << after_frame_ms / period_ms
            << " frame periods; the requested deadline is 1.5; `ip link set down` took "
            << static_cast<double>(t_cut_to - t_cut_from) * 1e-6 << " ms)" << std::endl;
  EXPECT_GT(missed->since_last_frame_ns, 0);
  EXPECT_LT(after_frame_ms, 2000.0);
  const std::string tracker_log = (dir / "lvt-tracker-0.log").string();
  const auto tracker_metric = [&](const std::string& series) -> std::optional<double> {
    std::smatch m;
    const std::string text = ReadText(tracker_log);
    if (!std::regex_search(text, m, std::regex(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)"))) {
      return std::nullopt;
    }
    const auto [code, scrape] = hosts.Ip({"netns",
                                          "exec",
                                          hosts.ns(1),
                                          "curl",
                                          "-s",
                                          "http://127.0.0.1:" + m[1].str() + "/metrics"});
    return code == 0 ? lvt::test::MetricValue(scrape, series) : std::nullopt;
  };
  bool both_stale = false;
  for (const auto end = Clock::now() + 30s; !both_stale && Clock::now() < end;) {
    both_stale = tracker_metric("lvt_tracker_unit_stale{unit=\"1\"}") == 1.0 &&
                 tracker_metric("lvt_tracker_unit_stale{unit=\"2\"}") == 1.0;
    if (!both_stale) probe.Pump(200ms);
  }
  EXPECT_TRUE(both_stale) << "the tracker did not mark units 1 and 2 stale\n" << logs();

  // The cable back: tracking resumes, nothing restarted.
  const std::int64_t t_restore = MonotonicNs();
  ASSERT_EQ(hosts.Ip({"-n", hosts.ns(0), "link", "set", hosts.veth(0), "up"}).first, 0);
  const auto back =
      log.WaitFor([&](const ProbeEvent& e) { return tracked(e) && e.mono_ns > t_restore; }, 120s);
  ASSERT_TRUE(back) << "tracking did not resume after the link came back\n" << logs();
  std::cout << "[measured] link restored -> Markers3D with units 1 and 2 again: "
            << static_cast<double>(back->mono_ns - t_restore) * 1e-6 << " ms" << std::endl;
  for (const auto& service : services) {
    EXPECT_TRUE(service->running()) << "pid " << service->pid() << " ended\n" << logs();
  }

  // A third unit on host A: its two services, then its calibration to the running lab. Host
  // B's tracker, whose config has no unit 3, takes it and solves with it.
  start(0, "lvt-camera-gateway", 3);
  start(0, "lvt-mirror-controller", 3);
  lvt::runtime::SubprocessOptions host_a;
  host_a.set_env = {{"CYCLONEDDS_URI", "file://" + profiles[0].string()}};
  Child publish({kIp,
                 "netns",
                 "exec",
                 hosts.ns(0),
                 (BinaryDir() / "bin" / "lvt").string(),
                 "publish-calibration",
                 "--lab",
                 lab.string(),
                 "--unit",
                 "3",
                 "--version",
                 "1",
                 "--linger",
                 "20"},
                host_a);
  const auto joined = log.WaitFor(
      [](const ProbeEvent& e) { return e.kind == ProbeEvent::kMarkers && Uses(e, {3}); }, 120s);
  EXPECT_TRUE(joined) << "unit 3 never contributed to a Markers3D\n"
                      << (publish.Pump(100ms), publish.output()) << logs();
  EXPECT_EQ(publish.Wait(60s), 0) << publish.output();
  EXPECT_NE(ReadText(tracker_log).find("unit 3 joined with calibration version 1"),
            std::string::npos)
      << logs();

  // Everything stops cleanly; the recorder (services[1]) says what the cut cost: exit 3,
  // the recording incomplete, with the lost messages counted per topic (docs/recording.md).
  for (const auto& service : services) service->Signal(SIGTERM);
  for (std::size_t i = 0; i < services.size(); ++i) {
    EXPECT_EQ(services[i]->Wait(30s), i == 1 ? 3 : 0) << "pid " << services[i]->pid() << "\n"
                                                      << logs();
  }
  std::smatch lost;
  const std::string recorder_log = ReadText(dir / "lvt-recorder-0.log");
  EXPECT_TRUE(std::regex_search(recorder_log, lost, std::regex(R"(recorded \d+ messages.*lost)")))
      << recorder_log;
  std::cout << "[measured] recorder on host B: " << lost.str() << std::endl;
}

}  // namespace
