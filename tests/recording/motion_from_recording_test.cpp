// From a recording to motion-capture files: a small MCAP written here as the recorder writes
// (CDR samples, self-contained IDL schemas, the lab config as metadata) with a 200 Hz take
// that has a missing instant, a duplicate instant, a jittered one, flagged points, a body
// marker and free markers, and poses (one invalid). recording::ReadMotion must give exactly
// the trajectories, gaps, empty frame and rate that follow from docs/formats.md "Exporting a
// recording"; then the real `lvt export` writes every format from it, exports a cut-off copy
// with a warning, and refuses a foreign and a missing file with exit 2 and the file's name.
#include "recording/motion_from_recording.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dds/cdr.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "mcap/writer.h"
#include "process_util.h"
#include "recording/conventions.h"
#include "recording/idl_texts.h"

namespace lvt::recording {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr std::int64_t kT0 = 1'000'000'000'000;
constexpr std::int64_t kPeriod = 5'000'000;  // 200 Hz
constexpr int kInstants = 200;               // i = 0..199, of which i = 4 is not recorded
constexpr int kMissing = 4;
constexpr std::int64_t kJitter = 40'000;  // instant 6 is 40 us late
// Right after instant 3, a second instant 1 us later: it falls on frame 3 and must be left out.
constexpr std::int64_t kDuplicateOffset = 1'000;

const char* const kLab = R"([lab]
name = "export-test"

[[body]]
name = "wand"
marker_ids = [3, 5, 9]
markers_m = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]
)";

std::int64_t InstantTime(int i) { return kT0 + i * kPeriod + (i == 6 ? kJitter : 0); }

Eigen::Vector3d Position(int id, int i) { return {0.1 * id, 0.001 * i, 1.0 + 0.01 * id}; }

struct Point {
  int id = 0;
  lvt_Marker3DQuality quality = lvt_POINT_OK;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::vector<std::int32_t> units = {};
};

// What the tracker reconstructs at instant i, listed in an order unlike the label order.
std::vector<Point> PointsAt(int i) {
  std::vector<Point> points;
  points.push_back({42,
                    i == 7   ? lvt_POINT_HIGH_SKEW
                    : i == 8 ? lvt_POINT_EXTRAPOLATED
                             : lvt_POINT_OK,
                    Position(42, i),
                    {2}});
  points.push_back({9, lvt_POINT_HIGH_SKEW, Position(9, i), {1}});  // never data
  if (i == 10) points.push_back({7, lvt_POINT_OK, Position(7, i), {}});
  points.push_back({5, i == 2 ? lvt_POINT_REJECTED_BY_BODY : lvt_POINT_OK, Position(5, i), {1}});
  points.push_back({3, lvt_POINT_OK, Position(3, i), {1, 2}});
  return points;
}

std::vector<std::uint8_t> MarkersCdr(std::uint64_t seq,
                                     std::int64_t t_ns,
                                     std::vector<Point> points) {
  std::vector<lvt_Marker3D> markers(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    lvt_Marker3D& m = markers[k];
    m.marker_id = static_cast<std::uint16_t>(points[k].id);
    m.quality = points[k].quality;
    for (int a = 0; a < 3; ++a) m.position_m[a] = points[k].position[a];
    m.rms_ray_distance_m = 0.0001 * points[k].id;
    m.t_sample_ns = t_ns;
    dds::BorrowSequence(m.unit_ids, std::span<std::int32_t>(points[k].units));
  }
  lvt_Markers3D sample{};
  sample.seq = seq;
  sample.t_ns = t_ns;
  sample.t_published_ns = t_ns + 1'000'000;
  dds::BorrowSequence(sample.markers, std::span<lvt_Marker3D>(markers));
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(dds::EncodeCdr(sample, bytes).ok());
  return bytes;
}

Eigen::Matrix3d Rotation(int i) {
  const double a = 0.01 * i;
  Eigen::Matrix3d r;
  r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return r;
}

std::vector<std::uint8_t> PoseCdr(std::uint64_t seq, std::int64_t t_ns, int i, bool valid) {
  lvt_RigidBodyPose pose{};
  EXPECT_TRUE(dds::SetString(pose.body_name, "wand").ok());
  pose.seq = seq;
  pose.t_ns = t_ns;
  pose.valid = valid;
  const Eigen::Matrix3d r = Rotation(i);
  for (int row = 0; row < 3; ++row)
    for (int c = 0; c < 3; ++c) pose.global_from_body_rotation[3 * row + c] = r(row, c);
  pose.global_from_body_translation_m[0] = 0.001 * i;
  pose.global_from_body_translation_m[2] = 0.5;
  pose.rms_residual_m = 0.0002;
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(dds::EncodeCdr(pose, bytes).ok());
  return bytes;
}

std::span<const std::uint8_t> Bytes(std::string_view text) {
  return {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
}

struct RecordingSpec {
  bool markers = true;
  std::string markers_schema = std::string(SelfContainedIdlFor("lvt::Markers3D"));
};

// The take above as the recorder would write it, in small chunks so that a cut-off copy still
// holds complete chunks.
void WriteTake(const fs::path& path, const RecordingSpec& spec = {}) {
  mcap::WriterOptions options;
  options.profile = kProfile;
  options.chunk_size_bytes = 4096;
  mcap::Status status;
  auto writer = mcap::Writer::Open(path, options, &status);
  ASSERT_NE(writer, nullptr) << status.message;
  const std::uint16_t markers_schema =
      writer->AddSchema("lvt::Markers3D", kSchemaEncoding, Bytes(spec.markers_schema));
  const std::uint16_t pose_schema = writer->AddSchema(
      "lvt::RigidBodyPose", kSchemaEncoding, Bytes(SelfContainedIdlFor("lvt::RigidBodyPose")));
  const std::uint16_t markers = writer->AddChannel(markers_schema, "Markers3D", kMessageEncoding);
  const std::uint16_t poses = writer->AddChannel(pose_schema, "RigidBodyPose", kMessageEncoding);
  ASSERT_TRUE(writer->WriteMetadata(kLabConfigMetadata, {{"text", kLab}}).ok);
  auto write = [&](std::uint16_t channel, std::uint64_t seq, std::int64_t t, auto bytes) {
    const auto at = static_cast<std::uint64_t>(t);
    ASSERT_TRUE(writer->WriteMessage(channel, static_cast<std::uint32_t>(seq), at, at, bytes).ok);
  };
  for (int i = 0; i < kInstants; ++i) {
    if (i == kMissing) continue;
    const auto seq = static_cast<std::uint64_t>(i);
    if (spec.markers)
      write(markers, seq, InstantTime(i), MarkersCdr(seq, InstantTime(i), PointsAt(i)));
    write(poses, seq, InstantTime(i), PoseCdr(seq, InstantTime(i), i, i != 1));
    if (i == 3) {
      const std::int64_t t = InstantTime(3) + kDuplicateOffset;
      std::vector<Point> moved = PointsAt(3);
      for (Point& p : moved) p.position.x() += 1.0;
      if (spec.markers) write(markers, 1003, t, MarkersCdr(1003, t, moved));
      write(poses, 1003, t, PoseCdr(1003, t, 3, true));
    }
  }
  ASSERT_TRUE(writer->WriteMetadata(kTotalsMetadata, {{"complete", "true"}}).ok);
  ASSERT_TRUE(writer->Close().ok);
}

MotionFromRecording Read(const fs::path& path, MotionReadOptions options = {}) {
  std::string error;
  const auto file = RecordingFile::Open(path, &error);
  EXPECT_NE(file, nullptr) << error;
  if (file == nullptr) return {};
  return ReadMotion(*file, options);
}

TEST(MotionFromRecording, TrajectoriesGapsAndFramesFollowTheRecording) {
  const fs::path dir = test::ScratchFolder("recording", "export-library");
  WriteTake(dir / "take.mcap");
  MotionReadOptions options;
  options.read_poses = true;
  const MotionFromRecording m = Read(dir / "take.mcap", options);
  ASSERT_TRUE(m.ok()) << m.error;
  EXPECT_TRUE(m.warnings.empty()) << m.warnings.front();
  EXPECT_TRUE(m.complete);
  EXPECT_EQ(m.labels_from, "recording");
  EXPECT_DOUBLE_EQ(m.rate_hz, 200.0);
  const io::MotionTrajectories& motion = m.motion;
  EXPECT_DOUBLE_EQ(motion.rate_hz, 200.0);
  EXPECT_EQ(motion.first_t_ns, kT0);
  // Bodies' markers in marker_ids order, then the others by id; marker 9 was never data.
  EXPECT_EQ(motion.marker_labels, (std::vector<std::string>{"wand_1", "wand_2", "M007", "M042"}));
  EXPECT_EQ(motion.marker_ids, (std::vector<int>{3, 5, 7, 42}));
  ASSERT_EQ(motion.frames.size(), 200u);
  EXPECT_EQ(m.instants, 199u);
  EXPECT_EQ(m.empty_frames, 1u);
  EXPECT_EQ(m.duplicate_instants, 1u);
  // 9 in each of the 199 exported instants, 5 at instant 2, 42 at instant 7.
  EXPECT_EQ(m.markers_flagged_as_gaps, 201u);
  EXPECT_EQ(m.gaps, (std::vector<std::size_t>{1, 2, 199, 2}));

  for (const io::MarkerSample& s : motion.frames[kMissing]) EXPECT_FALSE(s.present);
  EXPECT_EQ(motion.frame_t_ns[kMissing], kT0 + kMissing * kPeriod);
  EXPECT_EQ(motion.frame_t_ns[6], kT0 + 6 * kPeriod + kJitter);
  EXPECT_FALSE(motion.frames[2][1].present) << "POINT_REJECTED_BY_BODY is a gap";
  EXPECT_FALSE(motion.frames[7][3].present) << "POINT_HIGH_SKEW is a gap";
  EXPECT_TRUE(motion.frames[8][3].present) << "POINT_EXTRAPOLATED is data";
  EXPECT_TRUE(motion.frames[10][2].present);
  EXPECT_FALSE(motion.frames[11][2].present);
  const io::MarkerSample& wand_1 = motion.frames[3][0];
  ASSERT_TRUE(wand_1.present);
  EXPECT_EQ(wand_1.position_m, Position(3, 3)) << "the first instant on a frame stands";
  EXPECT_DOUBLE_EQ(wand_1.residual_m, 0.0003);
  EXPECT_EQ(wand_1.unit_mask, 0b11);
  EXPECT_EQ(motion.frames[150][3].position_m, Position(42, 150));
  EXPECT_EQ(motion.frames[150][3].unit_mask, 0b10);

  ASSERT_EQ(motion.body_names, std::vector<std::string>{"wand"});
  ASSERT_EQ(motion.body_frames.size(), 200u);
  EXPECT_FALSE(motion.body_frames[1][0].valid) << "valid = false stays an invalid row";
  EXPECT_FALSE(motion.body_frames[kMissing][0].valid);
  const io::BodySample& pose = motion.body_frames[5][0];
  ASSERT_TRUE(pose.valid);
  EXPECT_TRUE(pose.R_global_from_body.isApprox(Rotation(5)));
  EXPECT_EQ(pose.t_m, Eigen::Vector3d(0.005, 0.0, 0.5));
  EXPECT_TRUE(motion.body_frames[3][0].R_global_from_body.isApprox(Rotation(3)));
  EXPECT_EQ(m.poses_left_out, 1u) << "the duplicate instant's pose";
  ASSERT_EQ(m.bodies.size(), 1u);
  EXPECT_EQ(m.bodies[0].valid_frames, 198u);
  EXPECT_EQ(m.bodies[0].invalid_frames, 2u);
}

TEST(MotionFromRecording, LabelsFromAnotherLabAndAPartOfTheTake) {
  const fs::path dir = test::ScratchFolder("recording", "export-part");
  WriteTake(dir / "take.mcap");
  MotionReadOptions options;
  options.bodies = std::vector<config::BodyConfig>{};
  options.from_s = 0.5;
  options.to_s = 0.6;
  const MotionFromRecording m = Read(dir / "take.mcap", options);
  ASSERT_TRUE(m.ok()) << m.error;
  EXPECT_EQ(m.labels_from, "option");
  EXPECT_EQ(m.motion.marker_labels, (std::vector<std::string>{"M003", "M005", "M042"}));
  EXPECT_EQ(m.motion.frames.size(), 21u);  // instants 100..120
  EXPECT_EQ(m.motion.first_t_ns, InstantTime(100));
  EXPECT_TRUE(m.motion.body_names.empty());

  const LabBodies lab = ParseLabBodies(kLab, "lab.toml", dir);
  ASSERT_TRUE(lab.error.empty()) << lab.error;
  EXPECT_EQ(MarkerLabel(lab.bodies, 9), "wand_3");
  EXPECT_EQ(MarkerLabel(lab.bodies, 17), "M017");
  EXPECT_EQ(MarkerLabel(lab.bodies, 120), "M120");
  EXPECT_FALSE(ParseLabBodies("[[body]]\nname = 3\n", "bad.toml", dir).error.empty());
}

TEST(MotionFromRecording, RefusesWhatItCannotExport) {
  const fs::path dir = test::ScratchFolder("recording", "export-refusals");
  WriteTake(dir / "other-version.mcap",
            {true, "module lvt { @final struct Markers3D { long long t_ns; }; };"});
  MotionFromRecording m = Read(dir / "other-version.mcap");
  EXPECT_NE(m.error.find("other-version.mcap"), std::string::npos) << m.error;
  EXPECT_NE(m.error.find("another version of lvt::Markers3D"), std::string::npos) << m.error;

  WriteTake(dir / "no-markers.mcap", {false});
  m = Read(dir / "no-markers.mcap");
  EXPECT_NE(m.error.find("no-markers.mcap has no Markers3D messages (was the tracker running?"),
            std::string::npos)
      << m.error;

  MotionReadOptions late;
  late.from_s = 5.0;
  WriteTake(dir / "take.mcap");
  m = Read(dir / "take.mcap", late);
  EXPECT_NE(m.error.find("no Markers3D instant between"), std::string::npos) << m.error;
}

// `lvt export` as a process; its exit code and its output.
std::pair<int, std::string> Export(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {(test::BinaryDir() / "bin" / "lvt").string(), "export"};
  argv.insert(argv.end(), args.begin(), args.end());
  test::Child child(argv);
  EXPECT_TRUE(child.started()) << child.error();
  const std::optional<int> code = child.Wait(60s);
  EXPECT_TRUE(code.has_value()) << "lvt export did not end: " << child.output();
  return {code.value_or(-1), child.output()};
}

std::uintmax_t Size(const fs::path& p) {
  std::error_code ec;
  const std::uintmax_t n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

TEST(LvtExport, WritesEveryFormatAndSumsUp) {
  const fs::path dir = test::ScratchFolder("recording", "export-cli");
  WriteTake(dir / "take.mcap");
  const auto [code, output] = Export({(dir / "take.mcap").string(),
                                      "--c3d",
                                      (dir / "take.c3d").string(),
                                      "--trc",
                                      (dir / "take.trc").string(),
                                      "--csv",
                                      (dir / "take.csv").string(),
                                      "--bodies",
                                      (dir / "bodies.csv").string(),
                                      "--summary",
                                      (dir / "summary.json").string()});
  ASSERT_EQ(code, 0) << output;
  for (const char* f : {"take.c3d", "take.trc", "take.csv", "bodies.csv"})
    EXPECT_GT(Size(dir / f), 0u) << f;
  EXPECT_NE(output.find("200 frames at 200.000 Hz"), std::string::npos) << output;
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["frames"], 200);
  EXPECT_EQ(j["empty_frames"], 1);
  EXPECT_EQ(j["rate_hz"], 200.0);
  EXPECT_EQ(j["trajectories"], 4);
  EXPECT_EQ(j["gaps"]["wand_2"], 2);
  EXPECT_EQ(j["markers_flagged_as_gaps"], 201);
  EXPECT_EQ(j["bodies"][0]["name"], "wand");
  EXPECT_EQ(j["outputs"]["c3d"], (dir / "take.c3d").string());
}

TEST(LvtExport, ACutOffRecordingExportsWhatItHoldsWithAWarning) {
  const fs::path dir = test::ScratchFolder("recording", "export-cut");
  WriteTake(dir / "take.mcap");
  std::ifstream in(dir / "take.mcap", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.resize(bytes.size() * 6 / 10);
  std::ofstream(dir / "cut.mcap", std::ios::binary) << bytes;
  const auto [code, output] = Export({(dir / "cut.mcap").string(),
                                      "--csv",
                                      (dir / "cut.csv").string(),
                                      "--summary",
                                      (dir / "summary.json").string()});
  EXPECT_EQ(code, 3) << output;
  EXPECT_NE(
      output.find("warning: " + (dir / "cut.mcap").string() + " was not closed by the recorder"),
      std::string::npos)
      << output;
  EXPECT_GT(Size(dir / "cut.csv"), 0u);
  std::ifstream summary(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(summary, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_GT(j["frames"].get<int>(), 10);
  EXPECT_LT(j["frames"].get<int>(), 200);
  EXPECT_EQ(j["complete"], false);
}

TEST(LvtExport, ForeignAndMissingFilesAreRefusedByName) {
  const fs::path dir = test::ScratchFolder("recording", "export-bad");
  std::ofstream(dir / "notes.mcap") << "these are notes, not a recording\n";
  auto [code, output] = Export({(dir / "notes.mcap").string(), "--c3d", (dir / "x.c3d").string()});
  EXPECT_EQ(code, 2) << output;
  EXPECT_NE(output.find((dir / "notes.mcap").string() + ": not an MCAP file"), std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir / "x.c3d"));

  std::tie(code, output) =
      Export({(dir / "missing.mcap").string(), "--trc", (dir / "x.trc").string()});
  EXPECT_EQ(code, 2) << output;
  EXPECT_NE(output.find((dir / "missing.mcap").string()), std::string::npos) << output;

  std::tie(code, output) = Export({(dir / "notes.mcap").string()});
  EXPECT_EQ(code, 2) << output;
  EXPECT_NE(output.find("give at least one output"), std::string::npos) << output;
}

}  // namespace
}  // namespace lvt::recording
