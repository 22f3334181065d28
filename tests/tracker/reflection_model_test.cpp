// The tracker's reflection model (photogrammetry/reflections.h, built from the lab config's
// [[surface]] survey by tracker::ReflectionModelOf) against the virtual lab, which finds
// reflections independently by tracing each light path through the unit's mirror to the
// detector and merging the spots. The calibration structure stands at every static position
// of the default lab with the mirrors on it; for every detected image the lab's noise-free
// centroid, undistorted with the true sensor model, minus the true direct image is the bias a
// reflection gave it, and the model must predict it from the true marker position, the true
// virtual camera and the LED axis of the structure's [[body]] model. The effects that also
// move a centroid (intensity bias, emission shift, background light) are switched off so that
// the oracle is the reflection's alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <numbers>

#include "config/lab_config.h"
#include "evaluation/statistics.h"
#include "photogrammetry/reflections.h"
#include "sim/calibration_run.h"
#include "sim/effects.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"
#include "tracker_options.h"

namespace lvt::tracker {
namespace {

std::filesystem::path LabFile(const std::string& name) {
  const char* root = std::getenv("LVT_SOURCE_DIR");
  return std::filesystem::path(root ? root : ".") / "deploy/labs" / name;
}

TEST(ReflectionModel, PredictsTheVirtualLabsCentroidShifts) {
  const config::ConfigResult config = config::LoadLabConfig(LabFile("virtual-lab-2.toml"));
  ASSERT_TRUE(config.usable()) << config.ErrorText();
  sim::LabSpecResult spec = sim::LabSpecFromConfig(*config.config);
  ASSERT_TRUE(spec.usable()) << spec.ErrorText();
  for (const char* effect : {"intensity-bias", "emission-shift", "background"})
    ASSERT_TRUE(sim::SwitchOffEffect(spec.spec, effect)) << effect;
  sim::Lab lab(spec.spec);
  lab.EnableSubject(false);

  // The survey is in the floor frame, which is the virtual lab's: no [lab.floor_frame] here.
  config::LabConfig survey = *config.config;
  survey.floor_frame.reset();
  const photogrammetry::ReflectionModel model = ReflectionModelOf(survey);
  ASSERT_FALSE(model.empty());
  const auto structure =
      std::find_if(survey.bodies.begin(), survey.bodies.end(), [](const config::BodyConfig& b) {
        return b.name == "structure";
      });
  ASSERT_NE(structure, survey.bodies.end());
  ASSERT_EQ(structure->led_axes.size(), structure->marker_ids.size());

  std::vector<double> reflected_error_su, reflected_shift_su, clean_error_su;
  int reflected = 0, reflected_predicted = 0, clean = 0, clean_predicted = 0;
  for (const Eigen::Vector2d& position : spec.spec.static_positions_m) {
    lab.PlaceStructure(position, -0.5 * std::numbers::pi);
    lab.SetTableStep(0);
    const Eigen::Vector3d aim(position.x(), position.y(), lab.structure().Origin().z());
    for (int id : lab.unit_ids()) lab.SetMirrorAngle(id, sim::AimAngle(lab.unit(id), aim));
    lab.Step(lab.now_ns() + 50'000'000);
    const std::int64_t t = lab.now_ns();
    lab.Step(t + lab.frame_period_ns(lab.unit_ids().front()));
    std::map<int, Eigen::Vector3d> truth;
    for (const auto& m : lab.Truth(t).markers) truth[m.marker_id] = m.position_m;
    const Eigen::Matrix3d rotation = lab.structure().Rotation();
    for (int id : lab.unit_ids()) {
      std::vector<sim::SampleTruth> samples;
      lab.CaptureFrame(id, t, &samples);
      const auto& sensor = lab.unit(id).sensor();
      const double d = sensor.spec().principal_distance_su;
      for (const sim::SampleTruth& s : samples) {
        const auto marker = truth.find(s.marker_id);
        const auto index =
            std::find(structure->marker_ids.begin(), structure->marker_ids.end(), s.marker_id);
        if (!s.detected || !s.direct_path_visible || marker == truth.end() ||
            index == structure->marker_ids.end()) {
          continue;
        }
        const sim::VirtualCameraTruth v = lab.TrueVirtualCamera(id, s.mirror_angle_rad);
        const photogrammetry::CameraPose camera{v.M, v.x_oc};
        const Eigen::Vector2d actual = sensor.TrueNormalized(s.mean_su, s.range_m) -
                                       photogrammetry::ProjectNormalized(camera, marker->second);
        const Eigen::Vector3d axis =
            rotation *
            structure->led_axes[static_cast<std::size_t>(index - structure->marker_ids.begin())];
        const photogrammetry::CentroidBias predicted =
            photogrammetry::PredictCentroidBias(model, camera, marker->second, axis);
        const bool predicts = predicted.shift_normalized.norm() * d > 1.0;
        const double error_su = (actual - predicted.shift_normalized).norm() * d;
        if (s.reflections > 0) {
          ++reflected;
          reflected_predicted += predicts;
          reflected_error_su.push_back(error_su);
          reflected_shift_su.push_back(actual.norm() * d);
        } else {
          ++clean;
          clean_predicted += predicts;
          clean_error_su.push_back(error_su);
        }
      }
    }
  }
  const auto p = [](std::vector<double> v, double q) { return evaluation::Percentile(v, q); };
  std::cout << "[measured] reflected images " << reflected << ", shift median "
            << p(reflected_shift_su, 0.5) << " SU p95 " << p(reflected_shift_su, 0.95)
            << "; predicted " << reflected_predicted << ", left after the prediction median "
            << p(reflected_error_su, 0.5) << " SU p95 " << p(reflected_error_su, 0.95) << " max "
            << p(reflected_error_su, 1.0) << "; clean images " << clean
            << ", a reflection predicted for " << clean_predicted << ", residual median "
            << p(clean_error_su, 0.5) << " SU\n";
  ASSERT_GT(reflected, 100) << "the default lab's reflections reach many structure images";
  // Nearly every reflection the lab traced is predicted, and the prediction is the lab's
  // centroid: the two are the same physics computed two ways (measured at 1e-6 SU median, 3e-5
  // SU p95; the largest residuals are images whose bounce lies at a surface's edge).
  EXPECT_GE(reflected_predicted, 0.95 * reflected);
  EXPECT_GT(p(reflected_shift_su, 0.5), 50.0);
  EXPECT_LT(p(reflected_error_su, 0.5), 0.01);
  EXPECT_LT(p(reflected_error_su, 0.95), 0.5);
  // Where no path reached the camera the model rarely invents one (the lab's occluders, the
  // structure's post, hide some paths the survey cannot know of).
  EXPECT_LE(clean_predicted, 0.02 * clean);
  EXPECT_LT(p(clean_error_su, 0.5), 0.01);
}

// The same check on the walker: the LED axes from the lab config's [[body]] models turned by
// the true segment poses. It holds the deploy lab's led_axes to the virtual lab's LEDs (a
// lab's survey of its marker clusters): the feet's were 10-26 degrees off once, which left
// 9 SU of every foot reflection's predicted pull wrong. With the axes guessed along the line
// of sight instead, what is left is printed: that is what a marker of a body without a pose
// gets.
TEST(ReflectionModel, PredictsTheWalkersCentroidShiftsFromItsPoses) {
  const config::ConfigResult config = config::LoadLabConfig(LabFile("virtual-lab-2.toml"));
  ASSERT_TRUE(config.usable()) << config.ErrorText();
  sim::LabSpecResult spec = sim::LabSpecFromConfig(*config.config);
  ASSERT_TRUE(spec.usable()) << spec.ErrorText();
  spec.spec.subject.scenario = "walker";
  for (const char* effect : {"intensity-bias", "emission-shift", "background"})
    ASSERT_TRUE(sim::SwitchOffEffect(spec.spec, effect)) << effect;
  sim::Lab lab(spec.spec);
  config::LabConfig survey = *config.config;
  survey.floor_frame.reset();
  const photogrammetry::ReflectionModel model = ReflectionModelOf(survey);
  struct Led {
    std::string body;
    Eigen::Vector3d axis_in_body;
  };
  std::map<int, Led> leds;
  for (const config::BodyConfig& b : survey.bodies) {
    if (b.name == "structure") continue;
    ASSERT_EQ(b.led_axes.size(), b.marker_ids.size()) << b.name;
    for (std::size_t i = 0; i < b.marker_ids.size(); ++i)
      leds[b.marker_ids[i]] = {b.name, b.led_axes[i]};
  }

  std::vector<double> shift_su, known_axis_su, guessed_axis_su;
  const std::int64_t period = lab.frame_period_ns(lab.unit_ids().front());
  for (int k = 0; k < 400; ++k) {  // 2 s of walking, the mirrors aimed at the pelvis
    const std::int64_t t = k * period;
    Eigen::Vector3d target(1.5, 1.5, 1.0);
    for (const sim::BodyPose& b : lab.Truth(t).bodies)
      if (b.name == "pelvis") target = b.global_from_body_translation_m;
    for (int id : lab.unit_ids()) lab.SetMirrorAngle(id, sim::AimAngle(lab.unit(id), target));
    lab.Step(t + period);
    for (int id : lab.unit_ids()) {
      std::vector<sim::SampleTruth> samples;
      lab.CaptureFrame(id, t, &samples);
      const auto& sensor = lab.unit(id).sensor();
      const double d = sensor.spec().principal_distance_su;
      for (const sim::SampleTruth& s : samples) {
        const auto led = leds.find(s.marker_id);
        if (!s.detected || !s.direct_path_visible || s.reflections == 0 || led == leds.end())
          continue;
        const sim::GroundTruth truth = lab.Truth(s.sample_time_ns);
        const auto marker = std::find_if(
            truth.markers.begin(), truth.markers.end(), [&](const sim::MarkerTruth& m) {
              return m.marker_id == s.marker_id;
            });
        const auto body =
            std::find_if(truth.bodies.begin(), truth.bodies.end(), [&](const sim::BodyPose& b) {
              return b.name == led->second.body;
            });
        ASSERT_NE(marker, truth.markers.end());
        ASSERT_NE(body, truth.bodies.end());
        const sim::VirtualCameraTruth v = lab.TrueVirtualCamera(id, s.mirror_angle_rad);
        const photogrammetry::CameraPose camera{v.M, v.x_oc};
        const Eigen::Vector2d actual =
            sensor.TrueNormalized(s.mean_su, s.range_m) -
            photogrammetry::ProjectNormalized(camera, marker->position_m);
        const Eigen::Vector3d axis = body->global_from_body_rotation * led->second.axis_in_body;
        shift_su.push_back(actual.norm() * d);
        known_axis_su.push_back(
            (actual - photogrammetry::PredictCentroidBias(model, camera, marker->position_m, axis)
                          .shift_normalized)
                .norm() *
            d);
        guessed_axis_su.push_back(
            (actual - photogrammetry::PredictCentroidBias(model, camera, marker->position_m)
                          .shift_normalized)
                .norm() *
            d);
      }
    }
  }
  const auto p = [](std::vector<double> v, double q) { return evaluation::Percentile(v, q); };
  std::cout << "[measured] walker images a reflection reached " << shift_su.size()
            << ", shift median " << p(shift_su, 0.5) << " SU p95 " << p(shift_su, 0.95)
            << "; left after the prediction with the LED axes from the poses: median "
            << p(known_axis_su, 0.5) << " SU p95 " << p(known_axis_su, 0.95) << " max "
            << p(known_axis_su, 1.0) << "; with the axes guessed along the rays: median "
            << p(guessed_axis_su, 0.5) << " SU p95 " << p(guessed_axis_su, 0.95) << "\n";
  ASSERT_GT(shift_su.size(), 1000u) << "the floor's reflections reach many walker images";
  EXPECT_GT(p(shift_su, 0.5), 50.0);
  EXPECT_LT(p(known_axis_su, 0.5), 0.05);
  EXPECT_LT(p(known_axis_su, 0.95), 0.5);
}

}  // namespace
}  // namespace lvt::tracker
