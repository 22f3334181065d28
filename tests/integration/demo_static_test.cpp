// `lvt demo` end to end on the default 2-unit virtual lab (docs/demo.md): the real offline
// pipeline (calibration run, internal and LVT calibration, static accuracy map of 6.2.2) is run
// as the user runs it, as a separate process, and its JSON report is judged.
//
// The static map runs with the floor mat (3.2) and single frames (--static-frames 1). Markers
// whose image an extra light path reached (the metal panel beyond x = 8.5 m, the floor) are
// split off by the demo using the virtual lab's truth: a reflection merged into a centroid
// shifts two-ray points by up to ~0.3 m for the true calibration as much as for the estimate
// (3.2), which says nothing about calibration. Bounds on the reflection-free markers, from the
// thesis rather than from this run:
//  - mean 3D marker error and mean structure position error <= 10 mm: the thesis' own static
//    result over the same 7.3 m x 3 m area (6.2.2: "approximate mean static absolute position
//    error of 10 millimeters"), with thesis-level image noise as the virtual lab has;
//  - mean structure orientation error <= 0.6 deg, the thesis' figure from the same test;
//  - issue 6's criterion, estimated <= 1.3x true-calibration error with single frames (the
//    noise floor then dominates both): measured 1.18x on these seeds since the LVT bundle
//    refines the structure's as-built geometry (docs/calibration.md); before that it was 2.0x.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v == nullptr ? std::string() : std::string(v);
}

// Runs `lvt demo` with the arguments; returns the parsed report (null on failure).
json RunDemo(const std::string& args, const std::string& tag) {
  const std::string source = Env("LVT_SOURCE_DIR");
  const std::string binary = Env("LVT_BINARY_DIR");
  if (source.empty() || binary.empty()) {
    ADD_FAILURE() << "LVT_SOURCE_DIR / LVT_BINARY_DIR not set (run through ctest)";
    return nullptr;
  }
  const fs::path out_dir = fs::path(binary) / "tests" / "integration-demo";
  fs::create_directories(out_dir);
  const fs::path report = out_dir / (tag + ".json");
  const fs::path log = out_dir / (tag + ".log");
  fs::remove(report);
  const std::string command = "'" + binary + "/bin/lvt' demo --lab '" + source +
                              "/deploy/labs/virtual-lab-2.toml' --report '" + report.string() +
                              "' " + args + " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream log_in(log);
  std::stringstream log_text;
  log_text << log_in.rdbuf();
  std::cout << log_text.str();
  EXPECT_EQ(status, 0) << command;
  std::ifstream in(report);
  if (!in) {
    ADD_FAILURE() << "no report at " << report;
    return nullptr;
  }
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

double Num(const json& j, const char* a, const char* b) {
  if (!j.contains(a) || !j[a].contains(b) || !j[a][b].is_number()) return std::nan("");
  return j[a][b].get<double>();
}

// A few fixed seeds: each is a different virtual lab noise draw (as-built units are the lab's).
constexpr int kSeeds[] = {3, 11, 29};

json SingleFrameRun(int seed) {
  return RunDemo("--scenario static --seed " + std::to_string(seed) +
                     " --calibration-frames 30 --positions 14 --static-frames 1 --floor-mat",
                 "single-frames-seed" + std::to_string(seed));
}

void CheckRun(const json& r) {
  ASSERT_TRUE(r.is_object());
  ASSERT_TRUE(r["calibration"]["usable"].get<bool>()) << r["calibration"].dump();
  EXPECT_LT(r["calibration"]["rms_su"].get<double>(), 3.0);
  EXPECT_EQ(r["units"].get<int>(), 2);
  EXPECT_EQ(r["static_positions"].get<int>(), 14);
  EXPECT_EQ(r["frames"].get<int>(), 14);
  EXPECT_TRUE(r["in_process"].get<bool>());
  for (const auto& u : r["calibration"]["units"]) {
    EXPECT_TRUE(std::isfinite(u["x_om_error_mm"].get<double>()));
  }

  // Every marker: finite and ordered statistics.
  const double mean_all = Num(r, "error_mm", "mean");
  ASSERT_TRUE(std::isfinite(mean_all));
  EXPECT_LE(Num(r, "error_mm", "median"), Num(r, "error_mm", "p95"));
  EXPECT_LE(Num(r, "error_mm", "p95"), Num(r, "error_mm", "max"));
  EXPECT_GT(r["error_mm"]["n"].get<int>(), 14 * 8) << "most markers should be triangulated";

  const double mean = Num(r, "error_mm_no_reflection", "mean");
  const double mean_true = Num(r, "error_mm_no_reflection_true_calibration", "mean");
  ASSERT_TRUE(std::isfinite(mean));
  ASSERT_TRUE(std::isfinite(mean_true));
  EXPECT_GT(r["error_mm_no_reflection"]["n"].get<int>(), 14 * 6);
  std::cout << "[measured] reflection-free mean 3D error: estimated calibration " << mean
            << " mm, true calibration " << mean_true << " mm, ratio " << mean / mean_true << "\n";
  EXPECT_LE(mean, 10.0);
  EXPECT_LE(mean, 1.3 * mean_true) << "estimated " << mean << " mm vs true " << mean_true;

  const double pos = Num(r, "body_position_error_mm_no_reflection", "mean");
  const double rot = Num(r, "body_orientation_error_deg_no_reflection", "mean");
  ASSERT_TRUE(std::isfinite(pos));
  ASSERT_TRUE(std::isfinite(rot));
  EXPECT_LE(pos, 10.0);
  EXPECT_LE(rot, 0.6);

  // Scored as the thesis did (6.2.2): against the floor placements, no sim truth. At the
  // reflection-free positions it must agree with the truth-based figure above to within the
  // floor's own placement errors (levelling bubble), and stay within the thesis' accuracy.
  const auto& floor = r["thesis_scoring"]["estimated_calibration_positions_free_of_reflections"];
  if (!floor.is_null() && floor["placements_scored"].get<int>() >= 3) {
    const double floor_pos = floor["position_error_mm"]["mean"].get<double>();
    const double floor_rot = floor["orientation_error_deg"]["mean"].get<double>();
    std::cout << "[measured] floor-referenced, reflection-free: " << floor_pos << " mm, "
              << floor_rot << " deg; adjustment "
              << floor["reference_adjustment_deg"]["about_z"].get<double>() << " deg about Z\n";
    EXPECT_LE(floor_pos, 10.0);
    EXPECT_LE(floor_rot, 0.6);
  }
  ASSERT_TRUE(r["thesis_scoring"].contains("estimated_calibration"));

  // The structure's robust fit leaves out markers its geometry contradicts: the lab's own
  // record says those are the ones a reflection reached (the tracker's decision is not the
  // oracle), bar good markers beyond the gate: single frames of dim markers are noisier than
  // the noise model's full-intensity 0.5 SU says (measured 21 of 27, 22 of 22, 19 of 24).
  const int left_out = r["markers_left_out_by_body"].get<int>();
  const int left_out_reflected = r["markers_left_out_by_body_reflected"].get<int>();
  std::cout << "[measured] markers left out by the body: " << left_out << ", reflected "
            << left_out_reflected << "; invalid poses " << r["poses"]["invalid"].get<int>() << " ("
            << r["poses"]["invalid_inconsistent"].get<int>() << " inconsistent, "
            << r["poses"]["invalid_not_determined"].get<int>() << " not determined)\n";
  EXPECT_GE(left_out_reflected, left_out * 3 / 4);
  EXPECT_LE(r["poses"]["invalid"].get<int>(), 14 / 2);
  EXPECT_EQ(r["poses"]["valid"].get<int>() + r["poses"]["invalid"].get<int>(), 14);
}

TEST(DemoStatic, CalibratesAndMapsWithinTheThesisAccuracy) {
  for (int seed : kSeeds) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    CheckRun(SingleFrameRun(seed));
  }
}

// An experiment that switches the room's reflectors off (--without, docs/virtual-lab.md
// "Effects") must not leave them in what the map knows of the room: the map would then remove
// predicted reflections that are not there. With every effect off only the image noise and
// the encoder's repeatability are left, so no reflection-free marker may be far off
// (2026-12-18, before the survey followed the switches: p95 237 mm, max 351 mm).
TEST(DemoStatic, TheIdealLabLeavesNoGrossError) {
  const json r = RunDemo("--scenario static --without all --calibration-frames 30 --positions 14",
                         "without-all");
  ASSERT_TRUE(r.is_object());
  const double max = Num(r, "error_mm_no_reflection", "max");
  const double mean = Num(r, "error_mm_no_reflection", "mean");
  std::cout << "[measured] ideal lab: reflection-free 3D error mean " << mean << " mm, max " << max
            << " mm\n";
  EXPECT_LE(mean, 3.0);
  EXPECT_LE(max, 20.0);
}

}  // namespace
