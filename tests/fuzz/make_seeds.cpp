// Writes the generated seed inputs of tests/fuzz/corpus/ with the project's own writers, so the
// seeds are valid files of the current formats (tests/fuzz/README.md "Seeds"):
//   build-fuzz/fuzz/fuzz_make_seeds tests/fuzz/corpus
// mcap_reader/      recordings as lvt::mcap::Writer and the recorder's conventions make them
//                   (none / zstd / lz4 chunks, one cut off without its summary, one plain
//                   MCAP file that is no recording);
// calibration_data/ a small calibration-data file (FormatCalibrationData);
// unit_calibration/ an internal and an LVT unit calibration file (Format*, compact JSON).
// The lab_config/ seeds are the repository's TOML files, copied by hand (README.md).
// Every file written is read back through the reader the fuzzer targets and must be usable.
#include <Eigen/Geometry>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "dds/cdr.h"
#include "dds/topics.h"
#include "io/calibration_data.h"
#include "io/unit_calibration.h"
#include "mcap/writer.h"
#include "recording/conventions.h"
#include "recording/idl_texts.h"
#include "recording/recording_file.h"

namespace {

namespace fs = std::filesystem;

bool failed = false;

void Fail(const std::string& what) {
  std::fprintf(stderr, "make_seeds: %s\n", what.c_str());
  failed = true;
}

std::vector<std::uint8_t> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteText(const fs::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) Fail("cannot write " + path.string());
  std::printf("%8zu %s\n", text.size(), path.string().c_str());
}

// ---- recordings ----

template <typename T>
std::vector<std::vector<std::uint8_t>> Samples() {
  std::vector<std::vector<std::uint8_t>> out;
  T zero{};
  std::vector<std::uint8_t> bytes;
  if (!lvt::dds::EncodeCdr(zero, bytes).ok()) Fail("EncodeCdr of a zero sample");
  out.push_back(bytes);
  return out;
}

// Samples with filled sequences, for the types whose sequences matter most.
template <>
std::vector<std::vector<std::uint8_t>> Samples<lvt_CameraFrame>() {
  lvt_CameraMarker markers[2] = {};
  for (int i = 0; i < 2; ++i) {
    markers[i].marker_id = static_cast<std::uint16_t>(i + 1);
    markers[i].u_raw_su = 2000;
    markers[i].v_raw_su = 2100;
    markers[i].intensity = 9;
    markers[i].u_corrected_su = -48.5;
    markers[i].v_corrected_su = 52.25;
    markers[i].u_normalized = -0.0063;
    markers[i].v_normalized = 0.0068;
    markers[i].t_sample_ns = 1000 + i;
  }
  lvt_CameraFrame frame{};
  frame.unit_id = 1;
  frame.frame_seq = 7;
  frame.t_exposure_start_ns = 1000;
  frame.t_exposure_end_ns = 4000;
  frame.internal_calibration_version = 1;
  frame.principal_distance_su = 7643.25;
  frame.markers._maximum = frame.markers._length = 2;
  frame.markers._buffer = markers;
  frame.t_published_ns = 5000;
  std::vector<std::uint8_t> bytes;
  if (!lvt::dds::EncodeCdr(frame, bytes).ok()) Fail("EncodeCdr(CameraFrame)");
  const lvt_CameraFrame empty{};
  std::vector<std::uint8_t> empty_bytes;
  if (!lvt::dds::EncodeCdr(empty, empty_bytes).ok()) Fail("EncodeCdr(empty CameraFrame)");
  return {bytes, empty_bytes};
}

template <>
std::vector<std::vector<std::uint8_t>> Samples<lvt_CameraRaw>() {
  lvt_RawMarker markers[3] = {};
  for (int i = 0; i < 3; ++i) {
    markers[i].marker_id = static_cast<std::uint16_t>(i);
    markers[i].u_su = static_cast<std::uint16_t>(100 * i);
    markers[i].v_su = 4095;
    markers[i].intensity = 15;
    markers[i].detected = i != 1;
    markers[i].t_sample_ns = 10 * i;
  }
  lvt_CameraRaw raw{};
  raw.unit_id = 2;
  raw.frame_seq = 1;
  raw.markers._maximum = raw.markers._length = 3;
  raw.markers._buffer = markers;
  std::vector<std::uint8_t> bytes;
  if (!lvt::dds::EncodeCdr(raw, bytes).ok()) Fail("EncodeCdr(CameraRaw)");
  return {bytes};
}

template <>
std::vector<std::vector<std::uint8_t>> Samples<lvt_Markers3D>() {
  std::int32_t units[2] = {1, 2};
  lvt_Marker3D marker{};
  marker.marker_id = 3;
  marker.position_m[0] = 0.5;
  marker.position_m[1] = 1.5;
  marker.position_m[2] = -0.25;
  marker.skew_normalized = 1e-3;
  marker.unit_ids._maximum = marker.unit_ids._length = 2;
  marker.unit_ids._buffer = units;
  lvt_Markers3D m{};
  m.seq = 4;
  m.t_ns = 123456789;
  m.units_used._maximum = m.units_used._length = 2;
  m.units_used._buffer = units;
  m.markers._maximum = m.markers._length = 1;
  m.markers._buffer = &marker;
  std::vector<std::uint8_t> bytes;
  if (!lvt::dds::EncodeCdr(m, bytes).ok()) Fail("EncodeCdr(Markers3D)");
  return {bytes};
}

struct Recorded {
  std::string name;
  std::vector<std::vector<std::uint8_t>> samples;
};

template <typename T>
Recorded Topic() {
  return {lvt::dds::TopicTraits<T>::kName, Samples<T>()};
}

void WriteRecording(const fs::path& path,
                    lvt::mcap::Compression compression,
                    const std::vector<Recorded>& topics,
                    std::string_view lab_config_text) {
  lvt::mcap::WriterOptions options;
  options.profile = lvt::recording::kProfile;
  options.compression = compression;
  options.chunk_size_bytes = 300;  // several chunks in a small file
  lvt::mcap::Status status;
  auto writer = lvt::mcap::Writer::Open(path, options, &status);
  if (!writer) return Fail(status.message);
  (void)writer->WriteMetadata(lvt::recording::kSessionMetadata,
                              {{"lab", "fuzz-seed"}, {"version", "0.1.0"}, {"file_index", "0"}});
  if (!lab_config_text.empty()) {
    (void)writer->WriteMetadata(lvt::recording::kLabConfigMetadata,
                                {{"text", std::string(lab_config_text)}, {"path", "lab.toml"}});
  }
  std::vector<std::uint16_t> channels;
  for (const Recorded& t : topics) {
    const std::string type = "lvt::" + t.name;
    const std::string_view idl = lvt::recording::SelfContainedIdlFor(type);
    const std::uint16_t schema =
        writer->AddSchema(type,
                          lvt::recording::kSchemaEncoding,
                          {reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size()});
    channels.push_back(writer->AddChannel(schema,
                                          t.name,
                                          lvt::recording::kMessageEncoding,
                                          {{lvt::recording::kChannelQosProfileKey, "sensor"}}));
  }
  std::uint64_t t_ns = 1'000'000;
  for (int round = 0; round < 2; ++round) {
    for (std::size_t i = 0; i < topics.size(); ++i) {
      for (const auto& sample : topics[i].samples) {
        t_ns += 5'000'000;
        (void)writer->WriteMessage(
            channels[i], static_cast<std::uint32_t>(round), t_ns, t_ns, sample);
      }
    }
  }
  (void)writer->WriteMetadata(lvt::recording::kTotalsMetadata, {{"complete", "true"}});
  status = writer->Close();
  if (!status.ok) return Fail(status.message);
  std::printf(
      "%8llu %s\n", static_cast<unsigned long long>(fs::file_size(path)), path.string().c_str());
}

void CheckRecording(const fs::path& path, bool expect_usable_topics) {
  std::string error;
  const auto file = lvt::recording::RecordingFile::FromBytes(ReadBytes(path), &error);
  if (!file) return Fail(path.string() + ": " + error);
  std::size_t usable = 0;
  for (const auto& t : file->topics()) usable += t.usable() ? 1 : 0;
  if (expect_usable_topics && usable == 0) Fail(path.string() + ": no usable topic");
}

void MakeRecordings(const fs::path& dir, std::string_view lab_config_text) {
  using lvt::mcap::Compression;
  fs::create_directories(dir);
  WriteRecording(dir / "camera-none.mcap",
                 Compression::kNone,
                 {Topic<lvt_CameraFrame>(), Topic<lvt_CameraRaw>()},
                 lab_config_text);
  WriteRecording(dir / "tracking-zstd.mcap",
                 Compression::kZstd,
                 {Topic<lvt_Markers3D>(), Topic<lvt_RigidBodyPose>()},
                 "");
  WriteRecording(dir / "state-lz4.mcap",
                 Compression::kLz4,
                 {Topic<lvt_MirrorState>(),
                  Topic<lvt_ServiceStatus>(),
                  Topic<lvt_UnitCalibration>(),
                  Topic<lvt_RigState>(),
                  Topic<lvt_GroundTruth>()},
                 "");
  for (const char* name : {"camera-none.mcap", "tracking-zstd.mcap", "state-lz4.mcap"})
    CheckRecording(dir / name, true);
  // Cut off as by SIGKILL: no summary, no footer, the last chunk half written.
  std::vector<std::uint8_t> bytes = ReadBytes(dir / "camera-none.mcap");
  bytes.resize(bytes.size() * 45 / 100);
  WriteText(dir / "camera-cut-off.mcap",
            {reinterpret_cast<const char*>(bytes.data()), bytes.size()});
  CheckRecording(dir / "camera-cut-off.mcap", false);
  // A plain MCAP file that is no recording: JSON messages, no schema.
  {
    lvt::mcap::WriterOptions options;
    options.compression = lvt::mcap::Compression::kNone;
    options.chunk_size_bytes = 64;
    lvt::mcap::Status status;
    const fs::path path = dir / "plain-json.mcap";
    auto writer = lvt::mcap::Writer::Open(path, options, &status);
    if (!writer) return Fail(status.message);
    const std::uint16_t channel = writer->AddChannel(0, "/log", "json");
    for (int i = 0; i < 4; ++i) {
      const std::string msg = "{\"i\":" + std::to_string(i) + "}";
      (void)writer->WriteMessage(channel,
                                 static_cast<std::uint32_t>(i),
                                 100u * i,
                                 100u * i,
                                 {reinterpret_cast<const std::uint8_t*>(msg.data()), msg.size()});
    }
    status = writer->Close();
    if (!status.ok) return Fail(status.message);
    std::printf(
        "%8llu %s\n", static_cast<unsigned long long>(fs::file_size(path)), path.string().c_str());
  }
}

// ---- calibration data ----

void MakeCalibrationData(const fs::path& dir) {
  using namespace lvt::io;
  fs::create_directories(dir);
  CalibrationData data;
  data.metadata.lab_name = "fuzz-lab";
  data.metadata.generator = "fuzz_make_seeds";
  data.metadata.seed = 7;
  data.metadata.frames_per_observation = 300;
  data.metadata.structure_reference = "thesis table 4.2 nominal";
  data.metadata.extra["plotter_grid_nodes"] = "51";
  data.units.push_back({1, "selspot-1", 655360, 200.0});
  data.units.push_back({2, "selspot-2", 655360, 200.0});
  for (int m = 1; m <= 4; ++m)
    data.structure.push_back({m, Eigen::Vector3d(0.1 * m, -0.05 * m, -0.1025)});
  data.structure_distances.push_back({1, 2, 0.1118, 1e-4});
  data.structure_distances.push_back({2, 4, 0.2236, 2e-4});
  for (int k = 0; k < 6; ++k) {
    PlotterObservation row;
    row.unit_id = 1 + k % 2;
    row.distance_index = k / 3;
    row.nominal_distance_m = 1.5 + 0.5 * row.distance_index;
    row.node_i = 10 + k;
    row.node_j = 20 + k;
    row.target_m = {0.01 * k - 0.025, 0.02 * k};
    row.image_su = {2048.0 + 30 * k, 2000.5 - 12.25 * k};
    row.image_std_su = {0.5, 0.75};
    row.intensity = 9.5;
    row.sample_count = 300;
    data.plotter.push_back(row);
  }
  for (int k = 0; k < 6; ++k) {
    LvtObservation row;
    row.unit_id = 1 + k % 2;
    row.placement = k / 4;
    row.table_step = 9000 * (k % 4);
    row.table_angle_rad = 2.0 * 3.141592653589793 * static_cast<double>(row.table_step) / 36000.0;
    row.encoder_count = 1000 * k - 2000;
    row.mirror_angle_rad =
        2.0 * 3.141592653589793 * static_cast<double>(row.encoder_count) / 655360.0;
    row.marker_id = 1 + k % 4;
    row.image_su = {1500.0 + 100 * k, 2500.0 - 50 * k};
    row.image_std_su = {0.25, 0.5};
    row.intensity = 12;
    row.sample_count = 299;
    data.lvt.push_back(row);
  }
  const std::string text = FormatCalibrationData(data);
  const CalibrationDataResult back = ParseCalibrationData(text, "seed");
  if (!back.usable()) return Fail("calibration data seed: " + back.status.ToString());
  WriteText(dir / "small.csv", text);
  // Version 1: without the optional [structure_distances] section.
  CalibrationData v1 = data;
  v1.structure_distances.clear();
  v1.lvt.resize(2);
  v1.plotter.resize(2);
  const std::string text_v1 = FormatCalibrationData(v1);
  if (!ParseCalibrationData(text_v1, "seed").usable()) return Fail("calibration data seed v1");
  WriteText(dir / "no-distances.csv", text_v1);
}

// ---- unit calibration files ----

std::string Compact(const std::string& text) { return nlohmann::json::parse(text).dump() + "\n"; }

void MakeUnitCalibration(const fs::path& dir) {
  using namespace lvt::io;
  using Table = lvt::photogrammetry::InternalCorrectionTable;
  fs::create_directories(dir);
  InternalCalibrationFile internal;
  internal.unit_id = 1;
  internal.camera = "selspot-1";
  internal.source = "calibration-data.csv";
  internal.principal_distance_su = 7643.25;
  internal.principal_point_su = {2049.5, 2046.75};
  internal.centre_in_plotter_m = {0.001, -0.002, 0.05};
  internal.ray_convergence_rms_m = 1e-4;
  internal.rays = 2601;
  for (int iv = Table::kInvalidOuterRings; iv < Table::kNodesPerAxis - Table::kInvalidOuterRings;
       ++iv) {
    for (int iu = Table::kInvalidOuterRings; iu < Table::kNodesPerAxis - Table::kInvalidOuterRings;
         ++iu) {
      // Few distinct values keep the seed small; some inner nodes invalid.
      const bool valid = (iu + iv) % 17 != 0;
      internal.table.SetNode(
          iu, iv, Eigen::Vector2d(0.5 * ((iu % 3) - 1), 0.25 * ((iv % 3) - 1)), valid);
    }
  }
  internal.fit = {2400, 0.15, 0.5, 0.08};
  internal.validation = {1250, 0.2, 0.7, 0.1};
  const std::string internal_text = Compact(FormatInternalCalibration(internal));
  const auto internal_back = ParseInternalCalibration(internal_text, "seed");
  if (!internal_back.usable()) return Fail("internal seed: " + internal_back.status.ToString());
  WriteText(dir / "unit1-internal.json", internal_text);

  LvtUnitCalibrationFile lvt;
  lvt.unit_id = 3;
  lvt.model.M_cm =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.1, 0.2, 1).normalized()).toRotationMatrix();
  lvt.model.M_om =
      Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 0.3, -0.2).normalized()).toRotationMatrix();
  lvt.model.x_cm = {0.01, -0.004, 0.1};
  lvt.model.x_om = {1.5, 2.0, -0.5};
  lvt.model.gamma_rad = 0.79;
  lvt.model.encoder_zero_rad = 0.002;
  lvt.model.encoder_harmonic_cycles = 2;
  lvt.model.encoder_harmonic_cos_rad = 1e-4;
  lvt.model.encoder_harmonic_sin_rad = -5e-5;
  lvt.harmonic_estimated = true;
  lvt.covariance_parameters = {"gamma", "encoder_zero", "x_om.z"};
  lvt.covariance = Eigen::Matrix3d::Identity() * 1e-6;
  lvt.covariance(0, 1) = lvt.covariance(1, 0) = 2e-7;
  lvt.rms_su = 0.31;
  lvt.num_observations = 1000;
  lvt.num_outliers = 2;
  lvt.verdict = "marginal";
  lvt.principal_distance_su = 7643.25;
  lvt.principal_point_su = {2049.5, 2046.75};
  lvt.internal_calibration = "unit3-internal.json";
  lvt.num_rejected_by_table = 17;
  const std::string lvt_text = FormatLvtUnitCalibration(lvt);
  const auto lvt_back = ParseLvtUnitCalibration(lvt_text, "seed");
  if (!lvt_back.usable()) return Fail("lvt seed: " + lvt_back.status.ToString());
  WriteText(dir / "unit3-lvt.json", lvt_text);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR (e.g. tests/fuzz/corpus)\n", argv[0]);
    return 2;
  }
  const fs::path corpus = argv[1];
  std::string lab_text;
  {
    // A recording carries its lab config; use the config seed when it is there.
    const std::vector<std::uint8_t> lab = ReadBytes(corpus / "lab_config" / "lab_full.toml");
    lab_text.assign(lab.begin(), lab.end());
  }
  MakeRecordings(corpus / "mcap_reader", lab_text);
  MakeCalibrationData(corpus / "calibration_data");
  MakeUnitCalibration(corpus / "unit_calibration");
  return failed ? 1 : 0;
}
