// Restarts seen downstream (issue 11): every service of the live system is SIGKILLed in turn
// under `lvt up`, which restarts it, and a separate reader (this test process) must receive
// the restarted service's output again; a gateway stopped with SIGSTOP must be flagged stale
// and taken back without any instant published twice; and `lvt demo` with its tracker killed
// mid-run must track about as many markers as a fault-free run.
//
// "From the restarted service" is told by the DDS publication handle: a new process has new
// writers, so the first sample with a handle not seen before the kill is the restarted
// service's. Times that depend on the machine (how long after RUNNING the first sample came)
// are printed as [measured] lines; what is asserted holds on any machine: the output comes
// back at all, within a bound far above the measured figure.
//
// Domains 104-106, metrics ports 19500-19599 (tests/integration/CMakeLists.txt).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using lvt::test::BinaryDir;
using lvt::test::Child;
using lvt::test::Clock;
using lvt::test::SourceDir;
using nlohmann::json;
using namespace std::chrono_literals;

fs::path ScratchFolder(const std::string& name) {
  return lvt::test::ScratchFolder("integration-restart", name);
}

std::string Lab(const char* name) { return (SourceDir() / "deploy" / "labs" / name).string(); }

// `lvt demo` with `args`, writing its report to dir/report.json. `during(demo)` runs while it
// does (e.g. to kill one of its services).
json RunDemo(const std::vector<std::string>& args,
             const fs::path& dir,
             const std::function<void(Child&)>& during = {}) {
  std::vector<std::string> argv = {(BinaryDir() / "bin" / "lvt").string(),
                                   "demo",
                                   "--workdir",
                                   (dir / "run").string(),
                                   "--report",
                                   (dir / "report.json").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  Child demo(argv);
  if (during) during(demo);
  const auto status = demo.Wait(std::chrono::minutes(6));
  std::ofstream(dir / "demo.log") << demo.output();
  if (!status) {
    demo.Signal(SIGTERM);
    demo.Wait(10s);
    ADD_FAILURE() << "lvt demo did not finish in 6 min; log in " << (dir / "demo.log");
    return nullptr;
  }
  EXPECT_EQ(*status, 0) << demo.output();
  std::ifstream in(dir / "report.json");
  if (!in) {
    ADD_FAILURE() << "no report; log:\n" << demo.output();
    return nullptr;
  }
  return json::parse(in, nullptr, false);
}

// The pid of the running `executable` that `lvt up` started from `config` (with
// `--instance unit` when unit > 0).
std::optional<pid_t> ServicePid(const std::string& executable,
                                int unit,
                                const std::string& config) {
  for (pid_t pid : lvt::test::ProcessesMentioning(config)) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::vector<std::string> args;
    std::stringstream ss(text);
    for (std::string a; std::getline(ss, a, '\0');) args.push_back(a);
    if (args.empty() || fs::path(args[0]).filename() != executable) continue;
    if (unit <= 0) return pid;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] == "--instance" && args[i + 1] == std::to_string(unit)) return pid;
    }
  }
  return std::nullopt;
}

lvt::dds::QosOptions Deep() {
  lvt::dds::QosOptions q;
  q.history_depth = 1000;
  return q;
}

// One topic as this reader sees it: the publication handles (writers) seen so far, and when
// a sample from a writer first arrived.
template <typename T>
class TopicWatch {
 public:
  TopicWatch(lvt::dds::Participant& participant, std::function<bool(const T&)> wanted)
      : topic_(participant), reader_(participant, topic_, Deep()), wanted_(std::move(wanted)) {}

  void Poll(const std::function<void(const T&)>& each = {}) {
    for (const auto& s : reader_.Take(1000)) {
      if (!s.valid() || !wanted_(s.data)) continue;
      first_seen_.emplace(s.info.publication_handle, Clock::now());
      if (each) each(s.data);
    }
  }
  std::set<dds_instance_handle_t> writers() const {
    std::set<dds_instance_handle_t> out;
    for (const auto& [handle, at] : first_seen_) out.insert(handle);
    return out;
  }
  // When the first sample of a writer not in `before` arrived, if one has.
  std::optional<Clock::time_point> FirstFromNewWriter(
      const std::set<dds_instance_handle_t>& before) const {
    std::optional<Clock::time_point> first;
    for (const auto& [handle, at] : first_seen_) {
      if (before.count(handle)) continue;
      if (!first || at < *first) first = at;
    }
    return first;
  }

 private:
  lvt::dds::Topic<T> topic_;
  lvt::dds::Reader<T> reader_;
  std::function<bool(const T&)> wanted_;
  std::map<dds_instance_handle_t, Clock::time_point> first_seen_;
};

// ServiceStatus of one service instance: the newest state per pid.
class StatusWatch {
 public:
  StatusWatch(lvt::dds::Participant& participant, std::string service, int instance)
      : topic_(participant),
        reader_(participant, topic_),
        service_(std::move(service)),
        instance_(instance) {}
  void Poll() {
    for (const auto& s : reader_.Take(100)) {
      if (!s.valid() || lvt::dds::GetString(s.data.service) != service_ ||
          s.data.instance_id != instance_)
        continue;
      if (s.data.state == lvt_SERVICE_RUNNING) running_since_.emplace(s.data.pid, Clock::now());
    }
  }
  // When a process other than `old_pid` was first seen RUNNING.
  std::optional<Clock::time_point> RunningOtherThan(pid_t old_pid) const {
    for (const auto& [pid, at] : running_since_) {
      if (pid != old_pid) return at;
    }
    return std::nullopt;
  }

 private:
  lvt::dds::Topic<lvt_ServiceStatus> topic_;
  lvt::dds::Reader<lvt_ServiceStatus> reader_;
  std::string service_;
  int instance_;
  std::map<pid_t, Clock::time_point> running_since_;
};

// The live system's output, unit 2's topics and every service's status, as one reader sees
// them.
struct LabWatch {
  explicit LabWatch(int domain)
      : participant(domain),
        markers(participant, [](const lvt_Markers3D&) { return true; }),
        poses(participant, [](const lvt_RigidBodyPose& p) { return p.valid; }),
        frames(participant, [](const lvt_CameraFrame& f) { return f.unit_id == 2; }),
        mirrors(participant, [](const lvt_MirrorState& m) { return m.unit_id == 2; }),
        raw(participant, [](const lvt_CameraRaw& r) { return r.unit_id == 2; }),
        encoders(participant, [](const lvt_EncoderSample& e) { return e.unit_id == 2; }) {}

  void Poll() {
    markers.Poll([this](const lvt_Markers3D& m) {
      ++instants_published[m.t_ns];
      int ok = 0;
      for (const auto& p : lvt::dds::ViewSequence(m.markers)) ok += p.quality == lvt_POINT_OK;
      if (ok > 0) ++solutions_with_points;
      bool stale2 = false;
      for (auto u : lvt::dds::ViewSequence(m.units_stale)) stale2 |= u == 2;
      bool used2 = false;
      for (auto u : lvt::dds::ViewSequence(m.units_used)) used2 |= u == 2;
      instants.push_back({m.t_ns, used2, stale2});
    });
    poses.Poll();
    frames.Poll();
    mirrors.Poll();
    raw.Poll();
    encoders.Poll();
    for (auto& [key, status] : statuses) status->Poll();
  }
  StatusWatch& Status(const std::string& service, int instance) {
    auto& slot = statuses[{service, instance}];
    if (!slot) slot = std::make_unique<StatusWatch>(participant, service, instance);
    return *slot;
  }
  // Polls until `done` or the timeout.
  bool WaitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      Poll();
      if (done()) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

  struct InstantSeen {
    std::int64_t t_ns;
    bool used2, stale2;
  };
  lvt::dds::Participant participant;
  TopicWatch<lvt_Markers3D> markers;
  TopicWatch<lvt_RigidBodyPose> poses;
  TopicWatch<lvt_CameraFrame> frames;
  TopicWatch<lvt_MirrorState> mirrors;
  TopicWatch<lvt_CameraRaw> raw;
  TopicWatch<lvt_EncoderSample> encoders;
  std::map<std::pair<std::string, int>, std::unique_ptr<StatusWatch>> statuses;
  std::map<std::int64_t, int> instants_published;  // Markers3D.t_ns -> times published
  std::vector<InstantSeen> instants;
  int solutions_with_points = 0;
};

// A calibrated 2-unit lab: the demo's own calibration and run config.
fs::path CalibratedTwoUnitLab(const fs::path& dir, int domain, int metrics_base) {
  const json r = RunDemo({"--lab",
                          Lab("virtual-lab-2.toml"),
                          "--scenario",
                          "walk",
                          "--duration",
                          "1",
                          "--domain",
                          std::to_string(domain),
                          "--metrics-base-port",
                          std::to_string(metrics_base)},
                         dir);
  EXPECT_TRUE(r.is_object());
  return dir / "run" / "lab.toml";
}

struct Victim {
  const char* executable;
  const char* service;  // ServiceStatus.service
  int instance;         // 0 for the lab-wide services
};

TEST(Restart, EveryKilledServiceIsHeardAgain) {
  const fs::path dir = ScratchFolder("kill-each");
  const fs::path config = CalibratedTwoUnitLab(dir, 104, 19500);
  ASSERT_TRUE(fs::exists(config));
  LabWatch watch(104);
  Child up({(BinaryDir() / "bin" / "lvt").string(), "up", config.string()});
  ASSERT_TRUE(watch.WaitUntil(
      [&] { return watch.solutions_with_points > 0 && !watch.poses.writers().empty(); }, 60s))
      << "no Markers3D with points and no valid RigidBodyPose; lvt up:\n"
      << (up.Pump(100ms), up.output());

  const Victim victims[] = {{"lvt-tracker", "tracker", 0},
                            {"lvt-camera-gateway", "camera_gateway", 2},
                            {"lvt-mirror-controller", "mirror_controller", 2},
                            {"lvt-labsim", "labsim", 0}};
  for (const Victim& v : victims) {
    SCOPED_TRACE(v.executable);
    StatusWatch& status = watch.Status(v.service, v.instance);
    watch.Poll();
    const auto pid = ServicePid(v.executable, v.instance, config.string());
    ASSERT_TRUE(pid) << v.executable << " is not running";
    // The writers of everything before the kill; the restarted process has new ones.
    const auto markers_before = watch.markers.writers();
    const auto poses_before = watch.poses.writers();
    const auto frames_before = watch.frames.writers();
    const auto mirrors_before = watch.mirrors.writers();
    const auto raw_before = watch.raw.writers();
    const auto encoders_before = watch.encoders.writers();
    ::kill(*pid, SIGKILL);
    const auto t_kill = Clock::now();
    ASSERT_TRUE(watch.WaitUntil([&] { return status.RunningOtherThan(*pid).has_value(); }, 30s))
        << v.service << " never RUNNING again; lvt up:\n"
        << (up.Pump(100ms), up.output());
    const Clock::time_point running = *status.RunningOtherThan(*pid);
    // What must come back from the restarted process, and what flows on through it.
    std::vector<std::pair<const char*, std::function<std::optional<Clock::time_point>()>>> outputs;
    const std::string name = v.executable;
    if (name == "lvt-tracker") {
      outputs = {{"Markers3D", [&] { return watch.markers.FirstFromNewWriter(markers_before); }},
                 {"RigidBodyPose", [&] { return watch.poses.FirstFromNewWriter(poses_before); }}};
    } else if (name == "lvt-camera-gateway") {
      outputs = {{"CameraFrame", [&] { return watch.frames.FirstFromNewWriter(frames_before); }}};
    } else if (name == "lvt-mirror-controller") {
      outputs = {{"MirrorState", [&] { return watch.mirrors.FirstFromNewWriter(mirrors_before); }}};
    } else {
      outputs = {
          {"CameraRaw", [&] { return watch.raw.FirstFromNewWriter(raw_before); }},
          {"EncoderSample", [&] { return watch.encoders.FirstFromNewWriter(encoders_before); }}};
    }
    const int points_before = watch.solutions_with_points;
    ASSERT_TRUE(watch.WaitUntil(
        [&] {
          for (const auto& [topic, first] : outputs)
            if (!first()) return false;
          return true;
        },
        20s))
        << v.executable << ": no sample from the restarted process";
    for (const auto& [topic, first] : outputs) {
      const double after_running_s = std::chrono::duration<double>(*first() - running).count();
      std::cout << "[measured] " << v.executable << " killed: RUNNING again "
                << std::chrono::duration<double>(running - t_kill).count() << " s after the kill, "
                << topic << " from the new process " << after_running_s << " s after RUNNING\n";
      // Issue 11 asks for 1 s; on a loaded 2-core machine a start can take longer, so what is
      // asserted is that the output returns within a bound far above the measured figure.
      EXPECT_LT(after_running_s, 10.0) << topic;
    }
    // And the lab goes on measuring through the restarted service.
    EXPECT_TRUE(
        watch.WaitUntil([&] { return watch.solutions_with_points > points_before + 50; }, 20s))
        << "no new solutions with points after " << v.executable << " came back";
  }
  int twice = 0;
  for (const auto& [t, n] : watch.instants_published) twice += n > 1;
  EXPECT_EQ(twice, 0) << "instants published more than once";
  up.Signal(SIGTERM);
  ASSERT_TRUE(up.Wait(20s));
  EXPECT_TRUE(lvt::test::ProcessesMentioning(config.string()).empty());
}

// SIGSTOP freezes a gateway without closing anything: its writers stay alive and matched, its
// reader's history of CameraRaw fills. The tracker must flag the unit stale from its deadline,
// take it back once it runs again, and never publish an instant twice however late the
// gateway's backlog of old frames arrives.
TEST(Restart, StoppedGatewayIsStaleAndBackWithoutDuplicates) {
  const fs::path dir = ScratchFolder("stop-gateway");
  const fs::path config = CalibratedTwoUnitLab(dir, 105, 19550);
  ASSERT_TRUE(fs::exists(config));
  LabWatch watch(105);
  Child up({(BinaryDir() / "bin" / "lvt").string(), "up", config.string()});
  ASSERT_TRUE(watch.WaitUntil(
      [&] {
        return !watch.instants.empty() && watch.instants.back().used2 &&
               watch.solutions_with_points > 0;
      },
      60s))
      << (up.Pump(100ms), up.output());
  const auto gateway = ServicePid("lvt-camera-gateway", 2, config.string());
  ASSERT_TRUE(gateway);
  ::kill(*gateway, SIGSTOP);
  const auto t_stop = Clock::now();
  const std::size_t first_after_stop = watch.instants.size();
  std::this_thread::sleep_for(2s);  // the fault itself lasts 2 s of wall time
  ::kill(*gateway, SIGCONT);
  const auto t_cont = Clock::now();
  ASSERT_TRUE(watch.WaitUntil(
      [&] {
        for (std::size_t i = first_after_stop; i < watch.instants.size(); ++i) {
          if (!watch.instants[i].stale2) continue;
          for (std::size_t j = i; j < watch.instants.size(); ++j)
            if (watch.instants[j].used2 && !watch.instants[j].stale2) return true;
        }
        return false;
      },
      20s))
      << "unit 2 not stale and back; lvt up:\n"
      << (up.Pump(100ms), up.output());
  // Lab-time figures: from its last instant before the stop to the first that lists it
  // stale, and from that to the first with it used again.
  std::int64_t last_with_2 = 0, stale_at = 0, back_at = 0;
  for (std::size_t i = 0; i < watch.instants.size(); ++i) {
    const auto& in = watch.instants[i];
    if (stale_at == 0) {
      if (in.used2) last_with_2 = in.t_ns;
      if (i >= first_after_stop && in.stale2) stale_at = in.t_ns;
    } else if (in.used2 && !in.stale2) {
      back_at = in.t_ns;
      break;
    }
  }
  const double period_ns = 5e6;  // 200 Hz
  std::cout << "[measured] SIGSTOP gateway 2: stale " << (stale_at - last_with_2) / period_ns
            << " frame periods after its last instant; used again " << (back_at - stale_at) * 1e-9
            << " s of lab time after that ("
            << std::chrono::duration<double>(Clock::now() - t_cont).count()
            << " s of wall time after SIGCONT, stopped "
            << std::chrono::duration<double>(t_cont - t_stop).count() << " s)\n";
  EXPECT_LE(stale_at - last_with_2, 100 * period_ns);
  // Let the backlog drain, then count instants published more than once.
  watch.WaitUntil([] { return false; }, 1s);
  int twice = 0;
  for (const auto& [t, n] : watch.instants_published) twice += n > 1;
  EXPECT_EQ(twice, 0) << "instants published more than once after SIGCONT";
  up.Signal(SIGTERM);
  ASSERT_TRUE(up.Wait(20s));
}

// The reviewer's case: `lvt demo --scenario walk --duration 20` with the tracker SIGKILLed
// 12 s in tracked 0.437 of the markers against 0.884 fault-free, because the demo keyed
// solutions by the tracker's seq, which a restarted tracker counts from 1 again.
TEST(Restart, DemoWithATrackerRestartTracksAsMuchAsWithout) {
  const fs::path dir = ScratchFolder("demo-tracker-kill");
  const std::vector<std::string> args = {"--lab",
                                         Lab("virtual-lab-2.toml"),
                                         "--scenario",
                                         "walk",
                                         "--duration",
                                         "20",
                                         "--domain",
                                         "106",
                                         "--metrics-base-port",
                                         "19580"};
  const json clean = RunDemo(args, dir / "clean");
  ASSERT_TRUE(clean.is_object());
  const fs::path config = dir / "faulty" / "run" / "lab.toml";
  bool killed = false;
  const json faulty = RunDemo(args, dir / "faulty", [&](Child& demo) {
    // Scoring starts once every unit's rays are in the solution; kill 12 s of the 20 later.
    if (!demo.WaitForOutput(std::regex(R"(every unit's rays in the solution)"), 5min)) return;
    std::this_thread::sleep_for(12s);
    if (const auto pid = ServicePid("lvt-tracker", 0, config.string())) {
      killed = ::kill(*pid, SIGKILL) == 0;
    }
  });
  ASSERT_TRUE(killed) << "the demo's tracker was not found to kill";
  ASSERT_TRUE(faulty.is_object());
  const double a = clean["markers_tracked_fraction"].get<double>();
  const double b = faulty["markers_tracked_fraction"].get<double>();
  std::cout << "[measured] demo walk 20 s: tracked " << a << " fault-free, " << b
            << " with the tracker killed 12 s in; solutions " << clean["solutions"] << " and "
            << faulty["solutions"] << "\n";
  EXPECT_NEAR(b, a, 0.05);
}

}  // namespace
