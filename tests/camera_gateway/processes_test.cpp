// lvt-labsim and lvt-camera-gateway as real processes on the loopback profile (domain 80):
// every CameraFrame of unit 1 is checked field by field against the CameraRaw it came from
// and the correction against the internal-calibration file's table (a known bilinear
// field, computed here independently); killing the virtual lab makes the gateway count
// input deadline misses, scraped from its HTTP metrics endpoint, and the test's own
// CameraFrame reader sees the gateway's offered DEADLINE missed. Unit 2's calibration file
// does not exist: its gateway runs uncorrected and says so in its ServiceStatus.
// A second test replays a recording through the gateway process (domain 82) and checks what
// it published and how it named each bad message.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>

#include "../runtime/process_util.h"
#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/service_status.h"
#include "dds/topics.h"
#include "frame_recording.h"
#include "io/unit_calibration.h"
#include "raw_frame.h"
#include "runtime/supervisor.h"
#include "sim/calibration_run.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"

namespace lvt::test {
namespace {

using namespace std::chrono_literals;
using camera_gateway::RawFrame;
using camera_gateway::RawMarkerSample;
using std::chrono::milliseconds;
using test::ReadText;
namespace testing_support = camera_gateway::testing_support;
using testing_support::EncodeCameraRaw;
constexpr int kDomain = 80;

double FieldU(double u, double v) { return 0.8 + 6e-4 * u - 1.1e-3 * v + 2e-7 * u * v; }
double FieldV(double u, double v) { return -1.2 - 4e-4 * u + 9e-4 * v - 1e-7 * u * v; }
constexpr double kD = 7610.0;
constexpr double kUp = 2041.0, kVp = 2052.0;

io::InternalCalibrationFile FieldCalibrationFile() {
  io::InternalCalibrationFile f;
  f.unit_id = 1;
  f.camera = "selspot-1";
  f.principal_distance_su = kD;
  f.principal_point_su = {kUp, kVp};
  using Table = photogrammetry::InternalCorrectionTable;
  for (int iv = 2; iv <= 48; ++iv) {
    for (int iu = 2; iu <= 48; ++iu) {
      const double u = Table::NodePositionSu(iu), v = Table::NodePositionSu(iv);
      f.table.SetNode(iu, iv, {FieldU(u, v), FieldV(u, v)}, true);
    }
  }
  return f;
}

// Replaces the one occurrence of `from` (the test fails if it is not there).
void ReplaceOnce(std::string& text, const std::string& from, const std::string& to) {
  const std::size_t pos = text.find(from);
  ASSERT_NE(pos, std::string::npos) << "deploy/labs/virtual-lab-2.toml has no \"" << from << "\"";
  text.replace(pos, from.size(), to);
}

int MetricsPort(Child& child) {
  const auto match = child.WaitForOutput(std::regex(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)"),
                                         milliseconds(20000));
  return match ? std::stoi((*match)[1].str()) : -1;
}

bool Expected(int raw) {
  return raw > 185 && raw < 3911;
}  // inside the valid squares (nodes 2..48)
bool OnBoundary(int raw) { return raw == 185 || raw == 3911; }

TEST(CameraGatewayProcesses, FramesMatchRawAndCalibrationAndLabsimDeathIsADeadlineMiss) {
  ScratchDir dir("camera-gateway");
  ASSERT_TRUE(
      io::WriteInternalCalibration(FieldCalibrationFile(), dir.path() / "unit1-internal.json").ok);
  std::string lab = ReadText(SourceDir() / "deploy/labs/virtual-lab-2.toml");
  ASSERT_FALSE(lab.empty());
  ReplaceOnce(lab, "dds_domain = 0", "dds_domain = " + std::to_string(kDomain));
  ReplaceOnce(
      lab,
      "cyclonedds_profile = \"../cyclonedds/loopback.xml\"",
      "cyclonedds_profile = \"" + (SourceDir() / "deploy/cyclonedds/loopback.xml").string() + "\"");
  ReplaceOnce(lab,
              "internal_calibration = \"calib/unit1-internal.json\"",
              "internal_calibration = \"unit1-internal.json\"");
  ReplaceOnce(lab,
              "internal_calibration = \"calib/unit2-internal.json\"",
              "internal_calibration = \"not-yet-unit2-internal.json\"");
  ReplaceOnce(lab, "metrics_port = 9100", "metrics_port = 0");
  ReplaceOnce(
      lab, "metrics_port = 9110", "metrics_port = 0\nmin_intensity = 3\nsaturation_level = 15");
  const std::filesystem::path config = dir.Write("lab.toml", lab);

  dds::Participant participant(kDomain);
  dds::Topic<lvt_CameraRaw> raw_topic(participant);
  dds::Topic<lvt_CameraFrame> frame_topic(participant);
  dds::Topic<lvt_ServoCommand> servo_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 4000;
  dds::Reader<lvt_CameraRaw> raw_reader(participant, raw_topic, deep);
  dds::QosOptions frame_qos = deep;
  frame_qos.rate_hz = 200.0;  // request the gateway's offered deadline: 1.5 frame periods
  dds::Reader<lvt_CameraFrame> frame_reader(participant, frame_topic, frame_qos);
  dds::Writer<lvt_ServoCommand> servo_writer(participant, servo_topic);
  dds::ServiceStatusMonitor monitor(participant);

  const std::string bin = (BinaryDir() / "bin").string();
  Child gateway1({bin + "/lvt-camera-gateway",
                  "--config",
                  config.string(),
                  "--name",
                  "camera_gateway",
                  "--instance",
                  "1"});
  Child gateway2({bin + "/lvt-camera-gateway",
                  "--config",
                  config.string(),
                  "--name",
                  "camera_gateway",
                  "--instance",
                  "2"});
  auto labsim = std::make_unique<Child>(std::vector<std::string>{
      bin + "/lvt-labsim", "--config", config.string(), "--name", "labsim", "--instance", "0"});
  const int port1 = MetricsPort(gateway1);
  ASSERT_GT(port1, 0) << gateway1.output();
  ASSERT_TRUE(raw_reader.WaitForWriters(1, 20s).ok()) << labsim->output();
  ASSERT_TRUE(frame_reader.WaitForWriters(2, 20s).ok()) << gateway1.output() << gateway2.output();
  ASSERT_TRUE(servo_writer.WaitForReaders(1, 20s).ok());

  // Aim unit 1's mirror at the middle of the walker's path so it sees markers.
  const sim::LabSpecResult spec = sim::LabSpecFromTomlText(lab, "lab.toml");
  ASSERT_TRUE(spec.usable()) << spec.ErrorText();
  sim::Lab truth_lab(spec.spec);
  lvt_ServoCommand aim{};
  aim.unit_id = 1;
  aim.mode = lvt_SERVO_POSITION;
  aim.angle_rad = sim::AimAngle(truth_lab.unit(1), Eigen::Vector3d(3.0, 1.5, 0.9));
  aim.max_accel_rad_s2 = 25.0;
  ASSERT_TRUE(servo_writer.Write(aim).ok());

  // Collect until enough corrected markers were compared (bounded).
  std::map<std::uint64_t, lvt_CameraRaw> raws;
  std::map<std::uint64_t, std::vector<lvt_RawMarker>> raw_markers;
  std::map<std::uint64_t, lvt_CameraFrame> frames;
  std::map<std::uint64_t, std::vector<lvt_CameraMarker>> frame_markers;
  int unit2_frames = 0;
  std::uint32_t unit2_version = 99;
  const auto collect = [&] {
    for (const auto& s : raw_reader.Take(4000)) {
      if (!s.valid() || s.data.unit_id != 1) continue;
      raws[s.data.frame_seq] = s.data;
      const auto m = dds::ViewSequence(s.data.markers);
      raw_markers[s.data.frame_seq].assign(m.begin(), m.end());
    }
    for (const auto& s : frame_reader.Take(4000)) {
      if (!s.valid()) continue;
      if (s.data.unit_id == 2) {
        ++unit2_frames;
        unit2_version = s.data.internal_calibration_version;
        continue;
      }
      frames[s.data.frame_seq] = s.data;
      const auto m = dds::ViewSequence(s.data.markers);
      frame_markers[s.data.frame_seq].assign(m.begin(), m.end());
    }
  };
  int ok_markers = 0;
  const auto start = Clock::now();
  while (Clock::now() - start < 25s && (ok_markers < 300 || frames.size() < 400)) {
    frame_reader.WaitForData(20ms);
    collect();
    ok_markers = 0;
    for (const auto& [seq, markers] : frame_markers) {
      for (const auto& m : markers) ok_markers += m.status == lvt_MARKER_OK;
    }
    labsim->Pump(milliseconds(0));
    gateway1.Pump(milliseconds(0));
    gateway2.Pump(milliseconds(0));
  }
  std::printf("collected %zu CameraFrames of unit 1 (%d OK markers), %d of unit 2\n",
              frames.size(),
              ok_markers,
              unit2_frames);
  ASSERT_GE(frames.size(), 400u) << gateway1.output();
  EXPECT_GE(ok_markers, 300) << "unit 1 saw too few markers to check the correction";
  EXPECT_GT(unit2_frames, 0);
  EXPECT_EQ(unit2_version, 0u) << "unit 2 has no calibration file: uncorrected";

  // Every frame against its raw frame.
  int compared_frames = 0, corrected = 0, low = 0, saturated = 0, outside = 0, not_seen = 0;
  for (const auto& [seq, f] : frames) {
    const auto raw_it = raws.find(seq);
    if (raw_it == raws.end()) continue;  // raw reader and gateway may have started a frame apart
    ++compared_frames;
    const lvt_CameraRaw& r = raw_it->second;
    EXPECT_EQ(f.unit_id, 1);
    EXPECT_EQ(f.t_exposure_start_ns, r.t_exposure_start_ns);
    EXPECT_EQ(f.t_exposure_end_ns, r.t_exposure_end_ns);
    EXPECT_EQ(f.internal_calibration_version, 1u);
    EXPECT_DOUBLE_EQ(f.principal_distance_su, kD);
    const auto& rm = raw_markers[seq];
    const auto& fm = frame_markers[seq];
    ASSERT_EQ(fm.size(), rm.size()) << "frame " << seq;
    for (std::size_t i = 0; i < rm.size(); ++i) {
      const lvt_RawMarker& a = rm[i];
      const lvt_CameraMarker& b = fm[i];
      EXPECT_EQ(b.marker_id, a.marker_id);
      EXPECT_EQ(b.t_sample_ns, a.t_sample_ns);
      EXPECT_EQ(b.intensity, a.intensity);
      EXPECT_EQ(b.u_raw_su, a.u_su);
      EXPECT_EQ(b.v_raw_su, a.v_su);
      if (!a.detected) {
        EXPECT_EQ(b.status, lvt_MARKER_NOT_SEEN);
        EXPECT_TRUE(std::isnan(b.u_normalized));
        ++not_seen;
        continue;
      }
      if (OnBoundary(a.u_su) || OnBoundary(a.v_su)) continue;
      if (!Expected(a.u_su) || !Expected(a.v_su)) {
        EXPECT_EQ(b.status, lvt_MARKER_OUTSIDE_LUT) << a.u_su << ", " << a.v_su;
        ++outside;
        continue;
      }
      const lvt_MarkerStatus want = a.intensity >= 15 ? lvt_MARKER_SATURATED
                                    : a.intensity < 3 ? lvt_MARKER_LOW_INTENSITY
                                                      : lvt_MARKER_OK;
      EXPECT_EQ(b.status, want) << "intensity " << int(a.intensity);
      low += want == lvt_MARKER_LOW_INTENSITY;
      saturated += want == lvt_MARKER_SATURATED;
      const double ubar = a.u_su - kUp + FieldU(a.u_su, a.v_su);
      const double vbar = a.v_su - kVp + FieldV(a.u_su, a.v_su);
      EXPECT_NEAR(b.u_corrected_su, ubar, 1e-9);
      EXPECT_NEAR(b.v_corrected_su, vbar, 1e-9);
      EXPECT_NEAR(b.u_normalized, ubar / kD, 1e-12);
      EXPECT_NEAR(b.v_normalized, vbar / kD, 1e-12);
      ++corrected;
    }
  }
  std::printf(
      "compared %d frames: %d corrected markers (%d low intensity, %d saturated), %d outside the "
      "table, %d not seen\n",
      compared_frames,
      corrected,
      low,
      saturated,
      outside,
      not_seen);
  EXPECT_GE(compared_frames, 300);
  EXPECT_GE(corrected, 300);

  // Unit 2 runs uncorrected: DEGRADED in its ServiceStatus.
  const bool unit2_degraded = monitor.WaitUntil(
      [](const std::vector<dds::ServiceStatusEntry>& entries) {
        for (const auto& e : entries) {
          if (e.service == "camera_gateway" && e.instance_id == 2 &&
              e.state == lvt_SERVICE_DEGRADED)
            return true;
        }
        return false;
      },
      5s);
  EXPECT_TRUE(unit2_degraded);

  const auto scrape = [&](int port) { return HttpGet(port, "/metrics").value_or(""); };
  const std::string before = scrape(port1);
  ASSERT_FALSE(before.empty());
  EXPECT_GE(MetricValue(before, "lvt_camera_gateway_frames_total").value_or(-1), 400);
  EXPECT_EQ(MetricValue(before, "lvt_camera_gateway_calibration_version").value_or(-1), 1);
  EXPECT_EQ(MetricValue(before, "lvt_camera_gateway_input_stale").value_or(-1), 0);
  const double misses_before =
      MetricValue(before, "lvt_camera_gateway_input_deadline_missed_total").value_or(-1);
  ASSERT_GE(misses_before, 0);
  const std::uint64_t reader_misses_before = frame_reader.counters().deadline_missed.load();

  // Kill the virtual lab: the gateway's input goes stale.
  labsim->Signal(SIGKILL);
  ASSERT_TRUE(labsim->Wait(milliseconds(10000)).has_value());
  double misses_after = misses_before;
  double stale = 0;
  const auto kill_time = Clock::now();
  while (Clock::now() - kill_time < 10s && (misses_after < misses_before + 3 || stale != 1)) {
    std::this_thread::sleep_for(50ms);
    const std::string after = scrape(port1);
    misses_after =
        MetricValue(after, "lvt_camera_gateway_input_deadline_missed_total").value_or(-1);
    stale = MetricValue(after, "lvt_camera_gateway_input_stale").value_or(-1);
  }
  EXPECT_GE(misses_after, misses_before + 3);
  EXPECT_EQ(stale, 1);
  EXPECT_GT(frame_reader.counters().deadline_missed.load(), reader_misses_before)
      << "the gateway stopped publishing: its CameraFrame DEADLINE must be missed";

  gateway1.Signal(SIGTERM);
  gateway2.Signal(SIGTERM);
  const auto exit1 = gateway1.Wait(milliseconds(10000));
  const auto exit2 = gateway2.Wait(milliseconds(10000));
  ASSERT_TRUE(exit1.has_value());
  ASSERT_TRUE(exit2.has_value());
  EXPECT_EQ(*exit1, 0) << gateway1.output();
  EXPECT_EQ(*exit2, 0) << gateway2.output();
  EXPECT_NE(gateway2.output().find("running uncorrected"), std::string::npos) << gateway2.output();
}

RawFrame ReplayFrame(int unit_id, std::uint64_t seq) {
  RawFrame f;
  f.unit_id = unit_id;
  f.frame_seq = seq;
  f.t_exposure_start_ns = 1'000'000'000 + static_cast<std::int64_t>(seq) * 5'000'000;
  for (int i = 0; i < 3; ++i) {
    RawMarkerSample m;
    m.marker_id = static_cast<std::uint16_t>(1 + i);
    m.u_su = static_cast<std::uint16_t>(1000 + 10 * seq + 700 * i);
    m.v_su = static_cast<std::uint16_t>(2500 - 5 * seq);
    m.intensity = 9;
    m.detected = true;
    m.t_sample_ns = f.t_exposure_start_ns + 50'000 + 100'000 * i;
    f.markers.push_back(m);
  }
  f.t_exposure_end_ns = f.t_exposure_start_ns + 300'000;
  return f;
}

TEST(CameraGatewayProcesses, ReplaysARecording) {
  constexpr int kReplayDomain = 82;
  ScratchDir dir("camera-gateway-replay");
  std::vector<RawFrame> input;
  std::vector<std::vector<std::uint8_t>> recorded;
  for (std::uint64_t k = 0; k < 100; ++k) {
    RawFrame f = ReplayFrame(1, k);
    if (k == 20) f.markers[1].u_su = 5000;  // refused by the gateway: coordinate_out_of_range
    input.push_back(f);
    recorded.push_back(EncodeCameraRaw(f));
    if (k == 10) recorded.push_back(testing_support::UndecodableCameraRaw());  // skipped
    if (k == 30) recorded.push_back(EncodeCameraRaw(ReplayFrame(2, k)));       // another unit
    if (k == 40) recorded.push_back(EncodeCameraRaw(ReplayFrame(7, k)));       // not in the lab
  }
  testing_support::WriteFrameRecording(dir.path() / "replay.mcap", recorded);
  std::string unit;
  for (const char* id : {"1", "2"}) {
    unit +=
        std::string("[[unit]]\nid = ") + id + "\ncamera = \"selspot-" + id +
        "\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n"
        "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
        "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
  }
  const auto config = dir.Write(
      "lab.toml",
      "[lab]\nname = \"replay\"\ndds_domain = " + std::to_string(kReplayDomain) + "\n" + unit +
          "[services.camera_gateway]\nper_unit = true\nmetrics_port = 0\ndriver = \"replay\"\n"
          "replay_file = \"replay.mcap\"\nreplay_realtime = true\n");

  dds::Participant participant(kReplayDomain);
  dds::Topic<lvt_CameraFrame> frame_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 4000;
  dds::Reader<lvt_CameraFrame> reader(participant, frame_topic, deep);
  Child gateway({(BinaryDir() / "bin" / "lvt-camera-gateway").string(),
                 "--config",
                 config.string(),
                 "--name",
                 "camera_gateway",
                 "--instance",
                 "1"});
  std::vector<lvt_CameraFrame> frames;
  std::vector<std::vector<lvt_CameraMarker>> markers;
  std::optional<int> status;
  const auto start = Clock::now();
  while (Clock::now() - start < 30s) {
    reader.WaitForData(20ms);
    for (const auto& s : reader.Take(4000)) {
      if (!s.valid()) continue;
      frames.push_back(s.data);
      const auto m = dds::ViewSequence(s.data.markers);
      markers.emplace_back(m.begin(), m.end());
    }
    gateway.Pump(milliseconds(0));
    if (!status) status = gateway.Wait(milliseconds(0));
    if (status && frames.size() >= 99) break;
  }
  ASSERT_TRUE(status.has_value()) << "the gateway did not finish its replay: " << gateway.output();
  EXPECT_EQ(*status, 0) << gateway.output();
  EXPECT_NE(
      gateway.output().find("replay finished: 99 frames published, 1 refused, 2 bad messages"),
      std::string::npos)
      << gateway.output();
  // Each bad or refused message named by its own file and index.
  EXPECT_NE(gateway.output().find("replay.mcap: CameraRaw message 12: does not decode"),
            std::string::npos)
      << gateway.output();
  EXPECT_NE(gateway.output().find("replay.mcap: CameraRaw message 22: input frame_seq 20 refused "
                                  "(coordinate_out_of_range)"),
            std::string::npos)
      << gateway.output();
  EXPECT_NE(gateway.output().find(
                "replay.mcap: CameraRaw message 44: unit_id 7 is not a [[unit]] of the lab config"),
            std::string::npos)
      << gateway.output();
  ASSERT_EQ(frames.size(), 99u);
  std::size_t k = 0;
  for (std::uint64_t seq = 0; seq < 100; ++seq) {
    if (seq == 20) continue;
    const lvt_CameraFrame& f = frames[k];
    EXPECT_EQ(f.frame_seq, seq);
    EXPECT_EQ(f.t_exposure_start_ns, input[seq].t_exposure_start_ns)
        << "replay keeps the recorded times";
    EXPECT_EQ(f.internal_calibration_version, 0u);
    ASSERT_EQ(markers[k].size(), 3u);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(markers[k][i].u_raw_su, input[seq].markers[i].u_su);
      EXPECT_EQ(markers[k][i].status, lvt_MARKER_OK);
      EXPECT_DOUBLE_EQ(markers[k][i].u_corrected_su, input[seq].markers[i].u_su - 2048.0);
    }
    ++k;
  }
}

TEST(CameraGatewayProcesses, BrokenCalibrationFileOrKeyIsRefusedWithExit78) {
  ScratchDir dir("camera-gateway-refused");
  dir.Write("unit1-internal.json",
            "{\"format\": \"lvt-internal-calibration\", \"format_version\": 1");
  const std::string unit =
      "[[unit]]\nid = 1\ncamera = \"selspot-1\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n"
      "internal_calibration = \"unit1-internal.json\"\n"
      "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
      "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
  const auto run = [&](const std::string& section) {
    const auto config = dir.Write("lab.toml",
                                  "[lab]\nname = \"refused\"\ndds_domain = 83\n" + unit +
                                      "[services.camera_gateway]\nmetrics_port = 0\n" + section);
    Child child({(BinaryDir() / "bin" / "lvt-camera-gateway").string(),
                 "--config",
                 config.string(),
                 "--instance",
                 "1"});
    const auto status = child.Wait(milliseconds(20000));
    EXPECT_TRUE(status.has_value());
    return std::make_pair(status ? *status : -1, child.output());
  };
  const auto [code, output] = run("");
  EXPECT_EQ(code, 78) << output;
  EXPECT_NE(output.find("internal_calibration: " + (dir.path() / "unit1-internal.json").string()),
            std::string::npos)
      << output;
  const auto [key_code, key_output] = run("saturation_level = 0\n");
  EXPECT_EQ(key_code, 78) << key_output;
  EXPECT_NE(key_output.find("services.camera_gateway.saturation_level"), std::string::npos)
      << key_output;
}

TEST(CameraGatewayProcesses, LvtUpFindsTheGatewayForTheDeployedSection) {
  // The shipped lab config with the section enabled: `lvt up` must find lvt-camera-gateway next
  // to lvt (build/bin) and start one instance per unit.
  std::string lab = ReadText(SourceDir() / "deploy/labs/virtual-lab-2.toml");
  ASSERT_NE(lab.find("[services.camera_gateway]"), std::string::npos);
  const std::string disabled = "[services.camera_gateway]\nenabled = false";
  if (const std::size_t pos = lab.find(disabled); pos != std::string::npos) {
    lab.replace(pos, disabled.size(), "[services.camera_gateway]\nenabled = true");
  }
  const config::ConfigResult config =
      config::ParseLabConfig(lab, "virtual-lab-2.toml", SourceDir() / "deploy/labs");
  ASSERT_TRUE(config.usable()) << config.ErrorText();
  runtime::LaunchOverrides overrides;
  overrides.bin_dir = BinaryDir() / "bin";
  overrides.only = {"camera_gateway"};
  const runtime::LaunchPlan plan = runtime::PlanLaunch(*config.config, overrides);
  ASSERT_TRUE(plan.errors.empty()) << plan.errors.front().ToString();
  ASSERT_EQ(plan.processes.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const runtime::ProcessSpec& p = plan.processes[i];
    EXPECT_EQ(p.executable, (BinaryDir() / "bin" / "lvt-camera-gateway").string());
    EXPECT_EQ(p.instance, static_cast<int>(i) + 1);
  }
}

}  // namespace
}  // namespace lvt::test
