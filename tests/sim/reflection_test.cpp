// Floor optics, extra reflectors and background light of the virtual lab (thesis 3.2;
// docs/virtual-lab.md, "Reflections and background light").
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/lab.h"
#include "sim/optics.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Fresnel, HandComputedValuesForGlass) {
  // Straight on: ((n - 1) / (n + 1))^2 = (0.5 / 2.5)^2 = 0.04 for both polarisations.
  const FresnelReflectances normal = Fresnel(1.0, 1.5);
  EXPECT_NEAR(normal.s, 0.04, 1e-12);
  EXPECT_NEAR(normal.p, 0.04, 1e-12);
  EXPECT_NEAR(normal.unpolarised, 0.04, 1e-12);
  // 80 deg, by hand: sin t' = 0.98481 / 1.5 = 0.65654, cos t' = 0.75429, cos t = 0.17365;
  // r_s = (0.17365 - 1.13144) / (0.17365 + 1.13144) = -0.73389, R_s = 0.53860;
  // r_p = (0.26047 - 0.75429) / (0.26047 + 0.75429) = -0.48664, R_p = 0.23682.
  const FresnelReflectances f80 = Fresnel(std::cos(80.0 * kDeg), 1.5);
  EXPECT_NEAR(f80.s, 0.53860, 2e-5);
  EXPECT_NEAR(f80.p, 0.23682, 2e-5);
  EXPECT_NEAR(f80.unpolarised, 0.38771, 2e-5);
  // The lab's floor images lie at 73-83 deg: unpolarised 0.215 .. 0.508.
  EXPECT_NEAR(Fresnel(std::cos(73.0 * kDeg), 1.5).unpolarised, 0.2154, 1e-4);
  EXPECT_NEAR(Fresnel(std::cos(83.0 * kDeg), 1.5).unpolarised, 0.5084, 1e-4);
  // Grazing: everything is reflected.
  const FresnelReflectances grazing = Fresnel(0.0, 1.5);
  EXPECT_NEAR(grazing.s, 1.0, 1e-12);
  EXPECT_NEAR(grazing.p, 1.0, 1e-12);
  // n = 1: no boundary, no reflection.
  EXPECT_NEAR(Fresnel(0.3, 1.0).unpolarised, 0.0, 1e-15);
}

TEST(Fresnel, BrewsterAngleIsThePMinimum) {
  const double brewster = std::atan(1.5);  // 56.31 deg
  EXPECT_LT(Fresnel(std::cos(brewster), 1.5).p, 1e-20);
  for (double step_deg : {0.5, 2.0, 10.0}) {
    EXPECT_GT(Fresnel(std::cos(brewster + step_deg * kDeg), 1.5).p, 1e-6);
    EXPECT_GT(Fresnel(std::cos(brewster - step_deg * kDeg), 1.5).p, 1e-6);
  }
  // R_s rises monotonically from 0.04 to 1.
  double previous = 0.0;
  for (int a = 0; a <= 90; ++a) {
    const double s = Fresnel(std::cos(a * kDeg), 1.5).s;
    EXPECT_GE(s, previous);
    previous = s;
  }
}

// A lab with only the floor as a reflector (no walls, panel, baffles, background) and the
// structure 5 m in front of unit 1.
LabSpec FloorOnlyLab(double gloss) {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "none";
  spec.reflectors.clear();
  spec.baffles.clear();
  spec.background.intensity = 0.0;
  spec.led.emission_shift_max_m = 0.0;  // the source is then the marker's truth position
  spec.floor.gloss = gloss;
  return spec;
}

// The floor image of the structure's lowest markers (0.34 m high) at 5 m reaches unit 1 at
// ~77 deg incidence: its intensity is gloss x Fresnel there, far above the 0.04 of before.
TEST(LabReflections, FloorReflectionAtGrazingIncidenceFollowsFresnel) {
  const double gloss = 0.95;
  Lab with_floor(FloorOnlyLab(gloss));
  Lab without_floor(FloorOnlyLab(0.0));
  for (Lab* lab : {&with_floor, &without_floor})
    lab->PlaceStructure({1.5, 2.0}, -0.5 * std::numbers::pi);
  std::vector<SampleTruth> on, off;
  with_floor.CaptureFrame(1, 0, &on);
  without_floor.CaptureFrame(1, 0, &off);
  ASSERT_EQ(on.size(), off.size());
  const GroundTruth truth = with_floor.Truth(0);
  const MirrorUnit& unit = with_floor.unit(1);
  const CameraSpec& camera = unit.sensor().spec();
  int checked = 0;
  for (std::size_t k = 0; k < on.size(); ++k) {
    if (on[k].reflections == 0) continue;
    ASSERT_EQ(off[k].reflections, 0);
    ASSERT_TRUE(off[k].direct_path_visible);
    const double reflected = on[k].continuous_intensity - off[k].continuous_intensity;
    // The expected spot, from the geometry: the source's image below the floor's mean plane.
    Eigen::Vector3d source = Eigen::Vector3d::Zero(), facing = Eigen::Vector3d::UnitZ();
    for (const auto& m : truth.markers) {
      if (m.marker_id == on[k].marker_id) {
        source = m.position_m;
        facing = m.normal;
      }
    }
    const Eigen::Vector3d image(source.x(), source.y(), -source.z());
    const OpticalPath path = unit.ThroughMirror(image, on[k].mirror_angle_rad);
    ASSERT_TRUE(path.valid);
    const Eigen::Vector3d bounce =
        path.first_bounce_m + (path.first_bounce_m.z() / (path.first_bounce_m.z() - image.z())) *
                                  (image - path.first_bounce_m);
    EXPECT_NEAR(bounce.z(), 0.0, 1e-9);
    const double cos_incidence = (source - bounce).normalized().z();
    const double incidence_deg = std::acos(cos_incidence) / kDeg;
    EXPECT_GT(incidence_deg, 73.0);
    EXPECT_LT(incidence_deg, 83.0);
    const double emission = facing.dot((bounce - source).normalized());
    const double ratio = camera.full_scale_range_m / path.unfolded_length_m;
    const double floor_reflectance = gloss * Fresnel(cos_incidence, 1.5).unpolarised;
    const double expected = kFullScaleIntensity * ratio * ratio *
                            std::pow(emission, camera.emission_exponent) *
                            camera.mirror_reflectance * floor_reflectance;
    EXPECT_NEAR(reflected, expected, 1e-9 * expected) << on[k].marker_id;
    // The band: 0.2-0.5 at these angles, against the 0.04 of a fixed reflectance.
    EXPECT_GT(floor_reflectance, 0.19);
    EXPECT_LT(floor_reflectance, 0.5);
    EXPECT_GT(reflected / off[k].continuous_intensity, 0.1) << on[k].marker_id;
    ++checked;
  }
  EXPECT_GE(checked, 2);  // structure markers 13 and 14, 0.34 m above the floor
}

TEST(LabReflections, DefaultLabsHaveWallsAndThePanel) {
  for (const LabSpec& spec : {testing::DefaultLab2(), testing::DefaultLab4()}) {
    int walls = 0;
    for (const ReflectorSpec& r : spec.reflectors) {
      if (r.name.rfind("wall-", 0) == 0) {
        ++walls;
        EXPECT_LE(r.reflectance, 0.05) << r.name;  // matt paint
      }
    }
    EXPECT_EQ(walls, 4);
    EXPECT_EQ(spec.reflectors.size(), 5u);
    // The labs calibrate on the bare floor, as the thesis did (6.2.2).
    EXPECT_FALSE(spec.calibration.floor_covered);
  }
}

// Background light pulls a reading toward the background patch's centroid by
// B / (S + B) of the distance between them.
TEST(LabBackground, BiasPointsToThePatchAndScalesWithItsShare) {
  LabSpec spec = FloorOnlyLab(0.0);
  spec.background.intensity = 0.0;
  Lab dark(spec);
  spec.background.intensity = 0.03;
  spec.background.azimuth_rad = 75.0 * kDeg;  // 15 deg to the right of unit 1's view
  spec.background.elevation_rad = 5.0 * kDeg;
  Lab lit(spec);
  for (Lab* lab : {&dark, &lit}) lab->PlaceStructure({1.5, 2.0}, -0.5 * std::numbers::pi);
  EXPECT_FALSE(dark.BackgroundSpot(1, 0.0).has_value());
  const std::optional<LightSpot> patch = lit.BackgroundSpot(1, 0.0);
  ASSERT_TRUE(patch.has_value());
  // ~16 deg off the axis: exp(-0.5 (16/30)^2) = 0.87 of 0.03 x 0.95.
  EXPECT_GT(patch->intensity, 0.8 * 0.03 * 0.95);
  EXPECT_LT(patch->intensity, 0.92 * 0.03 * 0.95);
  // The direction is outside the +-15 deg field: its patch's centroid is on the edge.
  EXPECT_TRUE(patch->ideal_su.x() == 0.0 || patch->ideal_su.x() == kMaxSu);
  std::vector<SampleTruth> on, off;
  lit.CaptureFrame(1, 0, &on);
  dark.CaptureFrame(1, 0, &off);
  int checked = 0;
  for (std::size_t k = 0; k < on.size(); ++k) {
    if (!off[k].detected || off[k].saturated) continue;
    const double s = off[k].continuous_intensity;
    const double b = patch->intensity;
    EXPECT_NEAR(on[k].continuous_intensity, s + b, 1e-9);
    const Eigen::Vector2d expected = (patch->ideal_su - on[k].ideal_su) * b / (s + b);
    const Eigen::Vector2d shift = on[k].mean_su - off[k].mean_su;
    // The distortion's slope and the intensity bias's change add a few percent.
    EXPECT_GT(shift.normalized().dot(expected.normalized()), 0.99) << on[k].marker_id;
    EXPECT_NEAR(shift.norm(), expected.norm(), 0.1 * expected.norm() + 0.05) << on[k].marker_id;
    // A few SU at 5 m (1 SU = 0.65 mm there): the thesis' "few mm".
    EXPECT_GT(shift.norm(), 1.0);
    EXPECT_LT(shift.norm(), 15.0);
    ++checked;
  }
  EXPECT_GE(checked, 10);
  // Off: a background of zero changes nothing.
  LabSpec none = FloorOnlyLab(0.0);
  Lab again(none);
  again.PlaceStructure({1.5, 2.0}, -0.5 * std::numbers::pi);
  std::vector<SampleTruth> repeat;
  again.CaptureFrame(1, 0, &repeat);
  for (std::size_t k = 0; k < repeat.size(); ++k) EXPECT_EQ(repeat[k].mean_su, off[k].mean_su);
}

}  // namespace
}  // namespace lvt::sim
