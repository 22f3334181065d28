// lvt-mirror-controller takes calibrations through the calibration feed (wire/calibration_feed.h),
// as a process on DDS domain 86 (loopback): the lab config gives unit 1 a calibration file
// that is unit 2's, which is refused (the controller used to take it unchecked); a newer
// UnitCalibration is taken; an older one is refused (the controller used to take any version);
// another [[unit]]'s sample is passed over and a unit the lab does not have is refused. Every
// refusal is in lvt_mirror_calibration_refused_total{reason}. Waits are on the process's
// output and metrics, each bounded.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <regex>
#include <string>
#include <thread>

#include "dds/entities.h"
#include "dds/topics.h"
#include "io/unit_calibration.h"
#include "process_util.h"
#include "wire/unit_calibration.h"

namespace lvt::test {
namespace {

using std::chrono::milliseconds;
constexpr int kDomain = 86;  // mirror controller range 85-89 (docs/architecture.md)

std::string LabToml() {
  std::string t =
      "[lab]\nname = \"mirror-calibration-test\"\ndds_domain = " + std::to_string(kDomain) + "\n";
  for (int id = 1; id <= 2; ++id) {
    t += "\n[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
         "\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n"
         // Both units name unit 2's file: unit 1's is the mistake under test.
         "lvt_calibration = \"unit2-lvt.json\"\n"
         "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
         "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
  }
  return t + "\n[services.mirror_controller]\nmetrics_port = 0\n";
}

wire::UnitCalibrationData Calibration(int unit_id, std::uint32_t version) {
  wire::UnitCalibrationData d;
  d.unit_id = unit_id;
  d.version = version;
  d.internal.unit_id = unit_id;
  d.internal.principal_distance_su = 7600.0;
  d.lvt.unit_id = unit_id;
  return d;
}

TEST(MirrorControllerCalibration, RefusesAnotherUnitsFileAndOlderVersions) {
  ScratchDir dir("mirror-controller-calibration");
  io::LvtUnitCalibrationFile unit2;
  unit2.unit_id = 2;
  unit2.verdict = "good";
  unit2.principal_distance_su = 7600.0;
  ASSERT_TRUE(io::WriteLvtUnitCalibration(unit2, dir.path() / "unit2-lvt.json").ok);
  const auto config = dir.Write("lab.toml", LabToml());
  Child controller({(BinaryDir() / "bin" / "lvt-mirror-controller").string(),
                    "--config",
                    config.string(),
                    "--instance",
                    "1",
                    "--domain",
                    std::to_string(kDomain)});
  const auto url = controller.WaitForOutput(
      std::regex(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)"), milliseconds(15000));
  ASSERT_TRUE(url.has_value()) << controller.output();
  const int port = std::stoi((*url)[1].str());
  ASSERT_TRUE(controller
                  .WaitForOutput(std::regex(R"(calibration refused \(wrong_unit\).*is for unit 2, )"
                                            R"(not unit 1)"),
                                 milliseconds(10000))
                  .has_value())
      << controller.output();

  dds::Participant participant(kDomain);
  dds::Topic<lvt_UnitCalibration> topic(participant);
  dds::Writer<lvt_UnitCalibration> writer(participant, topic);
  ASSERT_TRUE(writer.WaitForReaders(1, std::chrono::seconds(15)).ok()) << controller.output();
  const auto publish = [&](int unit_id, std::uint32_t version) {
    wire::UnitCalibrationSample sample;
    std::string error;
    ASSERT_TRUE(wire::ToSample(Calibration(unit_id, version), sample, error)) << error;
    ASSERT_TRUE(writer.Write(sample.sample()).ok());
  };
  // Each sample is judged before the next one is written: the topic keeps one per unit.
  publish(1, 3);
  ASSERT_TRUE(
      controller
          .WaitForOutput(std::regex("unit 1: calibration version 3 from"), milliseconds(10000))
          .has_value())
      << controller.output();
  publish(1, 2);
  ASSERT_TRUE(
      controller
          .WaitForOutput(std::regex(R"(version 2 refused \(not_newer\).*keeping version 3)"),
                         milliseconds(10000))
          .has_value())
      << controller.output();
  publish(2, 7);
  publish(9, 1);
  ASSERT_TRUE(controller
                  .WaitForOutput(std::regex(R"(unit 9: calibration version 1 refused )"
                                            R"(\(unknown_unit\))"),
                                 milliseconds(10000))
                  .has_value())
      << controller.output();

  std::optional<std::string> scrape;
  const auto scrape_deadline = Clock::now() + milliseconds(5000);
  const std::string unknown = "lvt_mirror_calibration_refused_total{reason=\"unknown_unit\"}";
  const std::string bad_input = "lvt_mirror_bad_input_total{input=\"calibration\"}";
  // The feed counts a refusal, then the service its bad input: a scrape may fall between the
  // two, so wait for both.
  while (Clock::now() < scrape_deadline) {
    scrape = HttpGet(port, "/metrics");
    if (scrape && MetricValue(*scrape, unknown).value_or(0.0) >= 1.0 &&
        MetricValue(*scrape, bad_input).value_or(0.0) >= 2.0)
      break;
    std::this_thread::sleep_for(milliseconds(100));
  }
  ASSERT_TRUE(scrape.has_value());
  const auto refused = [&](const std::string& reason) {
    return MetricValue(*scrape, "lvt_mirror_calibration_refused_total{reason=\"" + reason + "\"}")
        .value_or(-1.0);
  };
  EXPECT_EQ(refused("wrong_unit"), 1.0);
  EXPECT_EQ(refused("not_newer"), 1.0);
  EXPECT_EQ(refused("unknown_unit"), 1.0);
  EXPECT_EQ(refused("malformed_sample"), 0.0);
  // Unit 2's sample was not this controller's business: neither counted nor logged.
  EXPECT_EQ(controller.output().find("unit 2:"), std::string::npos) << controller.output();
  // Bad input: the file and the unknown unit, not the repeat of an older version.
  EXPECT_EQ(MetricValue(*scrape, bad_input), 2.0);

  controller.Signal(SIGTERM);
  const auto status = controller.Wait(milliseconds(10000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << controller.output();
}

}  // namespace
}  // namespace lvt::test
