// lvt-labsim's core on DDS (domain 50, loopback profile): hardware topics at their rates, the
// servo obeying ServoCommand, the rig obeying RigCommand, and GroundTruth consistent with
// CameraRaw (true markers projected through the true virtual cameras land on the raw points
// within distortion + bias + noise).
#include "labsim.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>

#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "sim/calibration_run.h"
#include "test_lab_spec.h"

namespace lvt::labsim {
namespace {

constexpr int kDomain = 50;
using namespace std::chrono_literals;

// The pulses of unit `unit_id`'s frame starting at `t_exposure_start_ns` that an extra light
// path (floor, panel, wall) reached: the lab's own per-sample truth for that frame (captures
// are pure functions of time and seed), the oracle for "this raw point is a reflection".
std::set<std::pair<int, std::int64_t>> ReflectedPulses(const sim::Lab& lab,
                                                       int unit_id,
                                                       std::int64_t t_exposure_start_ns) {
  std::vector<sim::SampleTruth> samples;
  (void)lab.CaptureFrame(unit_id, t_exposure_start_ns, &samples);
  std::set<std::pair<int, std::int64_t>> reflected;
  for (const sim::SampleTruth& sample : samples) {
    if (sample.reflections > 0) reflected.insert({sample.marker_id, sample.sample_time_ns});
  }
  return reflected;
}

TEST(LabSim, PublishesHardwareTopicsConsistentWithTruth) {
  dds::Participant participant(kDomain);
  sim::LabSpec spec = sim::testing::DefaultLab2();
  // The background light's pull (tested in sim/reflection) is left out so that the oracle's
  // undoing of distortion and bias leaves image noise alone on reflection-free points.
  spec.background.intensity = 0.0;
  LabSim labsim(participant, spec, {});
  dds::Topic<lvt_CameraRaw> camera_topic(participant);
  dds::Topic<lvt_EncoderSample> encoder_topic(participant);
  dds::Topic<lvt_GroundTruth> truth_topic(participant);
  dds::Topic<lvt_ServoCommand> servo_topic(participant);
  dds::Topic<lvt_RigCommand> rig_topic(participant);
  dds::Topic<lvt_RigState> rig_state_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 4000;
  dds::Reader<lvt_CameraRaw> camera_reader(participant, camera_topic, deep);
  dds::Reader<lvt_EncoderSample> encoder_reader(participant, encoder_topic, deep);
  dds::Reader<lvt_GroundTruth> truth_reader(participant, truth_topic, deep);
  dds::Reader<lvt_RigState> rig_state_reader(participant, rig_state_topic);
  dds::Writer<lvt_ServoCommand> servo_writer(participant, servo_topic);
  dds::Writer<lvt_RigCommand> rig_writer(participant, rig_topic);
  ASSERT_TRUE(camera_reader.WaitForWriters(1, 5s).ok());
  ASSERT_TRUE(truth_reader.WaitForWriters(1, 5s).ok());
  ASSERT_TRUE(servo_writer.WaitForReaders(1, 5s).ok());

  // Turn unit 1's mirror at 0.2 rad/s within 25 rad/s^2.
  lvt_ServoCommand command{};
  command.unit_id = 1;
  command.mode = lvt_SERVO_VELOCITY;
  command.velocity_rad_s = 0.2;
  command.max_accel_rad_s2 = 25.0;
  ASSERT_TRUE(servo_writer.Write(command).ok());
  ASSERT_TRUE(servo_writer.WaitForAcks(5s).ok());

  std::map<int, int> frames, encoder;
  std::map<std::pair<int, std::int64_t>, std::map<int, lvt_RawMarker>> raw_points;
  std::map<std::int64_t, lvt_TruthMirror> unit1_truth;
  int truths = 0;
  int compared = 0;
  int reflected_points = 0;
  double worst = 0.0;
  for (int step = 0; step < 100; ++step) {  // 0.5 s of sim time in 5 ms steps
    labsim.AdvanceTo((step + 1) * 5000000LL);
    for (const auto& s : encoder_reader.Take(4000)) {
      if (s.valid()) ++encoder[s.data.unit_id];
    }
    std::map<std::int64_t, std::map<int, Eigen::Vector3d>> truth_at;
    for (const auto& s : truth_reader.Take(4000)) {
      if (!s.valid()) continue;
      ++truths;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        truth_at[s.data.t_ns][m.marker_id] = {m.position_m[0], m.position_m[1], m.position_m[2]};
      }
      for (const auto& m : dds::ViewSequence(s.data.mirrors)) {
        if (m.unit_id == 1) unit1_truth[s.data.t_ns] = m;
      }
    }
    for (const auto& s : camera_reader.Take(4000)) {
      if (!s.valid()) continue;
      ++frames[s.data.unit_id];
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        if (m.detected) raw_points[{m.marker_id, m.t_sample_ns}][s.data.unit_id] = m;
      }
      const sim::SelspotSensor& sensor = labsim.lab().unit(s.data.unit_id).sensor();
      const auto reflected =
          ReflectedPulses(labsim.lab(), s.data.unit_id, s.data.t_exposure_start_ns);
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        if (!m.detected) continue;
        if (reflected.count({m.marker_id, m.t_sample_ns})) {
          ++reflected_points;
          continue;
        }
        // Truth at the marker's own pulse time, through the true virtual camera then.
        const sim::GroundTruth truth = labsim.lab().Truth(m.t_sample_ns);
        const double angle = labsim.lab().TrueMirrorAngle(s.data.unit_id, m.t_sample_ns);
        const sim::VirtualCameraTruth v = labsim.lab().TrueVirtualCamera(s.data.unit_id, angle);
        for (const sim::MarkerTruth& t : truth.markers) {
          if (t.marker_id != m.marker_id) continue;
          const Eigen::Vector2d ideal = sensor.IdealImage(v.M * (t.position_m - v.x_oc));
          const double error = (Eigen::Vector2d(m.u_su, m.v_su) - ideal).norm();
          worst = std::max(worst, error);
          ++compared;
        }
      }
    }
  }
  EXPECT_NEAR(frames[1], 100, 2);
  EXPECT_NEAR(frames[2], 100, 2);
  EXPECT_GE(encoder[1], 495);  // >= 1 kHz
  EXPECT_GE(encoder[2], 495);
  EXPECT_NEAR(truths, 100, 2);
  ASSERT_FALSE(unit1_truth.empty());
  // The mirror obeyed: ~0.2 rad/s for ~0.5 s.
  EXPECT_NEAR(unit1_truth.rbegin()->second.angle_rad, 0.2 * 0.495, 0.01);
  EXPECT_NEAR(
      unit1_truth.rbegin()->second.encoder_angle_rad, unit1_truth.rbegin()->second.angle_rad, 2e-4);
  // Raw points no reflection reached sit on the truth within distortion + bias (<= ~12 + 10
  // SU) + background pull (<= ~10 SU, docs/virtual-lab.md) + noise; the bound is generous,
  // the count makes it mean something.
  EXPECT_GT(compared, 200);
  EXPECT_LT(worst, 60.0);
  std::printf("phase 1: %d raw points compared with truth, worst %.1f SU, %d reflected left out\n",
              compared,
              worst,
              reflected_points);

  // Phase 2: both drives in position mode aimed at the middle of the walker's pass; collect
  // the raw points while the walker crosses (sim time 2-3.5 s).
  raw_points.clear();
  std::set<std::pair<int, std::int64_t>> reflected;  // (marker, pulse time)
  for (int unit_id : {1, 2}) {
    lvt_ServoCommand aim{};
    aim.unit_id = unit_id;
    aim.mode = lvt_SERVO_POSITION;
    aim.angle_rad = sim::AimAngle(labsim.lab().unit(unit_id), Eigen::Vector3d(3.0, 1.5, 0.5));
    aim.max_accel_rad_s2 = 25.0;
    ASSERT_TRUE(servo_writer.Write(aim).ok());
  }
  ASSERT_TRUE(servo_writer.WaitForAcks(5s).ok());
  while (labsim.now_ns() < 3500000000LL) {
    labsim.AdvanceTo(labsim.now_ns() + 5000000);
    const bool collect = labsim.now_ns() > 2000000000LL;
    for (const auto& s : camera_reader.Take(4000)) {
      if (!s.valid() || !collect) continue;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        if (m.detected) raw_points[{m.marker_id, m.t_sample_ns}][s.data.unit_id] = m;
      }
      reflected.merge(ReflectedPulses(labsim.lab(), s.data.unit_id, s.data.t_exposure_start_ns));
    }
    (void)encoder_reader.Take(4000);
    (void)truth_reader.Take(4000);
  }
  for (int unit_id : {1, 2}) {
    const double aim = sim::AimAngle(labsim.lab().unit(unit_id), Eigen::Vector3d(3.0, 1.5, 0.5));
    EXPECT_NEAR(labsim.lab().TrueMirrorAngle(unit_id, labsim.now_ns()), aim, 2e-3);
  }

  // Triangulate the published raw points of markers both units saw in the same pulse: undo
  // the true distortion and bias (fixed-point), cast rays from the true virtual cameras at
  // the true mirror angles, and compare the midpoint with GroundTruth then.
  std::vector<double> errors_mm, reflection_free_mm;
  for (const auto& [key, per_unit] : raw_points) {
    if (per_unit.size() < 2) continue;
    Eigen::Vector3d origin[2], direction[2];
    int k = 0;
    for (const auto& [unit_id, m] : per_unit) {
      if (k == 2) break;
      const sim::SelspotSensor& sensor = labsim.lab().unit(unit_id).sensor();
      const Eigen::Vector2d raw(m.u_su, m.v_su);
      Eigen::Vector2d ideal = raw;
      for (int it = 0; it < 8; ++it) {
        ideal = raw - sensor.Distortion(ideal) - sensor.IntensityBias(ideal, m.intensity + 0.5);
      }
      const sim::VirtualCameraTruth v = labsim.lab().TrueVirtualCamera(
          unit_id, labsim.lab().TrueMirrorAngle(unit_id, key.second));
      origin[k] = v.x_oc;
      direction[k] = (v.M.inverse() * sensor.DirectionThrough(ideal)).normalized();
      ++k;
    }
    const Eigen::Vector3d w = origin[0] - origin[1];
    const double b = direction[0].dot(direction[1]);
    const double d = direction[0].dot(w);
    const double e = direction[1].dot(w);
    const double s0 = (b * e - d) / (1.0 - b * b);
    const double s1 = (e - b * d) / (1.0 - b * b);
    const Eigen::Vector3d point =
        0.5 * (origin[0] + s0 * direction[0] + origin[1] + s1 * direction[1]);
    for (const sim::MarkerTruth& t : labsim.lab().Truth(key.second).markers) {
      if (t.marker_id != key.first) continue;
      errors_mm.push_back(1e3 * (t.position_m - point).norm());
      if (!reflected.count(key)) reflection_free_mm.push_back(errors_mm.back());
    }
  }
  ASSERT_GT(errors_mm.size(), 50u);
  std::sort(errors_mm.begin(), errors_mm.end());
  const double median_mm = errors_mm[errors_mm.size() / 2];
  std::printf("triangulated %zu raw pairs: median %.2f mm, 90%% %.2f mm\n",
              errors_mm.size(),
              median_mm,
              errors_mm[errors_mm.size() * 9 / 10]);
  // The tail is light merged in from reflections (the centroid shift of 3.2): at the floor's
  // grazing angles (Fresnel, docs/virtual-lab.md) a good part of the walker's pass is reached.
  // Without it, what is left is image noise: ~1-5 SU at 3-8 m and a 4.3 m baseline is a few mm.
  ASSERT_GT(reflection_free_mm.size(), errors_mm.size() / 2);
  EXPECT_GT(errors_mm.size() - reflection_free_mm.size(), errors_mm.size() / 10);
  EXPECT_GT(errors_mm[errors_mm.size() * 9 / 10], 2.0 * median_mm);
  std::sort(reflection_free_mm.begin(), reflection_free_mm.end());
  const double clean_p90_mm = reflection_free_mm[reflection_free_mm.size() * 9 / 10];
  std::printf("reflection-free %zu pairs: median %.2f mm, 90%% %.2f mm, max %.2f mm\n",
              reflection_free_mm.size(),
              reflection_free_mm[reflection_free_mm.size() / 2],
              clean_p90_mm,
              reflection_free_mm.back());
  EXPECT_LT(clean_p90_mm, 8.0);
  EXPECT_LT(reflection_free_mm.back(), 25.0);

  // The rig obeys: place the structure at calibration placement 0, turn the table.
  lvt_RigCommand place{};
  place.device = lvt_RIG_STRUCTURE;
  place.seq = 7;
  place.placement_index = 0;
  ASSERT_TRUE(rig_writer.WaitForReaders(1, 5s).ok());
  ASSERT_TRUE(rig_writer.Write(place).ok());
  ASSERT_TRUE(rig_writer.WaitForAcks(5s).ok());
  labsim.AdvanceTo(labsim.now_ns() + 5000000);
  ASSERT_TRUE(rig_state_reader.WaitForData(5s));
  bool acknowledged = false;
  for (const auto& s : rig_state_reader.Take()) {
    if (s.valid() && s.data.device == lvt_RIG_STRUCTURE && s.data.command_seq == 7)
      acknowledged = true;
  }
  EXPECT_TRUE(acknowledged);
  EXPECT_TRUE(labsim.lab().structure().placement().placed);
  EXPECT_EQ(labsim.counters().rejected_commands, 0u);
}

// The 4-unit lab (deploy/labs/virtual-lab-4.toml) on its own domain: every unit publishes
// CameraRaw at its frame rate and EncoderSample at >= 1 kHz, and each unit's raw points sit
// on GroundTruth's markers projected through that unit's true virtual camera.
TEST(LabSim, FourUnitLabPublishesEveryUnit) {
  dds::Participant participant(kDomain + 1);
  sim::LabSpec spec = sim::testing::DefaultLab4();
  LabSim labsim(participant, spec, {});
  ASSERT_EQ(labsim.lab().unit_ids().size(), 4u);
  dds::Topic<lvt_CameraRaw> camera_topic(participant);
  dds::Topic<lvt_EncoderSample> encoder_topic(participant);
  dds::Topic<lvt_GroundTruth> truth_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 4000;
  dds::Reader<lvt_CameraRaw> camera_reader(participant, camera_topic, deep);
  dds::Reader<lvt_EncoderSample> encoder_reader(participant, encoder_topic, deep);
  dds::Reader<lvt_GroundTruth> truth_reader(participant, truth_topic, deep);
  ASSERT_TRUE(camera_reader.WaitForWriters(1, 5s).ok());
  ASSERT_TRUE(truth_reader.WaitForWriters(1, 5s).ok());

  // Mirrors set by the rig at the middle of the walker's pass, which it crosses at 2-3.5 s.
  for (int unit_id : labsim.lab().unit_ids()) {
    labsim.lab().SetMirrorAngle(
        unit_id, sim::AimAngle(labsim.lab().unit(unit_id), Eigen::Vector3d(3.0, 1.5, 0.5)));
  }
  constexpr std::int64_t kStartNs = 2000000000LL;
  for (std::int64_t t_ns = 5000000; t_ns <= kStartNs; t_ns += 5000000) {
    labsim.AdvanceTo(t_ns);
    (void)camera_reader.Take(4000);
    (void)encoder_reader.Take(4000);
    (void)truth_reader.Take(4000);
  }

  std::map<int, int> frames, encoder, compared;
  std::map<std::int64_t, std::map<int, Eigen::Vector3d>> truth_at;
  std::map<int, int> views_seen;
  int direct_total = 0;
  double worst_su = 0.0;
  for (int step = 0; step < 100; ++step) {  // 0.5 s of sim time in 5 ms steps
    labsim.AdvanceTo(kStartNs + (step + 1) * 5000000LL);
    for (const auto& s : encoder_reader.Take(4000)) {
      if (s.valid()) ++encoder[s.data.unit_id];
    }
    for (const auto& s : truth_reader.Take(4000)) {
      if (!s.valid()) continue;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        truth_at[s.data.t_ns][m.marker_id] = {m.position_m[0], m.position_m[1], m.position_m[2]};
        // Each marker's truth is at its own pulse inside the frame that starts at t_ns.
        EXPECT_GE(m.t_sample_ns, s.data.t_ns);
        EXPECT_LT(m.t_sample_ns, s.data.t_ns + 5000000);
      }
      // Every unit's view of the instant, and the walker seen directly by some unit.
      ASSERT_EQ(s.data.views._length, 4u);
      for (const auto& v : dds::ViewSequence(s.data.views)) {
        ++views_seen[v.unit_id];
        direct_total += static_cast<int>(v.direct_marker_ids._length);
      }
    }
    for (const auto& s : camera_reader.Take(4000)) {
      if (!s.valid()) continue;
      ++frames[s.data.unit_id];
      const sim::SelspotSensor& sensor = labsim.lab().unit(s.data.unit_id).sensor();
      const auto reflected =
          ReflectedPulses(labsim.lab(), s.data.unit_id, s.data.t_exposure_start_ns);
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        if (!m.detected || reflected.count({m.marker_id, m.t_sample_ns})) continue;
        const double angle = labsim.lab().TrueMirrorAngle(s.data.unit_id, m.t_sample_ns);
        const sim::VirtualCameraTruth v = labsim.lab().TrueVirtualCamera(s.data.unit_id, angle);
        for (const sim::MarkerTruth& t : labsim.lab().Truth(m.t_sample_ns).markers) {
          if (t.marker_id != m.marker_id) continue;
          const Eigen::Vector2d ideal = sensor.IdealImage(v.M * (t.position_m - v.x_oc));
          worst_su = std::max(worst_su, (Eigen::Vector2d(m.u_su, m.v_su) - ideal).norm());
          ++compared[s.data.unit_id];
        }
      }
    }
  }
  EXPECT_GE(truth_at.size(), 98u);
  EXPECT_GT(direct_total, 1000);  // 4 units x ~100 frames x some of 28 markers
  for (int unit_id : labsim.lab().unit_ids()) {
    SCOPED_TRACE("unit " + std::to_string(unit_id));
    EXPECT_EQ(views_seen[unit_id], static_cast<int>(truth_at.size()));
    EXPECT_NEAR(frames[unit_id], 100, 2);  // 200 Hz for 0.5 s
    EXPECT_GE(encoder[unit_id], 495);      // >= 1 kHz
  }
  int total_compared = 0;
  for (const auto& [unit_id, n] : compared) total_compared += n;
  // Same bound as the 2-unit test on the points no reflection reached: distortion + bias +
  // background pull + noise.
  EXPECT_GT(total_compared, 200);
  EXPECT_LT(worst_su, 60.0);
  std::printf(
      "4-unit lab: %d raw points compared with truth, worst %.1f SU\n", total_compared, worst_su);
}

// A SELSPOT frame is complete at its last LED pulse, not at the end of its frame period: the
// frame leaves then, and the sim says when that is so a real-time driver can wake for it.
TEST(LabSim, FrameLeavesWhenItsLastPulseIsPast) {
  dds::Participant participant(kDomain + 2);
  sim::LabSpec spec = sim::testing::DefaultLab2();
  LabSim labsim(participant, spec, {});
  dds::Topic<lvt_CameraRaw> camera_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 64;
  dds::Reader<lvt_CameraRaw> camera_reader(participant, camera_topic, deep);
  ASSERT_TRUE(camera_reader.WaitForWriters(1, 5s).ok());
  const auto unit1_frames = [&] {
    std::vector<lvt_CameraRaw> out;
    for (const auto& s : camera_reader.Take(64))
      if (s.valid() && s.data.unit_id == 1) out.push_back(s.data);
    return out;
  };
  labsim.AdvanceTo(1'000'000'000);  // the walker's markers are lit
  (void)camera_reader.WaitForData(100ms);
  (void)unit1_frames();
  const std::int64_t period = labsim.lab().frame_period_ns(1);
  // A frame not yet out: the one after the frame starting at 1 s, still in its exposure.
  const std::int64_t start = (1'000'000'000 / period + 1) * period;
  const std::int64_t end = labsim.lab().FrameExposureEndNs(start);
  const std::int64_t pulses = (end - start) / labsim.lab().pulse_period_ns();
  ASSERT_GT(pulses, 10) << "the walker's LEDs";
  ASSERT_LT(end, start + period) << "a frame shorter than its period, or nothing to show";

  // The publication count says when frames left, whatever DDS delivery takes. (The physics
  // advances in whole steps, so "just before" is one step before.)
  labsim.AdvanceTo(end - labsim.lab().physics_step_ns());
  // Nothing is due before it: encoder latches and drive ticks are on the 1 ms grid, one step
  // ago at the latest.
  EXPECT_EQ(labsim.next_event_ns(), end);
  const std::uint64_t before = labsim.counters().frames;
  labsim.AdvanceTo(end);
  EXPECT_EQ(labsim.counters().frames, before + 2) << "both units' frames at their last pulse";
  std::vector<lvt_CameraRaw> frames;
  const auto give_up = std::chrono::steady_clock::now() + 5s;
  while (frames.empty() && std::chrono::steady_clock::now() < give_up) {
    (void)camera_reader.WaitForData(100ms);
    for (const lvt_CameraRaw& f : unit1_frames())
      if (f.t_exposure_start_ns == start) frames.push_back(f);
  }
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].t_exposure_end_ns, end);
  EXPECT_EQ(static_cast<std::int64_t>(dds::ViewSequence(frames[0].markers).size()), pulses);
}

}  // namespace
}  // namespace lvt::labsim
