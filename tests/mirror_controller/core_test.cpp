// The mirror controller core without a lab or DDS: eq. 6.1 against the virtual lab's optics,
// the mode machine, command refusal, stale frames, soft and acceleration limits, SEARCH.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "controller.h"
#include "evaluation/true_unit_model.h"
#include "sim/lab.h"
#include "test_lab_spec.h"

namespace lvt::mirror_controller {
namespace {

constexpr std::int64_t kMs = 1000000;

DriveLimits Drive() { return DriveLimits{}; }

std::int64_t Counts(double angle_rad) {
  return static_cast<std::int64_t>(
      std::llround(angle_rad / (2.0 * 3.14159265358979323846) * 655360.0));
}

using lvt::evaluation::TrueUnitModel;

// A simple plant: the commanded velocity is followed exactly; the encoder reads the angle.
struct Plant {
  MirrorController& c;
  double angle = 0.0;
  std::uint64_t seq = 0;
  std::int64_t t = 0;
  double peak_accel = 0.0;
  double last_v = 0.0;
  void Run(std::int64_t until_ns, const std::function<void()>& each_ms = nullptr) {
    while (t < until_ns) {
      t += kMs;
      c.OnEncoder(++seq, t, Counts(angle), false);
      if (each_ms) each_ms();
      const ServoOutput out = c.Update();
      const double v = out.enabled ? out.velocity_rad_s : 0.0;
      peak_accel = std::max(peak_accel, std::abs(v - last_v) / 1e-3);
      last_v = v;
      angle += v * 1e-3;
    }
  }
};

FrameInput FrameAt(std::int64_t end_ns, const std::vector<std::pair<double, double>>& uv) {
  FrameInput f;
  f.frame_seq = static_cast<std::uint64_t>(end_ns / (5 * kMs));
  f.t_exposure_start_ns = end_ns - 2 * kMs;
  f.t_exposure_end_ns = end_ns;
  int id = 1;
  for (const auto& [u, v] : uv) f.markers.push_back({id++, u, v, end_ns - kMs});
  return f;
}

// Eq. 6.1 re-derived (docs/mirror-controller.md): at any mirror angle the image of a marker
// to the left of the view, seen through the lab's physical mirror, gives e = u' cos(Theta) +
// v' sin(Theta) equal to the turn that centres it, nominally (Theta = encoder angle) and with
// the calibration's roll.
TEST(Core, Equation61MatchesThePhysicalMirror) {
  sim::Lab lab(sim::testing::DefaultLab2());
  const sim::MirrorUnit& unit = lab.unit(1);
  MirrorController nominal({}, Drive(), std::nullopt);
  MirrorController calibrated({}, Drive(), TrueUnitModel(lab, 1));
  for (double angle : {-1.2, -0.5, 0.0, 0.4, 1.1}) {
    for (double offset : {-0.15, -0.05, 0.05, 0.15}) {
      // A point in the direction the mirror would face at angle + offset.
      const Eigen::Vector3d dir(std::cos(unit.spec().look_azimuth_rad + angle + offset),
                                std::sin(unit.spec().look_azimuth_rad + angle + offset),
                                0.0);
      // Far away, so that the virtual centre being ~9 cm off the axis does not matter.
      const Eigen::Vector3d point = unit.axis_point_m() + Eigen::Vector3d(0, 0, 0.5) + 20.0 * dir;
      const sim::OpticalPath path = unit.ThroughMirror(point, angle);
      ASSERT_TRUE(path.valid);
      const double u = path.point_in_camera.x() / path.point_in_camera.z();
      const double v = path.point_in_camera.y() / path.point_in_camera.z();
      const double roll_n = nominal.ImageRollAngle(angle);
      const double e_n = std::atan(u * std::cos(roll_n) + v * std::sin(roll_n));
      EXPECT_NEAR(e_n, offset, 0.012) << "angle " << angle << " offset " << offset;
      const double roll_c = calibrated.ImageRollAngle(angle);
      const double e_c = std::atan(u * std::cos(roll_c) + v * std::sin(roll_c));
      EXPECT_NEAR(e_c, offset, 0.006) << "angle " << angle << " offset " << offset;
      // The 3D form agrees (it is what SEARCH and the feed-forward use).
      const auto e3 = calibrated.PointingErrorTo(point, angle);
      ASSERT_TRUE(e3.has_value());
      EXPECT_NEAR(*e3, offset, 0.006);
    }
  }
}

TEST(Core, GotoReachesTargetWithinLimitsAndReportsInPosition) {
  ControllerParams p;
  p.start_mode = Mode::kHold;
  MirrorController c(p, Drive(), std::nullopt);
  Plant plant{c};
  plant.Run(10 * kMs);
  EXPECT_EQ(c.state().mode, Mode::kHold);
  CommandInput goto_cmd;
  goto_cmd.seq = 1;
  goto_cmd.mode = 2;
  goto_cmd.target_angle_rad = 1.2;
  EXPECT_TRUE(c.OnCommand(goto_cmd).accepted);
  plant.Run(200 * kMs);
  EXPECT_EQ(c.state().mode, Mode::kGoto);
  EXPECT_FALSE(c.state().in_position);  // 1.2 rad at <= 25 rad/s^2 takes > 0.44 s
  plant.Run(1500 * kMs);
  EXPECT_TRUE(c.state().in_position);
  EXPECT_NEAR(plant.angle, 1.2, 1e-3);
  EXPECT_LE(plant.peak_accel, 25.0 + 1e-6);
  // The same seq again is not acted on.
  goto_cmd.target_angle_rad = 0.0;
  const CommandResult again = c.OnCommand(goto_cmd);
  EXPECT_TRUE(again.duplicate);
  EXPECT_FALSE(again.accepted);
  plant.Run(1700 * kMs);
  EXPECT_NEAR(plant.angle, 1.2, 1e-3);
}

TEST(Core, OutOfRangeCommandsAreRefusedAndCounted) {
  MirrorController c({}, Drive(), std::nullopt);
  CommandInput cmd;
  cmd.seq = 1;
  cmd.mode = 2;
  cmd.target_angle_rad = 3.5;  // beyond the +3.1 soft limit
  CommandResult r = c.OnCommand(cmd);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.reason, RefuseReason::kBeyondSoftLimits);
  EXPECT_NE(r.message.find("soft limits"), std::string::npos);
  cmd.seq = 2;
  cmd.target_angle_rad = std::nan("");
  EXPECT_EQ(c.OnCommand(cmd).reason, RefuseReason::kNonFinite);
  cmd.seq = 3;
  cmd.mode = 17;
  EXPECT_EQ(c.OnCommand(cmd).reason, RefuseReason::kUnknownMode);
  cmd.seq = 4;
  cmd.mode = 4;  // MIRROR_FAULT
  EXPECT_EQ(c.OnCommand(cmd).reason, RefuseReason::kUnknownMode);
  cmd.seq = 5;
  cmd.mode = 3;
  cmd.track_marker_ids = {3, 200};
  EXPECT_EQ(c.OnCommand(cmd).reason, RefuseReason::kBadMarkerId);
  EXPECT_EQ(c.counters().commands_refused.at(RefuseReason::kBeyondSoftLimits), 1u);
  EXPECT_EQ(c.counters().commands_refused.at(RefuseReason::kUnknownMode), 2u);
  EXPECT_EQ(c.counters().commands_accepted, 0u);
  EXPECT_EQ(c.state().requested_mode, Mode::kTrack);
}

TEST(Core, TrackCentresTheMarkersAndStaleFramesHold) {
  MirrorController c({}, Drive(), std::nullopt);
  Plant plant{c};
  // No frame yet: TRACK cannot run, the mirror holds and FAULT says why.
  plant.Run(20 * kMs);
  EXPECT_EQ(c.state().mode, Mode::kFault);
  EXPECT_EQ(c.state().fault, FaultReason::kFramesStale);
  EXPECT_EQ(c.counters().stale_frame_holds, 1u);
  EXPECT_NEAR(plant.angle, 0.0, 1e-6);
  // A static target 0.1 rad to the left of the view at encoder angle 0 (Theta = angle, so the
  // image turns with the mirror: e = u cos + v sin, the target sits at world angle 0.1).
  const double target = 0.1;
  auto frames = [&] {
    if (plant.t % (5 * kMs) != 0) return;
    const double e = target - plant.angle;
    const double u = std::tan(e) * std::cos(plant.angle);
    const double v = std::tan(e) * std::sin(plant.angle);
    c.OnFrame(FrameAt(plant.t, {{u - 0.01, v}, {u + 0.01, v}}));
  };
  plant.Run(600 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kTrack);
  EXPECT_NEAR(plant.angle, target, c.params().dead_band_rad + 1e-3);
  EXPECT_LE(plant.peak_accel, 25.0 + 1e-6);
  // Frames stop: within the deadline plus latency the controller holds (FAULT) and stays.
  const double at_stop = plant.angle;
  plant.Run(650 * kMs);
  EXPECT_EQ(c.state().mode, Mode::kFault);
  EXPECT_EQ(c.counters().stale_frame_holds, 2u);
  EXPECT_NEAR(plant.angle, at_stop, 2e-3);
  // They resume: TRACK again.
  plant.Run(700 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kTrack);
}

// A lopsided marker set (one marker far to one side, three close together): the default
// centre keeps the whole set inside the field (the middle of its extent), the thesis' mean
// (track_centre = mean) sits near the cluster.
TEST(Core, FieldCentreTracksTheMiddleOfTheSetMeanTracksItsMean) {
  const std::vector<double> world = {-0.2, 0.05, 0.06, 0.07};
  for (const auto centre : {ControllerParams::Centre::kExtent, ControllerParams::Centre::kMean}) {
    ControllerParams p;
    p.track_centre = centre;
    MirrorController c(p, Drive(), std::nullopt);
    Plant plant{c};
    auto frames = [&] {
      if (plant.t % (5 * kMs) != 0) return;
      std::vector<std::pair<double, double>> uv;
      for (double w : world) {
        const double e = std::tan(w - plant.angle);
        uv.emplace_back(e * std::cos(plant.angle), e * std::sin(plant.angle));
      }
      c.OnFrame(FrameAt(plant.t, uv));
    };
    plant.Run(800 * kMs, frames);
    ASSERT_EQ(c.state().mode, Mode::kTrack);
    const double expected =
        centre == ControllerParams::Centre::kExtent ? 0.5 * (-0.2 + 0.07) : (-0.2 + 0.18) / 4.0;
    EXPECT_NEAR(plant.angle, expected, c.params().dead_band_rad + 2e-3);
  }
}

// Without any 3D data the camera's own frames give the feed-forward: a subject turning at
// 2 rad/s about the unit is followed without the proportional law's lag (2 / 15 = 0.13 rad);
// with the image rate off that lag is there.
TEST(Core, ImageRateFeedsForwardWithout3D) {
  for (const double window : {0.04, 0.0}) {
    ControllerParams p;
    p.image_rate_window_s = window;
    MirrorController c(p, Drive(), std::nullopt);
    Plant plant{c};
    constexpr double kRate = 2.0;
    auto frames = [&] {
      if (plant.t % (5 * kMs) != 0) return;
      const double w = -0.05 + kRate * static_cast<double>(plant.t - kMs) * 1e-9;
      std::vector<std::pair<double, double>> uv;
      for (double offset : {-0.03, 0.0, 0.04}) {
        const double e = std::tan(w + offset - plant.angle);
        uv.emplace_back(e * std::cos(plant.angle), e * std::sin(plant.angle));
      }
      c.OnFrame(FrameAt(plant.t, uv));
    };
    plant.Run(600 * kMs, frames);
    ASSERT_EQ(c.state().mode, Mode::kTrack) << "window " << window;
    if (window > 0.0) {
      EXPECT_EQ(c.state().feedforward_source, FeedForwardSource::kImage);
      EXPECT_NEAR(c.state().feedforward_rad_s, kRate, 0.05);
      EXPECT_LT(std::abs(c.state().pointing_error_rad), 0.02);
    } else {
      EXPECT_EQ(c.state().feedforward_source, FeedForwardSource::kNone);
      EXPECT_GT(std::abs(c.state().pointing_error_rad), 0.1);
    }
    EXPECT_LE(plant.peak_accel, 25.0 + 1e-6);
  }
}

TEST(Core, LostSubjectIsSearchedAndReacquired) {
  sim::Lab lab(sim::testing::DefaultLab2());
  ControllerParams p;
  p.search_timeout_s = 1.0;
  MirrorController c(p, Drive(), TrueUnitModel(lab, 1));
  Plant plant{c};
  // Frames arrive but show nothing; a 3D position was seen 0.5 s ago at 0.6 rad to the left.
  const sim::MirrorUnit& unit = lab.unit(1);
  const Eigen::Vector3d dir(std::cos(unit.spec().look_azimuth_rad + 0.6),
                            std::sin(unit.spec().look_azimuth_rad + 0.6),
                            0.0);
  const Eigen::Vector3d point = unit.axis_point_m() + 3.0 * dir;
  bool seen_phase = false;
  auto frames = [&] {
    if (plant.t % (5 * kMs) != 0) return;
    if (seen_phase && std::abs(plant.angle - 0.6) < 0.2) {
      const double e = 0.6 - plant.angle;
      c.OnFrame(FrameAt(
          plant.t, {{std::tan(e) * std::cos(plant.angle), std::tan(e) * std::sin(plant.angle)}}));
    } else {
      c.OnFrame(FrameAt(plant.t, {}));
    }
  };
  Markers3DInput m3d;
  m3d.t_ns = 5 * kMs;
  m3d.markers.push_back({1, point, 5 * kMs});
  plant.Run(5 * kMs, frames);
  c.OnMarkers3D(m3d);
  plant.Run(600 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kSearch);
  EXPECT_GE(c.counters().searches, 1u);
  // Heading for the last 3D position, at no more than the sweep speed.
  EXPECT_GT(plant.angle, 0.1);
  seen_phase = true;
  plant.Run(1200 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kTrack);
  EXPECT_GE(c.counters().reacquisitions, 1u);
  EXPECT_NEAR(plant.angle, 0.6, 0.02);
  EXPECT_LE(plant.peak_accel, 25.0 + 1e-6);
}

TEST(Core, SearchWithoutAnyDataSweepsWithinLimitsThenHolds) {
  ControllerParams p;
  p.search_timeout_s = 2.0;
  DriveLimits d = Drive();
  d.soft_limit_min_rad = -0.3;
  d.soft_limit_max_rad = 0.3;
  MirrorController c(p, d, std::nullopt);
  Plant plant{c};
  double lo = 0.0, hi = 0.0;
  auto frames = [&] {
    lo = std::min(lo, plant.angle);
    hi = std::max(hi, plant.angle);
    if (plant.t % (5 * kMs) == 0) c.OnFrame(FrameAt(plant.t, {}));
  };
  plant.Run(1500 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kSearch);
  EXPECT_GT(hi - lo, 0.3);     // it sweeps
  EXPECT_GE(lo, -0.3 - 1e-3);  // within the soft limits
  EXPECT_LE(hi, 0.3 + 1e-3);
  plant.Run(2600 * kMs, frames);
  EXPECT_EQ(c.state().mode, Mode::kHold);  // search timed out
}

TEST(Core, BadInputIsCountedNotUsed) {
  MirrorController c({}, Drive(), std::nullopt);
  Plant plant{c};
  plant.Run(5 * kMs);
  c.OnFrame(FrameAt(5 * kMs, {{std::nan(""), 0.0}, {5.0, 0.0}}));
  EXPECT_EQ(c.counters().markers_rejected, 2u);
  c.OnEncoder(1, 2 * kMs, 0, false);  // from the past
  EXPECT_EQ(c.counters().encoder_rejected, 1u);
  Markers3DInput m3d;
  m3d.t_ns = 5 * kMs;
  m3d.markers.push_back({1, Eigen::Vector3d(std::nan(""), 0, 0), 5 * kMs});
  m3d.markers.push_back({400, Eigen::Vector3d(1, 0, 0), 5 * kMs});
  c.OnMarkers3D(m3d);
  EXPECT_EQ(c.counters().points3d_rejected, 2u);
  plant.Run(10 * kMs);
  EXPECT_TRUE(std::isfinite(c.state().commanded_velocity_rad_s));
}

TEST(Core, EncoderFaultStopsTheMirror) {
  ControllerParams p;
  p.start_mode = Mode::kHold;
  MirrorController c(p, Drive(), std::nullopt);
  c.OnEncoder(1, kMs, 0, true);
  const ServoOutput out = c.Update();
  EXPECT_EQ(c.state().mode, Mode::kFault);
  EXPECT_EQ(c.state().fault, FaultReason::kEncoderFault);
  EXPECT_EQ(out.velocity_rad_s, 0.0);
  const ServoOutput lost = c.EncoderLost();
  EXPECT_EQ(c.state().fault, FaultReason::kEncoderStale);
  EXPECT_EQ(lost.velocity_rad_s, 0.0);
}

TEST(Core, ParamsValidation) {
  ControllerParams p;
  std::string why;
  EXPECT_TRUE(p.IsValid(&why)) << why;
  p.track_gain_per_s = -1.0;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_NE(why.find("track_gain_per_s"), std::string::npos);
  DriveLimits d;
  d.soft_limit_min_rad = 1.0;
  d.soft_limit_max_rad = 0.0;
  EXPECT_FALSE(d.IsValid(&why));
}

}  // namespace
}  // namespace lvt::mirror_controller
