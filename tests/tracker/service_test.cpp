// lvt-tracker between processes (issue 6, test c), domain 90: the test writes a small lab
// config and the units' LVT calibration files, starts the tracker, and plays the camera
// gateways and mirror controllers itself with frames synthesised from a known geometry
// (tests/tracker/synthetic.h). It checks the Markers3D and RigidBodyPose it gets back; that a
// unit whose frames stop is reported stale within two frame periods and rejoins when they
// resume; and that a new UnitCalibration version is taken without restart while a bad one is
// refused.
#include <gtest/gtest.h>

#include <limits>
#include <regex>
#include <thread>

#include "../runtime/process_util.h"
#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "io/unit_calibration.h"
#include "synthetic.h"
#include "wire/unit_calibration.h"

namespace lvt::tracker {
namespace {

using namespace std::chrono_literals;
using testing::SyntheticUnit;

constexpr int kDomain = 90;
constexpr double kFrameRateHz = 10.0;  // slow enough that "two periods" survives a loaded host
constexpr std::int64_t kPeriodNs = 100'000'000;

std::int64_t Now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

io::LvtUnitCalibrationFile FileOf(int unit_id, const calibration::UnitModel& m) {
  io::LvtUnitCalibrationFile f;
  f.unit_id = unit_id;
  f.model = m;
  f.verdict = "good";
  f.principal_distance_su = 7600.0;
  f.num_observations = 100;
  return f;
}

std::string LabToml() {
  std::string t = R"([lab]
name = "tracker-test"
dds_domain = 90
)";
  for (int id = 1; id <= 2; ++id) {
    t += "\n[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
         "\"\nframe_rate_hz = 10.0\nencoder_rate_hz = 1000.0\nlvt_calibration = \"unit" +
         std::to_string(id) + "-lvt.json\"\n" + R"([unit.mirror_drive]
max_speed_rad_s = 12.566
max_accel_rad_s2 = 25.0
soft_limit_min_rad = -3.1
soft_limit_max_rad = 3.1
encoder_counts_per_rev = 655360
)";
  }
  t += R"(
[[body]]
name = "wand"
marker_ids = [1, 2, 3, 4]
markers_m = [[0.0, 0.0, 0.0], [0.15, 0.0, 0.0], [0.0, 0.12, 0.0], [0.05, 0.05, 0.1]]

[services.tracker]
# Over half a frame period (as 20 ms is at 200 Hz), so the instant pending when a unit stops
# is still waiting when its deadline fires and carries the stale flag.
max_wait_ms = 80.0
summary_period_s = 1.0
)";
  return t;
}

// The tracker stamps a solution when it writes it: after its frames were written (this
// harness writes them at the exposure start, under 3 ms before the instant's mid-exposure
// t_ns) and before it was received.
bool Stamped(std::int64_t t_ns, std::int64_t published_ns, std::int64_t received_ns) {
  return published_ns >= t_ns - 3'000'000 && published_ns <= received_ns;
}

struct Received {
  std::int64_t rx_ns = 0;
  std::int64_t t_ns = 0, published_ns = 0;  // the instant's exposure; the tracker's write
  std::uint64_t seq = 0;
  std::vector<int> used, stale;
  std::vector<std::pair<int, Eigen::Vector3d>> markers;
  std::vector<int> qualities;
};

class Harness {
 public:
  Harness()
      : participant_(kDomain),
        frame_topic_(participant_),
        mirror_topic_(participant_),
        calibration_topic_(participant_),
        markers_topic_(participant_),
        pose_topic_(participant_),
        frame_writer_(participant_, frame_topic_, dds::QosOptions{.rate_hz = kFrameRateHz}),
        mirror_writer_(participant_, mirror_topic_, dds::QosOptions{.rate_hz = kFrameRateHz}),
        calibration_writer_(participant_, calibration_topic_),
        markers_reader_(participant_, markers_topic_),
        pose_reader_(participant_, pose_topic_) {}

  void PublishUnit(const SyntheticUnit& u,
                   std::uint64_t seq,
                   std::int64_t start_ns,
                   const std::vector<Eigen::Vector3d>& points) {
    // Encoder samples from the previous state up to past the frame's last pulse, as a mirror
    // controller at the frame rate would send them.
    std::int64_t& from = last_encoder_[u.unit_id];
    if (from == 0) from = start_ns - 50'000'000;
    const std::int64_t to = start_ns + 3'000'000;  // past the last pulse on the 1 ms grid
    // In states of at most MAX_ENCODER_SAMPLES, as a controller at >= 16 Hz would send them.
    std::vector<lvt_MirrorAngleSample> samples;
    for (const auto& [t, a] : testing::EncoderSamples(u, from + 1, to)) {
      samples.push_back({t, a});
      if (samples.size() == 64 || t + testing::kEncoderPeriodNs > to) {
        lvt_MirrorState state{};
        state.unit_id = u.unit_id;
        state.seq = ++mirror_seq_;
        state.t_ns = samples.back().t_ns;
        state.encoder_angle_rad = samples.back().encoder_angle_rad;
        state.mode = lvt_MIRROR_HOLD;
        dds::BorrowSequence(state.samples, std::span<lvt_MirrorAngleSample>(samples));
        ASSERT_TRUE(mirror_writer_.Write(state).ok());
        from = samples.back().t_ns;
        samples.clear();
      }
    }

    std::vector<int> ids;
    for (std::size_t i = 0; i < points.size(); ++i)
      ids.push_back(static_cast<int>(i) + 1);  // ids 1..
    const FrameInput f = testing::MakeFrame(u, seq, start_ns, ids, points);
    std::vector<lvt_CameraMarker> markers;
    for (const MarkerObservation& m : f.markers) {
      lvt_CameraMarker c{};
      c.marker_id = static_cast<std::uint16_t>(m.marker_id);
      c.status = lvt_MARKER_OK;
      c.intensity = 15;
      c.u_normalized = m.normalized.x();
      c.v_normalized = m.normalized.y();
      c.u_corrected_su = m.normalized.x() * 7600.0;
      c.v_corrected_su = m.normalized.y() * 7600.0;
      c.t_sample_ns = m.t_sample_ns;
      markers.push_back(c);
    }
    lvt_CameraFrame frame{};
    frame.unit_id = u.unit_id;
    frame.frame_seq = seq;
    frame.t_exposure_start_ns = f.t_exposure_start_ns;
    frame.t_exposure_end_ns = f.t_exposure_end_ns;
    frame.principal_distance_su = 7600.0;
    dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
    ASSERT_TRUE(frame_writer_.Write(frame).ok());
  }

  // A frame with one marker at `normalized` in both axes (for bad-input checks).
  void PublishRaw(int unit_id, std::uint64_t seq, std::int64_t start_ns, double normalized) {
    lvt_CameraMarker c{};
    c.marker_id = 1;
    c.status = lvt_MARKER_OK;
    c.u_normalized = normalized;
    c.v_normalized = normalized;
    c.t_sample_ns = start_ns;
    lvt_CameraFrame frame{};
    frame.unit_id = unit_id;
    frame.frame_seq = seq;
    frame.t_exposure_start_ns = start_ns;
    frame.t_exposure_end_ns = start_ns + 100'000;
    frame.principal_distance_su = 7600.0;
    dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(&c, 1));
    ASSERT_TRUE(frame_writer_.Write(frame).ok());
  }

  void PublishCalibration(const wire::UnitCalibrationData& data) {
    wire::UnitCalibrationSample sample;
    std::string error;
    ASSERT_TRUE(wire::ToSample(data, sample, error)) << error;
    ASSERT_TRUE(calibration_writer_.Write(sample.sample()).ok());
  }

  std::vector<Received> Take() {
    std::vector<Received> out;
    for (const auto& s : markers_reader_.Take(64)) {
      if (!s.valid()) continue;
      Received r;
      r.rx_ns = Now();
      r.t_ns = s.data.t_ns;
      r.published_ns = s.data.t_published_ns;
      r.seq = s.data.seq;
      for (std::int32_t u : dds::ViewSequence(s.data.units_used)) r.used.push_back(u);
      for (std::int32_t u : dds::ViewSequence(s.data.units_stale)) r.stale.push_back(u);
      for (const lvt_Marker3D& m : dds::ViewSequence(s.data.markers)) {
        r.markers.emplace_back(m.marker_id,
                               Eigen::Vector3d(m.position_m[0], m.position_m[1], m.position_m[2]));
        r.qualities.push_back(m.quality);
      }
      out.push_back(std::move(r));
    }
    return out;
  }

  int TakePoses(const geometry::RigidTransform& truth, int* valid_close) {
    int n = 0;
    for (const auto& s : pose_reader_.Take(64)) {
      if (!s.valid()) continue;
      ++n;
      if (!s.data.valid || dds::GetString(s.data.body_name) != "wand") continue;
      const Eigen::Vector3d t(s.data.global_from_body_translation_m[0],
                              s.data.global_from_body_translation_m[1],
                              s.data.global_from_body_translation_m[2]);
      const bool stamped = Stamped(s.data.t_ns, s.data.t_published_ns, Now());
      if ((t - truth.translation).norm() < 1e-4 && s.data.method == lvt_POSE_FROM_POINTS && stamped)
        ++*valid_close;
    }
    return n;
  }

  const dds::Reader<lvt_Markers3D>& markers_reader() const { return markers_reader_; }

 private:
  dds::Participant participant_;
  dds::Topic<lvt_CameraFrame> frame_topic_;
  dds::Topic<lvt_MirrorState> mirror_topic_;
  dds::Topic<lvt_UnitCalibration> calibration_topic_;
  dds::Topic<lvt_Markers3D> markers_topic_;
  dds::Topic<lvt_RigidBodyPose> pose_topic_;
  dds::Writer<lvt_CameraFrame> frame_writer_;
  dds::Writer<lvt_MirrorState> mirror_writer_;
  dds::Writer<lvt_UnitCalibration> calibration_writer_;
  dds::Reader<lvt_Markers3D> markers_reader_;
  dds::Reader<lvt_RigidBodyPose> pose_reader_;
  std::map<int, std::int64_t> last_encoder_;
  std::uint64_t mirror_seq_ = 0;
};

double MaxError(const Received& r, const std::vector<Eigen::Vector3d>& truth) {
  double worst = 0.0;
  for (const auto& [id, p] : r.markers)
    worst = std::max(worst, (p - truth[static_cast<std::size_t>(id - 1)]).norm());
  return worst;
}

bool Has(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

TEST(TrackerService, TracksUnitsComingAndGoingAndTakesNewCalibrations) {
  test::ScratchDir dir("tracker-service");
  std::vector<SyntheticUnit> units = testing::TwoUnits(0.05);
  for (const SyntheticUnit& u : units)
    ASSERT_TRUE(
        io::WriteLvtUnitCalibration(FileOf(u.unit_id, u.model),
                                    dir.path() / ("unit" + std::to_string(u.unit_id) + "-lvt.json"))
            .ok);
  const std::filesystem::path lab = dir.Write("lab.toml", LabToml());
  // The wand at a known pose; its markers are the points.
  geometry::RigidTransform wand;
  wand.translation = Eigen::Vector3d(1.45, 4.05, 1.0);
  const std::vector<Eigen::Vector3d> body = {
      {0.0, 0.0, 0.0}, {0.15, 0.0, 0.0}, {0.0, 0.12, 0.0}, {0.05, 0.05, 0.1}};
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3d& a : body) points.push_back(wand.Apply(a));
  for (const Eigen::Vector3d& p : testing::CloudPoints(12)) points.push_back(p);

  Harness h;
  test::Child tracker({(test::BinaryDir() / "bin" / "lvt-tracker").string(),
                       "--config",
                       lab.string(),
                       "--domain",
                       std::to_string(kDomain)});
  ASSERT_TRUE(tracker.WaitForOutput(std::regex("calibration version 1 from .*unit2-lvt.json"), 20s))
      << tracker.output();
  ASSERT_TRUE(h.markers_reader().WaitForWriters(1, 20s).ok()) << tracker.output();
  std::this_thread::sleep_for(500ms);  // let the tracker's readers match ours

  const std::int64_t t0 = Now();
  for (SyntheticUnit& u : units) u.mirror.t0_ns = t0;
  std::uint64_t seq = 0;
  std::int64_t next = t0;
  std::vector<Received> got;
  int poses = 0, poses_close = 0;
  auto run_frames = [&](int n, const std::vector<int>& publishing) {
    for (int k = 0; k < n; ++k) {
      while (Now() < next) std::this_thread::sleep_for(1ms);
      ++seq;
      for (const SyntheticUnit& u : units)
        if (Has(publishing, u.unit_id)) h.PublishUnit(u, seq, next, points);
      const std::int64_t until = next + kPeriodNs;
      while (Now() < until - 2'000'000) {
        for (Received& r : h.Take()) got.push_back(std::move(r));
        poses += h.TakePoses(wand, &poses_close);
        std::this_thread::sleep_for(1ms);
      }
      next = until;
    }
  };

  // 1. Both units: every instant has both, every marker within 0.1 mm, the wand from points.
  run_frames(10, {1, 2});
  ASSERT_GE(got.size(), 8u) << tracker.output();
  int good = 0;
  for (const Received& r : got) {
    const bool stamped = Stamped(r.t_ns, r.published_ns, r.rx_ns);
    if (r.used == std::vector<int>{1, 2} && r.markers.size() == points.size() &&
        MaxError(r, points) < 1e-4 && stamped)
      ++good;
  }
  EXPECT_GE(good, 8) << tracker.output();
  EXPECT_GE(poses_close, 8);

  // Bad input on the wire: a frame (with a NaN marker) of a unit the lab does not have. It is
  // counted and logged; the tracker goes on (the steps below).
  h.PublishRaw(7, 1000, Now(), std::numeric_limits<double>::quiet_NaN());
  ASSERT_TRUE(
      tracker.WaitForOutput(std::regex("bad input \\(unknown_unit\\): CameraFrame for unit 7"), 5s))
      << tracker.output();

  // 2. Unit 2 stops: stale within two frame periods of its last frame, unit 1 goes on alone.
  const std::int64_t last_unit2 = next - kPeriodNs;
  got.clear();
  run_frames(6, {1});
  std::int64_t stale_rx = 0;
  for (const Received& r : got)
    if (stale_rx == 0 && Has(r.stale, 2)) stale_rx = r.rx_ns;
  ASSERT_NE(stale_rx, 0) << tracker.output();
  const double stale_after_periods = static_cast<double>(stale_rx - last_unit2) / kPeriodNs;
  std::printf("unit 2 reported stale %.2f frame periods after its last frame\n",
              stale_after_periods);
  EXPECT_LE(stale_after_periods, 2.0);
  EXPECT_TRUE(tracker.WaitForOutput(std::regex("unit 2 stale"), 5s));
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.back().used, std::vector<int>{1});
  EXPECT_TRUE(got.back().markers.empty());  // one unit: no depth

  // 3. Unit 2 resumes: it rejoins.
  got.clear();
  run_frames(5, {1, 2});
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.back().used, (std::vector<int>{1, 2}));
  EXPECT_FALSE(Has(got.back().stale, 2));
  EXPECT_LT(MaxError(got.back(), points), 1e-4);
  // A spell long enough to be logged is closed in the log with its length.
  EXPECT_TRUE(tracker.WaitForOutput(std::regex("unit 2 back after [0-9.]+ s: frames again"), 5s));

  // 4. Unit 2's mirror is moved 5 cm and recalibrated: version 2 is published and, from then
  // on, its frames come from the new geometry. Only a tracker that took version 2 is accurate.
  wire::LoadedUnitCalibration v =
      wire::LoadUnitCalibrationFiles(2, "", (dir.path() / "unit2-lvt.json").string());
  ASSERT_TRUE(v.ok) << v.error;
  SyntheticUnit moved = units[1];
  moved.model.x_om += Eigen::Vector3d(0.05, 0.0, 0.0);
  v.data.version = 2;
  v.data.lvt = FileOf(2, moved.model);
  // No internal file here (the frames are already normalised); the wire still needs d.
  v.data.internal.principal_distance_su = 7600.0;
  h.PublishCalibration(v.data);
  ASSERT_TRUE(tracker.WaitForOutput(std::regex("unit 2: calibration version 2 in use"), 10s))
      << tracker.output();
  units[1] = moved;
  got.clear();
  run_frames(5, {1, 2});
  ASSERT_FALSE(got.empty());
  EXPECT_LT(MaxError(got.back(), points), 1e-4);
  EXPECT_EQ(got.back().markers.size(), points.size());

  // 5. A bad version 3 (M_om not a rotation) is refused; version 2 stays in use.
  {
    wire::UnitCalibrationData broken = v.data;
    broken.version = 3;
    broken.lvt.model.M_om(0, 0) = 3.0;
    h.PublishCalibration(broken);
  }
  ASSERT_TRUE(tracker.WaitForOutput(std::regex("version 3 refused.*keeping version 2"), 10s))
      << tracker.output();
  got.clear();
  run_frames(3, {1, 2});
  ASSERT_FALSE(got.empty());
  EXPECT_LT(MaxError(got.back(), points), 1e-4);

  // 6. A unit the lab config does not list joins by its calibration alone (adding a unit to a
  // running lab: docs/operations.md "Adding a unit"): its frames are unknown input until its
  // UnitCalibration arrives, then part of every solution.
  SyntheticUnit third = units[0];
  third.unit_id = 3;
  third.model.x_om += Eigen::Vector3d(0.0, 0.04, 0.02);
  units.push_back(third);
  run_frames(2, {1, 2, 3});
  ASSERT_TRUE(
      tracker.WaitForOutput(std::regex("bad input \\(unknown_unit\\): CameraFrame for unit 3"), 5s))
      << tracker.output();
  {
    wire::UnitCalibrationData joining = v.data;
    joining.unit_id = 3;
    joining.version = 1;
    joining.lvt = FileOf(3, third.model);
    h.PublishCalibration(joining);
  }
  ASSERT_TRUE(tracker.WaitForOutput(std::regex("unit 3 joined with calibration version 1"), 10s))
      << tracker.output();
  got.clear();
  run_frames(5, {1, 2, 3});
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.back().used, (std::vector<int>{1, 2, 3}));
  EXPECT_LT(MaxError(got.back(), points), 1e-4);
  EXPECT_EQ(got.back().markers.size(), points.size());

  tracker.Signal(SIGTERM);
  const auto status = tracker.Wait(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << tracker.output();
  std::printf("%s\n",
              tracker.output()
                  .substr(tracker.output().size() > 3000 ? tracker.output().size() - 3000 : 0)
                  .c_str());
}

}  // namespace
}  // namespace lvt::tracker
