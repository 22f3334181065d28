// TrackerCore against the virtual lab in-process (issue 6, test a): the default 2-unit lab,
// the walker, mirrors kept on the subject by a pointing loop on the truth (the controller is
// another service; here it only has to keep the markers in view), frames captured pulse by
// pulse, encoder read at 1 kHz, images normalised with the TRUE sensor model (distortion
// removed; the noise, quantisation, intensity bias and reflections stay in) and the TRUE unit
// model (TrueThesisParameters plus the encoder's true periodic error). With the calibration
// exact, what is left is the sensor's noise: the test checks the errors are at that level and
// that the points reflections corrupted are flagged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include "config/lab_config.h"
#include "evaluation/statistics.h"
#include "evaluation/true_unit_model.h"
#include "geometry/rotation.h"
#include "sim/effects.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"
#include "tracker_core.h"

namespace lvt::tracker {
namespace {

std::filesystem::path LabFile(const std::string& name) {
  const char* root = std::getenv("LVT_SOURCE_DIR");
  return std::filesystem::path(root ? root : ".") / "deploy/labs" / name;
}

using evaluation::Mean;
using evaluation::Percentile;

struct LabCase {
  const char* file;
  std::size_t units;
};

class TrackerVirtualLab : public ::testing::TestWithParam<LabCase> {};

TEST_P(TrackerVirtualLab, WalkerWithTrueCalibration) {
  const std::filesystem::path lab_file = LabFile(GetParam().file);
  const config::ConfigResult config = config::LoadLabConfig(lab_file);
  ASSERT_TRUE(config.usable()) << config.ErrorText();
  sim::LabSpecResult spec = sim::LabSpecFromConfig(*config.config);
  ASSERT_TRUE(spec.usable()) << spec.ErrorText();
  spec.spec.subject.scenario = "walker";
  // The background light pulls every image by a few SU (docs/virtual-lab.md, "Effects"): a
  // calibration absorbs part of it, the true calibration here none. Off, so that the
  // reflection-free error below is the sensor noise's and the distortion's alone.
  ASSERT_TRUE(sim::SwitchOffEffect(spec.spec, "background"));
  sim::Lab lab(spec.spec);

  std::vector<BodyDefinition> bodies;
  for (const config::BodyConfig& b : config.config->bodies)
    bodies.push_back({b.name, b.marker_ids, b.markers_m, b.led_axes});
  TrackerCore core({}, bodies);
  std::map<int, const sim::UnitSpec*> unit_specs;
  for (const sim::UnitSpec& u : lab.spec().units) {
    unit_specs[u.id] = &u;
    ASSERT_TRUE(core.SetCalibration(u.id, evaluation::TrueUnitModel(lab, u.id), 1));
  }
  const std::vector<int> unit_ids = lab.unit_ids();
  ASSERT_EQ(unit_ids.size(), GetParam().units);
  const std::int64_t period = lab.frame_period_ns(unit_ids[0]);
  const std::int64_t encoder_period = 1'000'000;

  // Point each mirror at the pelvis: the view azimuth is look_azimuth + theta (5.2.3).
  auto aim = [&](std::int64_t t_ns) {
    const sim::GroundTruth truth = lab.Truth(t_ns);
    Eigen::Vector3d target(1.5, 1.5, 1.0);
    for (const sim::BodyPose& b : truth.bodies)
      if (b.name == "pelvis") target = b.global_from_body_translation_m;
    for (int id : unit_ids) {
      const sim::UnitSpec& u = *unit_specs[id];
      const Eigen::Vector3d d = target - u.camera_centre_m;
      double want = std::atan2(d.y(), d.x()) - u.look_azimuth_rad;
      want = std::remainder(want, 2.0 * std::numbers::pi);
      const double err = want - lab.TrueMirrorAngle(id, t_ns);
      lab.CommandServoVelocity(id, std::clamp(30.0 * err, -8.0, 8.0));
    }
  };

  std::vector<double> error_mm;
  std::vector<double> error_clean_mm;  // markers no reflection reached in either unit
  std::vector<double> body_pos_mm, body_rot_deg;
  std::vector<double> body_pos_clean_mm, body_rot_clean_deg;
  double worst_frame_mismatch_mm = 0.0;
  // Body markers as the solved pose places them, against their true positions.
  std::vector<double> body_marker_mm, body_marker_clean_mm;
  int high_skew = 0, high_skew_reflected = 0, big_error_unflagged = 0;
  long long rays_rejected = 0;
  long long three_ray_markers = 0;
  int solutions = 0, bodies_valid = 0, bodies_from_rays = 0, two_unit_markers = 0;
  std::int64_t next_encoder = 0;
  const int frames = 500;  // 2.5 s of walking
  // Markers reached by a reflection in some unit, per instant (frame start).
  std::map<std::int64_t, std::map<int, int>> reflected;
  std::map<std::int64_t, std::map<int, int>> seen_by;

  for (int k = 0; k < frames; ++k) {
    const std::int64_t start = k * period;
    // Let the physics run to the end of the frame, steering every 5 ms.
    aim(lab.now_ns());
    lab.Step(start + period);
    while (next_encoder <= lab.now_ns()) {
      for (int id : unit_ids) {
        const sim::EncoderReading e = lab.ReadEncoder(id, next_encoder);
        core.AddMirrorSamples(id,
                              {{next_encoder,
                                2.0 * std::numbers::pi * static_cast<double>(e.count) /
                                    static_cast<double>(unit_specs[id]->encoder.counts_per_rev)}});
      }
      next_encoder += encoder_period;
    }
    for (int id : unit_ids) {
      std::vector<sim::SampleTruth> samples;
      const sim::CameraFrame raw = lab.CaptureFrame(id, start, &samples);
      FrameInput f;
      f.unit_id = id;
      f.frame_seq = static_cast<std::uint64_t>(k + 1);
      f.t_exposure_start_ns = start;
      f.t_exposure_end_ns = start;
      const sim::SelspotSensor& sensor = lab.unit(id).sensor();
      f.principal_distance_su = sensor.spec().principal_distance_su;
      for (const sim::RawPoint& p : raw.points) {
        MarkerObservation m;
        m.marker_id = p.marker_id;
        m.usable = true;
        m.intensity = p.intensity;
        m.t_sample_ns = p.sample_time_ns;
        m.normalized = sensor.TrueNormalized(Eigen::Vector2d(p.u_su, p.v_su));
        f.markers.push_back(m);
        seen_by[start][p.marker_id] += 1;
      }
      for (const sim::SampleTruth& s : samples) {
        f.t_exposure_end_ns =
            std::max(f.t_exposure_end_ns, s.sample_time_ns + lab.pulse_period_ns() / 2);
        if (s.detected && s.reflections > 0) reflected[start][s.marker_id] += 1;
      }
      core.AddFrame(f);
    }
    for (const Solution& s : core.Poll(lab.now_ns())) {
      ++solutions;
      rays_rejected += s.stats.rays_rejected;
      three_ray_markers += s.stats.markers_three_rays;
      const std::int64_t instant = (s.t_ns / period) * period;
      for (const MarkerSolution& m : s.markers) {
        const sim::GroundTruth truth = lab.Truth(m.t_sample_ns);
        const auto it = std::find_if(
            truth.markers.begin(), truth.markers.end(), [&](const sim::MarkerTruth& t) {
              return t.marker_id == m.marker_id;
            });
        ASSERT_NE(it, truth.markers.end());
        const double e = (m.position_m - it->position_m).norm() * 1e3;
        const bool was_reflected = reflected[instant].count(m.marker_id) != 0;
        if (m.quality == kPointHighSkew) {
          ++high_skew;
          if (was_reflected) ++high_skew_reflected;
          continue;
        }
        ++two_unit_markers;
        error_mm.push_back(e);
        if (!was_reflected) error_clean_mm.push_back(e);
        if (e > 30.0 && !was_reflected) ++big_error_unflagged;
      }
      const sim::GroundTruth truth = lab.Truth(s.t_ns);
      for (const BodySolution& b : s.bodies) {
        if (!b.valid) continue;
        // The body's markers all reflection-free in this instant: the pose error is then the
        // sensor noise's alone.
        bool clean = true;
        for (int id : b.marker_ids) clean = clean && reflected[instant].count(id) == 0;
        ++bodies_valid;
        if (b.from_rays) ++bodies_from_rays;
        for (const sim::BodyPose& t : truth.bodies) {
          if (t.name != b.name) continue;
          // The config's body frame is the virtual lab's: its markers land on the truth.
          for (const BodyDefinition& def : bodies) {
            if (def.name != b.name) continue;
            for (std::size_t j = 0; j < def.marker_ids.size(); ++j) {
              const Eigen::Vector3d p =
                  t.global_from_body_rotation * def.markers_m[j] + t.global_from_body_translation_m;
              const Eigen::Vector3d q = b.global_from_body.Apply(def.markers_m[j]);
              for (const sim::MarkerTruth& mt : truth.markers) {
                if (mt.marker_id != def.marker_ids[j]) continue;
                worst_frame_mismatch_mm =
                    std::max(worst_frame_mismatch_mm, (p - mt.position_m).norm() * 1e3);
                body_marker_mm.push_back((q - mt.position_m).norm() * 1e3);
                if (clean) body_marker_clean_mm.push_back(body_marker_mm.back());
              }
            }
          }
          body_pos_mm.push_back(
              (b.global_from_body.translation - t.global_from_body_translation_m).norm() * 1e3);
          body_rot_deg.push_back(geometry::RotationAngleBetween(b.global_from_body.rotation,
                                                                t.global_from_body_rotation) *
                                 180.0 / std::numbers::pi);
          if (clean) {
            body_pos_clean_mm.push_back(body_pos_mm.back());
            body_rot_clean_deg.push_back(body_rot_deg.back());
          }
        }
      }
    }
  }
  for (const Solution& s : core.Flush()) (void)s;

  std::printf(
      "virtual lab %s, walker, true calibration: %d instants, %d two-unit points, %d "
      "high-skew "
      "(%d with a reflection)\n  3D error mm: mean %.2f p50 %.2f p95 %.2f max %.2f; no reflection: "
      "mean %.2f "
      "p95 %.2f\n  bodies valid %d (%d from rays): position mm mean %.2f p95 %.2f, orientation deg "
      "mean "
      "%.3f p95 %.3f\n  bodies without a reflected marker %zu: position mm mean %.2f p95 %.2f, "
      "orientation deg mean %.3f p95 %.3f\n  accepted reflection-free points > 30 mm: %d\n  "
      "rejected rays %llu, bad "
      "input %llu\n",
      GetParam().file,
      solutions,
      two_unit_markers,
      high_skew,
      high_skew_reflected,
      Mean(error_mm),
      Percentile(error_mm, 0.5),
      Percentile(error_mm, 0.95),
      Percentile(error_mm, 1.0),
      Mean(error_clean_mm),
      Percentile(error_clean_mm, 0.95),
      bodies_valid,
      bodies_from_rays,
      Mean(body_pos_mm),
      Percentile(body_pos_mm, 0.95),
      Mean(body_rot_deg),
      Percentile(body_rot_deg, 0.95),
      body_pos_clean_mm.size(),
      Mean(body_pos_clean_mm),
      Percentile(body_pos_clean_mm, 0.95),
      Mean(body_rot_clean_deg),
      Percentile(body_rot_clean_deg, 0.95),
      big_error_unflagged,
      static_cast<unsigned long long>(rays_rejected),
      static_cast<unsigned long long>(core.counters().bad_input()));

  std::printf("  markers with three or more rays: %lld\n", three_ray_markers);
  std::printf(
      "  body frame vs truth markers: worst %.3f mm\n  body markers placed by the pose: mean %.2f "
      "mm "
      "(all), %.2f mm (no reflected marker)\n",
      worst_frame_mismatch_mm,
      Mean(body_marker_mm),
      Mean(body_marker_clean_mm));
  EXPECT_GE(solutions, frames - 2);
  EXPECT_EQ(core.counters().bad_input(), 0u);
  // The walker is seen from one side: about 10 of its 28 markers by both units per frame.
  ASSERT_GT(two_unit_markers, 6 * frames) << "the mirrors lost the walker";
  // Noise level: ~1 SU at d ~ 7600 SU over 3-6 m gives ~1 mm across each ray; two rays
  // meeting at 30-60 degrees stretch it along the bisector by a factor 2-3.
  EXPECT_LT(Mean(error_clean_mm), 4.0);
  EXPECT_LT(Percentile(error_clean_mm, 0.95), 10.0);
  // Reflections: with two units a reflection is visible only as skew. Most flagged points had
  // a reflection in some unit, and no reflection-free point is grossly wrong.
  EXPECT_GE(high_skew_reflected, high_skew * 8 / 10);
  EXPECT_EQ(big_error_unflagged, 0);
  // The body definitions are the virtual lab's frames (LED surface vs emission centre: 1 mm).
  EXPECT_LT(worst_frame_mismatch_mm, 1.5);
  // Bodies: a pose places its markers no worse than the points it was fitted to (the fit
  // averages their noise); the body-origin figures are larger because the segment origin
  // (the proximal joint) lies outside the marker cluster, which levers the rotation noise.
  ASSERT_GT(body_pos_mm.size(), 100u);
  // Over all points, reflections included, the bodies are no help yet: the skew gate passes
  // reflection shifts along the epipolar line and a least-squares fit spreads a shifted
  // marker's error over its body (issue 14's robust bodies are to change that). Without
  // reflected markers a pose is as good as its points.
  EXPECT_LT(Mean(body_marker_clean_mm), Mean(error_clean_mm) * 1.1);
  EXPECT_LT(Mean(body_rot_clean_deg), 5.0);
  // Four units (two on each side of the walkway) see both sides of the walker: about twice
  // the two-unit points. Each side's markers are seen by that side's two units only, so no
  // marker gets three rays and leave-one-out never applies here (tracker/core tests it).
  if (GetParam().units > 2) {
    EXPECT_GT(two_unit_markers, 12 * frames);
  }
  if (three_ray_markers == 0) {
    EXPECT_EQ(rays_rejected, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Labs,
                         TrackerVirtualLab,
                         ::testing::Values(LabCase{"virtual-lab-2.toml", 2},
                                           LabCase{"virtual-lab-4.toml", 4}));

}  // namespace
}  // namespace lvt::tracker
