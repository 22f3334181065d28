// The calibrator's parts without DDS (issue 15, docs/calibrator.md): the plan reader, the
// robust averaging of an observation, the centring step, the versioned result folder.
#include "plan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "observation.h"
#include "process_util.h"
#include "result_folder.h"

namespace {

namespace fs = std::filesystem;
using namespace lvt::calibrator;

constexpr const char* kMinimalPlan = R"(
[plan]
name = "p"
kind = "lvt"
placements = [0, 1]
table_angles_deg = [-30.0, 0.0, 30.0]
mirror_offsets_deg = [-5.0, 5.0]
)";

bool Mentions(const PlanResult& r, const std::string& key, const std::string& text) {
  for (const auto& e : r.errors)
    if (e.key_path == key && e.message.find(text) != std::string::npos) return true;
  ADD_FAILURE() << "no error at " << key << " mentioning '" << text << "' in:\n" << r.ErrorText();
  return false;
}

TEST(Plan, ReadsTheDeployedPlan) {
  const PlanResult r =
      LoadPlan(lvt::test::SourceDir() / "deploy" / "plans" / "lvt-virtual-lab.toml");
  ASSERT_TRUE(r.usable()) << r.ErrorText();
  EXPECT_EQ(r.plan.steps(), 5 * 3 * 3);
  EXPECT_EQ(r.plan.placements.front(), 0);
  EXPECT_EQ(r.plan.distances.size(), 8u);
  EXPECT_NEAR(r.plan.mirror_offsets_rad.back(), 5.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(r.plan.acquire.scan_step_rad, 20.0 * std::numbers::pi / 180.0, 1e-12);
}

TEST(Plan, CountsStepsAndKeepsDefaults) {
  const PlanResult r = ParsePlan(kMinimalPlan, "p.toml");
  ASSERT_TRUE(r.usable()) << r.ErrorText();
  EXPECT_EQ(r.plan.steps(), 2 * 3 * 2);
  EXPECT_EQ(r.plan.frames_per_step, 100);
  EXPECT_EQ(r.plan.publish_verdicts, std::vector<std::string>{"good"});
}

TEST(Plan, RefusesWhatItCannotRunNamingTheKey) {
  EXPECT_TRUE(
      Mentions(ParsePlan("[plan]\nname = \"p\"\nkind = \"internal\"\nplacements = [0]\n", "p.toml"),
               "plan.kind",
               "lvt calib internal"));
  EXPECT_TRUE(Mentions(ParsePlan(std::string(kMinimalPlan) + "frames_per_stpe = 3\n", "p.toml"),
                       "plan.frames_per_stpe",
                       "frames_per_step"));
  EXPECT_TRUE(
      Mentions(ParsePlan(std::string(kMinimalPlan) + "publish_verdicts = [\"fine\"]\n", "p.toml"),
               "plan.publish_verdicts",
               "\"fine\""));
  EXPECT_TRUE(Mentions(ParsePlan(std::string(kMinimalPlan) +
                                     "[[structure_distance]]\nmarkers = [101]\ndistance_m = 0.6\n"
                                     "std_m = 0.0004\n",
                                 "p.toml"),
                       "structure_distance[0].markers",
                       "two different"));
  EXPECT_TRUE(
      Mentions(ParsePlan(std::string(kMinimalPlan) + "[acquire]\nscan_step_deg = 40.0\n", "p.toml"),
               "acquire.scan_step_deg",
               "[1, 25]"));
  // 30.001 and 30.002 deg fall on one of 36000 table steps: observations would repeat.
  std::string twice = kMinimalPlan;
  twice.replace(twice.find("[-30.0, 0.0, 30.0]"), 18, "[30.001, 0.0, 30.002]");
  EXPECT_TRUE(Mentions(ParsePlan(twice, "p.toml"), "plan.table_angles_deg", "one table step"));
  const PlanResult broken = ParsePlan("[plan\nname = 1\n", "p.toml");
  ASSERT_FALSE(broken.usable());
  EXPECT_EQ(broken.errors.front().line, 1);
}

TEST(Observation, DropsAStrayPulseAndAveragesTheRest) {
  std::vector<ImageSample> samples;
  for (int k = 0; k < 40; ++k)
    samples.push_back({1000.0 + (k % 5) - 2.0, 2000.0 + (k % 3) - 1.0, 9.0});
  samples.push_back({1400.0, 2000.0, 15.0});  // a reflection's pulse
  const AveragedMarker m = AverageRobustly(samples);
  EXPECT_EQ(m.samples, 40);
  EXPECT_EQ(m.rejected, 1);
  EXPECT_NEAR(m.mean_su.x(), 1000.0, 1e-9);
  EXPECT_NEAR(m.mean_su.y(), 2000.0 - 1.0 / 40.0, 1e-9);  // 14 x -1, 13 x 0, 13 x +1
  EXPECT_NEAR(m.intensity, 9.0, 1e-12);
  EXPECT_NEAR(m.std_su.x(), std::sqrt(2.0 * 40.0 / 39.0), 1e-9);
}

TEST(Observation, KeepsAQuantisedStillMarker) {
  // Every frame the same SU: the MAD is 0, the floor keeps the samples.
  const AveragedMarker m = AverageRobustly(std::vector<ImageSample>(10, {512.0, 512.0, 3.0}));
  EXPECT_EQ(m.samples, 10);
  EXPECT_EQ(m.rejected, 0);
  EXPECT_EQ(m.std_su, Eigen::Vector2d::Zero());
}

TEST(Observation, CentringStepLandsOnTheCentreForLinearMotion) {
  const Eigen::Vector2d centre(2048, 2048);
  const Eigen::Vector2d rate(-7000.0, 300.0);  // SU per rad: mostly along u
  const Eigen::Vector2d start(900.0, 2100.0);
  const double step = CentringStep(start, rate, centre);
  const Eigen::Vector2d after = start + rate * step;
  // What is left is perpendicular to the motion: no mirror angle can remove it.
  EXPECT_NEAR((after - centre).dot(rate), 0.0, 1e-6);
  EXPECT_EQ(CentringStep(start, Eigen::Vector2d::Zero(), centre), 0.0);
}

TEST(ResultFolder, VersionsStartAfterTheLabFilesAndSkipInterruptedOnes) {
  const fs::path root = lvt::test::ScratchFolder("calibrator", "result_folder");
  EXPECT_EQ(NextVersion(root), 2u);  // version 1 is the lab config's files
  fs::create_directories(root / "v2");
  fs::create_directories(root / "v5");  // interrupted: no calibration.json
  fs::create_directories(root / "notes");
  EXPECT_EQ(NextVersion(root), 6u);
  EXPECT_FALSE(LatestPublished(root).has_value());

  ResultSummary s;
  s.version = 2;
  s.folder = root / "v2";
  s.units = {1, 2};
  s.published = true;
  ASSERT_EQ(WriteSummary(s, root, true), "");
  ResultSummary refused = s;
  refused.version = 3;
  refused.folder = root / "v3";
  refused.published = false;
  fs::create_directories(refused.folder);
  ASSERT_EQ(WriteSummary(refused, root, true), "");
  const std::optional<ResultSummary> latest = LatestPublished(root);
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(latest->version, 2u);  // v3 was not published
  EXPECT_EQ(latest->units, (std::vector<int>{1, 2}));
  EXPECT_EQ(ReadSummary(root / "last-run.json")->version, 3u);
}

TEST(ResultFolder, NamesThePoorlyDeterminedParameters) {
  const fs::path root = lvt::test::ScratchFolder("calibrator", "determination");
  // A unit file's covariance (rad^2, m^2) over the solve's parameter names.
  nlohmann::json unit = {
      {"covariance_parameters", {"M_cm.wx", "x_om.y", "gamma", "encoder_harmonic_cos"}},
      {"covariance",
       {{std::pow(0.0015, 2), 0, 0, 0},
        {0, std::pow(0.131, 2), 0, 0},
        {0, 0, std::pow(0.0004, 2), 0},
        {0, 0, 0, 1.0}}}};
  std::ofstream(root / "unit1-lvt.json") << unit.dump();
  const std::vector<std::string> poor = PoorlyDetermined(root, {1}, {0.002, 0.010, 0.001});
  ASSERT_EQ(poor.size(), 1u) << (poor.empty() ? "" : poor.front());
  EXPECT_EQ(poor.front(), "unit 1 x_om.y: sigma 131 mm above 10 mm");
  EXPECT_EQ(PoorlyDetermined(root, {1}, {0.001, 0.2, 0.001}).size(), 1u);  // now M_cm.wx
  const std::vector<std::string> missing = PoorlyDetermined(root, {2}, {});
  ASSERT_EQ(missing.size(), 1u);
  EXPECT_NE(missing.front().find("no covariance"), std::string::npos);
}

}  // namespace
