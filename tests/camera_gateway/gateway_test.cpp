// The Gateway on DDS in one process (domain 81, loopback profile), fed by a scripted driver:
// published CameraFrame content against the raw input, bad input refused and counted without
// losing the good frames around it, a newer UnitCalibration replacing the table without a
// restart, a bad or older one refused/ignored and counted, and input staleness counted once
// the frames stop.
#include "gateway.h"

#include <gtest/gtest.h>
#include <prometheus/registry.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <sstream>
#include <thread>

#include "dds/sample_util.h"
#include "runtime/service.h"
#include "wire/unit_calibration.h"

namespace lvt::camera_gateway {
namespace {

using namespace std::chrono_literals;
constexpr int kDomain = 81;

class ScriptedDriver : public CameraDriver {
 public:
  explicit ScriptedDriver(std::deque<RawFrame>* queue) : queue_(queue) {}
  std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) override {
    if (queue_->empty()) {
      std::this_thread::sleep_for(timeout);
      return 0;
    }
    std::size_t n = 0;
    while (!queue_->empty()) {
      frames.push_back(std::move(queue_->front()));
      queue_->pop_front();
      ++n;
    }
    return n;
  }
  std::string Describe() const override { return "scripted"; }

 private:
  std::deque<RawFrame>* queue_;
};

RawFrame Frame(std::uint64_t seq) {
  RawFrame f;
  f.unit_id = 1;
  f.frame_seq = seq;
  f.source_id = 1;
  f.t_exposure_start_ns = 5'000'000 * static_cast<std::int64_t>(seq + 1);
  for (int i = 0; i < 6; ++i) {
    RawMarkerSample m;
    m.marker_id = static_cast<std::uint16_t>(10 + i);
    m.u_su = static_cast<std::uint16_t>(600 + 500 * i);
    m.v_su = static_cast<std::uint16_t>(3000 - 300 * i);
    m.intensity = static_cast<std::uint8_t>(2 + 2 * i);
    m.detected = i != 4;
    m.t_sample_ns = f.t_exposure_start_ns + 50'000 + 100'000 * i;
    f.markers.push_back(m);
  }
  f.markers[5].u_su = 4000;  // in the invalid border
  f.t_exposure_end_ns = f.t_exposure_start_ns + 600'000;
  return f;
}

double Value(const prometheus::Registry& registry,
             const std::string& name,
             const std::string& label = "",
             const std::string& label_value = "") {
  for (const auto& family : registry.Collect()) {
    if (family.name != name) continue;
    for (const auto& metric : family.metric) {
      bool match = label.empty();
      for (const auto& l : metric.label)
        match = match || (l.name == label && l.value == label_value);
      if (!match) continue;
      return family.type == prometheus::MetricType::Counter ? metric.counter.value
                                                            : metric.gauge.value;
    }
  }
  return -1.0;
}

// du = 0.5 + 1e-3 u - 2e-3 v (bilinear, so the table reproduces it exactly).
double FieldU(double u, double v) { return 0.5 + 1e-3 * u - 2e-3 * v; }
double FieldV(double u, double v) { return -1.0 + 5e-4 * u + 1e-3 * v; }

wire::UnitCalibrationData FieldCalibration(std::uint32_t version) {
  wire::UnitCalibrationData data;
  data.unit_id = 1;
  data.version = version;
  data.internal.unit_id = 1;
  data.internal.principal_distance_su = 7500.0;
  data.internal.principal_point_su = {2030.0, 2070.0};
  using Table = photogrammetry::InternalCorrectionTable;
  for (int iv = 2; iv <= 48; ++iv) {
    for (int iu = 2; iu <= 48; ++iu) {
      const double u = Table::NodePositionSu(iu), v = Table::NodePositionSu(iv);
      data.internal.table.SetNode(iu, iv, {FieldU(u, v), FieldV(u, v)}, true);
    }
  }
  return data;
}

struct Received {
  std::vector<lvt_CameraFrame> frames;
  std::vector<std::vector<lvt_CameraMarker>> markers;
};

void TakeFrames(const dds::Reader<lvt_CameraFrame>& reader, Received& out) {
  for (const auto& s : reader.Take(64)) {
    if (!s.valid()) continue;
    out.frames.push_back(s.data);
    const auto m = dds::ViewSequence(s.data.markers);
    out.markers.emplace_back(m.begin(), m.end());
  }
}

TEST(Gateway, PublishesCorrectsRefusesAndTakesNewCalibrations) {
  dds::Participant participant(kDomain);
  prometheus::Registry registry;
  std::ostringstream log_text;
  auto logger = std::make_shared<spdlog::logger>(
      "gateway_test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text));
  std::vector<std::pair<bool, std::string>> states;
  GatewayEnvironment env;
  env.metrics = &registry;
  env.log = logger.get();
  env.on_state = [&](bool degraded, const std::string& m) { states.emplace_back(degraded, m); };

  config::UnitConfig unit;
  unit.id = 1;
  unit.frame_rate_hz = 200.0;
  GatewayConfig config;
  config.thresholds = {.min_intensity = 3, .saturation_level = 12};
  std::deque<RawFrame> queue;
  Gateway gateway(participant, unit, config, std::make_unique<ScriptedDriver>(&queue), env);
  ASSERT_FALSE(states.empty());
  EXPECT_TRUE(states.back().first) << "uncorrected is DEGRADED";

  dds::Topic<lvt_CameraFrame> frame_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 1000;
  dds::Reader<lvt_CameraFrame> reader(participant, frame_topic, deep);
  ASSERT_TRUE(reader.WaitForWriters(1, 5s).ok());

  // Good, bad (each a different reason), good: only the good ones are published.
  queue.push_back(Frame(0));
  RawFrame too_many = Frame(1);
  too_many.markers.resize(129);
  queue.push_back(too_many);
  RawFrame bad_u = Frame(1);
  bad_u.markers[0].u_su = 4096;
  queue.push_back(bad_u);
  RawFrame bad_times = Frame(1);
  std::swap(bad_times.markers[1].t_sample_ns, bad_times.markers[2].t_sample_ns);
  queue.push_back(bad_times);
  queue.push_back(Frame(0));  // frame_seq not increasing
  queue.push_back(Frame(3));  // a gap of 2 (lost frames)
  const std::int64_t before_step_ns = runtime::LabClockNs();
  gateway.Step(10ms);
  const std::int64_t after_step_ns = runtime::LabClockNs();

  Received got;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (got.frames.size() < 2 && std::chrono::steady_clock::now() < deadline) {
    reader.WaitForData(50ms);
    TakeFrames(reader, got);
  }
  ASSERT_EQ(got.frames.size(), 2u);
  EXPECT_EQ(got.frames[0].frame_seq, 0u);
  EXPECT_EQ(got.frames[1].frame_seq, 3u);
  const RawFrame raw = Frame(3);
  const lvt_CameraFrame& f = got.frames[1];
  EXPECT_EQ(f.unit_id, 1);
  EXPECT_EQ(f.t_exposure_start_ns, raw.t_exposure_start_ns);
  EXPECT_EQ(f.t_exposure_end_ns, raw.t_exposure_end_ns);
  EXPECT_EQ(f.internal_calibration_version, 0u);
  EXPECT_DOUBLE_EQ(f.principal_distance_su, 7643.2);
  EXPECT_GE(f.t_published_ns, before_step_ns);
  EXPECT_LE(f.t_published_ns, after_step_ns);
  ASSERT_EQ(got.markers[1].size(), raw.markers.size());
  const lvt_MarkerStatus expected_status[6] = {lvt_MARKER_LOW_INTENSITY,
                                               lvt_MARKER_OK,
                                               lvt_MARKER_OK,
                                               lvt_MARKER_OK,
                                               lvt_MARKER_NOT_SEEN,
                                               lvt_MARKER_OUTSIDE_LUT};
  for (std::size_t i = 0; i < raw.markers.size(); ++i) {
    const lvt_CameraMarker& m = got.markers[1][i];
    EXPECT_EQ(m.marker_id, raw.markers[i].marker_id);
    EXPECT_EQ(m.u_raw_su, raw.markers[i].u_su);
    EXPECT_EQ(m.v_raw_su, raw.markers[i].v_su);
    EXPECT_EQ(m.intensity, raw.markers[i].intensity);
    EXPECT_EQ(m.t_sample_ns, raw.markers[i].t_sample_ns);
    EXPECT_EQ(m.status, expected_status[i]) << i;
    if (m.status == lvt_MARKER_OK || m.status == lvt_MARKER_LOW_INTENSITY) {
      EXPECT_DOUBLE_EQ(m.u_corrected_su, raw.markers[i].u_su - 2048.0);
      EXPECT_DOUBLE_EQ(m.v_normalized, (raw.markers[i].v_su - 2048.0) / 7643.2);
    } else {
      EXPECT_TRUE(std::isnan(m.u_corrected_su));
    }
  }
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_frames_total"), 2);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_markers_total"), 12);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_bad_input_total", "reason", "too_many_markers"), 1);
  EXPECT_EQ(
      Value(registry, "lvt_camera_gateway_bad_input_total", "reason", "coordinate_out_of_range"),
      1);
  EXPECT_EQ(
      Value(registry, "lvt_camera_gateway_bad_input_total", "reason", "sample_time_not_increasing"),
      1);
  EXPECT_EQ(
      Value(registry, "lvt_camera_gateway_bad_input_total", "reason", "frame_seq_not_increasing"),
      1);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_input_frames_missing_total"), 2);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_rejected_points_total", "reason", "outside_lut"),
            2);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_rejected_points_total", "reason", "low_intensity"),
            2);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_marker_status_total", "status", "not_seen"), 2);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibration_version"), 0);
  EXPECT_NE(log_text.str().find("too_many_markers"), std::string::npos) << log_text.str();

  // A newer calibration on the durable topic replaces the uncorrected state without restart.
  dds::Topic<lvt_UnitCalibration> calibration_topic(participant);
  dds::Writer<lvt_UnitCalibration> calibration_writer(participant, calibration_topic);
  wire::UnitCalibrationSample v2;
  std::string error;
  ASSERT_TRUE(wire::ToSample(FieldCalibration(2), v2, error)) << error;
  ASSERT_TRUE(calibration_writer.WaitForReaders(1, 5s).ok());
  ASSERT_TRUE(calibration_writer.Write(v2.sample()).ok());
  // Frames keep coming while calibrations arrive, as they would from a camera.
  std::uint64_t seq = 4;
  const auto step_with_frame = [&] {
    queue.push_back(Frame(seq++));
    gateway.Step(10ms);
  };
  const auto cal_deadline = std::chrono::steady_clock::now() + 5s;
  while (gateway.correction().version != 2 && std::chrono::steady_clock::now() < cal_deadline) {
    step_with_frame();
  }
  ASSERT_EQ(gateway.correction().version, 2u);
  EXPECT_FALSE(states.back().first) << states.back().second;
  EXPECT_NE(states.back().second.find("internal calibration v2"), std::string::npos)
      << states.back().second;
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibration_version"), 2);

  // A bad sample (principal distance <= 0) and an older version change nothing.
  wire::UnitCalibrationSample v3;
  ASSERT_TRUE(wire::ToSample(FieldCalibration(3), v3, error)) << error;
  lvt_UnitCalibration bad = v3.sample();  // shares v3's sequence buffers, for one write
  bad.principal_distance_su = -1.0;
  // KEEP_LAST(1) per unit: each sample is judged before the next replaces it in the cache.
  ASSERT_TRUE(calibration_writer.Write(bad).ok());
  const auto refused_deadline = std::chrono::steady_clock::now() + 5s;
  while (Value(registry, "lvt_camera_gateway_calibrations_total", "result", "refused") < 1 &&
         std::chrono::steady_clock::now() < refused_deadline) {
    step_with_frame();
  }
  wire::UnitCalibrationSample v1;
  ASSERT_TRUE(wire::ToSample(FieldCalibration(1), v1, error)) << error;
  ASSERT_TRUE(calibration_writer.Write(v1.sample()).ok());
  const auto judged_deadline = std::chrono::steady_clock::now() + 5s;
  while (Value(registry, "lvt_camera_gateway_calibrations_total", "result", "not_newer") < 1 &&
         std::chrono::steady_clock::now() < judged_deadline) {
    step_with_frame();
  }
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibrations_total", "result", "refused"), 1);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibrations_total", "result", "not_newer"), 1);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibrations_total", "result", "applied"), 1);
  EXPECT_EQ(gateway.correction().version, 2u);
  EXPECT_EQ(
      Value(registry, "lvt_camera_gateway_calibration_refused_total", "reason", "malformed_sample"),
      1);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_calibration_refused_total", "reason", "not_newer"),
            1);
  EXPECT_NE(log_text.str().find("version 3 refused (malformed_sample)"), std::string::npos)
      << log_text.str();
  EXPECT_NE(log_text.str().find("keeping version 2"), std::string::npos) << log_text.str();

  // Frames after the switch are corrected with v2's table and intrinsics.
  step_with_frame();
  got = {};
  const auto v2_deadline = std::chrono::steady_clock::now() + 5s;
  while ((got.frames.empty() || got.frames.back().frame_seq + 1 < seq) &&
         std::chrono::steady_clock::now() < v2_deadline) {
    reader.WaitForData(50ms);
    TakeFrames(reader, got);
  }
  ASSERT_FALSE(got.frames.empty());
  EXPECT_EQ(got.frames.back().frame_seq + 1, seq) << "no frame lost while the table changed";
  int checked = 0;
  for (std::size_t k = 0; k < got.frames.size(); ++k) {
    if (got.frames[k].internal_calibration_version != 2) {
      EXPECT_EQ(got.frames[k].internal_calibration_version, 0u);
      continue;
    }
    EXPECT_DOUBLE_EQ(got.frames[k].principal_distance_su, 7500.0);
    const RawFrame raw_k = Frame(got.frames[k].frame_seq);
    for (std::size_t i = 0; i < raw_k.markers.size(); ++i) {
      const lvt_CameraMarker& m = got.markers[k][i];
      if (m.status != lvt_MARKER_OK) continue;
      const double u = raw_k.markers[i].u_su, v = raw_k.markers[i].v_su;
      EXPECT_NEAR(m.u_corrected_su, u - 2030.0 + FieldU(u, v), 1e-9);
      EXPECT_NEAR(m.v_corrected_su, v - 2070.0 + FieldV(u, v), 1e-9);
      EXPECT_NEAR(m.u_normalized, (u - 2030.0 + FieldU(u, v)) / 7500.0, 1e-12);
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);

  // No more frames: the input goes stale (first miss after 7.5 ms, then one per 5 ms).
  const auto stale_deadline = std::chrono::steady_clock::now() + 5s;
  while (Value(registry, "lvt_camera_gateway_input_deadline_missed_total") < 3 &&
         std::chrono::steady_clock::now() < stale_deadline) {
    gateway.Step(5ms);
  }
  EXPECT_GE(Value(registry, "lvt_camera_gateway_input_deadline_missed_total"), 3);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_input_stale"), 1);
  EXPECT_TRUE(states.back().first);
  EXPECT_NE(states.back().second.find("input stale"), std::string::npos) << states.back().second;
  // A frame ends the staleness.
  queue.push_back(Frame(seq++));
  gateway.Step(1ms);
  EXPECT_EQ(Value(registry, "lvt_camera_gateway_input_stale"), 0);
  EXPECT_FALSE(states.back().first);
}

TEST(GatewayConfig, KeysAreReadAndErrorsNameTheKey) {
  const auto parse = [](const std::string& section) {
    const std::string text =
        "[lab]\nname = \"t\"\n[[unit]]\nid = 1\ncamera = \"c\"\nframe_rate_hz = 200.0\n"
        "encoder_rate_hz = 1000.0\n[unit.mirror_drive]\nmax_speed_rad_s = 1.0\n"
        "max_accel_rad_s2 = 1.0\nsoft_limit_min_rad = -1.0\nsoft_limit_max_rad = 1.0\n"
        "encoder_counts_per_rev = 100\n[services.camera_gateway]\n" +
        section;
    config::ConfigResult r = config::ParseLabConfig(text, "lab.toml", "/tmp");
    EXPECT_TRUE(r.usable()) << r.ErrorText();
    GatewayConfig config;
    std::string errors;
    for (const auto& e : ReadGatewayConfig(*r.config, "camera_gateway", config))
      errors += e.ToString() + "\n";
    return std::make_pair(config, errors);
  };
  auto [defaults, no_errors] = parse("");
  EXPECT_EQ(no_errors, "");
  EXPECT_EQ(defaults.driver, DriverKind::kLabsim);
  EXPECT_EQ(defaults.thresholds.min_intensity, 1);
  EXPECT_EQ(defaults.thresholds.saturation_level, 16);
  EXPECT_DOUBLE_EQ(defaults.nominal_principal_distance_su, 7643.2);
  EXPECT_TRUE(defaults.replay_realtime);

  auto [set, set_errors] = parse(
      "min_intensity = 3\nsaturation_level = 15\nreplay_realtime = false\n"
      "nominal_principal_distance_su = 7000\n");
  EXPECT_EQ(set_errors, "");
  EXPECT_EQ(set.thresholds.min_intensity, 3);
  EXPECT_EQ(set.thresholds.saturation_level, 15);
  EXPECT_FALSE(set.replay_realtime);
  EXPECT_DOUBLE_EQ(set.nominal_principal_distance_su, 7000.0);

  auto [bad, bad_errors] =
      parse("driver = \"usb\"\nmin_intensity = \"low\"\nsaturation_level = 40\n");
  EXPECT_NE(bad_errors.find(
                "services.camera_gateway.driver: expected \"labsim\" or \"replay\", got \"usb\""),
            std::string::npos)
      << bad_errors;
  EXPECT_NE(bad_errors.find("services.camera_gateway.min_intensity"), std::string::npos)
      << bad_errors;
  EXPECT_NE(bad_errors.find("services.camera_gateway.saturation_level"), std::string::npos)
      << bad_errors;

  auto [replay, replay_errors] = parse("driver = \"replay\"\n");
  EXPECT_NE(
      replay_errors.find("services.camera_gateway.replay_file: required when driver = \"replay\""),
      std::string::npos)
      << replay_errors;
  auto [missing, missing_errors] = parse("driver = \"replay\"\nreplay_file = \"no/such.mcap\"\n");
  EXPECT_NE(
      missing_errors.find("services.camera_gateway.replay_file: no such file: /tmp/no/such.mcap"),
      std::string::npos)
      << missing_errors;

  // The JSON-lines input log of earlier versions is gone; its key says where recording went.
  auto [old_key, old_key_errors] = parse("raw_log_file = \"frames.jsonl\"\n");
  EXPECT_NE(old_key_errors.find("services.camera_gateway.raw_log_file: no longer exists: the "
                                "recorder keeps every unit's CameraRaw"),
            std::string::npos)
      << old_key_errors;
  EXPECT_EQ(old_key_errors.find("unknown key"), std::string::npos) << old_key_errors;
}

}  // namespace
}  // namespace lvt::camera_gateway
