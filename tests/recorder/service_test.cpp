// lvt-recorder between processes (issue 13), domains 125-127: this test publishes samples of
// several topics itself, counting its own writes, while a real lvt-recorder records them.
//  - every sample comes back from the file as the bytes Cyclone put on the wire (compared with
//    dds::EncodeCdr of what was written), the summary says 0 lost, and Foxglove's own npm
//    libraries decode every message to the values written (when node is installed);
//  - after SIGKILL the file opens and gives back a gap-free prefix of what was written, and
//    `lvt record repair` turns it into a complete file;
//  - a 4-unit lab's frames and encoder samples at a high rate: recorded count = written count
//    per topic, 0 lost (LVT_RECORDER_LOAD_SECONDS / _RATE_HZ scale it up for the acceptance run).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "../dds/fixture_samples.h"
#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "mcap/reader.h"
#include "process_util.h"
#include "recording/recording_file.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using lvt::test::Child;
using nlohmann::json;

std::string LabToml(int domain, const fs::path& file, const std::string& extra = "") {
  return "[lab]\nname = \"recorder-test\"\ndds_domain = " + std::to_string(domain) +
         "\n\n[services.recorder]\nfile = \"" + file.string() + "\"\nmetrics_port = 0\n" + extra;
}

// lvt-recorder on `lab`, its output appended to dir/recorder.log.
Child StartRecorder(const fs::path& dir, const std::string& lab_text) {
  std::ofstream(dir / "lab.toml") << lab_text;
  lvt::runtime::SubprocessOptions options;
  options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = dir / "recorder.log";
  return Child({(lvt::test::BinaryDir() / "bin" / "lvt-recorder").string(),
                "--config",
                (dir / "lab.toml").string()},
               options);
}

std::string Log(const fs::path& dir) {
  std::ifstream in(dir / "recorder.log");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// What one topic's writer wrote: the wire bytes of every sample, in order. The writer keeps
// a deep history: the test writes in bursts far beyond a lab's rates, and a datagram the
// loaded machine drops must still be there to be sent again.
lvt::dds::QosOptions DeepHistory() {
  lvt::dds::QosOptions q;
  q.history_depth = 5000;
  return q;
}

template <typename T>
struct Published {
  explicit Published(const lvt::dds::Participant& p) : topic(p), writer(p, topic, DeepHistory()) {}
  void Write(const T& sample) {
    ASSERT_TRUE(writer.Write(sample).ok());
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(lvt::dds::EncodeCdr(sample, bytes).ok());
    wire.push_back(std::move(bytes));
  }
  lvt::dds::Topic<T> topic;
  lvt::dds::Writer<T> writer;
  std::vector<std::vector<std::uint8_t>> wire;
};

std::map<std::string, std::vector<std::vector<std::uint8_t>>> Recorded(const fs::path& file) {
  std::string error;
  const auto recording = lvt::recording::RecordingFile::Open(file, &error);
  EXPECT_NE(recording, nullptr) << error;
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> got;
  if (recording == nullptr) return got;
  (void)recording->ForEach({}, [&](const auto& topic, const lvt::mcap::MessageView& m) {
    got[topic.topic].emplace_back(m.data.begin(), m.data.end());
    return true;
  });
  return got;
}

lvt_Markers3D MakeMarkers(std::uint64_t seq, std::vector<lvt_Marker3D>& storage) {
  storage.assign(3 + seq % 5, lvt_Marker3D{});
  for (std::size_t k = 0; k < storage.size(); ++k) {
    storage[k].marker_id = static_cast<std::uint16_t>(k + 1);
    storage[k].quality = k == 2 ? lvt_POINT_REJECTED_BY_BODY : lvt_POINT_OK;
    storage[k].position_m[0] = 0.001 * static_cast<double>(seq) + 0.1 * static_cast<double>(k);
    storage[k].position_m[1] = -1.5;
    storage[k].position_m[2] = 1.0 / 3.0;
    storage[k].skew_normalized = 1e-4;
    storage[k].t_sample_ns = 1'000'000'000LL + static_cast<std::int64_t>(seq);
  }
  lvt_Markers3D m{};
  m.seq = seq;
  m.t_ns = 1'000'000'000LL + static_cast<std::int64_t>(seq) * 5'000'000LL;
  m.t_published_ns = m.t_ns + 1234;
  lvt::dds::BorrowSequence(m.markers, std::span<lvt_Marker3D>(storage));
  return m;
}

lvt_RigidBodyPose MakePose(std::uint64_t seq, const char* body) {
  lvt_RigidBodyPose p{};
  (void)lvt::dds::SetString(p.body_name, body);
  p.seq = seq;
  p.t_ns = 7 + static_cast<std::int64_t>(seq);
  p.valid = seq % 3 != 0;
  p.method = lvt_POSE_FROM_POINTS;
  for (int i = 0; i < 9; ++i) p.global_from_body_rotation[i] = i % 4 == 0 ? 1.0 : 0.0;
  p.global_from_body_translation_m[0] = 0.25 * static_cast<double>(seq);
  p.rms_residual_m = 1e-3;
  return p;
}

// The decoded CameraFrame values Foxglove's reader gave back equal what was written.
void ExpectSameFrame(const json& value, const lvt_CameraFrame& f) {
  EXPECT_EQ(value.at("unit_id").get<int>(), f.unit_id);
  EXPECT_EQ(value.at("frame_seq").get<std::string>(), std::to_string(f.frame_seq));
  EXPECT_EQ(value.at("t_exposure_start_ns").get<std::string>(),
            std::to_string(f.t_exposure_start_ns));
  EXPECT_EQ(value.at("principal_distance_su").get<double>(), f.principal_distance_su);
  const json& markers = value.at("markers");
  ASSERT_EQ(markers.size(), f.markers._length);
  for (std::size_t k = 0; k < markers.size(); ++k) {
    const lvt_CameraMarker& m = f.markers._buffer[k];
    EXPECT_EQ(markers[k].at("marker_id").get<int>(), m.marker_id);
    EXPECT_EQ(markers[k].at("status").get<int>(), static_cast<int>(m.status));
    EXPECT_EQ(markers[k].at("u_raw_su").get<int>(), m.u_raw_su);
    EXPECT_EQ(markers[k].at("intensity").get<int>(), m.intensity);
    EXPECT_EQ(markers[k].at("u_corrected_su").get<double>(), m.u_corrected_su);
    EXPECT_EQ(markers[k].at("v_normalized").get<double>(), m.v_normalized);
    EXPECT_EQ(markers[k].at("t_sample_ns").get<std::string>(), std::to_string(m.t_sample_ns));
  }
}

TEST(RecorderService, EverySampleIsRecordedAsItTravelledAndFoxgloveDecodesIt) {
  const fs::path dir = lvt::test::ScratchFolder("recorder", "every-sample");
  const fs::path file = dir / "rec.mcap";
  Child recorder = StartRecorder(dir, LabToml(125, file, "chunk_kb = 64\n"));
  lvt::dds::Participant participant(125);
  Published<lvt_CameraFrame> frames(participant);
  Published<lvt_UnitCalibration> calibrations(participant);
  Published<lvt_Markers3D> markers(participant);
  Published<lvt_RigidBodyPose> poses(participant);
  Published<lvt_EncoderSample> encoders(participant);
  for (const lvt::dds::WriterBase* w : std::initializer_list<const lvt::dds::WriterBase*>{
           &frames.writer, &calibrations.writer, &markers.writer, &poses.writer, &encoders.writer})
    ASSERT_TRUE(w->WaitForReaders(1, 30s).ok()) << Log(dir);

  std::vector<lvt_CameraFrame> frame_values;
  std::vector<std::vector<lvt_CameraMarker>> frame_markers(600);
  frame_values.resize(600);
  for (std::uint64_t i = 0; i < 600; ++i) {
    // frame_seq +1 per sample of each unit, as the recorder's gap count expects.
    lvt::test::MakeFrame(1 + static_cast<int>(i % 3), i / 3, frame_markers[i], frame_values[i]);
    frames.Write(frame_values[i]);
  }
  for (std::uint32_t v = 1; v <= 2; ++v) {
    lvt::test::CalibrationStorage storage;
    lvt_UnitCalibration c{};
    lvt::test::MakeCalibration(1, v, storage, c);
    calibrations.Write(c);
    // Durable state keeps only the newest sample per key, in the writer too: version 2 written
    // before version 1 reached the recorder would replace it (DDS semantics, not a loss).
    ASSERT_TRUE(calibrations.writer.WaitForAcks(30s).ok());
  }
  for (std::uint64_t i = 0; i < 300; ++i) {
    std::vector<lvt_Marker3D> storage;
    markers.Write(MakeMarkers(i, storage));
    poses.Write(MakePose(i, i % 2 ? "pelvis" : "thigh_left"));
  }
  for (std::uint64_t i = 0; i < 2000; ++i) {
    lvt_EncoderSample e{};
    e.unit_id = 1 + static_cast<int>(i % 2);
    e.seq = i / 2;  // +1 per sample of each unit, as the recorder's gap count expects
    e.t_ns = static_cast<std::int64_t>(i) * 1'000'000;
    e.count = static_cast<std::int64_t>(i * i) - 5000;
    e.fault = i % 100 == 0;
    encoders.Write(e);
  }
  // Acknowledged by the recorder's reliable readers = in its history: stopping now loses none.
  for (const lvt::dds::WriterBase* w : std::initializer_list<const lvt::dds::WriterBase*>{
           &frames.writer, &calibrations.writer, &markers.writer, &poses.writer, &encoders.writer})
    ASSERT_TRUE(w->WaitForAcks(30s).ok());
  recorder.Signal(SIGTERM);
  const auto code = recorder.Wait(30s);
  ASSERT_TRUE(code.has_value()) << Log(dir);
  EXPECT_EQ(*code, 0) << Log(dir);

  const auto got = Recorded(file);
  EXPECT_EQ(got.at("CameraFrame"), frames.wire);
  EXPECT_EQ(got.at("UnitCalibration"), calibrations.wire);
  EXPECT_EQ(got.at("Markers3D"), markers.wire);
  EXPECT_EQ(got.at("RigidBodyPose"), poses.wire);
  EXPECT_EQ(got.at("EncoderSample"), encoders.wire);

  std::ifstream summary_in(dir / "rec.summary.json");
  const json summary = json::parse(summary_in, nullptr, false);
  ASSERT_TRUE(summary.is_object()) << "no summary; " << Log(dir);
  EXPECT_TRUE(summary.at("ok").get<bool>());
  EXPECT_EQ(summary.at("lost").get<int>(), 0);
  EXPECT_EQ(summary.at("topics").at("CameraFrame").at("messages").get<std::size_t>(), 600u);

  // Foxglove's readers (tests/recording/foxglove), when node and the packages are installed.
  const char* decoder = std::getenv("LVT_FOXGLOVE_DECODER");
  const char* node_path = std::getenv("LVT_NODE");
  if (decoder == nullptr || node_path == nullptr) {
    // README.md: node and npm are not installed by ./lvt test; the check is named as not made.
    GTEST_SKIP() << "node is not installed: the Foxglove decode of the recording was not checked";
  }
  Child node({node_path,
              decoder,
              file.string(),
              "--out",
              (dir / "decoded.json").string(),
              "--max-per-channel",
              "1000"});
  const auto node_code = node.Wait(120s);
  ASSERT_TRUE(node_code.has_value());
  ASSERT_EQ(*node_code, 0) << node.output();
  std::ifstream decoded_in(dir / "decoded.json");
  const json decoded = json::parse(decoded_in, nullptr, false);
  ASSERT_TRUE(decoded.is_object());
  EXPECT_TRUE(decoded.at("ok").get<bool>());
  for (const json& channel : decoded.at("channels")) {
    EXPECT_EQ(channel.at("decoded_count"), channel.at("message_count")) << channel.at("topic");
    if (channel.at("topic") != "CameraFrame") continue;
    ASSERT_EQ(channel.at("samples").size(), 600u);
    for (std::size_t i = 0; i < 600; ++i) {
      SCOPED_TRACE("frame " + std::to_string(i));
      ExpectSameFrame(channel.at("samples")[i].at("value"), frame_values[i]);
    }
  }
}

// Chunks of `file` on disk now (a scan of what the recorder has written so far).
std::size_t ChunksOnDisk(const fs::path& file) {
  lvt::mcap::Status status;
  const auto reader = lvt::mcap::Reader::Open(file, &status);
  return reader == nullptr ? 0 : reader->chunk_indexes().size();
}

TEST(RecorderService, AfterSigkillTheFileGivesAGapFreePrefixAndRepairs) {
  const fs::path dir = lvt::test::ScratchFolder("recorder", "sigkill");
  const fs::path file = dir / "rec.mcap";
  Child recorder =
      StartRecorder(dir, LabToml(126, file, "chunk_kb = 16\nflush_interval_ms = 50\n"));
  lvt::dds::Participant participant(126);
  Published<lvt_CameraFrame> frames(participant);
  ASSERT_TRUE(frames.writer.WaitForReaders(1, 30s).ok()) << Log(dir);
  // Frames at ~1 kHz until the recorder has closed five chunks, then SIGKILL mid-stream.
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  std::uint64_t seq = 0;
  const auto give_up = std::chrono::steady_clock::now() + 60s;
  while (ChunksOnDisk(file) < 5 && std::chrono::steady_clock::now() < give_up) {
    for (int k = 0; k < 20; ++k, ++seq) {
      lvt::test::MakeFrame(1 + static_cast<int>(seq % 2), seq, markers, frame);
      frames.Write(frame);
      std::this_thread::sleep_for(1ms);
    }
  }
  ASSERT_GE(ChunksOnDisk(file), 5u) << "the recorder flushed no chunks in 60 s; " << Log(dir);
  recorder.Signal(SIGKILL);
  ASSERT_TRUE(recorder.Wait(10s).has_value());

  std::string error;
  const auto recording = lvt::recording::RecordingFile::Open(file, &error);
  ASSERT_NE(recording, nullptr) << error;
  EXPECT_TRUE(recording->container().recovered()) << "a killed recorder wrote no summary";
  const auto got = Recorded(file);
  ASSERT_TRUE(got.count("CameraFrame"));
  const auto& recorded = got.at("CameraFrame");
  ASSERT_GT(recorded.size(), 0u);
  ASSERT_LE(recorded.size(), frames.wire.size());
  for (std::size_t i = 0; i < recorded.size(); ++i)
    ASSERT_EQ(recorded[i], frames.wire[i]) << "message " << i << ": not the prefix written";
  std::cout << "[measured] " << frames.wire.size() << " frames written, " << recorded.size()
            << " recovered after SIGKILL from " << recording->container().chunk_indexes().size()
            << " complete chunks\n";

  // `lvt record info` says the file was not closed; `lvt record repair` completes it.
  const std::string lvt = (lvt::test::BinaryDir() / "bin" / "lvt").string();
  Child info({lvt, "record", "info", file.string()});
  const auto info_code = info.Wait(60s);
  ASSERT_TRUE(info_code.has_value());
  EXPECT_EQ(*info_code, 1) << info.output();
  EXPECT_NE(info.output().find("lvt record repair"), std::string::npos) << info.output();
  const fs::path repaired = dir / "repaired.mcap";
  Child repair({lvt, "record", "repair", file.string(), "--output", repaired.string()});
  const auto repair_code = repair.Wait(60s);
  ASSERT_TRUE(repair_code.has_value());
  ASSERT_EQ(*repair_code, 0) << repair.output();
  const auto fixed = lvt::recording::RecordingFile::Open(repaired, &error);
  ASSERT_NE(fixed, nullptr) << error;
  EXPECT_TRUE(fixed->container().indexed());
  EXPECT_FALSE(fixed->container().recovered());
  EXPECT_EQ(Recorded(repaired).at("CameraFrame"), recorded);
}

double EnvNumber(const char* name, double fallback) {
  const char* text = std::getenv(name);
  return text != nullptr && *text != '\0' ? std::strtod(text, nullptr) : fallback;
}

// CPU seconds (user + system) a process has used, from /proc/<pid>/stat.
double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  double ticks = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i)
    if (i == 14 || i == 15) ticks += std::strtod(field.c_str(), nullptr);
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

TEST(RecorderService, AFourUnitLabAtRateLosesNothing) {
  // Default: 4 units x (CameraFrame with 32 markers + EncoderSample) at 1 kHz for 10 s. The
  // acceptance run is 600 s (the 10 minutes: 4.8 million messages).
  const double rate_hz = EnvNumber("LVT_RECORDER_LOAD_RATE_HZ", 1000.0);
  const double seconds = EnvNumber("LVT_RECORDER_LOAD_SECONDS", 10.0);
  const fs::path dir = lvt::test::ScratchFolder("recorder", "load");
  const fs::path file = dir / "rec.mcap";
  Child recorder = StartRecorder(dir, LabToml(127, file));
  lvt::dds::Participant participant(127);
  lvt::dds::Topic<lvt_CameraFrame> frame_topic(participant);
  lvt::dds::Topic<lvt_EncoderSample> encoder_topic(participant);
  // The lab's sensor-stream writer QoS (KEEP_LAST 256 per key, common/dds/qos.cpp): a
  // recorder that fell behind further than that history would miss samples, and must say so
  // (sequence gaps) rather than exit 0. LVT_RECORDER_LOAD_WRITER_DEPTH=N tries another depth.
  lvt::dds::QosOptions writer_qos;
  if (const char* depth = std::getenv("LVT_RECORDER_LOAD_WRITER_DEPTH"))
    writer_qos.history_depth = std::atoi(depth);
  lvt::dds::Writer<lvt_CameraFrame> frames(participant, frame_topic, writer_qos);
  lvt::dds::Writer<lvt_EncoderSample> encoders(participant, encoder_topic, writer_qos);
  ASSERT_TRUE(frames.WaitForReaders(1, 30s).ok()) << Log(dir);
  ASSERT_TRUE(encoders.WaitForReaders(1, 30s).ok()) << Log(dir);

  std::vector<lvt_CameraMarker> markers(32);
  lvt_CameraFrame frame{};
  std::uint64_t written_frames = 0, written_encoders = 0;
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rate_hz));
  const std::uint64_t ticks = static_cast<std::uint64_t>(rate_hz * seconds);
  const double cpu_before = CpuSeconds(recorder.pid());
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  for (std::uint64_t tick = 0; tick < ticks; ++tick) {
    for (int unit = 1; unit <= 4; ++unit) {
      lvt::test::MakeFrame(unit, tick, markers, frame);
      markers.resize(32, markers.back());
      lvt::dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
      ASSERT_TRUE(frames.Write(frame).ok());
      ++written_frames;
      lvt_EncoderSample e{};
      e.unit_id = unit;
      e.seq = tick;
      e.t_ns = static_cast<std::int64_t>(tick) * period.count();
      e.count = static_cast<std::int64_t>(tick) * 7;
      ASSERT_TRUE(encoders.Write(e).ok());
      ++written_encoders;
    }
    next += period;
    std::this_thread::sleep_until(next);
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(frames.WaitForAcks(60s).ok());
  ASSERT_TRUE(encoders.WaitForAcks(60s).ok());
  const double cpu_s = CpuSeconds(recorder.pid()) - cpu_before;
  recorder.Signal(SIGTERM);
  const auto code = recorder.Wait(60s);
  ASSERT_TRUE(code.has_value()) << Log(dir);
  EXPECT_EQ(*code, 0) << "the recorder says it lost samples; " << Log(dir);

  std::ifstream summary_in(dir / "rec.summary.json");
  const json summary = json::parse(summary_in, nullptr, false);
  ASSERT_TRUE(summary.is_object()) << Log(dir);
  EXPECT_EQ(summary.at("lost").get<std::uint64_t>(), 0u);
  EXPECT_EQ(summary.at("topics").at("CameraFrame").at("messages").get<std::uint64_t>(),
            written_frames);
  EXPECT_EQ(summary.at("topics").at("EncoderSample").at("messages").get<std::uint64_t>(),
            written_encoders);
  std::string error;
  const auto recording = lvt::recording::RecordingFile::Open(file, &error);
  ASSERT_NE(recording, nullptr) << error;
  std::map<std::string, std::uint64_t> in_file;
  (void)recording->ForEach({}, [&](const auto& t, const auto&) {
    ++in_file[t.topic];
    return true;
  });
  EXPECT_EQ(in_file["CameraFrame"], written_frames);
  EXPECT_EQ(in_file["EncoderSample"], written_encoders);
  const double messages = static_cast<double>(written_frames + written_encoders);
  std::cout << "[measured] " << messages << " messages in " << wall_s << " s (" << messages / wall_s
            << " /s, " << summary.value("file_bytes", 0) / 1e6 << " MB file), recorder CPU "
            << cpu_s << " s = " << 100 * cpu_s / wall_s << " % of a core, "
            << 1e6 * cpu_s / messages << " us per message\n";
}

}  // namespace
