// `lvt calibrate` with real processes (issue 15): the virtual lab obeys the rig commands, the
// camera gateways and mirror controllers run as in the live lab, and lvt-calibrator runs the
// deployed LVT plan over DDS. Domains 135-137.
//  - the result is a complete v2/ folder whose solve `lvt calib lvt` repeats offline bit for
//    bit from the files in it, and the running gateways and controllers switched to it;
//  - `lvt verify` maps that calibration at four floor positions against the truth, and `lvt
//    demo --calibration` tracks the walker with it;
//  - a calibrator killed mid-plan leaves no result and publishes nothing; a rerun is clean;
//  - a result that fails the plan's checks is kept on disk, explained, and never published.
#include <gtest/gtest.h>
#include <signal.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;

fs::path Lvt() { return lvt::test::BinaryDir() / "bin" / "lvt"; }
fs::path Lab() { return lvt::test::SourceDir() / "deploy" / "labs" / "virtual-lab-2.toml"; }

std::vector<std::string> Calibrate(const fs::path& out,
                                   int domain,
                                   int frames,
                                   const fs::path& plan = {}) {
  std::vector<std::string> argv = {Lvt().string(),
                                   "calibrate",
                                   "--lab",
                                   Lab().string(),
                                   "--out",
                                   out.string(),
                                   "--domain",
                                   std::to_string(domain),
                                   "--metrics-base-port",
                                   "0",
                                   "--frames",
                                   std::to_string(frames)};
  if (!plan.empty()) argv.insert(argv.end(), {"--plan", plan.string()});
  return argv;
}

json ReadJson(const fs::path& file) {
  return json::parse(lvt::test::ReadText(file), nullptr, /*allow_exceptions=*/false);
}

// Same structure and text, numbers equal to 1e-9 relative: the solve is repeatable, its last
// bits are not (Ceres' threads sum in any order).
void ExpectNear(const json& a, const json& b, const std::string& where) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    EXPECT_LE(std::abs(x - y), 1e-9 * (1.0 + std::abs(y))) << where << ": " << x << " vs " << y;
  } else if (a.is_object() && b.is_object()) {
    EXPECT_EQ(a.size(), b.size()) << where;
    for (const auto& [key, value] : b.items())
      if (a.contains(key)) ExpectNear(a[key], value, where + "." + key);
  } else if (a.is_array() && b.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (std::size_t i = 0; i < a.size(); ++i)
      ExpectNear(a[i], b[i], where + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_EQ(a, b) << where;
  }
}

// The one session folder a run made under out/sessions/.
fs::path OnlySession(const fs::path& out) {
  std::vector<fs::path> sessions;
  for (const auto& e : fs::directory_iterator(out / "sessions")) sessions.push_back(e.path());
  EXPECT_EQ(sessions.size(), 1u);
  return sessions.empty() ? fs::path() : sessions.front();
}

// `lvt verify` on that calibration, at four of figure 6.4's positions: the live tracker's
// poses against the truth, beside the true calibration's on the same frames.
void Verify(const fs::path& dir, const fs::path& calibration) {
  const auto [code, output] = lvt::test::RunToEnd({Lvt().string(),
                                                   "verify",
                                                   "--lab",
                                                   Lab().string(),
                                                   "--calibration",
                                                   calibration.string(),
                                                   "--positions",
                                                   "4",
                                                   "--frames",
                                                   "20",
                                                   "--report",
                                                   (dir / "verify.json").string(),
                                                   "--svg",
                                                   (dir / "maps").string(),
                                                   "--workdir",
                                                   (dir / "verify").string(),
                                                   "--domain",
                                                   "135",
                                                   "--metrics-base-port",
                                                   "0"},
                                                  10min);
  ASSERT_EQ(code, 0) << output;
  const json r = ReadJson(dir / "verify.json");
  ASSERT_TRUE(r.is_object());
  EXPECT_EQ(r["positions"], 4);
  EXPECT_LE(r["invalid_positions"].get<int>(), 1);
  // A wrong datum, frame or averaging shows as centimetres to metres; the lab measures a few
  // millimetres (docs/calibrator.md has the figures of the full map).
  EXPECT_LT(r["mean_abs_error_mm"].get<double>(), 15.0) << r.dump(2);
  EXPECT_LT(r["orientation_mean_error_angle_deg"].get<double>(), 1.0) << r.dump(2);
  EXPECT_LT(r["true_calibration"]["mean_abs_error_mm"].get<double>(), 15.0) << r.dump(2);
  for (const char* map : {"map-x-mm.svg",
                          "map-y-mm.svg",
                          "map-z-mm.svg",
                          "map-alpha-deg.svg",
                          "map-beta-deg.svg",
                          "map-gamma-deg.svg"}) {
    const std::string svg = lvt::test::ReadText(dir / "maps" / map);
    std::size_t discs = 0;
    for (std::size_t at = svg.find("<circle"); at != std::string::npos;
         at = svg.find("<circle", at + 1))
      ++discs;
    EXPECT_EQ(discs, 4 - r["invalid_positions"].get<std::size_t>())
        << map;  // one per valid position
  }
}

TEST(CalibratorService, CalibratesThroughTheServicesAndPublishes) {
  const fs::path dir = lvt::test::ScratchFolder("calibrator", "calibrates");
  const fs::path out = dir / "calibration";
  const auto [code, output] = lvt::test::RunToEnd(Calibrate(out, 135, 20), 10min);
  ASSERT_EQ(code, 0) << output;
  EXPECT_NE(output.find("step 44 of 45"), std::string::npos) << output;  // progress shown
  EXPECT_NE(output.find("published as UnitCalibration"), std::string::npos) << output;

  const fs::path v2 = out / "v2";
  const json summary = ReadJson(v2 / "calibration.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["version"], 2);
  EXPECT_TRUE(summary["published"].get<bool>());
  EXPECT_EQ(summary["steps"], 45);
  const std::string verdict = summary["verdict"];
  EXPECT_TRUE(verdict == "good" || verdict == "marginal") << verdict;
  // Every unit sees all 16 markers at most steps (the offline run of the same lab: 1310 rows,
  // rms 1.26 SU); a calibrator that averaged moving mirrors or wrong frames would not fit.
  EXPECT_GT(summary["observations"].get<int>(), 1000);
  EXPECT_LT(summary["rms_su"].get<double>(), 1.6);
  EXPECT_EQ(summary["window_restarts"], 0);
  EXPECT_EQ(ReadJson(out / "last-run.json"), summary);
  for (const char* f : {"calibration-data.txt",
                        "plan.toml",
                        "lvt-calibration-report.json",
                        "unit1-internal.json",
                        "unit2-internal.json",
                        "unit1-lvt.json",
                        "unit2-lvt.json"})
    EXPECT_TRUE(fs::exists(v2 / f)) << f;

  // The solve again, offline, from the folder alone: the same unit files (to rounding).
  const fs::path again = dir / "offline";
  const auto [solve_code, solve_output] =
      lvt::test::RunToEnd({Lvt().string(),
                           "calib",
                           "lvt",
                           "--input",
                           (v2 / "calibration-data.txt").string(),
                           "--output-dir",
                           again.string(),
                           "--internal",
                           (v2 / "unit1-internal.json").string(),
                           (v2 / "unit2-internal.json").string()});
  ASSERT_EQ(solve_code, 0) << solve_output;
  for (const char* f : {"unit1-lvt.json", "unit2-lvt.json"})
    ExpectNear(ReadJson(again / f), ReadJson(v2 / f), f);

  // The lab's own services took version 2 while they ran (their logs, under lvt up).
  const std::string log = lvt::test::ReadText(OnlySession(out) / "logs" / "lvt-up.log");
  for (const char* who :
       {"camera_gateway@1", "camera_gateway@2", "mirror_controller@1", "mirror_controller@2"}) {
    const std::regex took("\\[" + std::string(who) + "\\][^\\n]*calibration version 2");
    EXPECT_TRUE(std::regex_search(log, took)) << who << " did not take version 2";
  }
  Verify(dir, v2);

  // The live demo on that calibration: the walker tracked as well as with the true one.
  const auto [demo_code, demo_output] = lvt::test::RunToEnd({Lvt().string(),
                                                             "demo",
                                                             "--lab",
                                                             Lab().string(),
                                                             "--scenario",
                                                             "walk",
                                                             "--duration",
                                                             "2",
                                                             "--calibration",
                                                             v2.string(),
                                                             "--domain",
                                                             "135",
                                                             "--metrics-base-port",
                                                             "20200",
                                                             "--workdir",
                                                             (dir / "demo").string(),
                                                             "--report",
                                                             (dir / "demo.json").string()},
                                                            10min);
  ASSERT_EQ(demo_code, 0) << demo_output;
  const json demo = ReadJson(dir / "demo.json");
  ASSERT_TRUE(demo.is_object());
  EXPECT_GT(demo["markers_tracked_fraction_no_reflection"].get<double>(), 0.9) << demo.dump(2);
  EXPECT_LT(demo["ratio_to_true_calibration"]["body_position_mean"].get<double>(), 1.3)
      << demo.dump(2);
}

TEST(CalibratorService, AKilledRunLeavesNothingAndARerunIsClean) {
  const fs::path dir = lvt::test::ScratchFolder("calibrator", "killed");
  const fs::path out = dir / "calibration";
  lvt::test::Child run(Calibrate(out, 136, 20));
  ASSERT_TRUE(run.started()) << run.error();
  ASSERT_TRUE(run.WaitForOutput(std::regex("step 6 of 45"), 3min).has_value()) << run.output();
  // The calibrator's PID, as lvt up started it.
  const fs::path session = OnlySession(out);
  const std::regex started("started calibrator@0 \\(pid ([0-9]+)\\)");
  std::smatch m;
  const std::string log = lvt::test::ReadText(session / "logs" / "lvt-up.log");
  ASSERT_TRUE(std::regex_search(log, m, started)) << log;
  ASSERT_EQ(::kill(std::stoi(m[1]), SIGKILL), 0);
  const std::optional<int> code = run.Wait(2min);
  ASSERT_TRUE(code.has_value()) << run.output();
  EXPECT_EQ(*code, 2);
  EXPECT_NE(run.output().find("the calibrator stopped without a result"), std::string::npos)
      << run.output();
  EXPECT_FALSE(fs::exists(out / "last-run.json"));
  // Killed while it collected: no version folder at all (one interrupted in its solve would
  // lack calibration.json, which nothing reads a folder without).
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_TRUE(e.path().filename() == "sessions" || e.path().filename() == "internal")
        << "left behind: " << e.path();
  const std::string after = lvt::test::ReadText(session / "logs" / "lvt-up.log");
  EXPECT_EQ(after.find("calibration version 2"), std::string::npos);  // nothing published

  fs::remove_all(out / "sessions");
  const auto [rerun, output] = lvt::test::RunToEnd(Calibrate(out, 137, 10), 10min);
  ASSERT_EQ(rerun, 0) << output;
  EXPECT_TRUE(ReadJson(out / "v2" / "calibration.json")["published"].get<bool>());
}

// One placement at one table angle cannot determine the units: the solve refuses it or leaves
// their poses unknown to ~0.1 m (rms 0.7 SU all the same); the calibrator keeps it on disk,
// says why, and publishes nothing.
TEST(CalibratorService, APoorlyDeterminedResultIsKeptButNotPublished) {
  const fs::path dir = lvt::test::ScratchFolder("calibrator", "refused");
  std::string plan =
      lvt::test::ReadText(lvt::test::SourceDir() / "deploy" / "plans" / "lvt-virtual-lab.toml");
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"placements = [0, 1, 2, 3, 4]", "placements = [0]"},
        {"table_angles_deg = [-30.0, 0.0, 30.0]", "table_angles_deg = [0.0]"}}) {
    ASSERT_NE(plan.find(from), std::string::npos) << from;
    plan.replace(plan.find(from), from.size(), to);
  }
  std::ofstream(dir / "one-placement.toml") << plan;
  const fs::path out = dir / "calibration";
  const auto [code, output] =
      lvt::test::RunToEnd(Calibrate(out, 138, 10, dir / "one-placement.toml"), 10min);
  EXPECT_EQ(code, 2) << output;
  EXPECT_NE(output.find("NOT published"), std::string::npos) << output;
  const json summary = ReadJson(out / "v2" / "calibration.json");
  ASSERT_TRUE(summary.is_object()) << output;
  EXPECT_FALSE(summary["published"].get<bool>());
  // Depending on the noise the solve refuses it (inadmissible) or fits it with parameters
  // far above the plan's limits; either way it says why.
  const std::string verdict = summary["verdict"];
  EXPECT_TRUE(verdict == "rejected" || !summary["poorly_determined"].empty()) << summary.dump(2);
  EXPECT_FALSE(summary["not_published"].get<std::string>().empty());
  EXPECT_TRUE(fs::exists(out / "v2" / "calibration-data.txt"));  // kept for the record
  const std::string log = lvt::test::ReadText(OnlySession(out) / "logs" / "lvt-up.log");
  EXPECT_EQ(log.find("calibration version 2"), std::string::npos);  // every service kept v1
}

}  // namespace
