// The virtual lab's named effects (sim/effects.h, docs/virtual-lab.md "Effects"): each one,
// switched off, changes what the lab produces, and "all" leaves a lab without reflections or
// background light.
#include "sim/effects.h"

#include <gtest/gtest.h>

#include <numbers>
#include <vector>

#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

// The static map's views: the structure at each floor position, every mirror aimed at it,
// one frame's per-sample truth per unit.
std::vector<SampleTruth> StaticMapViews(Lab& lab) {
  std::vector<SampleTruth> all;
  for (const Eigen::Vector2d& xy : lab.spec().static_positions_m) {
    lab.PlaceStructure(xy, -0.5 * std::numbers::pi);
    for (int unit_id : lab.unit_ids()) {
      lab.SetMirrorAngle(unit_id, AimAngle(lab.unit(unit_id), {xy.x(), xy.y(), 1.0}));
      std::vector<SampleTruth> samples;
      (void)lab.CaptureFrame(unit_id, 0, &samples);
      all.insert(all.end(), samples.begin(), samples.end());
    }
  }
  return all;
}

// Everything the lab yields, as numbers: a calibration run's (2 frames per observation) every
// observation's averaged image, intensity and encoder count and the measured distances, then
// the expected readings of the static map's views. The subject is off; plotter runs are left
// out (the structure observations carry the camera's effects too).
std::vector<double> Fingerprint(LabSpec spec) {
  spec.subject.scenario = "none";
  spec.calibration.frames_per_observation = 2;
  Lab lab(spec);
  CalibrationRunOptions options;
  options.plotter = false;
  const CalibrationRun run = RunCalibration(lab, options);
  std::vector<double> numbers;
  for (const LvtRecord& r : run.lvt) {
    numbers.insert(numbers.end(),
                   {r.image.mean_su.x(),
                    r.image.mean_su.y(),
                    r.image.intensity,
                    static_cast<double>(r.encoder_count)});
  }
  for (const DistanceRecord& d : run.distances) numbers.push_back(d.distance_m);
  // The walls and the panel reach only the static map's views.
  for (const SampleTruth& t : StaticMapViews(lab)) {
    numbers.insert(numbers.end(), {t.mean_su.x(), t.mean_su.y(), t.continuous_intensity});
  }
  return numbers;
}

TEST(LabEffects, EachSwitchedOffChangesWhatTheLabYields) {
  const LabSpec defaults = testing::DefaultLab2();
  const std::vector<double> all_on = Fingerprint(defaults);
  ASSERT_GT(all_on.size(), 100u);
  EXPECT_EQ(Fingerprint(defaults), all_on);  // the comparison below means something
  for (const LabEffect& effect : LabEffects()) {
    LabSpec spec = defaults;
    ASSERT_TRUE(SwitchOffEffect(spec, effect.name));
    EXPECT_NE(Fingerprint(spec), all_on) << effect.name << " changed nothing";
    EXPECT_FALSE(effect.thesis.empty());
    EXPECT_FALSE(effect.summary.empty());
  }
}

TEST(LabEffects, AllLeavesNoReflectionOrBackground) {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "none";
  ASSERT_TRUE(SwitchOffEffect(spec, "all"));
  Lab lab(spec);
  EXPECT_FALSE(lab.BackgroundSpot(1, 0.0).has_value());
  int seen = 0;
  for (const SampleTruth& s : StaticMapViews(lab)) {
    EXPECT_EQ(s.reflections, 0) << "marker " << s.marker_id;
    seen += s.detected;
  }
  EXPECT_GT(seen, 500);
}

TEST(LabEffects, UnknownNamesAreRefused) {
  LabSpec spec = testing::DefaultLab2();
  EXPECT_FALSE(SwitchOffEffect(spec, "reflections"));
  EXPECT_FALSE(SwitchOffEffect(spec, ""));
  EXPECT_NE(EffectNames().find("floor-reflections"), std::string::npos);
  EXPECT_TRUE(UnknownEffectError("all").empty());
  EXPECT_TRUE(UnknownEffectError("panel").empty());
  EXPECT_NE(UnknownEffectError("reflections").find("unknown effect 'reflections'"),
            std::string::npos);
}

}  // namespace
}  // namespace lvt::sim
