// Every real service under a systemd-like supervisor (issue 16): started with NOTIFY_SOCKET
// and WATCHDOG_USEC as systemd sets them for Type=notify with WatchdogSec=, each sends
// READY=1 with its status, WATCHDOG=1 at least once per interval while it runs, and
// STOPPING=1 on SIGTERM, then exits 0. Each runs alone on the shipped lab file (no hardware,
// no calibration: the services that need them say DEGRADED, which is still READY). That the
// pings stop when a main loop hangs is the runtime's own (runtime/service_process, fixture
// service with hang_ms); every service uses that runtime.
//
// Domain 133; metrics on free ports (the shipped lab's metrics_port 0).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <string>
#include <vector>

#include "process_util.h"

namespace {

using lvt::test::BinaryDir;
using lvt::test::Child;
using lvt::test::Clock;
using lvt::test::NotifySocket;
using lvt::test::SourceDir;
using namespace std::chrono_literals;

struct Service {
  const char* program;
  int instance;
};

class Notify : public ::testing::TestWithParam<Service> {};

TEST_P(Notify, ReadyWatchdogStopping) {
  const Service service = GetParam();
  const auto scratch = lvt::test::ScratchFolder("deploy-notify", service.program);
  NotifySocket socket;
  ASSERT_TRUE(socket.bound()) << socket.error();
  std::vector<std::string> argv = {
      (BinaryDir() / "bin" / service.program).string(),
      "--config",
      (SourceDir() / "deploy" / "labs" / "virtual-lab-2.toml").string(),
      "--instance",
      std::to_string(service.instance),
      "--domain",
      "133"};
  if (std::string(service.program) == "lvt-recorder") {
    argv.insert(argv.end(), {"--output", (scratch / "recording.mcap").string()});
  }
  // 200 ms: the runtime pings every 100 ms, so a run of a few seconds gets many.
  Child child(argv,
              lvt::test::WithEnvironment(
                  {{"NOTIFY_SOCKET", socket.path().string()}, {"WATCHDOG_USEC", "200000"}},
                  {"WATCHDOG_PID"}));
  ASSERT_TRUE(socket.WaitFor("READY=1", 60s)) << (child.Pump(100ms), child.output());
  // Several pings, not one: the watchdog is fed from the running loop.
  for (const auto deadline = Clock::now() + 60s; Clock::now() < deadline;) {
    int pings = 0;
    for (const std::string& m : socket.messages()) pings += m == "WATCHDOG=1";
    if (pings >= 5) break;
    socket.WaitFor("no such message", 100ms);  // collects what arrives within 100 ms
  }
  int pings = 0;
  for (const std::string& m : socket.messages()) pings += m == "WATCHDOG=1";
  EXPECT_GE(pings, 5) << (child.Pump(100ms), child.output());
  child.Signal(SIGTERM);
  ASSERT_TRUE(socket.WaitFor("STOPPING=1", 30s)) << (child.Pump(100ms), child.output());
  EXPECT_EQ(child.Wait(30s), 0) << child.output();
  bool status_text = false;
  for (const std::string& m : socket.messages()) {
    if (m.find("READY=1") != std::string::npos) {
      status_text = m.find("STATUS=RUNNING") != std::string::npos ||
                    m.find("STATUS=DEGRADED") != std::string::npos;
    }
  }
  EXPECT_TRUE(status_text) << "READY=1 without a STATUS= line";
}

INSTANTIATE_TEST_SUITE_P(EveryService,
                         Notify,
                         ::testing::Values(Service{"lvt-labsim", 0},
                                           Service{"lvt-camera-gateway", 1},
                                           Service{"lvt-mirror-controller", 2},
                                           Service{"lvt-tracker", 0},
                                           Service{"lvt-recorder", 0}),
                         [](const ::testing::TestParamInfo<Service>& param_info) {
                           std::string name = param_info.param.program + 4;  // drop "lvt-"
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

}  // namespace
