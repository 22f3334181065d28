#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/scene.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

using testing::DefaultLab2;
using testing::DefaultLab4;
using testing::LabsFolder;
using testing::ReadSourceFile;

TEST(LabSpec, DefaultLabsParse) {
  const LabSpec two = DefaultLab2();
  ASSERT_EQ(two.units.size(), 2u);
  EXPECT_EQ(two.lab_name, "virtual-lab-2");
  EXPECT_EQ(two.units[0].encoder.counts_per_rev, 655360);
  EXPECT_NEAR(two.units[0].gamma_rad, 45.18 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_EQ(two.static_positions_m.size(), 42u);
  EXPECT_EQ(two.calibration.placements.size(), 5u);
  const LabSpec four = DefaultLab4();
  ASSERT_EQ(four.units.size(), 4u);
  EXPECT_EQ(four.units[3].id, 4);
}

// The tracker's [[body]] layouts must be the ones the lab puts on the walker.
TEST(LabSpec, ConfigBodiesMatchTheWalkerClusters) {
  const LabSpec spec = DefaultLab2();
  for (const BodyMarkers& expected : DefaultWalkerBodies()) {
    bool found = false;
    for (const BodyMarkers& body : spec.bodies) {
      if (body.name != expected.name) continue;
      found = true;
      ASSERT_EQ(body.marker_ids, expected.marker_ids);
      for (std::size_t i = 0; i < body.markers_m.size(); ++i) {
        EXPECT_LT((body.markers_m[i] - expected.markers_m[i]).norm(), 1e-9) << body.name;
      }
    }
    EXPECT_TRUE(found) << expected.name;
  }
  bool structure = false;
  const std::vector<Eigen::Vector3d> nominal = NominalStructureMarkers();
  for (const BodyMarkers& body : spec.bodies) {
    if (body.name != "structure") continue;
    structure = true;
    ASSERT_EQ(body.markers_m.size(), 16u);
    for (std::size_t i = 0; i < 16; ++i) EXPECT_LT((body.markers_m[i] - nominal[i]).norm(), 1e-9);
  }
  EXPECT_TRUE(structure);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(LabSpec, ErrorsNameTheKey) {
  const std::string good = ReadSourceFile("deploy/labs/virtual-lab-2.toml");
  struct Case {
    std::string from, to, key;
  };
  const Case cases[] = {
      {"gamma_deg = 45.18", "gamma_deg = \"45\"", "sim.unit[0].gamma_deg"},
      {"gamma_deg = 45.18", "gamma_deg = 70.0", "sim.unit[0].gamma_deg"},
      {"noise_exponent = 0.68", "noise_exponent = -1.0", "sim.camera.noise_exponent"},
      {"scenario = \"walker\"          #", "scenario = \"swimmer\"  #", "sim.subject.scenario"},
      {"as_built = \"table-4.2\"", "as_built = \"perfect\"", "sim.structure.as_built"},
      {"camera_centre_m = [1.5, -3.0, 0.8]",
       "camera_centre_m = [1.5, -3.0]",
       "sim.unit[0].camera_centre_m"},
      {"[[sim.unit]]\nid = 2", "[[sim.unit]]\nid = 7", "sim.unit[1].id"},
      {"distances_m = [1.5, 2.5]", "distances_m = [1.5, 0.01]", "sim.plotter.distances_m"},
      {"measured_distances = [[1, 5],",
       "measured_distances = [[1, 1],",
       "sim.calibration.measured_distances"},
      {"measured_distances = [[1, 5],",
       "measured_distances = [[1, 17],",
       "sim.calibration.measured_distances"},
      {"distance_std_m = 0.0004", "distance_std_m = -1", "sim.calibration.distance_std_m"},
      {"distance_std_m = 0.0004", "distance_std_m = 0.011", "sim.calibration.distance_std_m"},
      // A [[sim.reflector]] header twice: an element without a place is refused.
      {"[[sim.reflector]]", "[[sim.reflector]]\n[[sim.reflector]]", "sim.reflector[0].centre_m"},
      {"[[sim.calibration.placement]]",
       "[[sim.calibration.placement]]\n[[sim.calibration.placement]]",
       "sim.calibration.placement[0].position_m"},
      // The detector's non-linearity and the lens' range dependence (docs/virtual-lab.md).
      {"radial_range_coefficient = 0.1",
       "radial_range_coefficient = 1.5",
       "sim.camera.radial_range_coefficient"},
      {"radial_range_coefficient = 0.1",
       "radial_range_coefficient = -1.01",
       "sim.camera.radial_range_coefficient"},
      {"radial_reference_range_m = 1.875",
       "radial_reference_range_m = 0.05",
       "sim.camera.radial_reference_range_m"},
      {"radial_reference_range_m = 1.875",
       "radial_reference_range_m = 2000.0",
       "sim.camera.radial_reference_range_m"},
      {"nonlinearity_rms_su = 0.7", "nonlinearity_rms_su = -0.1", "sim.camera.nonlinearity_rms_su"},
      {"nonlinearity_rms_su = 0.7", "nonlinearity_rms_su = 21.0", "sim.camera.nonlinearity_rms_su"},
      {"nonlinearity_wavelength_su = [100.0, 500.0]",
       "nonlinearity_wavelength_su = [5.0, 500.0]",
       "sim.camera.nonlinearity_wavelength_su"},
      {"nonlinearity_wavelength_su = [100.0, 500.0]",
       "nonlinearity_wavelength_su = [100.0, 5000.0]",
       "sim.camera.nonlinearity_wavelength_su"},
      {"nonlinearity_wavelength_su = [100.0, 500.0]",
       "nonlinearity_wavelength_su = [500.0, 100.0]",
       "sim.camera.nonlinearity_wavelength_su"},
      {"nonlinearity_border_su = 250.0",
       "nonlinearity_border_su = -1.0",
       "sim.camera.nonlinearity_border_su"},
      {"nonlinearity_border_su = 250.0",
       "nonlinearity_border_su = 2049.0",
       "sim.camera.nonlinearity_border_su"},
      {"nonlinearity_border_gain = 2.0",
       "nonlinearity_border_gain = -0.5",
       "sim.camera.nonlinearity_border_gain"},
      {"nonlinearity_border_gain = 2.0",
       "nonlinearity_border_gain = 101.0",
       "sim.camera.nonlinearity_border_gain"},
      {"nonlinearity_seed = 145", "nonlinearity_seed = -1", "sim.unit[0].camera.nonlinearity_seed"},
      {"nonlinearity_seed = 145",
       "nonlinearity_seed = 1.5",
       "sim.unit[0].camera.nonlinearity_seed"},
      // The calibration references and the frame's encoder latch (docs/virtual-lab.md).
      {"table_error_once_arcsec = 110.0",
       "table_error_once_arcsec = -1.0",
       "sim.structure.table_error_once_arcsec"},
      {"table_error_once_arcsec = 110.0",
       "table_error_once_arcsec = 3601.0",
       "sim.structure.table_error_once_arcsec"},
      {"table_error_twice_arcsec = 40.0",
       "table_error_twice_arcsec = -0.1",
       "sim.structure.table_error_twice_arcsec"},
      {"table_error_twice_arcsec = 40.0",
       "table_error_twice_arcsec = 3600.5",
       "sim.structure.table_error_twice_arcsec"},
      {"table_error_step_std_arcsec = 10.0",
       "table_error_step_std_arcsec = -1.0",
       "sim.structure.table_error_step_std_arcsec"},
      {"table_error_step_std_arcsec = 10.0",
       "table_error_step_std_arcsec = 4000.0",
       "sim.structure.table_error_step_std_arcsec"},
      {"emission_shift_max_m = 0.00025",
       "emission_shift_max_m = -0.00001",
       "sim.led.emission_shift_max_m"},
      {"emission_shift_max_m = 0.00025",
       "emission_shift_max_m = 0.0051",
       "sim.led.emission_shift_max_m"},
      {"[sim.led]", "[sim.led]\nemission_shift_m = 0.0", "sim.led.emission_shift_m"},
      {"frame_latch_latency_us = 50.0",
       "frame_latch_latency_us = -1.0",
       "sim.encoder.frame_latch_latency_us"},
      {"frame_latch_latency_us = 50.0",
       "frame_latch_latency_us = 10001.0",
       "sim.encoder.frame_latch_latency_us"},
      {"frame_latch_jitter_us = 5.0",
       "frame_latch_jitter_us = -0.5",
       "sim.encoder.frame_latch_jitter_us"},
      {"frame_latch_jitter_us = 5.0",
       "frame_latch_jitter_us = 1000.5",
       "sim.encoder.frame_latch_jitter_us"},
      // Floor optics and background light (docs/virtual-lab.md, "Reflections and background").
      // (the [sim.floor] line, not the [[surface]] survey's, which comes first in the file)
      {"refractive_index = 1.5      # Fresnel",
       "refractive_index = 0.99     # Fresnel",
       "sim.floor.refractive_index"},
      {"refractive_index = 1.5      # Fresnel",
       "refractive_index = 3.01     # Fresnel",
       "sim.floor.refractive_index"},
      {"gloss = 0.95", "gloss = -0.01", "sim.floor.gloss"},
      {"gloss = 0.95", "gloss = 1.01", "sim.floor.gloss"},
      // The fixed reflectance of before is no longer a floor key.
      {"gloss = 0.95", "gloss = 0.95\nreflectance = 0.04", "sim.floor.reflectance"},
      {"intensity = 0.01", "intensity = -0.01", "sim.background.intensity"},
      {"intensity = 0.01", "intensity = 15.01", "sim.background.intensity"},
      {"azimuth_deg = 60.0", "azimuth_deg = 360.5", "sim.background.azimuth_deg"},
      {"azimuth_deg = 60.0", "azimuth_deg = -360.5", "sim.background.azimuth_deg"},
      {"elevation_deg = 15.0", "elevation_deg = 90.5", "sim.background.elevation_deg"},
      {"elevation_deg = 15.0", "elevation_deg = -90.5", "sim.background.elevation_deg"},
      {"width_deg = 30.0", "width_deg = 0.05", "sim.background.width_deg"},
      {"width_deg = 30.0", "width_deg = 180.5", "sim.background.width_deg"},
      {"width_deg = 30.0", "width_deg = 30.0\nbrightness = 1.0", "sim.background.brightness"},
  };
  for (const Case& c : cases) {
    const LabSpecResult result =
        LabSpecFromTomlText(Replace(good, c.from, c.to), "lab.toml", LabsFolder());
    EXPECT_FALSE(result.usable()) << c.to;
    EXPECT_NE(result.ErrorText().find(c.key), std::string::npos) << result.ErrorText();
    // Named with its line.
    EXPECT_NE(result.ErrorText().find("(line "), std::string::npos) << result.ErrorText();
  }
  // A unit without its truth is refused.
  const std::size_t second = good.find("[[sim.unit]]\nid = 2");
  const std::size_t end = good.find("[sim.floor]");
  std::string missing = good;
  missing.erase(second, end - second);
  const LabSpecResult result = LabSpecFromTomlText(missing, "lab.toml", LabsFolder());
  EXPECT_FALSE(result.usable());
  EXPECT_NE(result.ErrorText().find("unit 2"), std::string::npos) << result.ErrorText();
  // Syntax errors carry the position.
  const LabSpecResult syntax = LabSpecFromTomlText("[sim\nseed = 1\n", "bad.toml");
  EXPECT_FALSE(syntax.usable());
  EXPECT_NE(syntax.ErrorText().find("bad.toml: not valid TOML"), std::string::npos)
      << syntax.ErrorText();
  EXPECT_NE(syntax.ErrorText().find("(line 1)"), std::string::npos) << syntax.ErrorText();
}

// A misspelt [sim] key took its default silently before the one TOML reader (a typo in the
// virtual lab's truth changes every accuracy figure without a word): now each is refused
// with its line and the nearest known key, and every error of the file is reported at once.
TEST(LabSpec, MisspeltSimKeysAreRefusedWithTheNearestKnownKey) {
  const std::string good = ReadSourceFile("deploy/labs/virtual-lab-2.toml");
  std::string typo = Replace(good, "gamma_deg = 45.18", "gama_deg = 45.18");
  typo = Replace(typo, "noise_exponent = 0.68", "noise_exponant = 0.68");
  const LabSpecResult r = LabSpecFromTomlText(typo, "lab.toml", LabsFolder());
  ASSERT_FALSE(r.usable());
  EXPECT_EQ(r.errors.size(), 2u) << r.ErrorText();
  EXPECT_NE(r.ErrorText().find("sim.unit[0].gama_deg: unknown key (did you mean gamma_deg?)"),
            std::string::npos)
      << r.ErrorText();
  EXPECT_NE(r.ErrorText().find("sim.camera.noise_exponant: unknown key (did you mean "
                               "noise_exponent?)"),
            std::string::npos)
      << r.ErrorText();
}

TEST(LabSpec, MissingKeysTakeTheDocumentedDefaults) {
  const LabSpecResult result = LabSpecFromTomlText(
      "[lab]\nname = \"minimal\"\n"
      "[[unit]]\nid = 3\ncamera = \"selspot\"\nframe_rate_hz = 200\nencoder_rate_hz = 1000\n"
      "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
      "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n"
      "[[sim.unit]]\nid = 3\n",
      "minimal.toml");
  ASSERT_TRUE(result.usable()) << result.ErrorText();
  const UnitSpec& unit = result.spec.units.at(0);
  EXPECT_NEAR(unit.camera_model.principal_distance_su,
              2048.0 / std::tan(15.0 * std::numbers::pi / 180.0),
              0.1);
  EXPECT_EQ(unit.encoder.counts_per_rev, 655360);
  EXPECT_NEAR(unit.encoder.periodic_amplitude_rad * 206264.806, 30.0, 1e-9);
  EXPECT_NEAR(unit.servo.max_speed_rad_s, 4.0 * std::numbers::pi, 1e-3);
  EXPECT_EQ(result.spec.plotter.grid_nodes, 51);
  // 4.2.1's residual non-linearity, 250 SU border and the plotter's reference range.
  EXPECT_EQ(unit.camera_model.nonlinearity_rms_su, 0.7);
  EXPECT_EQ(unit.camera_model.nonlinearity_wavelength_su, Eigen::Vector2d(100.0, 500.0));
  EXPECT_EQ(unit.camera_model.nonlinearity_border_su, 250.0);
  EXPECT_EQ(unit.camera_model.nonlinearity_border_gain, 2.0);
  EXPECT_EQ(unit.camera_model.radial_range_coefficient, 0.1);
  EXPECT_EQ(unit.camera_model.radial_reference_range_m, 1.875);
  EXPECT_EQ(result.spec.structure.table_steps_per_rev, 36000);
  // 4.2.2's 3.0 arcmin table, 3.3.2's 0.25 mm emission centre, appendix C's frame latch and a
  // distance measured between LED centres to 0.4 mm.
  EXPECT_NEAR(result.spec.structure.table_error_once_rad * 206264.806, 110.0, 1e-9);
  EXPECT_NEAR(result.spec.structure.table_error_twice_rad * 206264.806, 40.0, 1e-9);
  EXPECT_NEAR(result.spec.structure.table_error_step_std_rad * 206264.806, 10.0, 1e-9);
  EXPECT_EQ(result.spec.led.emission_shift_max_m, 0.00025);
  EXPECT_EQ(unit.encoder.frame_latch_latency_s, 50e-6);
  EXPECT_EQ(unit.encoder.frame_latch_jitter_std_s, 5e-6);
  EXPECT_EQ(result.spec.calibration.distance_std_m, 0.0004);
  // The thesis lab: a polished n = 1.5 floor, no mat during calibration, background on.
  EXPECT_EQ(result.spec.floor.refractive_index, 1.5);
  EXPECT_EQ(result.spec.floor.gloss, 0.95);
  EXPECT_FALSE(result.spec.calibration.floor_covered);
  EXPECT_EQ(result.spec.background.intensity, 0.01);
  EXPECT_NEAR(result.spec.background.azimuth_rad * 180.0 / std::numbers::pi, 60.0, 1e-12);
  EXPECT_NEAR(result.spec.background.elevation_rad * 180.0 / std::numbers::pi, 15.0, 1e-12);
  EXPECT_NEAR(result.spec.background.width_rad * 180.0 / std::numbers::pi, 30.0, 1e-12);
}

}  // namespace
}  // namespace lvt::sim
