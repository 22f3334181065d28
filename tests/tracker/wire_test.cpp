// The tracker's sample conversions (tracker_wire.h), without a participant: a CameraFrame
// becomes the FrameInput the core takes (only MARKER_OK usable), and a Solution's Markers3D
// and RigidBodyPose samples survive the CDR codec Cyclone uses with every field in place.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "dds/cdr.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "tracker_wire.h"

namespace lvt::tracker {
namespace {

TEST(TrackerWire, FrameFromSampleKeepsOnlyMarkerOkUsable) {
  std::vector<lvt_CameraMarker> markers(3, lvt_CameraMarker{});
  markers[0].marker_id = 7;
  markers[0].status = lvt_MARKER_OK;
  markers[0].u_normalized = 0.125;
  markers[0].v_normalized = -0.25;
  markers[0].u_corrected_su = 999.0;  // SU are not what the core uses
  markers[0].intensity = 11;
  markers[0].t_sample_ns = 1'000'150;
  markers[1].marker_id = 8;
  markers[1].status = lvt_MARKER_SATURATED;
  markers[2].marker_id = 9;
  markers[2].status = lvt_MARKER_OUTSIDE_LUT;
  lvt_CameraFrame sample{};
  sample.unit_id = 2;
  sample.frame_seq = 41;
  sample.t_exposure_start_ns = 1'000'000;
  sample.t_exposure_end_ns = 1'003'200;
  sample.principal_distance_su = 7643.2;
  dds::BorrowSequence(sample.markers, std::span<lvt_CameraMarker>(markers));

  FrameInput f;
  f.markers.resize(10);  // left over from an earlier frame: replaced, not appended to
  FrameFromSample(sample, f);
  EXPECT_EQ(f.unit_id, 2);
  EXPECT_EQ(f.frame_seq, 41u);
  EXPECT_EQ(f.t_exposure_start_ns, 1'000'000);
  EXPECT_EQ(f.t_exposure_end_ns, 1'003'200);
  EXPECT_EQ(f.principal_distance_su, 7643.2);
  ASSERT_EQ(f.markers.size(), 3u);
  EXPECT_EQ(f.markers[0].marker_id, 7);
  EXPECT_TRUE(f.markers[0].usable);
  EXPECT_EQ(f.markers[0].normalized, Eigen::Vector2d(0.125, -0.25));
  EXPECT_EQ(f.markers[0].intensity, 11);
  EXPECT_EQ(f.markers[0].t_sample_ns, 1'000'150);
  EXPECT_FALSE(f.markers[1].usable);
  EXPECT_FALSE(f.markers[2].usable);
}

Solution MakeSolution() {
  Solution s;
  s.seq = 12;
  s.t_ns = 5'000'000'000;
  s.units_used = {1, 3};
  s.units_stale = {2};
  MarkerSolution a;
  a.marker_id = 4;
  a.position_m = {0.5, -1.25, 1.0};
  a.skew_normalized = 2e-4;
  a.rms_ray_distance_m = 1e-4;
  a.quality = kPointExtrapolated;
  a.t_sample_ns = 5'000'000'100;
  a.unit_ids = {1, 3};
  MarkerSolution b = a;
  b.marker_id = 5;
  b.quality = kPointHighSkew;
  b.unit_ids = {3};
  s.markers = {a, b};
  BodySolution wand;
  wand.name = "wand";
  wand.valid = true;
  wand.from_rays = true;
  wand.global_from_body.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  wand.global_from_body.translation = {0.1, 0.2, 0.3};
  wand.rms_residual_m = 0.002;
  wand.marker_ids = {4, 5};
  BodySolution unnamed = wand;
  unnamed.name = std::string(40, 'x');  // over the 32-character bound
  s.bodies = {wand, unnamed};
  return s;
}

TEST(TrackerWire, SolutionSurvivesTheWire) {
  const Solution s = MakeSolution();
  SolutionSamples samples;
  ToSamples(s, samples);

  std::vector<uint8_t> cdr;
  ASSERT_TRUE(dds::EncodeCdr(samples.markers(), cdr).ok());
  dds::DecodedSample<lvt_Markers3D> m;
  ASSERT_TRUE(m.Decode(cdr).ok());
  EXPECT_EQ(m.get().seq, 12u);
  EXPECT_EQ(m.get().t_ns, 5'000'000'000);
  EXPECT_EQ(m.get().t_published_ns, 0);  // stamped by the writer
  const auto used = dds::ViewSequence(m.get().units_used);
  EXPECT_EQ(std::vector<std::int32_t>(used.begin(), used.end()), (std::vector<std::int32_t>{1, 3}));
  ASSERT_EQ(m.get().units_stale._length, 1u);
  EXPECT_EQ(m.get().units_stale._buffer[0], 2);
  const auto markers = dds::ViewSequence(m.get().markers);
  ASSERT_EQ(markers.size(), 2u);
  EXPECT_EQ(markers[0].marker_id, 4);
  EXPECT_EQ(markers[0].quality, lvt_POINT_EXTRAPOLATED);
  EXPECT_EQ(markers[0].position_m[1], -1.25);
  EXPECT_EQ(markers[0].skew_normalized, 2e-4);
  EXPECT_EQ(markers[0].rms_ray_distance_m, 1e-4);
  EXPECT_EQ(markers[0].t_sample_ns, 5'000'000'100);
  EXPECT_EQ(markers[0].unit_ids._length, 2u);
  EXPECT_EQ(markers[1].quality, lvt_POINT_HIGH_SKEW);
  ASSERT_EQ(markers[1].unit_ids._length, 1u);
  EXPECT_EQ(markers[1].unit_ids._buffer[0], 3);

  // The body whose name does not fit is left out; the other is complete.
  ASSERT_EQ(samples.poses().size(), 1u);
  cdr.clear();
  ASSERT_TRUE(dds::EncodeCdr(samples.poses()[0], cdr).ok());
  dds::DecodedSample<lvt_RigidBodyPose> p;
  ASSERT_TRUE(p.Decode(cdr).ok());
  EXPECT_EQ(dds::GetString(p.get().body_name), "wand");
  EXPECT_EQ(p.get().seq, 12u);
  EXPECT_EQ(p.get().t_ns, 5'000'000'000);
  EXPECT_TRUE(p.get().valid);
  EXPECT_EQ(p.get().method, lvt_POSE_FROM_RAYS);
  EXPECT_EQ(p.get().rms_residual_m, 0.002);
  const geometry::RigidTransform back = GlobalFromBody(p.get());
  EXPECT_EQ(back.rotation, s.bodies[0].global_from_body.rotation);
  EXPECT_EQ(back.translation, s.bodies[0].global_from_body.translation);
  // Row after row on the wire: element 1 is rotation(0, 1).
  EXPECT_EQ(p.get().global_from_body_rotation[1], s.bodies[0].global_from_body.rotation(0, 1));
  const auto ids = dds::ViewSequence(p.get().marker_ids);
  EXPECT_EQ(std::vector<std::uint16_t>(ids.begin(), ids.end()), (std::vector<std::uint16_t>{4, 5}));
}

// One SolutionSamples serves every solution: a smaller one after a larger leaves nothing of
// the first behind.
TEST(TrackerWire, ReusedSamplesHoldOnlyTheNewestSolution) {
  SolutionSamples samples;
  ToSamples(MakeSolution(), samples);
  Solution empty;
  empty.seq = 13;
  ToSamples(empty, samples);
  EXPECT_EQ(samples.markers().seq, 13u);
  EXPECT_EQ(samples.markers().markers._length, 0u);
  EXPECT_EQ(samples.markers().units_used._length, 0u);
  EXPECT_TRUE(samples.poses().empty());
}

}  // namespace
}  // namespace lvt::tracker
