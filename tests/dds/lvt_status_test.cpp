// `lvt status` against two fixture services publishing ServiceStatus (domain 15): both are
// listed; one SIGKILLed is seen gone within its liveliness lease, and a fresh `lvt status`
// no longer lists it as live.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include "child_process.h"
#include "dds/service_status.h"

namespace lvt::dds {
namespace {

using namespace std::chrono_literals;
using runtime::Subprocess;
using test::BinaryDir;
using test::FixturePath;

constexpr int kDomain = 15;
constexpr double kLeaseS = 1.0;

// The row of `service` `instance` in lvt status output, or "" if absent.
std::string RowOf(const std::string& output, const std::string& service, int instance) {
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string s;
    int i = -1;
    if (words >> s >> i && s == service && i == instance) return line;
  }
  return "";
}

// A lab config named `name` in `domain` with units 1 and 2.
void WriteTwoUnitLab(const std::string& path, const std::string& name, int domain) {
  std::ofstream config(path);
  config << "[lab]\nname = \"" << name << "\"\ndds_domain = " << domain << "\n";
  for (int id : {1, 2}) {
    config << "\n[[unit]]\nid = " << id
           << "\ncamera = \"selspot\"\nframe_rate_hz = 200\nencoder_rate_hz = 1000\n"
              "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
              "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\n"
              "encoder_counts_per_rev = 655360\n";
  }
}

std::string RunStatus(const std::vector<std::string>& extra, int* exit_code = nullptr) {
  std::vector<std::string> argv{BinaryDir() + "/bin/lvt", "status"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  Subprocess status(argv, test::StdoutOnly());
  EXPECT_TRUE(status.started());
  const auto code = status.Wait(30s);
  EXPECT_TRUE(code.has_value());
  if (exit_code && code) *exit_code = *code;
  return status.output();
}

TEST(LvtStatus, ShowsServicesAndLosesAKilledOneWithinItsLease) {
  const std::string domain = "domain=" + std::to_string(kDomain);
  Subprocess gateway({FixturePath(),
                      "status",
                      domain,
                      "service=camera-gateway",
                      "instance=1",
                      "lease_s=1.0",
                      "rate_hz=5"});
  Subprocess tracker({FixturePath(),
                      "status",
                      domain,
                      "service=tracker",
                      "instance=0",
                      "lease_s=1.0",
                      "rate_hz=5"});
  ASSERT_TRUE(gateway.WaitForLine("PUBLISHING", 20s)) << gateway.output();
  ASSERT_TRUE(tracker.WaitForLine("PUBLISHING", 20s)) << tracker.output();

  // A monitor in this process watches the kill as it happens.
  Participant participant(kDomain);
  ServiceStatusMonitor monitor(participant);
  auto both_alive = [](const std::vector<ServiceStatusEntry>& entries) {
    int n = 0;
    for (const auto& e : entries) n += e.alive && e.state == lvt_SERVICE_RUNNING ? 1 : 0;
    return n == 2;
  };
  ASSERT_TRUE(monitor.WaitUntil(both_alive, 20s));

  std::string out = RunStatus({"--domain", std::to_string(kDomain), "--wait", "1.5"});
  EXPECT_NE(RowOf(out, "camera-gateway", 1).find("RUNNING"), std::string::npos) << out;
  EXPECT_NE(RowOf(out, "tracker", 0).find("RUNNING"), std::string::npos) << out;
  EXPECT_NE(out.find("unit 1: camera-gateway"), std::string::npos) << out;

  const auto killed = std::chrono::steady_clock::now();
  gateway.Signal(SIGKILL);
  ASSERT_TRUE(gateway.Wait(5s).has_value());
  auto gateway_gone = [](const std::vector<ServiceStatusEntry>& entries) {
    for (const auto& e : entries) {
      if (e.service == "camera-gateway" && e.instance_id == 1) return !e.alive;
    }
    return false;
  };
  ASSERT_TRUE(monitor.WaitUntil(gateway_gone, 10s));
  const double gone_after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::cout << "[measured] killed service seen gone " << gone_after_s << " s after SIGKILL (lease "
            << kLeaseS << " s)\n";
  EXPECT_LE(gone_after_s, kLeaseS + 0.5) << "seen gone " << gone_after_s << " s after SIGKILL";
  for (const auto& e : monitor.Entries()) {
    if (e.service == "tracker") {
      EXPECT_TRUE(e.alive);
    }
  }

  // A fresh `lvt status` with a lab config listing units 1 and 2: tracker live, gateway not,
  // both units without a live service -> exit code 2.
  const std::string config_path = BinaryDir() + "/tests/dds_status_lab.toml";
  WriteTwoUnitLab(config_path, "status-test", kDomain);
  int code = -1;
  out = RunStatus({"--config", config_path, "--wait", "1.5"}, &code);
  EXPECT_NE(RowOf(out, "tracker", 0).find("RUNNING"), std::string::npos) << out;
  const std::string gw = RowOf(out, "camera-gateway", 1);
  EXPECT_TRUE(gw.empty() || gw.find("GONE") != std::string::npos) << out;
  EXPECT_NE(out.find("unit 1: no live service"), std::string::npos) << out;
  EXPECT_NE(out.find("unit 2: no live service"), std::string::npos) << out;
  EXPECT_NE(out.find("status-test"), std::string::npos) << out;
  EXPECT_EQ(code, 2);

  tracker.Signal(SIGTERM);
  auto status = tracker.Wait(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(*status == 0);
}

// The calibration in force per unit: a UnitCalibration its publisher still serves (here
// `lvt publish-calibration`, as the calibrator would), or none (domain 16).
TEST(LvtStatus, ShowsEachUnitsCalibrationInForce) {
  constexpr int kCalibrationDomain = 16;
  const std::string config_path = BinaryDir() + "/tests/dds_status_calibration_lab.toml";
  WriteTwoUnitLab(config_path, "status-calibration", kCalibrationDomain);
  const char* source = std::getenv("LVT_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  Subprocess publisher({BinaryDir() + "/bin/lvt",
                        "publish-calibration",
                        "--lab",
                        config_path,
                        "--unit",
                        "1",
                        "--version",
                        "7",
                        "--lvt",
                        std::string(source) + "/tests/data/replay-walk/calib/unit1-lvt.json",
                        "--readers",
                        "0",
                        "--wait",
                        "0",
                        "--linger",
                        "60"});
  ASSERT_TRUE(publisher.started());
  ASSERT_TRUE(publisher.WaitForOutput(std::regex("published unit 1 calibration version 7"), 20s)
                  .has_value())
      << publisher.output();
  const std::string out = RunStatus({"--config", config_path, "--wait", "1.5"});
  EXPECT_NE(out.find("unit 1: no live service; calibration v7 (made"), std::string::npos) << out;
  EXPECT_NE(out.find("replay-walk/calib/unit1-lvt.json)"), std::string::npos) << out;
  EXPECT_NE(out.find("unit 2: no live service; calibration: none published"), std::string::npos)
      << out;
  publisher.Signal(SIGTERM);
  EXPECT_TRUE(publisher.Wait(10s).has_value());
}

TEST(LvtStatus, BadConfigNamesTheKey) {
  const std::string config_path = BinaryDir() + "/tests/dds_status_bad.toml";
  {
    std::ofstream config(config_path);
    config << "[lab]\ndds_domain = \"fifteen\"\n";
  }
  Subprocess status({BinaryDir() + "/bin/lvt", "status", "--config", config_path, "--wait", "0"});
  const auto rc = status.Wait(10s);
  ASSERT_TRUE(rc.has_value());
  const std::string out = status.output();
  EXPECT_TRUE(*rc != 0);
  // The lab config's own reader: file, key path, range, what was found, line.
  EXPECT_NE(out.find("lab.dds_domain: expected an integer in [0, 232], got \"fifteen\" (line 2)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find(config_path), std::string::npos) << out;
}

}  // namespace
}  // namespace lvt::dds
