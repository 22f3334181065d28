// camera_gateway_core without DDS: the per-marker correction against an independent
// computation (a table holding a known bilinear field, which the thesis' shape functions
// (4.2.1) reproduce exactly, so the expected value is the field itself), the statuses and
// their precedence, the input checks with every reject reason, the staleness monitor and
// the replay driver.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "frame_correction.h"
#include "frame_recording.h"
#include "raw_frame.h"
#include "recording/recording_writer.h"
#include "replay_driver.h"
#include "staleness.h"

namespace lvt::camera_gateway {
namespace {

using photogrammetry::InternalCorrectionTable;

// du = a + b u + c v + e u v (and dv likewise): bilinear in (u, v), so bilinear
// interpolation between nodes is exact everywhere inside a valid square.
struct Field {
  double a, b, c, e;
  double operator()(double u, double v) const { return a + b * u + c * v + e * u * v; }
};
const Field kDu{1.5, 1.0e-3, -2.0e-3, 4.0e-7};
const Field kDv{-2.0, -5.0e-4, 1.5e-3, -3.0e-7};

InternalCorrectionTable FieldTable() {
  InternalCorrectionTable table;
  for (int iv = 0; iv < InternalCorrectionTable::kNodesPerAxis; ++iv) {
    for (int iu = 0; iu < InternalCorrectionTable::kNodesPerAxis; ++iu) {
      const double u = InternalCorrectionTable::NodePositionSu(iu);
      const double v = InternalCorrectionTable::NodePositionSu(iv);
      const bool valid = iu >= 2 && iu <= 48 && iv >= 2 && iv <= 48;  // outer two rings invalid
      table.SetNode(iu, iv, {kDu(u, v), kDv(u, v)}, valid);
    }
  }
  return table;
}

UnitCorrection FieldCorrection() {
  UnitCorrection c;
  c.version = 3;
  c.intrinsics.principal_distance_su = 7600.0;
  c.intrinsics.principal_point_su = {2040.0, 2056.0};
  c.table = FieldTable();
  return c;
}

RawMarkerSample Detected(int id, int u, int v, int intensity, std::int64_t t) {
  return {static_cast<std::uint16_t>(id),
          static_cast<std::uint16_t>(u),
          static_cast<std::uint16_t>(v),
          static_cast<std::uint8_t>(intensity),
          true,
          t};
}

TEST(CorrectMarker, MatchesTheKnownFieldInsideTheValidTable) {
  const UnitCorrection c = FieldCorrection();
  const Thresholds thresholds;
  std::mt19937 rng(7);
  // The valid squares span nodes 2..48: 185 .. 3911 SU.
  std::uniform_int_distribution<int> coordinate(186, 3910);
  for (int trial = 0; trial < 2000; ++trial) {
    const int u = coordinate(rng);
    const int v = coordinate(rng);
    const CorrectedMarker m = CorrectMarker(Detected(5, u, v, 9, 100), c, thresholds);
    ASSERT_EQ(m.status, MarkerStatus::kOk) << u << ", " << v;
    const double ubar = u - 2040.0 + kDu(u, v);  // eq. 2.4 chain: ubar = u - u_p + du
    const double vbar = v - 2056.0 + kDv(u, v);
    EXPECT_NEAR(m.u_corrected_su, ubar, 1e-9);
    EXPECT_NEAR(m.v_corrected_su, vbar, 1e-9);
    EXPECT_NEAR(m.u_normalized, ubar / 7600.0, 1e-12);  // u' = ubar / d
    EXPECT_NEAR(m.v_normalized, vbar / 7600.0, 1e-12);
    EXPECT_EQ(m.u_raw_su, u);
    EXPECT_EQ(m.v_raw_su, v);
    EXPECT_EQ(m.intensity, 9);
    EXPECT_EQ(m.t_sample_ns, 100);
  }
}

TEST(CorrectMarker, MidpointOfASquareIsTheMeanOfItsCorners) {
  // A random (non-bilinear) table: at a square's centre the four shape functions are 1/4.
  InternalCorrectionTable table;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> value(-10.0, 10.0);
  for (int iv = 2; iv <= 48; ++iv) {
    for (int iu = 2; iu <= 48; ++iu) table.SetNode(iu, iv, {value(rng), value(rng)}, true);
  }
  UnitCorrection c = FieldCorrection();
  c.table = table;
  for (int iu = 2; iu < 48; iu += 7) {
    for (int iv = 2; iv < 48; iv += 5) {
      // Node spacing 81 SU is odd, so the centre is half-way; use the nearest integer pair
      // and the corresponding exact bilinear weights instead.
      const int u = static_cast<int>(InternalCorrectionTable::NodePositionSu(iu)) + 40;
      const int v = static_cast<int>(InternalCorrectionTable::NodePositionSu(iv)) + 40;
      const double r = 40.0 / 81.0, s = 40.0 / 81.0;
      const auto node = [&](int du, int dv) { return table.NodeCorrection(iu + du, iv + dv); };
      const Eigen::Vector2d expected = (1 - r) * (1 - s) * node(0, 0) + r * (1 - s) * node(1, 0) +
                                       (1 - r) * s * node(0, 1) + r * s * node(1, 1);
      const CorrectedMarker m = CorrectMarker(Detected(1, u, v, 9, 0), c, {});
      ASSERT_EQ(m.status, MarkerStatus::kOk);
      EXPECT_NEAR(m.u_corrected_su, u - 2040.0 + expected.x(), 1e-9);
      EXPECT_NEAR(m.v_corrected_su, v - 2056.0 + expected.y(), 1e-9);
    }
  }
}

TEST(CorrectMarker, InvalidBorderIsOutsideLut) {
  const UnitCorrection c = FieldCorrection();
  // 23 SU border outside the grid, the two invalid outer rings, and both far sides.
  for (const auto& [u, v] : std::vector<std::pair<int, int>>{{10, 2000},
                                                             {2000, 10},
                                                             {100, 2000},
                                                             {2000, 150},
                                                             {4000, 2000},
                                                             {2000, 4090},
                                                             {4095, 4095},
                                                             {0, 0}}) {
    const CorrectedMarker m = CorrectMarker(Detected(2, u, v, 9, 0), c, {});
    EXPECT_EQ(m.status, MarkerStatus::kOutsideLut) << u << ", " << v;
    EXPECT_TRUE(std::isnan(m.u_corrected_su));
    EXPECT_TRUE(std::isnan(m.v_normalized));
    EXPECT_EQ(m.u_raw_su, u);
  }
  // An interior node marked invalid by a calibration makes its four squares unusable.
  UnitCorrection holed = c;
  holed.table.SetNode(25, 25, {0.0, 0.0}, false);
  const int node = static_cast<int>(InternalCorrectionTable::NodePositionSu(25));
  EXPECT_EQ(CorrectMarker(Detected(2, node - 30, node + 30, 9, 0), holed, {}).status,
            MarkerStatus::kOutsideLut);
  EXPECT_EQ(CorrectMarker(Detected(2, node - 30, node + 30, 9, 0), c, {}).status,
            MarkerStatus::kOk);
}

TEST(CorrectMarker, StatusesAndTheirPrecedence) {
  const UnitCorrection c = FieldCorrection();
  const Thresholds t{.min_intensity = 4, .saturation_level = 14};
  RawMarkerSample hidden = Detected(3, 2000, 2000, 9, 0);
  hidden.detected = false;
  const CorrectedMarker not_seen = CorrectMarker(hidden, c, t);
  EXPECT_EQ(not_seen.status, MarkerStatus::kNotSeen);
  EXPECT_TRUE(std::isnan(not_seen.u_corrected_su));

  const CorrectedMarker low = CorrectMarker(Detected(3, 2000, 2000, 3, 0), c, t);
  EXPECT_EQ(low.status, MarkerStatus::kLowIntensity);
  EXPECT_NEAR(low.u_corrected_su, 2000 - 2040.0 + kDu(2000, 2000), 1e-9);  // still corrected
  EXPECT_EQ(CorrectMarker(Detected(3, 2000, 2000, 4, 0), c, t).status, MarkerStatus::kOk);
  EXPECT_EQ(CorrectMarker(Detected(3, 2000, 2000, 13, 0), c, t).status, MarkerStatus::kOk);
  const CorrectedMarker saturated = CorrectMarker(Detected(3, 2000, 2000, 14, 0), c, t);
  EXPECT_EQ(saturated.status, MarkerStatus::kSaturated);
  EXPECT_FALSE(std::isnan(saturated.v_normalized));
  // Outside the table wins over intensity: there is nothing to correct.
  EXPECT_EQ(CorrectMarker(Detected(3, 50, 2000, 15, 0), c, t).status, MarkerStatus::kOutsideLut);
  EXPECT_EQ(CorrectMarker(Detected(3, 50, 2000, 1, 0), c, t).status, MarkerStatus::kOutsideLut);
  // The defaults use every reading the detector reports.
  for (int i = 1; i <= 15; ++i) {
    EXPECT_EQ(CorrectMarker(Detected(3, 2000, 2000, i, 0), c, {}).status, MarkerStatus::kOk) << i;
  }
}

TEST(CorrectMarker, UncorrectedUsesTheNominalIntrinsicsAndTheThesisBorder) {
  const UnitCorrection c = UnitCorrection::Uncorrected(7643.2);
  EXPECT_FALSE(c.corrected());
  const CorrectedMarker m = CorrectMarker(Detected(1, 3000, 1000, 8, 0), c, {});
  ASSERT_EQ(m.status, MarkerStatus::kOk);
  EXPECT_DOUBLE_EQ(m.u_corrected_su, 3000.0 - 2048.0);
  EXPECT_DOUBLE_EQ(m.v_corrected_su, 1000.0 - 2048.0);
  EXPECT_DOUBLE_EQ(m.u_normalized, 952.0 / 7643.2);
  EXPECT_EQ(CorrectMarker(Detected(1, 100, 1000, 8, 0), c, {}).status, MarkerStatus::kOutsideLut);
}

RawFrame GoodFrame(std::uint64_t seq, std::uint64_t source = 9) {
  RawFrame f;
  f.unit_id = 1;
  f.frame_seq = seq;
  f.source_id = source;
  f.t_exposure_start_ns = 1'000'000'000 + static_cast<std::int64_t>(seq) * 5'000'000;
  for (int i = 0; i < 4; ++i) {
    RawMarkerSample m =
        Detected(i + 1, 1000 + 100 * i, 2000, 9, f.t_exposure_start_ns + 50'000 + 100'000 * i);
    m.detected = i != 2;
    f.markers.push_back(m);
  }
  f.t_exposure_end_ns = f.t_exposure_start_ns + 400'000;
  return f;
}

TEST(CorrectFrame, CopiesTheFrameAndCountsStatuses) {
  const UnitCorrection c = FieldCorrection();
  RawFrame raw = GoodFrame(17);
  raw.markers[3].u_su = 60;  // outside the table
  CorrectedFrame out;
  CorrectFrame(raw, c, {}, out);
  EXPECT_EQ(out.unit_id, 1);
  EXPECT_EQ(out.frame_seq, 17u);
  EXPECT_EQ(out.t_exposure_start_ns, raw.t_exposure_start_ns);
  EXPECT_EQ(out.t_exposure_end_ns, raw.t_exposure_end_ns);
  EXPECT_EQ(out.internal_calibration_version, 3u);
  EXPECT_DOUBLE_EQ(out.principal_distance_su, 7600.0);
  ASSERT_EQ(out.markers.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(out.markers[i].marker_id, raw.markers[i].marker_id);
    EXPECT_EQ(out.markers[i].t_sample_ns, raw.markers[i].t_sample_ns);
  }
  EXPECT_EQ(out.status_counts[static_cast<int>(MarkerStatus::kOk)], 2);
  EXPECT_EQ(out.status_counts[static_cast<int>(MarkerStatus::kNotSeen)], 1);
  EXPECT_EQ(out.status_counts[static_cast<int>(MarkerStatus::kOutsideLut)], 1);
}

TEST(InputChecker, EveryRejectReasonAndNothingElseLost) {
  InputChecker checker(1);
  ASSERT_TRUE(checker.Check(GoodFrame(10)).ok());
  const auto expect_reject = [&](RawFrame f, InputReject reason, const std::string& detail) {
    const InputCheck check = checker.Check(f);
    EXPECT_EQ(check.reason, reason) << ToString(reason);
    EXPECT_NE(check.detail.find(detail), std::string::npos) << check.detail;
  };
  RawFrame f = GoodFrame(11);
  f.unit_id = 2;
  expect_reject(f, InputReject::kWrongUnit, "unit_id = 2");
  f = GoodFrame(11);
  f.markers.resize(129);
  expect_reject(f, InputReject::kTooManyMarkers, "129 markers");
  f = GoodFrame(11);
  f.markers[1].marker_id = 128;
  expect_reject(f, InputReject::kMarkerIdOutOfRange, "markers[1].marker_id = 128");
  f = GoodFrame(11);
  f.markers[3].marker_id = 1;
  expect_reject(f, InputReject::kDuplicateMarker, "markers[3].marker_id = 1");
  f = GoodFrame(11);
  f.markers[1].u_su = 4096;
  expect_reject(f, InputReject::kCoordinateOutOfRange, "markers[1].u_su = 4096");
  f = GoodFrame(11);
  f.markers[0].v_su = 65535;
  expect_reject(f, InputReject::kCoordinateOutOfRange, "markers[0].v_su = 65535");
  f = GoodFrame(11);
  f.markers[2].u_su = 9999;  // not detected: u means nothing and is not checked
  EXPECT_TRUE(InputChecker(1).Check(f).ok());
  f = GoodFrame(11);
  f.markers[0].intensity = 16;
  expect_reject(f, InputReject::kIntensityOutOfRange, "markers[0].intensity = 16");
  f = GoodFrame(11);
  f.t_exposure_end_ns = f.t_exposure_start_ns - 1;
  expect_reject(f, InputReject::kExposureInverted, "t_exposure_end_ns");
  f = GoodFrame(11);
  f.markers[2].t_sample_ns = f.markers[1].t_sample_ns;
  expect_reject(f, InputReject::kSampleTimeNotIncreasing, "markers[2].t_sample_ns");
  f = GoodFrame(11);
  f.markers[3].t_sample_ns = f.t_exposure_end_ns + 1;
  expect_reject(f, InputReject::kSampleTimeOutsideExposure, "markers[3].t_sample_ns");
  expect_reject(GoodFrame(10), InputReject::kFrameSeqNotIncreasing, "frame_seq 10 after 10");
  expect_reject(GoodFrame(3), InputReject::kFrameSeqNotIncreasing, "frame_seq 3 after 10");
  // A corrupt counter (2^64 - 1; accepted at 40abead, after which every later frame was
  // refused as "not increasing") is refused itself.
  expect_reject(GoodFrame(std::numeric_limits<std::uint64_t>::max()),
                InputReject::kFrameSeqJump,
                "frame_seq 18446744073709551615 after 10");
  // None of the refused frames moved the reference: 11 follows 10 without a gap.
  EXPECT_TRUE(checker.Check(GoodFrame(11)).ok());
  EXPECT_EQ(checker.frames_missing(), 0u);
  EXPECT_TRUE(checker.Check(GoodFrame(15)).ok());
  EXPECT_EQ(checker.frames_missing(), 3u);
  // A new source (a restarted virtual lab) starts its own sequence.
  EXPECT_TRUE(checker.Check(GoodFrame(0, 42)).ok());
  EXPECT_TRUE(checker.Check(GoodFrame(1, 42)).ok());
  EXPECT_EQ(checker.Check(GoodFrame(1, 42)).reason, InputReject::kFrameSeqNotIncreasing);
  EXPECT_EQ(checker.frames_missing(), 3u);
  // An empty frame (no marker addressed) is valid.
  RawFrame empty = GoodFrame(2, 42);
  empty.markers.clear();
  EXPECT_TRUE(checker.Check(empty).ok());
}

TEST(StalenessMonitor, FirstMissAfterTheDeadlineThenOnePerPeriod) {
  StalenessMonitor monitor(7'500'000, 5'000'000);  // 200 Hz: 1.5 periods, then 1 period
  EXPECT_EQ(monitor.Poll(1'000'000'000), 0u);      // nothing before the first frame
  monitor.OnFrame(0);
  EXPECT_EQ(monitor.Poll(7'499'999), 0u);
  EXPECT_FALSE(monitor.stale());
  EXPECT_EQ(monitor.Poll(7'500'000), 1u);
  EXPECT_TRUE(monitor.stale());
  EXPECT_EQ(monitor.Poll(12'499'999), 0u);
  EXPECT_EQ(monitor.Poll(22'500'000), 3u);  // 12.5, 17.5, 22.5 ms
  EXPECT_EQ(monitor.total(), 4u);
  monitor.OnFrame(23'000'000);
  EXPECT_FALSE(monitor.stale());
  EXPECT_EQ(monitor.Poll(30'000'000), 0u);
  EXPECT_EQ(monitor.Poll(30'500'000), 1u);
}

using testing_support::EncodeCameraRaw;

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::path(::testing::TempDir()) / name;
}

// A recording replays as its CameraRaw frames of this unit, in order, with their recorded
// contents; other units are passed over (counted, not bad); every message that does not
// decode and every frame of a unit the lab lacks is counted and named by its own message
// index (at 40abead only the last of a batch was kept), the rest kept.
TEST(ReplayDriver, ReadsARecordingsCameraRawAndNamesEveryBadMessage) {
  RawFrame other = GoodFrame(2), stranger = GoodFrame(3);
  other.unit_id = 2;
  stranger.unit_id = 9;
  std::vector<std::vector<std::uint8_t>> messages = {
      EncodeCameraRaw(GoodFrame(1)), EncodeCameraRaw(other), EncodeCameraRaw(stranger)};
  for (int k = 0; k < 12; ++k) messages.push_back(testing_support::UndecodableCameraRaw());
  messages.push_back(EncodeCameraRaw(GoodFrame(5)));
  const std::filesystem::path path = TempPath("replay_recording.mcap");
  testing_support::WriteFrameRecording(path, messages);

  ReplayDriver driver(path, {.unit_id = 1, .realtime = false, .lab_unit_ids = {1, 2}});
  ASSERT_TRUE(driver.open_status().ok) << driver.open_status().ToString();
  std::vector<RawFrame> frames;
  while (!driver.finished()) driver.Poll(std::chrono::milliseconds(10), frames);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].frame_seq, 1u);
  EXPECT_EQ(frames[1].frame_seq, 5u);
  const RawFrame want = GoodFrame(5);
  ASSERT_EQ(frames[1].markers.size(), want.markers.size());
  EXPECT_EQ(frames[1].markers[1].u_su, want.markers[1].u_su);
  EXPECT_EQ(frames[1].markers[1].t_sample_ns, want.markers[1].t_sample_ns);
  EXPECT_EQ(frames[1].t_exposure_end_ns, want.t_exposure_end_ns);
  EXPECT_EQ(driver.Origin(frames[1]), path.string() + ": CameraRaw message 16");
  EXPECT_EQ(driver.frames_other_units(), 1u);
  EXPECT_EQ(driver.bad_input(), 13u);  // unit 9, and the 12 messages that do not decode
  const std::vector<std::string> bad = driver.TakeBadInputMessages();
  ASSERT_EQ(bad.size(), 13u);
  EXPECT_EQ(bad[0],
            path.string() + ": CameraRaw message 3: unit_id 9 is not a [[unit]] of the lab config");
  for (int k = 0; k < 12; ++k) {
    EXPECT_EQ(bad[1 + k],
              path.string() + ": CameraRaw message " + std::to_string(4 + k) +
                  ": does not decode (damaged or not a CameraRaw sample)");
  }
  EXPECT_TRUE(driver.TakeBadInputMessages().empty());  // each reported once
}

TEST(ReplayDriver, AsFastAsPossibleHandsOverBatches) {
  std::vector<std::vector<std::uint8_t>> messages;
  for (std::uint64_t k = 1; k <= 3; ++k) messages.push_back(EncodeCameraRaw(GoodFrame(k)));
  const std::filesystem::path path = TempPath("replay_fast.mcap");
  testing_support::WriteFrameRecording(path, messages);
  ReplayDriver driver(path, {.unit_id = 1, .realtime = false, .max_batch = 2});
  ASSERT_TRUE(driver.open_status().ok) << driver.open_status().ToString();
  std::vector<RawFrame> frames;
  EXPECT_EQ(driver.Poll(std::chrono::milliseconds(10), frames), 2u);  // batch limit
  EXPECT_EQ(driver.Poll(std::chrono::milliseconds(10), frames), 1u);
  EXPECT_EQ(driver.Poll(std::chrono::milliseconds(10), frames), 0u);
  EXPECT_TRUE(driver.finished());
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].frame_seq, 3u);
  EXPECT_EQ(frames[2].markers.size(), 4u);
  EXPECT_EQ(driver.bad_input(), 0u);
}

TEST(ReplayDriver, OriginalTimingWaitsOutTheRecordedGaps) {
  std::vector<std::vector<std::uint8_t>> messages;
  for (std::uint64_t k = 0; k < 4; ++k) {
    RawFrame f = GoodFrame(k);
    f.t_exposure_start_ns =
        1'000'000'000 + static_cast<std::int64_t>(k) * 30'000'000;  // 30 ms apart
    f.t_exposure_end_ns = f.t_exposure_start_ns + 400'000;
    for (std::size_t i = 0; i < f.markers.size(); ++i) {
      f.markers[i].t_sample_ns =
          f.t_exposure_start_ns + 50'000 + 100'000 * static_cast<std::int64_t>(i);
    }
    messages.push_back(EncodeCameraRaw(f));
  }
  const std::filesystem::path path = TempPath("replay_timed.mcap");
  testing_support::WriteFrameRecording(path, messages);
  ReplayDriver driver(path, {.unit_id = 1, .realtime = true});
  std::vector<RawFrame> frames;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::chrono::steady_clock::duration> arrivals;
  while (!driver.finished() &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(10)) {
    const std::size_t before = frames.size();
    driver.Poll(std::chrono::milliseconds(5), frames);
    for (std::size_t i = before; i < frames.size(); ++i)
      arrivals.push_back(std::chrono::steady_clock::now() - start);
  }
  ASSERT_EQ(frames.size(), 4u);
  // A lower bound only (never a speed limit): frame k is not handed over before k * 30 ms.
  for (std::size_t k = 1; k < arrivals.size(); ++k) {
    EXPECT_GE(arrivals[k], std::chrono::milliseconds(30 * static_cast<int>(k))) << k;
  }
}

// A file the driver cannot replay is refused at open, naming the file and what to do, and the
// driver is finished at once.
TEST(ReplayDriver, RefusesWhatIsNotARecordingWithCameraRaw) {
  const auto refused = [](const std::filesystem::path& path) {
    ReplayDriver driver(path, {.unit_id = 1});
    EXPECT_FALSE(driver.open_status().ok);
    EXPECT_TRUE(driver.finished());
    std::vector<RawFrame> frames;
    EXPECT_EQ(driver.Poll(std::chrono::milliseconds(1), frames), 0u);
    return driver.open_status().ToString();
  };
  EXPECT_EQ(refused("/nonexistent/replay.mcap"), "/nonexistent/replay.mcap: no such file");

  const std::filesystem::path json = TempPath("replay_old.jsonl");
  std::ofstream(json) << "{\"format\":\"lvt-raw-frame-log\",\"version\":1}\n";
  EXPECT_NE(refused(json).find("not an MCAP recording"), std::string::npos) << refused(json);

  const std::filesystem::path no_raw = TempPath("replay_no_raw.mcap");
  mcap::Status status;
  auto writer = recording::RecordingWriter::Open(
      no_raw, {}, {*recording::ChannelForTopic("Markers3D")}, {}, "", &status);
  ASSERT_NE(writer, nullptr) << status.message;
  ASSERT_TRUE(writer->Close({}).ok);
  EXPECT_NE(refused(no_raw).find("no CameraRaw channel"), std::string::npos) << refused(no_raw);
}

}  // namespace
}  // namespace lvt::camera_gateway
