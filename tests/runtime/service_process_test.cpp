// A service built on RunService, as a real process (the lvt-fixture-* programs): refused
// configs, the metrics endpoint over HTTP, sd_notify datagrams, and stopping on a signal.
#include <gtest/gtest.h>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/service_status.h"
#include "process_util.h"

namespace lvt::test {
namespace {

using std::chrono::milliseconds;

std::string FixtureService() { return (BinaryDir() / "bin" / "lvt-fixture-service").string(); }
std::string FixtureUnit() { return (BinaryDir() / "bin" / "lvt-fixture-unit").string(); }

std::string Unit(int id, const std::string& frame_rate = "200.0") {
  return "[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
         "\"\nframe_rate_hz = " + frame_rate +
         "\nencoder_rate_hz = 1000.0\n[unit.mirror_drive]\nmax_speed_rad_s = 12.566\n"
         "max_accel_rad_s2 = 25.0\nsoft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\n"
         "encoder_counts_per_rev = 655360\n";
}

std::string Lab(const std::string& units, const std::string& services) {
  return "[lab]\nname = \"fixture-lab\"\ndds_domain = 35\n" + units + services;
}

const std::string kServices =
    "[services.fixture]\ntick_ms = 20\nmetrics_port = 0\n"
    "[services.fixture-unit]\ntick_ms = 20\ncount_dds_event = \"deadline_missed\"\n";

// Runs a fixture to completion (bounded) and returns its exit code and output.
std::pair<int, std::string> RunToEnd(const std::vector<std::string>& argv) {
  Child child(argv);
  const auto status = child.Wait(milliseconds(20000));
  EXPECT_TRUE(status.has_value()) << "did not exit: " << argv[0];
  return {status ? *status : -1, child.output()};
}

TEST(ServiceProcess, MissingKeyIsRefusedNamingFileAndKey) {
  ScratchDir dir("svc-missing");
  std::string unit2 = Unit(2);
  unit2.erase(unit2.find("frame_rate_hz"), std::string("frame_rate_hz = 200.0\n").size());
  const auto config = dir.Write("lab.toml", Lab(Unit(1) + unit2, kServices));
  const auto [code, output] = RunToEnd({FixtureService(), "--config", config.string()});
  EXPECT_EQ(code, 78) << output;
  EXPECT_NE(output.find(config.string() + ": unit[1].frame_rate_hz: missing required key"),
            std::string::npos)
      << output;
}

TEST(ServiceProcess, WrongTypeIsRefusedNamingTheValue) {
  ScratchDir dir("svc-type");
  const auto config = dir.Write("lab.toml", Lab(Unit(1, "\"fast\"") + Unit(2), kServices));
  const auto [code, output] =
      RunToEnd({FixtureUnit(), "--config", config.string(), "--instance", "2"});
  EXPECT_EQ(code, 78) << output;
  EXPECT_NE(output.find(config.string() +
                        ": unit[0].frame_rate_hz: expected a number in (0, 10000], got \"fast\""),
            std::string::npos)
      << output;
}

TEST(ServiceProcess, UnknownUnitIsRefusedNamingTheInstance) {
  ScratchDir dir("svc-unit");
  const auto config = dir.Write("lab.toml", Lab(Unit(1) + Unit(2), kServices));
  const auto [code, output] =
      RunToEnd({FixtureUnit(), "--config", config.string(), "--instance", "7"});
  EXPECT_EQ(code, 78) << output;
  EXPECT_NE(output.find("--instance: fixture-unit runs once per unit, but there is no [[unit]] "
                        "with id = 7 (units in the file: 1, 2)"),
            std::string::npos)
      << output;
  // A per-unit service without --instance is a usage error.
  const auto [usage_code, usage] = RunToEnd({FixtureUnit(), "--config", config.string()});
  EXPECT_EQ(usage_code, 64) << usage;
  EXPECT_NE(usage.find("--instance UNIT_ID is required"), std::string::npos) << usage;
}

TEST(ServiceProcess, ServiceKeyOfWrongTypeIsRefused) {
  ScratchDir dir("svc-key");
  const auto config =
      dir.Write("lab.toml", Lab(Unit(1), "[services.fixture]\ntick_ms = \"soon\"\n"));
  const auto [code, output] = RunToEnd({FixtureService(), "--config", config.string()});
  EXPECT_EQ(code, 78) << output;
  EXPECT_NE(
      output.find("services.fixture.tick_ms: expected an integer in [1, 60000], got \"soon\""),
      std::string::npos)
      << output;
  const auto missing_file =
      RunToEnd({FixtureService(), "--config", (dir.path() / "none.toml").string()});
  EXPECT_EQ(missing_file.first, 78);
  EXPECT_NE(missing_file.second.find("none.toml: file not found"), std::string::npos);
}

TEST(ServiceProcess, MetricsEndpointServesRuntimeAndServiceCounters) {
  ScratchDir dir("svc-metrics");
  const auto config = dir.Write("lab.toml", Lab(Unit(1) + Unit(2), kServices));
  // A ServiceStatus reader in this process: its match with the service's status writer is a
  // real DDS status event, which the service must count in its metrics.
  dds::Participant participant(35, dds::ChooseProfile());
  dds::ServiceStatusMonitor monitor(participant);
  Child child({FixtureUnit(), "--config", config.string(), "--instance", "2"});
  const auto url = child.WaitForOutput(std::regex(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)"),
                                       milliseconds(20000));
  ASSERT_TRUE(url.has_value()) << child.output();
  const int port = std::stoi((*url)[1].str());
  ASSERT_TRUE(child.WaitForOutput(std::regex("state RUNNING"), milliseconds(20000)))
      << child.output();
  // Scrape until the fixture has ticked a few times (bounded: the test has a TIMEOUT).
  std::string scrape;
  for (int attempt = 0; attempt < 400; ++attempt) {
    const auto response = HttpGet(port, "/metrics");
    ASSERT_TRUE(response.has_value()) << "no HTTP answer on port " << port;
    scrape = *response;
    if (MetricValue(scrape, "lvt_fixture_ticks_total").value_or(0) >= 3 &&
        MetricValue(
            scrape,
            R"(lvt_dds_status_events_total{event="publication_matched",topic="ServiceStatus"})")
                .value_or(0) >= 1) {
      break;
    }
    std::this_thread::sleep_for(milliseconds(25));
  }
  EXPECT_GE(MetricValue(scrape, "lvt_fixture_ticks_total").value_or(0), 3) << scrape;
  EXPECT_EQ(MetricValue(scrape, "lvt_service_state"), 1.0) << scrape;  // RUNNING
  EXPECT_TRUE(std::regex_search(
      scrape,
      std::regex(
          R"(lvt_service_info\{[^}]*config_hash="[0-9a-f]{16}"[^}]*lvt_instance="2"[^}]*service="fixture-unit"[^}]*\} 1)")))
      << scrape;
  EXPECT_TRUE(std::regex_search(
      scrape,
      std::regex(
          R"(lvt_dds_status_events_total\{event="deadline_missed",topic="FixtureTopic"\} [1-9])")))
      << scrape;
  EXPECT_GE(MetricValue(
                scrape,
                R"(lvt_dds_status_events_total{event="publication_matched",topic="ServiceStatus"})")
                .value_or(0),
            1)
      << scrape;
  // The same service seen through DDS: RUNNING, with the config hash of the metrics.
  ASSERT_TRUE(monitor.WaitUntil(
      [](const std::vector<dds::ServiceStatusEntry>& entries) {
        return entries.size() == 1 && entries[0].alive && entries[0].state == lvt_SERVICE_RUNNING;
      },
      std::chrono::seconds(20)));
  const dds::ServiceStatusEntry entry = monitor.Entries().front();
  EXPECT_EQ(entry.service, "fixture-unit");
  EXPECT_EQ(entry.instance_id, 2);
  EXPECT_EQ(entry.pid, child.pid());
  EXPECT_NE(scrape.find("config_hash=\"" + entry.config_hash + "\""), std::string::npos) << scrape;
  EXPECT_TRUE(
      std::regex_search(scrape, std::regex(R"(lvt_log_messages_total\{level="info"\} [1-9])")))
      << scrape;
  EXPECT_GE(MetricValue(scrape, "lvt_service_status_reports_total").value_or(0), 1) << scrape;
  child.Signal(SIGTERM);
  const auto status = child.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << child.output();
}

TEST(ServiceProcess, NotifiesReadyWatchdogAndStopping) {
  ScratchDir dir("svc-notify");
  const auto config = dir.Write("lab.toml", Lab(Unit(1), kServices));
  NotifySocket socket;
  ASSERT_TRUE(socket.bound()) << socket.error();
  Child child(
      {FixtureService(), "--config", config.string()},
      WithEnvironment({{"NOTIFY_SOCKET", socket.path().string()}, {"WATCHDOG_USEC", "200000"}},
                      {"WATCHDOG_PID"}));
  ASSERT_TRUE(socket.WaitFor("READY=1", milliseconds(20000))) << child.output();
  ASSERT_TRUE(socket.WaitFor("WATCHDOG=1", milliseconds(20000))) << child.output();
  child.Signal(SIGTERM);
  ASSERT_TRUE(socket.WaitFor("STOPPING=1", milliseconds(20000))) << child.output();
  const auto status = child.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0);
  // READY comes before STOPPING, and READY carries the running status text.
  std::size_t ready = 0;
  std::size_t stopping = 0;
  for (std::size_t i = 0; i < socket.messages().size(); ++i) {
    if (socket.messages()[i].find("READY=1") != std::string::npos) ready = i + 1;
    if (socket.messages()[i].find("STOPPING=1") != std::string::npos && stopping == 0)
      stopping = i + 1;
  }
  EXPECT_GT(ready, 0u);
  EXPECT_LT(ready, stopping);
  EXPECT_NE(socket.messages()[ready - 1].find("STATUS=RUNNING: ticking every 20 ms"),
            std::string::npos)
      << socket.messages()[ready - 1];
}

TEST(ServiceProcess, WatchdogStopsWhileTheMainLoopHangs) {
  ScratchDir dir("svc-watchdog");
  const auto config =
      dir.Write("lab.toml", Lab(Unit(1), "[services.fixture]\ntick_ms = 10\nhang_ms = 1500\n"));
  NotifySocket socket;
  ASSERT_TRUE(socket.bound()) << socket.error();
  // WatchdogSec = 100 ms: pings every 50 ms while alive.
  Child child(
      {FixtureService(), "--config", config.string()},
      WithEnvironment({{"NOTIFY_SOCKET", socket.path().string()}, {"WATCHDOG_USEC", "100000"}},
                      {"WATCHDOG_PID"}));
  // Read the socket while waiting, so each datagram's arrival time is its send time.
  const auto deadline = Clock::now() + milliseconds(20000);
  while (child.output().find("hang over") == std::string::npos && Clock::now() < deadline) {
    socket.WaitFor("never-sent", milliseconds(5));
    child.Pump(milliseconds(5));
  }
  ASSERT_NE(child.output().find("hang over"), std::string::npos) << child.output();
  // A few pings after the hang show the watchdog resumed.
  const std::size_t before = socket.messages().size();
  socket.WaitFor("never-sent", milliseconds(400));
  std::size_t after_pings = 0;
  for (std::size_t i = before; i < socket.messages().size(); ++i) {
    after_pings += socket.messages()[i] == "WATCHDOG=1";
  }
  EXPECT_GE(after_pings, 1u);
  // During the 1.5 s hang no ping may be sent after the first interval: look for the gap.
  std::vector<Clock::time_point> pings;
  for (std::size_t i = 0; i < socket.messages().size(); ++i) {
    if (socket.messages()[i] == "WATCHDOG=1") pings.push_back(socket.arrivals()[i]);
  }
  ASSERT_GE(pings.size(), 2u);
  milliseconds longest_gap{0};
  for (std::size_t i = 1; i < pings.size(); ++i) {
    longest_gap =
        std::max(longest_gap, std::chrono::duration_cast<milliseconds>(pings[i] - pings[i - 1]));
  }
  std::printf("longest gap between watchdog pings: %lld ms (hang 1500 ms, interval 100 ms)\n",
              static_cast<long long>(longest_gap.count()));
  EXPECT_GE(longest_gap, milliseconds(1000));
  child.Signal(SIGTERM);
  ASSERT_TRUE(child.Wait(milliseconds(20000)).has_value());
}

TEST(ServiceProcess, SigtermAndSigintStopWithinOneSecond) {
  // The operations contract (docs/operations.md): a service stops within a second of SIGTERM.
  // This bounds shutdown behaviour (a loop that waits on the token), it is not a speed test.
  ScratchDir dir("svc-stop");
  const auto config = dir.Write("lab.toml", Lab(Unit(1) + Unit(2), kServices));
  for (const int signal_number : {SIGTERM, SIGINT, SIGTERM}) {
    Child child({FixtureUnit(), "--config", config.string(), "--instance", "1"});
    ASSERT_TRUE(child.WaitForOutput(std::regex("state RUNNING"), milliseconds(20000)))
        << child.output();
    const auto sent = Clock::now();
    child.Signal(signal_number);
    const auto status = child.Wait(milliseconds(1000));
    ASSERT_TRUE(status.has_value()) << "still running 1 s after " << strsignal(signal_number);
    EXPECT_EQ(*status, 0) << child.output();
    std::printf("stopped %lld ms after %s\n",
                static_cast<long long>(
                    std::chrono::duration_cast<milliseconds>(Clock::now() - sent).count()),
                strsignal(signal_number));
    EXPECT_NE(child.output().find("state STOPPING"), std::string::npos) << child.output();
  }
}

TEST(ServiceProcess, ExitCodeOfTheServiceIsReturned) {
  ScratchDir dir("svc-exit");
  const auto config = dir.Write(
      "lab.toml",
      Lab(Unit(1), "[services.fixture]\ntick_ms = 5\nexit_after_ms = 20\nexit_code = 3\n"));
  const auto [code, output] = RunToEnd({FixtureService(), "--config", config.string()});
  EXPECT_EQ(code, 3) << output;
  EXPECT_NE(output.find("state FAILED: exiting with code 3"), std::string::npos) << output;
}

TEST(ServiceProcess, JournalFormatWhenStderrIsTheJournalStream) {
  ScratchDir dir("svc-journal");
  const auto config =
      dir.Write("lab.toml", Lab(Unit(1), "[services.fixture]\ntick_ms = 5\nexit_after_ms = 20\n"));
  runtime::SubprocessOptions journal;
  journal.journal_stream = true;
  Child child({FixtureService(), "--config", config.string()}, journal);
  const auto status = child.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << child.output();
  // Every line carries a syslog priority and no timestamp of its own.
  std::istringstream lines(child.output());
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    EXPECT_TRUE(std::regex_match(line, std::regex(R"(<[2-7]>[^0-9].*)"))) << line;
    ++count;
  }
  EXPECT_GE(count, 3);
  EXPECT_NE(child.output().find("<4>exit_after_ms reached"), std::string::npos) << child.output();
}

}  // namespace
}  // namespace lvt::test
