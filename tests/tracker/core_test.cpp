// Unit tests of TrackerCore on a known geometry (tests/tracker/synthetic.h): grouping,
// interpolation and extrapolation of mirror angles, stale units, calibration replacement,
// leave-one-out, rigid bodies from points and from rays, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "geometry/rotation.h"
#include "synthetic.h"
#include "tracker_core.h"

namespace lvt::tracker {
namespace {

using testing::CloudPoints;
using testing::EncoderSamples;
using testing::kFramePeriodNs;
using testing::MakeFrame;
using testing::SyntheticUnit;
using testing::TwoUnits;

std::vector<int> Ids(int n, int first = 0) {
  std::vector<int> ids;
  for (int i = 0; i < n; ++i) ids.push_back(first + i);
  return ids;
}

TrackerCore MakeCore(const std::vector<SyntheticUnit>& units,
                     TrackerOptions options = {},
                     std::vector<BodyDefinition> bodies = {}) {
  TrackerCore core(options, std::move(bodies));
  for (const SyntheticUnit& u : units) EXPECT_TRUE(core.SetCalibration(u.unit_id, u.model, 1));
  return core;
}

// Feeds one frame per unit starting at `start_ns` and the encoder samples up to `encoder_to_ns`.
void Feed(TrackerCore& core,
          const std::vector<SyntheticUnit>& units,
          std::uint64_t seq,
          std::int64_t start_ns,
          const std::vector<int>& ids,
          const std::vector<Eigen::Vector3d>& points,
          std::int64_t encoder_from_ns,
          std::int64_t encoder_to_ns) {
  for (const SyntheticUnit& u : units) {
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, encoder_from_ns, encoder_to_ns));
    core.AddFrame(MakeFrame(u, seq, start_ns, ids, points));
  }
}

double MaxError(const Solution& s, const std::vector<Eigen::Vector3d>& truth) {
  double worst = 0.0;
  for (const MarkerSolution& m : s.markers)
    worst = std::max(worst, (m.position_m - truth[static_cast<std::size_t>(m.marker_id)]).norm());
  return worst;
}

TEST(InterpolateAngle, LinearBetweenSamplesFlaggedOutside) {
  std::deque<std::pair<std::int64_t, double>> s = {{0, 0.0}, {1'000'000, 1.0}, {2'000'000, 3.0}};
  AngleEstimate a = InterpolateAngle(s, 500'000, 10'000'000);
  EXPECT_TRUE(a.available);
  EXPECT_FALSE(a.extrapolated);
  EXPECT_DOUBLE_EQ(a.encoder_angle_rad, 0.5);
  a = InterpolateAngle(s, 1'500'000, 10'000'000);
  EXPECT_DOUBLE_EQ(a.encoder_angle_rad, 2.0);
  a = InterpolateAngle(s, 2'000'000, 10'000'000);
  EXPECT_FALSE(a.extrapolated);
  EXPECT_DOUBLE_EQ(a.encoder_angle_rad, 3.0);
  a = InterpolateAngle(s, 2'500'000, 10'000'000);  // past the newest: last slope, flagged
  EXPECT_TRUE(a.available);
  EXPECT_TRUE(a.extrapolated);
  EXPECT_DOUBLE_EQ(a.encoder_angle_rad, 4.0);
  a = InterpolateAngle(s, -500'000, 10'000'000);
  EXPECT_TRUE(a.extrapolated);
  EXPECT_DOUBLE_EQ(a.encoder_angle_rad, -0.5);
  EXPECT_FALSE(InterpolateAngle(s, 20'000'000, 10'000'000).available);
  EXPECT_FALSE(InterpolateAngle({}, 0, 10'000'000).available);
}

TEST(TrackerCore, TriangulatesAtEachMarkersOwnMirrorAngle) {
  // 3 rad/s: the mirrors turn 0.3 mrad between consecutive LED pulses (6 mm at 4 m when the
  // view turns with the mirror), so a frame-wide angle would be visibly wrong.
  const auto units = TwoUnits(3.0);
  const auto points = CloudPoints(32);
  TrackerCore core = MakeCore(units);
  Feed(core, units, 1, 0, Ids(32), points, -10'000'000, 10'000'000);
  std::vector<Solution> out = core.Poll(4'000'000);
  ASSERT_EQ(out.size(), 1u);
  const Solution& s = out[0];
  EXPECT_FALSE(s.stats.forced);
  EXPECT_EQ(s.units_used, (std::vector<int>{1, 2}));
  ASSERT_EQ(s.markers.size(), 32u);
  EXPECT_LT(MaxError(s, points), 1e-6);
  for (const MarkerSolution& m : s.markers) {
    EXPECT_EQ(m.quality, kPointOk);
    EXPECT_LT(m.skew_normalized, 1e-6);
    EXPECT_EQ(m.unit_ids, (std::vector<int>{1, 2}));
  }
  // Mid-exposure time of the instant.
  EXPECT_EQ(s.t_ns, 32 * testing::kPulseNs / 2);

  // The same frames solved with one angle per frame (what ignoring the pulse times would do)
  // are off by millimetres: the test would notice a tracker that did that.
  auto frozen = units;
  for (auto& u : frozen) u.mirror.rate_rad_s = 0.0;
  TrackerCore wrong = MakeCore(frozen);
  for (std::size_t i = 0; i < units.size(); ++i) {
    wrong.AddMirrorSamples(units[i].unit_id, EncoderSamples(frozen[i], -10'000'000, 10'000'000));
    wrong.AddFrame(MakeFrame(units[i], 1, 0, Ids(32), points));
  }
  out = wrong.Poll(4'000'000);
  ASSERT_EQ(out.size(), 1u);
  double worst = 0.0;
  for (const MarkerSolution& m : out[0].markers)
    worst = std::max(worst, (m.position_m - points[static_cast<std::size_t>(m.marker_id)]).norm());
  EXPECT_GT(worst, 2e-3);
}

TEST(TrackerCore, GroupsByExposureTimeWithinTolerance) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  core.AddMirrorSamples(1, EncoderSamples(units[0], -10'000'000, 40'000'000));
  core.AddMirrorSamples(2, EncoderSamples(units[1], -10'000'000, 40'000'000));
  // Unit 2's camera runs 0.7 ms behind unit 1 and counts frames from 100: one instant each.
  core.AddFrame(MakeFrame(units[0], 1, 0, Ids(8), points));
  core.AddFrame(MakeFrame(units[1], 100, 700'000, Ids(8), points));
  core.AddFrame(MakeFrame(units[0], 2, kFramePeriodNs, Ids(8), points));
  core.AddFrame(MakeFrame(units[1], 101, kFramePeriodNs + 700'000, Ids(8), points));
  const std::vector<Solution> out = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 2u);
  for (const Solution& s : out) {
    EXPECT_EQ(s.units_used, (std::vector<int>{1, 2}));
    EXPECT_EQ(s.markers.size(), 8u);
  }
  EXPECT_LT(out[0].t_ns, out[1].t_ns);
  EXPECT_EQ(out[1].seq, out[0].seq + 1);
}

TEST(TrackerCore, GroupsByFrameSeqWhenConfigured) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerOptions options;
  options.grouping = GroupingMode::kFrameSeq;
  TrackerCore core = MakeCore(units, options);
  core.AddMirrorSamples(1, EncoderSamples(units[0], -10'000'000, 40'000'000));
  core.AddMirrorSamples(2, EncoderSamples(units[1], -10'000'000, 40'000'000));
  // 3 ms apart: beyond the time tolerance, but the same frame number.
  core.AddFrame(MakeFrame(units[0], 7, 0, Ids(8), points));
  core.AddFrame(MakeFrame(units[1], 7, 3'000'000, Ids(8), points));
  const std::vector<Solution> out = core.Poll(5'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1, 2}));

  // In time mode the same two frames are two instants of one unit each: no 3D point.
  TrackerCore by_time = MakeCore(units);
  by_time.AddMirrorSamples(1, EncoderSamples(units[0], -10'000'000, 40'000'000));
  by_time.AddMirrorSamples(2, EncoderSamples(units[1], -10'000'000, 40'000'000));
  by_time.AddFrame(MakeFrame(units[0], 7, 0, Ids(8), points));
  by_time.AddFrame(MakeFrame(units[1], 7, 3'000'000, Ids(8), points));
  const std::vector<Solution> split = by_time.Poll(10'000'000 + TrackerOptions{}.max_wait_wall_ns);
  ASSERT_EQ(split.size(), 2u);
  EXPECT_TRUE(split[0].markers.empty());
  EXPECT_EQ(split[0].stats.markers_single_ray, 8);
}

TEST(TrackerCore, WaitsForMirrorSamplesThenExtrapolatesWhenTheWaitExpires) {
  const auto units = TwoUnits(1.0);
  const auto points = CloudPoints(16);
  TrackerOptions options;
  options.max_wait_ns = 20'000'000;
  options.max_wait_wall_ns = 40'000'000;
  TrackerCore core = MakeCore(units, options);
  // Encoder samples only up to t = 1 ms; the markers pulse until 1.6 ms.
  Feed(core, units, 1, 0, Ids(16), points, -10'000'000, 1'000'000);
  EXPECT_TRUE(core.Poll(5'000'000).empty()) << "must wait for samples past the last marker";
  // More samples arrive: complete, interpolated, nothing flagged.
  for (const SyntheticUnit& u : units)
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, 2'000'000, 3'000'000));
  std::vector<Solution> out = core.Poll(5'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].stats.rays_extrapolated, 0);
  EXPECT_LT(MaxError(out[0], points), 1e-6);

  // Next frame, and every stream stops: no newer data ends the wait, so it is solved at the
  // clock's backstop, extrapolated (still accurate at constant speed), and flagged.
  Feed(core, units, 2, kFramePeriodNs, Ids(16), points, 4'000'000, 5'000'000);
  EXPECT_TRUE(core.Poll(kFramePeriodNs + 10'000'000).empty());
  EXPECT_TRUE(core.Poll(kFramePeriodNs + 1'600'000 + options.max_wait_ns).empty())
      << "data time has not moved: a paused pipeline must not force instants out";
  out = core.Poll(kFramePeriodNs + 1'600'000 + options.max_wait_wall_ns);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].stats.forced);
  EXPECT_EQ(out[0].stats.rays_extrapolated, 32);
  ASSERT_EQ(out[0].markers.size(), 16u);
  for (const MarkerSolution& m : out[0].markers) EXPECT_EQ(m.quality, kPointExtrapolated);
  EXPECT_LT(MaxError(out[0], points), 1e-6);
}

TEST(TrackerCore, StaleUnitIsNotWaitedForAndIsReported) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  Feed(core, units, 1, 0, Ids(8), points, -10'000'000, 30'000'000);
  ASSERT_EQ(core.Poll(1'000'000).size(), 1u);
  // Unit 2 goes silent: unit 1's frame waits for it.
  core.AddFrame(MakeFrame(units[0], 2, kFramePeriodNs, Ids(8), points));
  EXPECT_TRUE(core.Poll(kFramePeriodNs + 2'000'000).empty());
  core.SetUnitStale(2, true);
  std::vector<Solution> out = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1}));
  EXPECT_EQ(out[0].units_stale, (std::vector<int>{2}));
  EXPECT_TRUE(out[0].markers.empty());  // one unit: no depth
  EXPECT_EQ(out[0].stats.markers_single_ray, 8);
  // Back: it is waited for again and used.
  core.SetUnitStale(2, false);
  Feed(core, units, 3, 2 * kFramePeriodNs, Ids(8), points, 0, 0);
  out = core.Poll(2 * kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1, 2}));
  EXPECT_TRUE(out[0].units_stale.empty());
  EXPECT_EQ(out[0].markers.size(), 8u);
}

TEST(TrackerCore, ACalibratedUnitJoinsWhenItsFramesStart) {
  auto units = TwoUnits();
  SyntheticUnit third;
  third.unit_id = 3;
  third.model = testing::MakeUnit({1.5, 8.0, 0.8}, -Eigen::Vector3d::UnitY());
  third.mirror.angle0_rad = testing::AimAngle(third.model, {1.5, 4.0, 1.0});
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  // Calibrated (from its files at start) but its gateway is not running: not waited for.
  ASSERT_TRUE(core.SetCalibration(3, third.model, 1));
  Feed(core, units, 1, 0, Ids(8), points, -10'000'000, 30'000'000);
  std::vector<Solution> out = core.Poll(1'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].stats.forced);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1, 2}));
  // Its gateway starts: from the next instant on it is part of the solution.
  units.push_back(third);
  Feed(core, units, 2, kFramePeriodNs, Ids(8), points, -10'000'000, 30'000'000);
  out = core.Poll(kFramePeriodNs + 1'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(out[0].markers.size(), 8u);
  EXPECT_EQ(out[0].markers[0].unit_ids, (std::vector<int>{1, 2, 3}));
  EXPECT_LT(MaxError(out[0], points), 1e-6);
}

TEST(TrackerCore, MissingFrameOvertakenByNewerFrameIsNotWaitedFor) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  for (const SyntheticUnit& u : units)
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 30'000'000));
  core.AddFrame(MakeFrame(units[0], 1, 0, Ids(8), points));  // unit 2 lost frame 1
  core.AddFrame(MakeFrame(units[0], 2, kFramePeriodNs, Ids(8), points));
  core.AddFrame(MakeFrame(units[1], 2, kFramePeriodNs, Ids(8), points));
  const std::vector<Solution> out = core.Poll(kFramePeriodNs + 1'000'000);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].units_missing, (std::vector<int>{2}));
  EXPECT_EQ(out[1].units_used, (std::vector<int>{1, 2}));
}

// A loaded machine pauses the whole pipeline and then delivers a burst, one unit's frames
// before the other's: the clock has run far past every instant, but the data has not, so
// nothing is forced out and every instant gets both units.
TEST(TrackerCore, BurstAfterAPauseIsGroupedNotForcedOut) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  for (const SyntheticUnit& u : units)
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 60'000'000));
  for (const SyntheticUnit& u : units) core.AddFrame(MakeFrame(u, 0, 0, Ids(8), points));
  ASSERT_EQ(core.Poll(2'000'000).size(), 1u);      // both units live
  const std::int64_t late_clock_ns = 600'000'000;  // the pause
  for (int k = 1; k <= 5; ++k)
    core.AddFrame(MakeFrame(units[0], k, k * kFramePeriodNs, Ids(8), points));
  EXPECT_TRUE(core.Poll(late_clock_ns).empty()) << "unit 2's frames are still on their way";
  for (int k = 1; k <= 5; ++k)
    core.AddFrame(MakeFrame(units[1], k, k * kFramePeriodNs, Ids(8), points));
  const std::vector<Solution> out = core.Poll(late_clock_ns);
  ASSERT_EQ(out.size(), 5u);
  for (const Solution& solution : out) {
    EXPECT_EQ(solution.units_used, (std::vector<int>{1, 2}));
    EXPECT_FALSE(solution.stats.forced);
    EXPECT_EQ(solution.markers.size(), 8u);
  }
}

TEST(TrackerCore, NewCalibrationVersionReplacesTheOldAndBadOneIsRefused) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  auto wrong = units;
  wrong[1].model.x_om += Eigen::Vector3d(0.05, 0.0, 0.0);  // a 5 cm error in unit 2's mirror
  TrackerCore core = MakeCore(wrong);
  Feed(core, units, 1, 0, Ids(8), points, -10'000'000, 30'000'000);
  std::vector<Solution> out = core.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(MaxError(out[0], points), 5e-3);
  EXPECT_TRUE(core.SetCalibration(2, units[1].model, 2));
  EXPECT_EQ(core.calibration_version(2), 2u);
  calibration::UnitModel bad = units[1].model;
  bad.M_om(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(core.SetCalibration(2, bad, 3));
  bad = units[1].model;
  bad.M_cm *= 1.1;  // not orthonormal
  EXPECT_FALSE(core.SetCalibration(2, bad, 3));
  EXPECT_EQ(core.counters().calibrations_refused, 2u);
  EXPECT_EQ(core.calibration_version(2), 2u);
  Feed(core, units, 2, kFramePeriodNs, Ids(8), points, 0, 0);
  out = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_LT(MaxError(out[0], points), 1e-6);
  // Without a calibration a unit's frames are not used and the unit is listed stale.
  core.RemoveCalibration(2);
  Feed(core, units, 3, 2 * kFramePeriodNs, Ids(8), points, 0, 0);
  out = core.Poll(2 * kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].units_used, (std::vector<int>{1}));
  EXPECT_EQ(out[0].units_stale, (std::vector<int>{2}));
  EXPECT_EQ(core.counters().frames_uncalibrated, 1u);
}

TEST(TrackerCore, LeaveOneOutRejectsTheReflectedRay) {
  auto units = TwoUnits();
  SyntheticUnit third;
  third.unit_id = 3;
  third.model = testing::MakeUnit({1.5, 8.0, 0.8}, -Eigen::Vector3d::UnitY());
  third.mirror.angle0_rad = testing::AimAngle(third.model, {1.5, 4.0, 1.0});
  units.push_back(third);
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  for (const SyntheticUnit& u : units) {
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 30'000'000));
    FrameInput f = MakeFrame(u, 1, 0, Ids(8), points);
    // A floor reflection pulls marker 5's centroid by 40 SU in unit 2 (thesis 3.2).
    if (u.unit_id == 2)
      for (MarkerObservation& m : f.markers)
        if (m.marker_id == 5) m.normalized.y() += 40.0 / 7600.0;
    core.AddFrame(f);
  }
  const std::vector<Solution> out = core.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].markers.size(), 8u);
  EXPECT_EQ(out[0].stats.rays_rejected, 1);
  const MarkerSolution& m5 = out[0].markers[5];
  EXPECT_EQ(m5.marker_id, 5);
  EXPECT_EQ(m5.quality, kPointOk);
  EXPECT_EQ(m5.rays_rejected, 1);
  EXPECT_EQ(m5.unit_ids, (std::vector<int>{1, 3}));
  EXPECT_LT((m5.position_m - points[5]).norm(), 1e-6);

  // With two units the same error cannot be attributed: the point is flagged, not trusted.
  TrackerCore two = MakeCore({units[0], units[1]});
  for (int k = 0; k < 2; ++k) {
    const SyntheticUnit& u = units[static_cast<std::size_t>(k)];
    two.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 30'000'000));
    FrameInput f = MakeFrame(u, 1, 0, Ids(8), points);
    if (u.unit_id == 2)
      for (MarkerObservation& m : f.markers)
        if (m.marker_id == 5) m.normalized.y() += 40.0 / 7600.0;
    two.AddFrame(f);
  }
  const std::vector<Solution> flagged = two.Poll(2'000'000);
  ASSERT_EQ(flagged.size(), 1u);
  EXPECT_EQ(flagged[0].markers[5].quality, kPointHighSkew);
  EXPECT_EQ(flagged[0].stats.markers_high_skew, 1);
}

// A glossy surface below the markers (a table top at z = 0.3 m, in the field of both units):
// its reflections pull every centroid (3.2). With the survey set the tracker removes the bias
// and the points are exact; a correction it cannot trust is flagged, never published good.
TEST(TrackerCore, ReflectionModelRemovesTheCentroidBiasOrFlagsThePoint) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  photogrammetry::ReflectionModel room;
  photogrammetry::Surface table;
  table.name = "table";
  table.centre_m = {1.5, 4.0, 0.3};
  table.normal = Eigen::Vector3d::UnitZ();
  table.up = Eigen::Vector3d::UnitY();
  table.half_width_m = 3.0;
  table.half_height_m = 3.0;
  table.reflectance = 0.95;
  table.refractive_index = 1.5;
  room.reflectors.push_back(table);
  // The frames as the detectors report them: each centroid moved by its reflection's pull.
  auto feed = [&](TrackerCore& core) {
    int biased = 0;
    for (const SyntheticUnit& u : units) {
      core.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 30'000'000));
      FrameInput f = MakeFrame(u, 1, 0, Ids(8), points);
      for (MarkerObservation& m : f.markers) {
        const photogrammetry::CameraPose camera =
            calibration::VirtualCamera(u.model, u.mirror.At(m.t_sample_ns));
        const photogrammetry::CentroidBias b = photogrammetry::PredictCentroidBias(
            room, camera, points[static_cast<std::size_t>(m.marker_id)]);
        m.normalized += b.shift_normalized;
        if (b.shift_normalized.norm() > 10.0 / 7600.0) ++biased;
      }
      core.AddFrame(f);
    }
    return biased;
  };

  TrackerCore blind = MakeCore(units);
  ASSERT_GE(feed(blind), 4) << "the table's reflections must reach several images";
  std::vector<Solution> out = blind.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(MaxError(out[0], points), 5e-3) << "uncorrected, the bias moves the points";

  TrackerCore corrected = MakeCore(units);
  corrected.SetReflectionModel(room);
  feed(corrected);
  out = corrected.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].markers.size(), 8u);
  EXPECT_LT(MaxError(out[0], points), 1e-5);
  EXPECT_GT(out[0].stats.markers_reflection_corrected, 0);
  for (const MarkerSolution& m : out[0].markers) EXPECT_EQ(m.quality, kPointOk) << m.marker_id;

  // A correction that would move a point further than allowed is not trusted: the point is
  // the plain one, flagged, and counted.
  TrackerOptions strict;
  strict.max_reflection_shift_m = 1e-6;
  TrackerCore flagged = MakeCore(units, strict);
  flagged.SetReflectionModel(room);
  feed(flagged);
  out = flagged.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  const int uncorrected = out[0].stats.markers_reflection_uncorrected;
  EXPECT_EQ(out[0].stats.markers_reflection_corrected, 0);
  EXPECT_GT(uncorrected, 0);
  // Every one of them is flagged (as uncorrected, or as high skew where the plain rays miss
  // each other by more than the gate); the points no reflection reached stay good.
  int flags = 0, good = 0;
  for (const MarkerSolution& m : out[0].markers) {
    if (m.quality == kPointReflectionUncorrected) ++flags;
    if (m.quality == kPointOk) ++good;
  }
  EXPECT_GT(flags, 0);
  EXPECT_EQ(good, 8 - uncorrected);
}

TEST(TrackerCore, ReportedSkewIsTheGatedQuantity) {
  // Issue 10, item 4: a marker flagged POINT_HIGH_SKEW must report a skew above the gate and an
  // accepted one a skew at or below it (the gate once tested 2 d_i / r_i for the worst ray and
  // the report gave skew / mean range). Markers about 1 m from unit 1 and 3 m from unit 2,
  // both mirrors aimed at them, unit 2's images shifted by 0-60 SU in v.
  auto units = TwoUnits();
  const Eigen::Vector3d centre(0.3, 1.0, 1.0);
  for (SyntheticUnit& u : units) u.mirror.angle0_rad = testing::AimAngle(u.model, centre);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 24; ++k)
    points.push_back(centre + Eigen::Vector3d(0.008 * k - 0.1, 0.1 - 0.008 * k, 0.01 * (k % 5)));
  TrackerCore core = MakeCore(units);
  int flagged = 0, accepted = 0, inconsistent = 0;
  for (int shift = 0; shift <= 60; shift += 4) {
    const std::uint64_t seq = static_cast<std::uint64_t>(1 + shift);
    const std::int64_t start = static_cast<std::int64_t>(shift) * kFramePeriodNs;
    for (const SyntheticUnit& u : units) {
      core.AddMirrorSamples(u.unit_id, EncoderSamples(u, start - 10'000'000, start + 10'000'000));
      FrameInput f = MakeFrame(u, seq, start, Ids(24), points);
      if (u.unit_id == 2)
        for (MarkerObservation& m : f.markers) m.normalized.y() += shift / 7600.0;
      core.AddFrame(f);
    }
    for (const Solution& s : core.Poll(start + 4'000'000)) {
      for (const MarkerSolution& m : s.markers) {
        const bool over = m.skew_normalized > core.options().max_skew_normalized;
        if (m.quality == kPointHighSkew) {
          ++flagged;
          if (!over) ++inconsistent;
        } else {
          ++accepted;
          if (over) ++inconsistent;
        }
      }
    }
  }
  std::printf(
      "accepted %d, flagged %d, inconsistent with the gate %d\n", accepted, flagged, inconsistent);
  EXPECT_GT(flagged, 50);
  EXPECT_GT(accepted, 50);
  EXPECT_EQ(inconsistent, 0);
}

BodyDefinition Wand() {
  BodyDefinition b;
  b.name = "wand";
  b.marker_ids = {10, 11, 12, 13, 14};
  b.markers_m = {
      {0.0, 0.0, 0.0}, {0.15, 0.0, 0.0}, {0.0, 0.12, 0.0}, {0.0, 0.0, 0.1}, {0.1, 0.1, 0.05}};
  return b;
}

// The body's markers at `pose`, global frame.
std::vector<Eigen::Vector3d> Placed(const BodyDefinition& body,
                                    const geometry::RigidTransform& pose) {
  std::vector<Eigen::Vector3d> global;
  for (const Eigen::Vector3d& a : body.markers_m) global.push_back(pose.Apply(a));
  return global;
}

geometry::RigidTransform WandPose() {
  geometry::RigidTransform t;
  t.rotation = geometry::RotationFromVector(Eigen::Vector3d(0.3, -0.2, 0.5));
  t.translation = Eigen::Vector3d(1.4, 3.9, 1.1);
  return t;
}

TEST(TrackerCore, BodyFromPointsAndFromRays) {
  const auto units = TwoUnits();
  const BodyDefinition wand = Wand();
  const geometry::RigidTransform pose = WandPose();
  std::vector<Eigen::Vector3d> global;
  for (const Eigen::Vector3d& a : wand.markers_m) global.push_back(pose.Apply(a));
  TrackerCore core = MakeCore(units, {}, {wand});
  for (const SyntheticUnit& u : units)
    core.AddMirrorSamples(u.unit_id, EncoderSamples(u, -10'000'000, 30'000'000));
  // Instant 1: both units see every marker -> fit to points.
  for (const SyntheticUnit& u : units) core.AddFrame(MakeFrame(u, 1, 0, wand.marker_ids, global));
  // Instant 2: unit 1 sees markers 10, 11, 12, unit 2 sees 12, 13, 14: one marker
  // triangulated, the pose comes from the rays (appendix B, one shared marker).
  core.AddFrame(
      MakeFrame(units[0], 2, kFramePeriodNs, {10, 11, 12}, {global[0], global[1], global[2]}));
  core.AddFrame(
      MakeFrame(units[1], 2, kFramePeriodNs, {12, 13, 14}, {global[2], global[3], global[4]}));
  const std::vector<Solution> out = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 2u);
  ASSERT_EQ(out[0].bodies.size(), 1u);
  const BodySolution& a = out[0].bodies[0];
  EXPECT_TRUE(a.valid) << a.reason;
  EXPECT_FALSE(a.from_rays);
  EXPECT_EQ(a.marker_ids.size(), 5u);
  EXPECT_LT((a.global_from_body.translation - pose.translation).norm(), 1e-6);
  EXPECT_LT((a.global_from_body.rotation - pose.rotation).norm(), 1e-6);
  ASSERT_EQ(out[1].markers.size(), 1u);
  const BodySolution& b = out[1].bodies[0];
  EXPECT_TRUE(b.valid) << b.reason;
  EXPECT_TRUE(b.from_rays);
  EXPECT_LT((b.global_from_body.translation - pose.translation).norm(), 1e-5);
  EXPECT_LT((b.global_from_body.rotation - pose.rotation).norm(), 1e-5);
  EXPECT_LT(b.rms_residual_m, 1e-6);

  // Too little: two markers of one unit. Not valid, with a reason.
  core.AddFrame(MakeFrame(units[0], 3, 2 * kFramePeriodNs, {10, 11}, {global[0], global[1]}));
  core.AddFrame(MakeFrame(units[1], 3, 2 * kFramePeriodNs, {}, {}));
  const std::vector<Solution> none = core.Poll(2 * kFramePeriodNs + 2'000'000);
  ASSERT_EQ(none.size(), 1u);
  EXPECT_FALSE(none[0].bodies[0].valid);
  EXPECT_FALSE(none[0].bodies[0].reason.empty());
}

// A reflection moving one marker's image along the epipolar line in both units gives a point
// without skew, 3 cm off (thesis 3.2): the body's geometry finds it. It is flagged
// POINT_REJECTED_BY_BODY and counted, and the pose comes from the other four, exact.
TEST(TrackerCore, BodyLeavesOutTheMarkerItsGeometryContradicts) {
  const auto units = TwoUnits();
  const BodyDefinition wand = Wand();
  const geometry::RigidTransform pose = WandPose();
  std::vector<Eigen::Vector3d> seen = Placed(wand, pose);
  seen[3] += Eigen::Vector3d(0.0, 0.0, -0.03);
  TrackerCore core = MakeCore(units, {}, {wand});
  Feed(core, units, 1, 0, wand.marker_ids, seen, -10'000'000, 30'000'000);
  const std::vector<Solution> out = core.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  const BodySolution& b = out[0].bodies[0];
  EXPECT_TRUE(b.valid) << b.reason;
  EXPECT_EQ(b.marker_ids, (std::vector<int>{10, 11, 12, 14}));
  EXPECT_LT((b.global_from_body.translation - pose.translation).norm(), 1e-6);
  EXPECT_EQ(out[0].stats.markers_rejected_by_body, 1);
  for (const MarkerSolution& m : out[0].markers) {
    EXPECT_LT(m.skew_normalized, 1e-9);  // the skew gate cannot see it
    EXPECT_EQ(m.quality, m.marker_id == 13 ? kPointRejectedByBody : kPointOk) << m.marker_id;
  }

  // Two of five wrong the same way (one reflector, two markers): still found.
  seen[1] += Eigen::Vector3d(0.0, 0.0, -0.03);
  for (const SyntheticUnit& u : units) {
    core.AddFrame(MakeFrame(u, 2, kFramePeriodNs, wand.marker_ids, seen));
  }
  const std::vector<Solution> two = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(two.size(), 1u);
  EXPECT_TRUE(two[0].bodies[0].valid) << two[0].bodies[0].reason;
  EXPECT_EQ(two[0].bodies[0].marker_ids, (std::vector<int>{10, 12, 14}));
  EXPECT_EQ(two[0].stats.markers_rejected_by_body, 2);
}

TEST(TrackerCore, NearlyColinearBodyIsInvalidWithTheReason) {
  // Issue 10, item 8: a "stick" whose four markers are within 0.5 mm of a 0.3 m line fixes
  // no rotation about that line (conditioning ~3e-3). Neither route may publish a pose.
  const auto units = TwoUnits();
  BodyDefinition stick;
  stick.name = "stick";
  stick.marker_ids = {20, 21, 22, 23};
  stick.markers_m = {{0.0, 0.0, 0.0}, {0.1, 0.0005, 0.0}, {0.2, 0.0, 0.0005}, {0.3, 0.0, 0.0}};
  const geometry::RigidTransform pose = WandPose();
  TrackerCore core = MakeCore(units, {}, {stick});
  Feed(core, units, 1, 0, stick.marker_ids, Placed(stick, pose), -10'000'000, 30'000'000);
  const std::vector<Solution> out = core.Poll(2'000'000);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].markers.size(), 4u);
  ASSERT_EQ(out[0].bodies.size(), 1u);
  const BodySolution& b = out[0].bodies[0];
  std::printf("stick: valid %d, reason \"%s\"\n", b.valid ? 1 : 0, b.reason.c_str());
  EXPECT_FALSE(b.valid);
  EXPECT_NE(b.reason.find("point fit: markers nearly colinear"), std::string::npos) << b.reason;
  EXPECT_NE(b.reason.find("direct pose: markers nearly colinear"), std::string::npos) << b.reason;
}

TEST(TrackerCore, BadInputIsCountedNeverFatal) {
  const auto units = TwoUnits();
  const auto points = CloudPoints(8);
  TrackerCore core = MakeCore(units);
  core.AddMirrorSamples(0, {{0, 0.0}});
  core.AddMirrorSamples(1, {{5, std::numeric_limits<double>::quiet_NaN()}});
  Feed(core, units, 1, 0, Ids(8), points, -10'000'000, 30'000'000);
  core.AddMirrorSamples(1, {{-20'000'000, 0.0}});  // older than the newest
  FrameInput bad_unit = MakeFrame(units[0], 9, 0, Ids(8), points);
  bad_unit.unit_id = 0;
  core.AddFrame(bad_unit);
  FrameInput bad_time = MakeFrame(units[0], 9, 0, Ids(8), points);
  bad_time.t_exposure_end_ns = -1;
  core.AddFrame(bad_time);
  core.AddFrame(MakeFrame(units[0], 1, 0, Ids(8), points));  // same exposure again
  ASSERT_EQ(core.Poll(2'000'000).size(), 1u);
  FrameInput late = MakeFrame(units[1], 0, -kFramePeriodNs + 1, Ids(8), points);
  core.AddFrame(late);  // before the solved instant (and before unit 2's last frame)
  FrameInput f1 = MakeFrame(units[0], 2, kFramePeriodNs, Ids(8), points);
  f1.markers[0].marker_id = 200;
  f1.markers[1].normalized.x() = std::numeric_limits<double>::infinity();
  f1.markers[2].marker_id = f1.markers[3].marker_id;
  core.AddFrame(f1);
  core.AddFrame(MakeFrame(units[1], 2, kFramePeriodNs, Ids(8), points));
  const std::vector<Solution> out = core.Poll(kFramePeriodNs + 2'000'000);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].markers.size(), 5u);  // 8 minus the three bad ones of unit 1
  const InputCounters& c = core.counters();
  EXPECT_EQ(c.mirror_samples_bad_unit, 1u);
  EXPECT_EQ(c.mirror_samples_non_finite, 1u);
  EXPECT_EQ(c.mirror_samples_non_monotonic, 1u);
  EXPECT_EQ(c.frames_bad_unit, 1u);
  EXPECT_EQ(c.frames_bad_time, 1u);
  EXPECT_EQ(c.frames_non_monotonic, 2u);
  EXPECT_EQ(c.markers_bad_id, 1u);
  EXPECT_EQ(c.markers_non_finite, 1u);
  EXPECT_EQ(c.markers_duplicate, 1u);
  EXPECT_EQ(c.bad_input(), 10u);
}

TEST(TrackerOptions, IsValidNamesTheKey) {
  TrackerOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.min_rays = 1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("min_rays"), std::string::npos);
}

}  // namespace
}  // namespace lvt::tracker
