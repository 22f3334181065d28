// DDS between real processes on loopback (issue 2 acceptance): keyed exchange, DEADLINE miss,
// TRANSIENT_LOCAL late joiner, liveliness loss after SIGKILL. The publisher is the
// lvt_dds_fixture program; this process is the reader. Domains 10-13.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include "child_process.h"
#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "fixture_samples.h"

namespace lvt::dds {
namespace {

using namespace std::chrono_literals;
using runtime::Subprocess;
using test::FixturePath;

std::string DomainArg(int d) { return "domain=" + std::to_string(d); }

TEST(DdsProcesses, KeyedCameraFramesArriveCompleteAndInOrder) {
  constexpr int kDomain = 10;
  constexpr int kCount = 20;
  Participant participant(kDomain);
  Topic<lvt_CameraFrame> topic(participant);
  QosOptions q;
  q.rate_hz = 100.0;
  Reader<lvt_CameraFrame> reader(participant, topic, q);
  // A second reader takes the same frames as raw CDR, as the recorder does.
  QosOptions lossless;
  lossless.keep_all = true;
  Reader<lvt_CameraFrame> raw_reader(participant, topic, lossless);
  Subprocess writer({FixturePath(),
                     "frames",
                     DomainArg(kDomain),
                     "units=1,2,3",
                     "count=" + std::to_string(kCount),
                     "rate_hz=100",
                     "linger_s=0"});
  ASSERT_TRUE(writer.started());
  ASSERT_TRUE(writer.WaitForLine("MATCHED", 20s)) << writer.output();

  std::map<int32_t, std::vector<uint64_t>> seqs;
  std::map<int32_t, dds_instance_handle_t> instance;
  int received = 0;
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (received < 3 * kCount && std::chrono::steady_clock::now() < until) {
    reader.WaitForData(100ms);
    for (const auto& s : reader.Take()) {
      if (!s.valid()) continue;
      ++received;
      const lvt_CameraFrame& f = s.data;
      seqs[f.unit_id].push_back(f.frame_seq);
      // One instance per unit: the same handle for every frame of a unit.
      auto [it, fresh] = instance.emplace(f.unit_id, s.info.instance_handle);
      EXPECT_EQ(it->second, s.info.instance_handle);
      // Every field as the writer must have filled it.
      std::vector<lvt_CameraMarker> expected;
      lvt_CameraFrame e{};
      test::MakeFrame(f.unit_id, f.frame_seq, expected, e);
      EXPECT_EQ(f.t_exposure_start_ns, e.t_exposure_start_ns);
      EXPECT_EQ(f.t_exposure_end_ns, e.t_exposure_end_ns);
      ASSERT_EQ(f.markers._length, expected.size());
      for (size_t k = 0; k < expected.size(); ++k) {
        const auto& m = f.markers._buffer[k];
        EXPECT_EQ(m.marker_id, expected[k].marker_id);
        EXPECT_EQ(m.u_raw_su, expected[k].u_raw_su);
        EXPECT_EQ(m.v_corrected_su, expected[k].v_corrected_su);
        EXPECT_EQ(m.t_sample_ns, expected[k].t_sample_ns);
      }
    }
  }
  EXPECT_EQ(received, 3 * kCount);
  ASSERT_EQ(seqs.size(), 3u);
  for (const auto& [unit, list] : seqs) {
    ASSERT_EQ(list.size(), static_cast<size_t>(kCount)) << "unit " << unit;
    for (int i = 0; i < kCount; ++i)
      EXPECT_EQ(list[static_cast<size_t>(i)], static_cast<uint64_t>(i));
  }
  EXPECT_EQ(instance.size(), 3u);
  EXPECT_NE(instance[1], instance[2]);

  // The raw bytes from the other process equal the local encoding of the expected frame.
  std::vector<RawSample> raw;
  const auto raw_until = std::chrono::steady_clock::now() + 10s;
  while (raw.size() < 3u * kCount && std::chrono::steady_clock::now() < raw_until) {
    raw_reader.WaitForData(50ms);
    ASSERT_TRUE(raw_reader.TakeRaw(raw).ok());
  }
  ASSERT_EQ(raw.size(), 3u * kCount);
  for (const RawSample& r : raw) {
    ASSERT_TRUE(r.valid());
    DecodedSample<lvt_CameraFrame> decoded;
    ASSERT_TRUE(decoded.Decode(r.cdr).ok());
    std::vector<lvt_CameraMarker> expected;
    lvt_CameraFrame e{};
    test::MakeFrame(decoded.get().unit_id, decoded.get().frame_seq, expected, e);
    std::vector<uint8_t> local;
    ASSERT_TRUE(EncodeCdr(e, local).ok());
    EXPECT_EQ(r.cdr, local);
  }
  EXPECT_TRUE(writer.WaitForLine("DONE", 20s));
  auto status = writer.Wait(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(*status == 0);
}

TEST(DdsProcesses, DeadlineMissReportedWithinTwoPeriodsAndCounted) {
  constexpr int kDomain = 11;
  // A slow rate keeps the two-period bound meaningful on a loaded 2-core CI machine, where
  // listener wake-up jitter of tens of ms was observed: period 200 ms, deadline 300 ms.
  constexpr double kRateHz = 5.0;
  constexpr int64_t kPeriodNs = 200'000'000;
  constexpr int kFrames = 8;
  Participant participant(kDomain);
  Topic<lvt_CameraFrame> topic(participant);
  QosOptions q;
  q.rate_hz = kRateHz;
  auto counters = std::make_shared<EventCounters>();
  std::mutex mutex;
  std::vector<int64_t> miss_times_ns;
  EventOptions events;
  events.counters = counters;
  events.on_event = [&](const Event& e) {
    if (e.kind == EventKind::kDeadlineMissed) {
      std::lock_guard lock(mutex);
      miss_times_ns.push_back(dds_time());
    }
  };
  Reader<lvt_CameraFrame> reader(participant, topic, q, events);
  Subprocess writer({FixturePath(),
                     "frames",
                     DomainArg(kDomain),
                     "units=4",
                     "count=" + std::to_string(kFrames),
                     "rate_hz=5",
                     "linger_s=5"});
  ASSERT_TRUE(writer.WaitForLine("MATCHED", 20s)) << writer.output();

  // Read until the writer says it stopped; remember when the last frame was written.
  int64_t last_source_ns = 0;
  int received = 0;
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (received < kFrames && std::chrono::steady_clock::now() < until) {
    reader.WaitForData(50ms);
    for (const auto& s : reader.Take()) {
      if (!s.valid()) continue;
      ++received;
      last_source_ns = s.info.source_timestamp;
    }
  }
  ASSERT_EQ(received, kFrames);
  const uint64_t misses_while_running = counters->deadline_missed.load();
  size_t first_after = 0;
  {
    std::lock_guard lock(mutex);
    first_after = miss_times_ns.size();
  }
  // The writer is alive but silent: the next miss must come within two periods of the last
  // write (deadline = 1.5 periods), and misses keep being counted once per period.
  std::this_thread::sleep_for(std::chrono::nanoseconds(5 * kPeriodNs));
  std::lock_guard lock(mutex);
  ASSERT_GT(miss_times_ns.size(), first_after) << "no deadline miss after the writer stopped";
  const int64_t first_miss_ns = miss_times_ns[first_after];
  std::cout << "[measured] first deadline miss " << (first_miss_ns - last_source_ns) / 1e6
            << " ms after the last frame (period 200 ms, deadline 300 ms)\n";
  EXPECT_LE(first_miss_ns - last_source_ns, 2 * kPeriodNs)
      << "first miss " << (first_miss_ns - last_source_ns) / 1e6 << " ms after the last frame";
  EXPECT_GE(first_miss_ns - last_source_ns, kPeriodNs) << "miss before the deadline elapsed";
  EXPECT_GE(counters->deadline_missed.load(), misses_while_running + 2);
  writer.Signal(SIGTERM);
}

TEST(DdsProcesses, TransientLocalCalibrationReachesLateReader) {
  constexpr int kDomain = 12;
  Subprocess writer(
      {FixturePath(), "calibration", DomainArg(kDomain), "unit=2", "version=7", "linger_s=30"});
  ASSERT_TRUE(writer.WaitForLine("WRITTEN", 20s)) << writer.output();
  // Only now does the reader exist.
  Participant participant(kDomain);
  Topic<lvt_UnitCalibration> topic(participant);
  Reader<lvt_UnitCalibration> reader(participant, topic);
  ASSERT_TRUE(reader.WaitForData(20s)) << "late reader got no durable sample";
  auto samples = reader.Take();
  ASSERT_EQ(samples.size(), 1u);
  const lvt_UnitCalibration& c = samples[0].data;
  test::CalibrationStorage storage;
  lvt_UnitCalibration e{};
  test::MakeCalibration(2, 7, storage, e);
  EXPECT_EQ(c.unit_id, 2);
  EXPECT_EQ(c.version, 7u);
  EXPECT_EQ(GetString(c.internal_calibration_file), "calib/unit-internal.json");
  ASSERT_EQ(c.correction_u_su._length, 51u * 51u);
  ASSERT_EQ(c.correction_v_su._length, 51u * 51u);
  for (size_t i = 0; i < storage.du.size(); ++i) {
    ASSERT_EQ(c.correction_u_su._buffer[i], storage.du[i]) << i;
    ASSERT_EQ(c.correction_v_su._buffer[i], storage.dv[i]) << i;
  }
  for (int i = 0; i < 9; ++i)
    EXPECT_EQ(c.mirror_from_global_rotation[i], e.mirror_from_global_rotation[i]);
  EXPECT_EQ(c.gamma_rad, e.gamma_rad);
  ASSERT_EQ(c.encoder_harmonics._length, 2u);
  EXPECT_EQ(c.encoder_harmonics._buffer[0].sin_rad, -2e-5);
  writer.Signal(SIGTERM);
  auto status = writer.Wait(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(*status == 0);
}

TEST(DdsProcesses, SigkilledWriterSeenLostWithinLease) {
  constexpr int kDomain = 13;
  constexpr double kLeaseS = 0.5;
  Participant participant(kDomain);
  Topic<lvt_MirrorState> topic(participant);
  auto counters = std::make_shared<EventCounters>();
  std::atomic<int64_t> lost_at_ns{0};
  EventOptions events;
  events.counters = counters;
  events.on_event = [&](const Event& e) {
    if (e.kind == EventKind::kLivelinessChanged && e.not_alive_count_change > 0) {
      int64_t zero = 0;
      lost_at_ns.compare_exchange_strong(zero, dds_time());
    }
  };
  Reader<lvt_MirrorState> reader(participant, topic, QosOptions{}, events);
  Subprocess writer(
      {FixturePath(), "alive", DomainArg(kDomain), "unit=3", "lease_s=0.5", "rate_hz=50"});
  ASSERT_TRUE(writer.WaitForLine("WRITING", 20s)) << writer.output();
  ASSERT_TRUE(reader.WaitForData(20s));
  ASSERT_GT(reader.Take().size(), 0u);
  EXPECT_EQ(counters->liveliness_lost.load(), 0u);

  const int64_t killed_at_ns = dds_time();
  writer.Signal(SIGKILL);
  ASSERT_TRUE(writer.Wait(5s).has_value());
  const auto until = std::chrono::steady_clock::now() + 10s;
  while (lost_at_ns.load() == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_NE(lost_at_ns.load(), 0) << "writer never seen lost";
  const double seen_after_s = static_cast<double>(lost_at_ns.load() - killed_at_ns) * 1e-9;
  // Lost at (last liveliness assertion + lease) <= kill time + lease; allow for the
  // lease-expiry check's own granularity on a loaded machine.
  std::cout << "[measured] SIGKILLed writer seen lost " << seen_after_s
            << " s after the kill (lease " << kLeaseS << " s)\n";
  EXPECT_LE(seen_after_s, kLeaseS + 0.25) << "seen lost " << seen_after_s << " s after SIGKILL";
  EXPECT_EQ(counters->liveliness_lost.load(), 1u);
  // Its instance is NOT_ALIVE_NO_WRITERS (the writer did not dispose: autodispose off).
  bool saw_no_writers = false;
  for (const auto& s : reader.Read()) {
    if (s.data.unit_id == 3 && s.info.instance_state == DDS_IST_NOT_ALIVE_NO_WRITERS)
      saw_no_writers = true;
  }
  EXPECT_TRUE(saw_no_writers);
}

}  // namespace
}  // namespace lvt::dds
