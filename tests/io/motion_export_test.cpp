// Motion-capture exports (io/c3d_writer.h, io/trc_writer.h, io/motion_csv.h): a C3D file read
// back by the tests' own reader from the C3D.org guide gives the same points, gaps, residuals,
// labels and frame range; the TRC file has the lines OpenSim's reader requires; the CSV files
// have their columns, gaps and values; bad input is refused with the file named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "c3d_test_reader.h"
#include "io/c3d_writer.h"
#include "io/motion_csv.h"
#include "io/trc_writer.h"

namespace {

using lvt::io::ExportOptions;
using lvt::io::MarkerSample;
using lvt::io::MotionTrajectories;
using lvt::io::UpAxis;

class MotionExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("lvt_motion_export_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path Path(const std::string& name) const { return dir_ / name; }

  std::filesystem::path dir_;
};

// Five trajectories over 200 frames at 100 Hz in a 10 m lab: one with a 30-frame gap, one
// absent on the first and the last frame, and random single dropouts elsewhere.
MotionTrajectories Recording(int frames = 200) {
  MotionTrajectories m;
  m.rate_hz = 100.0;
  m.first_t_ns = 1'700'000'000'000'000'000;
  m.marker_labels = {"pelvis_0", "pelvis_1", "M017", "M018", "thigh_2"};
  m.marker_ids = {3, 4, 17, 18, 40};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-5.0, 5.0);
  std::uniform_real_distribution<double> z(0.0, 2.5);
  std::uniform_real_distribution<double> residual(1e-5, 2e-3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int f = 0; f < frames; ++f) {
    std::vector<MarkerSample> frame;
    for (int k = 0; k < 5; ++k) {
      MarkerSample s;
      s.present = u(rng) > 0.05;
      if (k == 2 && f >= 50 && f < 80) s.present = false;
      if (k == 4 && (f == 0 || f == frames - 1)) s.present = false;
      s.position_m = Eigen::Vector3d(xy(rng), xy(rng), z(rng));
      s.residual_m = residual(rng);
      s.unit_mask = static_cast<std::uint8_t>(k == 3 ? 0xFF : (1 << k) | 1);
      frame.push_back(s);
    }
    m.frames.push_back(frame);
  }
  return m;
}

Eigen::Vector3d InFile(const Eigen::Vector3d& p_m, const ExportOptions& o) {
  const double units = o.units == "mm" ? 1000.0 : 1.0;
  const Eigen::Vector3d p = units * p_m;
  if (o.up == UpAxis::kY) return {p.x(), p.z(), -p.y()};
  return p;
}

std::vector<std::string> Lines(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// Every field between separators, empty ones included.
std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> out(1);
  for (const char c : line) {
    if (c == separator) {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

void ExpectRefused(const lvt::io::IoStatus& status,
                   const std::filesystem::path& path,
                   const std::string& words) {
  EXPECT_FALSE(status.ok);
  EXPECT_EQ(status.file, path.string());
  EXPECT_NE(status.message.find(words), std::string::npos) << status.ToString();
  EXPECT_FALSE(std::filesystem::exists(path)) << "a refused export must leave no file";
}

void CheckC3dRoundTrip(const MotionTrajectories& m,
                       const ExportOptions& o,
                       const std::filesystem::path& path) {
  ASSERT_TRUE(lvt::io::WriteC3d(m, o, path).ok);
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  const c3d_test::File c3d = c3d_test::Read(path);
  ASSERT_EQ(c3d.error, "");
  EXPECT_EQ(c3d.parameter_block, 2);
  EXPECT_EQ(c3d.data_key, 0x50);
  EXPECT_EQ(c3d.processor, 84);
  EXPECT_EQ(c3d.header_points, 5);
  EXPECT_EQ(c3d.header_analog_per_frame_total, 0);
  EXPECT_EQ(c3d.header_first_frame, 1);
  EXPECT_EQ(c3d.header_last_frame, static_cast<int>(m.frames.size()));
  EXPECT_EQ(c3d.header_event_key, 12345);
  EXPECT_FLOAT_EQ(c3d.header_rate, 100.0f);
  ASSERT_NE(c3d.Find("POINT", "SCALE"), nullptr);
  const float scale = c3d.Find("POINT", "SCALE")->Float();
  EXPECT_LT(scale, 0.0f);
  EXPECT_EQ(c3d.header_scale, scale);
  EXPECT_EQ(c3d.header_data_start, static_cast<int>(c3d.Find("POINT", "DATA_START")->Uint16()));
  EXPECT_EQ(c3d.header_data_start, 2 + c3d.parameter_blocks);
  EXPECT_EQ(c3d.Find("POINT", "USED")->Int16(), 5);
  EXPECT_FLOAT_EQ(c3d.Find("POINT", "RATE")->Float(), 100.0f);
  EXPECT_EQ(c3d.Find("POINT", "LABELS")->Texts(), m.marker_labels);
  EXPECT_EQ(c3d.Find("POINT", "DESCRIPTIONS")->Texts().size(), 5u);
  EXPECT_EQ(c3d.Find("POINT", "UNITS")->Text(), o.units);
  EXPECT_TRUE(c3d.Find("POINT", "RATE")->locked);
  EXPECT_EQ(c3d.Find("ANALOG", "USED")->Int16(), 0);
  ASSERT_NE(c3d.Find("ANALOG", "RATE"), nullptr);
  EXPECT_EQ(c3d.Find("TRIAL", "ACTUAL_START_FIELD")->Uint16(0), 1u);
  EXPECT_EQ(c3d.Find("TRIAL", "ACTUAL_END_FIELD")->Uint16(0), m.frames.size());
  EXPECT_EQ(c3d.Find("TRIAL", "ACTUAL_END_FIELD")->Uint16(1), 0u);
  EXPECT_EQ(c3d.Find("MANUFACTURER", "COMPANY")->Text(), "Large Volume TRACK");
  EXPECT_EQ(c3d.Find("MANUFACTURER", "SOFTWARE")->Text(), "lvt");
  ASSERT_NE(c3d.Find("LVT", "MARKER_IDS"), nullptr);
  EXPECT_EQ(c3d.Find("LVT", "MARKER_IDS")->Int16(2), 17);
  EXPECT_EQ(c3d.Find("LVT", "FIRST_T_NS")->Text(), std::to_string(m.first_t_ns));
  EXPECT_EQ(c3d.groups,
            (std::vector<std::string>{"POINT", "ANALOG", "TRIAL", "MANUFACTURER", "LVT"}));

  ASSERT_EQ(c3d.frame_count, static_cast<std::int64_t>(m.frames.size()));
  ASSERT_EQ(c3d.frames.size(), m.frames.size());
  const std::size_t data_bytes = m.frames.size() * 5 * 16;
  EXPECT_EQ(
      c3d.file_bytes,
      512 * static_cast<std::size_t>(c3d.header_data_start - 1) + (data_bytes + 511) / 512 * 512);
  const double unit = std::fabs(static_cast<double>(scale));
  const double per_m = o.units == "mm" ? 1000.0 : 1.0;
  for (std::size_t f = 0; f < m.frames.size(); ++f) {
    for (std::size_t k = 0; k < 5; ++k) {
      const MarkerSample& s = m.frames[f][k];
      const c3d_test::Point& p = c3d.frames[f][k];
      ASSERT_EQ(p.valid, s.present) << "frame " << f + 1 << " point " << k;
      if (!s.present) {
        // "invalid point": residual word -1 and coordinates 0.
        EXPECT_EQ(p.fourth_word, -1.0f);
        EXPECT_EQ(p.x, 0.0f);
        EXPECT_EQ(p.y, 0.0f);
        EXPECT_EQ(p.z, 0.0f);
        continue;
      }
      const Eigen::Vector3d want = InFile(s.position_m, o);
      const double tolerance = 1e-6 * want.cwiseAbs().maxCoeff() + 1e-9;
      EXPECT_NEAR(p.x, want.x(), tolerance);
      EXPECT_NEAR(p.y, want.y(), tolerance);
      EXPECT_NEAR(p.z, want.z(), tolerance);
      EXPECT_EQ(p.camera_mask, s.unit_mask & 0x7F);
      // One byte of |scale| units, at least one count (0 would mean "not measured").
      const double r = s.residual_m * per_m;
      EXPECT_GE(p.residual, unit * 0.999);
      if (r >= unit / 2) {
        EXPECT_NEAR(p.residual, r, unit / 2 + 1e-9);
      }
    }
  }
}

TEST_F(MotionExportTest, C3dReadsBackYUpMillimetres) {
  CheckC3dRoundTrip(Recording(), ExportOptions{}, Path("trial.c3d"));
}

TEST_F(MotionExportTest, C3dReadsBackZUpMetres) {
  ExportOptions o;
  o.up = UpAxis::kZ;
  o.units = "m";
  CheckC3dRoundTrip(Recording(), o, Path("trial_m.c3d"));
}

TEST_F(MotionExportTest, YUpRotatesLabZToFileY) {
  MotionTrajectories m = Recording(3);
  m.frames[1][0].present = true;
  m.frames[1][0].position_m = Eigen::Vector3d(1.0, 2.0, 3.0);
  ASSERT_TRUE(lvt::io::WriteC3d(m, ExportOptions{}, Path("axes.c3d")).ok);
  const c3d_test::File c3d = c3d_test::Read(Path("axes.c3d"));
  ASSERT_EQ(c3d.error, "");
  EXPECT_FLOAT_EQ(c3d.frames[1][0].x, 1000.0f);
  EXPECT_FLOAT_EQ(c3d.frames[1][0].y, 3000.0f);  // lab +z is file +y
  EXPECT_FLOAT_EQ(c3d.frames[1][0].z, -2000.0f);
  EXPECT_EQ(c3d.Find("POINT", "Y_SCREEN")->Text(), "+Y");
  EXPECT_EQ(c3d.Find("LVT", "UP_AXIS")->Text(), "+Y");
  // The swap is a proper rotation: right-handed axes stay right-handed.
  EXPECT_NEAR(lvt::io::ExportAxesFromLab(UpAxis::kY).determinant(), 1.0, 1e-15);
}

TEST_F(MotionExportTest, C3dBeyond65535FramesUsesTheSpecExtensions) {
  MotionTrajectories m;
  m.rate_hz = 200.0;
  m.marker_labels = {"M001"};
  m.frames.assign(70000, std::vector<MarkerSample>(1));
  m.frames[69999][0].present = true;
  m.frames[69999][0].position_m = Eigen::Vector3d(0.5, 0.25, 1.0);
  m.frames[69999][0].residual_m = 1e-3;
  ASSERT_TRUE(lvt::io::WriteC3d(m, ExportOptions{}, Path("long.c3d")).ok);
  const c3d_test::File c3d = c3d_test::Read(Path("long.c3d"));
  ASSERT_EQ(c3d.error, "");
  EXPECT_EQ(c3d.header_last_frame, 65535);
  EXPECT_EQ(c3d.Find("POINT", "FRAMES")->type, 4);
  EXPECT_FLOAT_EQ(c3d.Find("POINT", "FRAMES")->Float(), 70000.0f);
  EXPECT_FLOAT_EQ(c3d.Find("POINT", "LONG_FRAMES")->Float(), 70000.0f);
  EXPECT_EQ(c3d.Find("TRIAL", "ACTUAL_END_FIELD")->Uint16(0) +
                65536u * c3d.Find("TRIAL", "ACTUAL_END_FIELD")->Uint16(1),
            70000u);
  ASSERT_EQ(c3d.frame_count, 70000);
  EXPECT_FALSE(c3d.frames[69998][0].valid);
  ASSERT_TRUE(c3d.frames[69999][0].valid);
  EXPECT_FLOAT_EQ(c3d.frames[69999][0].y, 1000.0f);
}

TEST_F(MotionExportTest, C3dRefusesWhatItCannotHold) {
  MotionTrajectories m = Recording(4);
  m.marker_labels[1] = std::string(33, 'L');
  ExpectRefused(lvt::io::WriteC3d(m, ExportOptions{}, Path("long_label.c3d")),
                Path("long_label.c3d"),
                "longer than 32");
  // The text formats have no such width: the same label goes into TRC and CSV.
  EXPECT_TRUE(lvt::io::WriteTrc(m, ExportOptions{}, Path("long_label.trc")).ok);
  EXPECT_TRUE(lvt::io::WriteMarkerCsv(m, ExportOptions{}, Path("long_label.csv")).ok);

  MotionTrajectories many;
  many.rate_hz = 100;
  for (int k = 0; k < 256; ++k) many.marker_labels.push_back("M" + std::to_string(k));
  many.frames.assign(2, std::vector<MarkerSample>(256));
  ExpectRefused(
      lvt::io::WriteC3d(many, ExportOptions{}, Path("many.c3d")), Path("many.c3d"), "at most 255");
}

TEST_F(MotionExportTest, TrcHasTheLinesOpenSimRequires) {
  const MotionTrajectories m = Recording();
  const ExportOptions o;
  ASSERT_TRUE(lvt::io::WriteTrc(m, o, Path("walk.trc")).ok);
  const std::vector<std::string> lines = Lines(Path("walk.trc"));
  ASSERT_EQ(lines.size(), 6u + 200u);
  EXPECT_EQ(Split(lines[0], '\t'),
            (std::vector<std::string>{"PathFileType", "4", "(X/Y/Z)", "walk.trc"}));
  EXPECT_EQ(Split(lines[1], '\t'),
            (std::vector<std::string>{"DataRate",
                                      "CameraRate",
                                      "NumFrames",
                                      "NumMarkers",
                                      "Units",
                                      "OrigDataRate",
                                      "OrigDataStartFrame",
                                      "OrigNumFrames"}));
  std::vector<std::string> values = Split(lines[2], '\t');
  if (values.back().empty()) values.pop_back();
  EXPECT_EQ(values, (std::vector<std::string>{"100", "100", "200", "5", "mm", "100", "1", "200"}));
  std::vector<std::string> want_labels{"Frame#", "Time"};
  std::vector<std::string> want_axes{"", ""};
  for (int k = 0; k < 5; ++k) {
    for (const std::string& x :
         {m.marker_labels[static_cast<std::size_t>(k)], std::string(), std::string()}) {
      want_labels.push_back(x);
    }
    for (const char* axis : {"X", "Y", "Z"}) want_axes.push_back(axis + std::to_string(k + 1));
  }
  want_labels.emplace_back();  // every field ends with a tab
  want_axes.emplace_back();
  EXPECT_EQ(Split(lines[3], '\t'), want_labels);
  EXPECT_EQ(Split(lines[4], '\t'), want_axes);
  EXPECT_EQ(lines[5], "");

  for (std::size_t f = 0; f < 200; ++f) {
    std::vector<std::string> row = Split(lines[6 + f], '\t');
    // As OpenSim tokenizes: the tab after the last field opens no further field.
    ASSERT_EQ(row.back(), "");
    row.pop_back();
    ASSERT_EQ(row.size(), 2u + 3u * 5u) << "frame " << f + 1;
    EXPECT_EQ(row[0], std::to_string(f + 1));
    EXPECT_DOUBLE_EQ(std::stod(row[1]), static_cast<double>(f) / 100.0);
    for (std::size_t k = 0; k < 5; ++k) {
      const MarkerSample& s = m.frames[f][k];
      for (std::size_t axis = 0; axis < 3; ++axis) {
        const std::string& cell = row[2 + 3 * k + axis];
        if (!s.present) {
          EXPECT_EQ(cell, "") << "gap at frame " << f + 1;
        } else {
          EXPECT_NEAR(std::stod(cell), InFile(s.position_m, o)[static_cast<int>(axis)], 1e-9);
        }
      }
    }
  }
  // A known cell: trajectory 3 (M017) is in its gap at frame 60, and frame 10's x of pelvis_0.
  EXPECT_EQ(Split(lines[6 + 59], '\t')[2 + 3 * 2], "");
  ASSERT_TRUE(m.frames[9][0].present);
  EXPECT_NEAR(
      std::stod(Split(lines[6 + 9], '\t')[2]), 1000.0 * m.frames[9][0].position_m.x(), 1e-9);
}

TEST_F(MotionExportTest, MarkerCsvColumnsGapsAndValues) {
  MotionTrajectories m = Recording();
  m.frame_t_ns.clear();
  ExportOptions o;
  o.up = UpAxis::kZ;
  ASSERT_TRUE(lvt::io::WriteMarkerCsv(m, o, Path("markers.csv")).ok);
  const std::vector<std::string> lines = Lines(Path("markers.csv"));
  ASSERT_EQ(lines.size(), 201u);
  std::vector<std::string> header = Split(lines[0], ',');
  ASSERT_EQ(header.size(), 3u + 4u * 5u);
  EXPECT_EQ(header[0], "frame");
  EXPECT_EQ(header[1], "t_s");
  EXPECT_EQ(header[2], "lab_t_ns");
  EXPECT_EQ(header[3], "pelvis_0_x_mm");
  EXPECT_EQ(header[6], "pelvis_0_residual_mm");
  EXPECT_EQ(header[3 + 4 * 2 + 1], "M017_y_mm");
  for (std::size_t f = 0; f < 200; ++f) {
    const std::vector<std::string> row = Split(lines[1 + f], ',');
    ASSERT_EQ(row.size(), header.size());
    EXPECT_EQ(row[0], std::to_string(f + 1));
    EXPECT_EQ(std::stoll(row[2]), m.first_t_ns + static_cast<std::int64_t>(f) * 10'000'000);
    for (std::size_t k = 0; k < 5; ++k) {
      const MarkerSample& s = m.frames[f][k];
      if (!s.present) {
        for (std::size_t c = 0; c < 4; ++c) EXPECT_EQ(row[3 + 4 * k + c], "");
        continue;
      }
      EXPECT_NEAR(std::stod(row[3 + 4 * k + 2]), 1000.0 * s.position_m.z(), 1e-9);
      EXPECT_NEAR(std::stod(row[3 + 4 * k + 3]), 1000.0 * s.residual_m, 1e-12);
    }
  }
}

TEST_F(MotionExportTest, BodyCsvQuaternionPositionAndInvalidRows) {
  MotionTrajectories m;
  m.rate_hz = 50.0;
  m.first_t_ns = 1000;
  m.frame_t_ns = {1000, 21000, 41000};
  m.body_names = {"pelvis", "thigh"};
  m.body_frames.assign(3, std::vector<lvt::io::BodySample>(2));
  lvt::io::BodySample& pose = m.body_frames[1][0];
  pose.valid = true;
  pose.R_global_from_body = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.t_m = Eigen::Vector3d(1.0, 2.0, 0.9);
  pose.rms_residual_m = 4e-4;
  ASSERT_TRUE(lvt::io::WriteBodyCsv(m, ExportOptions{}, Path("bodies.csv")).ok);
  const std::vector<std::string> lines = Lines(Path("bodies.csv"));
  ASSERT_EQ(lines.size(), 4u);
  const std::vector<std::string> header = Split(lines[0], ',');
  ASSERT_EQ(header.size(), 3u + 9u * 2u);
  EXPECT_EQ(header[3], "pelvis_valid");
  EXPECT_EQ(header[7], "pelvis_qw");
  EXPECT_EQ(header[11], "pelvis_rms_mm");
  EXPECT_EQ(header[12], "thigh_valid");
  const std::vector<std::string> row = Split(lines[2], ',');
  ASSERT_EQ(row.size(), header.size());
  EXPECT_EQ(row[2], "21000");
  EXPECT_EQ(row[3], "1");
  EXPECT_NEAR(std::stod(row[4]), 1000.0, 1e-9);
  EXPECT_NEAR(std::stod(row[5]), 900.0, 1e-9);  // Y-up: lab z
  EXPECT_NEAR(std::stod(row[6]), -2000.0, 1e-9);
  const Eigen::Quaterniond q(
      std::stod(row[7]), std::stod(row[8]), std::stod(row[9]), std::stod(row[10]));
  EXPECT_GE(q.w(), 0.0);
  Eigen::Matrix3d y_up;  // (x, y, z)_file = (x, z, -y)_lab, spelt out here, not the writer's
  y_up << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Eigen::Matrix3d want = y_up * pose.R_global_from_body;
  EXPECT_LT((q.toRotationMatrix() - want).norm(), 1e-12);
  EXPECT_NEAR(std::stod(row[11]), 0.4, 1e-12);
  const std::vector<std::string> invalid = Split(lines[1], ',');
  ASSERT_EQ(invalid.size(), header.size());
  EXPECT_EQ(invalid[3], "0");
  for (std::size_t c = 4; c < 12; ++c) EXPECT_EQ(invalid[c], "");

  m.body_frames[2][1].valid = true;
  m.body_frames[2][1].R_global_from_body = 2.0 * Eigen::Matrix3d::Identity();
  ExpectRefused(lvt::io::WriteBodyCsv(m, ExportOptions{}, Path("bad.csv")),
                Path("bad.csv"),
                "frame 3, 'thigh': R_global_from_body is not a rotation");
}

TEST_F(MotionExportTest, EmptyRecordingsAreRefused) {
  MotionTrajectories none = Recording(0);
  ExpectRefused(
      lvt::io::WriteC3d(none, ExportOptions{}, Path("a.c3d")), Path("a.c3d"), "no frames");
  ExpectRefused(
      lvt::io::WriteTrc(none, ExportOptions{}, Path("a.trc")), Path("a.trc"), "no frames");
  ExpectRefused(
      lvt::io::WriteMarkerCsv(none, ExportOptions{}, Path("a.csv")), Path("a.csv"), "no frames");
  ExpectRefused(
      lvt::io::WriteBodyCsv(none, ExportOptions{}, Path("b.csv")), Path("b.csv"), "no frames");
  MotionTrajectories no_markers = Recording(3);
  no_markers.marker_labels.clear();
  no_markers.marker_ids.clear();
  for (auto& frame : no_markers.frames) frame.clear();
  ExpectRefused(lvt::io::WriteTrc(no_markers, ExportOptions{}, Path("c.trc")),
                Path("c.trc"),
                "no marker trajectories");
}

TEST_F(MotionExportTest, NonFiniteAndMalformedInputIsRefusedNotWritten) {
  MotionTrajectories m = Recording(20);
  m.frames[12][3].present = true;
  m.frames[12][3].position_m.y() = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [name, status] :
       {std::pair{"n.c3d", lvt::io::WriteC3d(m, ExportOptions{}, Path("n.c3d"))},
        std::pair{"n.trc", lvt::io::WriteTrc(m, ExportOptions{}, Path("n.trc"))},
        std::pair{"n.csv", lvt::io::WriteMarkerCsv(m, ExportOptions{}, Path("n.csv"))}}) {
    ExpectRefused(status, Path(name), "frame 13, 'M018': position is not finite");
  }
  m = Recording(5);
  m.marker_labels[4] = "M017";
  ExpectRefused(
      lvt::io::WriteTrc(m, ExportOptions{}, Path("d.trc")), Path("d.trc"), "'M017' appears twice");
  m = Recording(5);
  m.marker_labels[0] = "left knee";
  ExpectRefused(
      lvt::io::WriteMarkerCsv(m, ExportOptions{}, Path("s.csv")), Path("s.csv"), "'left knee'");
  m = Recording(5);
  ExportOptions inches;
  inches.units = "in";
  ExpectRefused(lvt::io::WriteC3d(m, inches, Path("i.c3d")), Path("i.c3d"), "units");
  m.rate_hz = 0;
  ExpectRefused(lvt::io::WriteC3d(m, ExportOptions{}, Path("r.c3d")), Path("r.c3d"), "rate_hz");
}

TEST_F(MotionExportTest, UnwritablePathIsNamed) {
  const MotionTrajectories m = Recording(5);
  const std::filesystem::path nowhere = Path("no_such_dir") / "out";
  for (const auto& status : {lvt::io::WriteC3d(m, ExportOptions{}, nowhere),
                             lvt::io::WriteTrc(m, ExportOptions{}, nowhere),
                             lvt::io::WriteMarkerCsv(m, ExportOptions{}, nowhere)}) {
    EXPECT_FALSE(status.ok);
    EXPECT_EQ(status.file, nowhere.string());
    EXPECT_NE(status.ToString().find(nowhere.string()), std::string::npos);
    EXPECT_NE(status.message.find("cannot open for writing"), std::string::npos);
  }
}

}  // namespace
