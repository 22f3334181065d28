#include "io/calibration_data.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>

#include "../fuzz/fuzz_inputs.h"
#include "io/calibration_truth.h"

namespace lvt::io {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// A random but valid data set: values drawn over wide ranges, including awkward doubles.
CalibrationData RandomData(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> any(-1e4, 1e4);
  std::uniform_real_distribution<double> su(0.0, 4095.0);
  std::uniform_real_distribution<double> positive(0.0, 30.0);
  std::uniform_real_distribution<double> intensity(0.0, 15.0);
  std::uniform_int_distribution<int> count(1, 300);
  CalibrationData data;
  data.metadata.lab_name = "lab-" + std::to_string(rng() % 1000);
  data.metadata.generator = "test generator, with a comma";
  data.metadata.seed = rng();
  data.metadata.table_steps_per_rev = 36000;
  data.metadata.frames_per_observation = count(rng);
  data.metadata.structure_reference = "thesis table 4.2 nominal";
  data.metadata.extra["plotter_grid_nodes"] = "51";
  const int units = 1 + static_cast<int>(rng() % 4);
  for (int u = 1; u <= units; ++u) {
    data.units.push_back({u, "selspot-" + std::to_string(u), 655360, 200.0});
  }
  for (int m = 1; m <= 16; ++m) {
    data.structure.push_back({m, Eigen::Vector3d(any(rng), any(rng), any(rng)) * 1e-4});
  }
  // Some data sets carry measured distances, some do not (the section is optional).
  const int distances = static_cast<int>(rng() % 3) * 4;
  for (int k = 0; k < distances; ++k) {
    // Distinct pairs (the reader refuses a pair given twice), std within a tenth of it.
    const double d = 0.01 + positive(rng);
    data.structure_distances.push_back({k + 1, k + 2, d, 3e-3 * d * positive(rng) / 30.0});
  }
  for (int k = 0; k < 50; ++k) {
    PlotterObservation row;
    row.unit_id = 1 + static_cast<int>(rng() % static_cast<unsigned>(units));
    // Distinct (distance, node) per row: the reader refuses a node observed twice.
    row.distance_index = k % 2;
    row.nominal_distance_m = 1.0 + positive(rng);
    row.node_i = k % 51;
    row.node_j = (7 * k + static_cast<int>(rng() % 3)) % 51;
    row.target_m = {any(rng) * 1e-4, any(rng) * 1e-4};
    row.image_su = {su(rng), su(rng)};
    row.image_std_su = {positive(rng), positive(rng)};
    row.intensity = intensity(rng);
    row.sample_count = count(rng);
    data.plotter.push_back(row);
  }
  for (int k = 0; k < 40; ++k) {
    PlotterFilterObservation row;
    row.unit_id = 1 + static_cast<int>(rng() % static_cast<unsigned>(units));
    row.node_i = k % 17;
    row.node_j = k / 17;  // with the filter: no row twice
    row.target_m = {0.01 * k, -0.02 * k};
    row.filter_index = static_cast<int>(rng() % 8);
    row.transmission = 1.0 / (1 + row.filter_index);
    row.image_su = {su(rng), su(rng)};
    row.image_std_su = {positive(rng), positive(rng)};
    row.intensity = intensity(rng);
    row.sample_count = count(rng);
    data.plotter_filter.push_back(row);
  }
  for (int k = 0; k < 50; ++k) {
    LvtObservation row;
    row.unit_id = 1 + static_cast<int>(rng() % static_cast<unsigned>(units));
    row.placement = k / 16;  // with marker k % 16: no row twice
    row.table_step = static_cast<std::int64_t>(rng() % 36000) - 18000;
    row.table_angle_rad = kTwoPi * static_cast<double>(row.table_step) / 36000.0;
    row.encoder_count = static_cast<std::int64_t>(rng() % 655360) - 327680;
    row.mirror_angle_rad = kTwoPi * static_cast<double>(row.encoder_count) / 655360.0;
    row.marker_id = 1 + k % 16;
    row.image_su = {su(rng), su(rng)};
    row.image_std_su = {positive(rng), positive(rng)};
    row.intensity = intensity(rng);
    row.sample_count = count(rng);
    data.lvt.push_back(row);
  }
  return data;
}

void ExpectEqual(const CalibrationData& a, const CalibrationData& b) {
  EXPECT_EQ(a.metadata.lab_name, b.metadata.lab_name);
  EXPECT_EQ(a.metadata.generator, b.metadata.generator);
  EXPECT_EQ(a.metadata.seed, b.metadata.seed);
  EXPECT_EQ(a.metadata.frames_per_observation, b.metadata.frames_per_observation);
  EXPECT_EQ(a.metadata.extra, b.metadata.extra);
  ASSERT_EQ(a.units.size(), b.units.size());
  ASSERT_EQ(a.structure.size(), b.structure.size());
  for (std::size_t i = 0; i < a.structure.size(); ++i) {
    EXPECT_EQ(a.structure[i].position_m, b.structure[i].position_m);  // exact: lossless
  }
  ASSERT_EQ(a.structure_distances.size(), b.structure_distances.size());
  for (std::size_t i = 0; i < a.structure_distances.size(); ++i) {
    EXPECT_EQ(a.structure_distances[i].marker_a, b.structure_distances[i].marker_a);
    EXPECT_EQ(a.structure_distances[i].marker_b, b.structure_distances[i].marker_b);
    EXPECT_EQ(a.structure_distances[i].distance_m, b.structure_distances[i].distance_m);
    EXPECT_EQ(a.structure_distances[i].std_m, b.structure_distances[i].std_m);
  }
  ASSERT_EQ(a.plotter.size(), b.plotter.size());
  for (std::size_t i = 0; i < a.plotter.size(); ++i) {
    EXPECT_EQ(a.plotter[i].image_su, b.plotter[i].image_su);
    EXPECT_EQ(a.plotter[i].image_std_su, b.plotter[i].image_std_su);
    EXPECT_EQ(a.plotter[i].target_m, b.plotter[i].target_m);
    EXPECT_EQ(a.plotter[i].intensity, b.plotter[i].intensity);
    EXPECT_EQ(a.plotter[i].node_i, b.plotter[i].node_i);
    EXPECT_EQ(a.plotter[i].sample_count, b.plotter[i].sample_count);
  }
  ASSERT_EQ(a.plotter_filter.size(), b.plotter_filter.size());
  for (std::size_t i = 0; i < a.plotter_filter.size(); ++i) {
    EXPECT_EQ(a.plotter_filter[i].image_su, b.plotter_filter[i].image_su);
    EXPECT_EQ(a.plotter_filter[i].transmission, b.plotter_filter[i].transmission);
    EXPECT_EQ(a.plotter_filter[i].filter_index, b.plotter_filter[i].filter_index);
    EXPECT_EQ(a.plotter_filter[i].intensity, b.plotter_filter[i].intensity);
  }
  ASSERT_EQ(a.lvt.size(), b.lvt.size());
  for (std::size_t i = 0; i < a.lvt.size(); ++i) {
    EXPECT_EQ(a.lvt[i].encoder_count, b.lvt[i].encoder_count);
    EXPECT_EQ(a.lvt[i].mirror_angle_rad, b.lvt[i].mirror_angle_rad);
    EXPECT_EQ(a.lvt[i].table_angle_rad, b.lvt[i].table_angle_rad);
    EXPECT_EQ(a.lvt[i].image_su, b.lvt[i].image_su);
    EXPECT_EQ(a.lvt[i].marker_id, b.lvt[i].marker_id);
  }
}

TEST(CalibrationData, RoundTripIsExactAndByteStable) {
  std::mt19937_64 rng(20261213);
  for (int trial = 0; trial < 200; ++trial) {
    const CalibrationData data = RandomData(rng);
    const std::string text = FormatCalibrationData(data);
    const CalibrationDataResult read = ParseCalibrationData(text, "mem.csv");
    ASSERT_TRUE(read.usable()) << read.status.ToString();
    ExpectEqual(data, read.data);
    EXPECT_EQ(FormatCalibrationData(read.data), text);
  }
}

TEST(CalibrationData, FileRoundTrip) {
  std::mt19937_64 rng(7);
  const CalibrationData data = RandomData(rng);
  const auto dir =
      std::filesystem::temp_directory_path() / ("lvt_io_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "calib.csv";
  ASSERT_TRUE(WriteCalibrationData(data, path).usable());
  const CalibrationDataResult read = ReadCalibrationData(path);
  ASSERT_TRUE(read.usable()) << read.status.ToString();
  ExpectEqual(data, read.data);
  const CalibrationDataResult missing = ReadCalibrationData(dir / "absent.csv");
  EXPECT_FALSE(missing.usable());
  EXPECT_NE(missing.status.ToString().find("absent.csv"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Locates `needle` in `text` as 1-based line and column.
std::pair<int, int> LineColumnOf(const std::string& text, std::size_t offset) {
  int line = 1;
  int column = 1;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

TEST(CalibrationData, ErrorsNameFileLineAndColumn) {
  std::mt19937_64 rng(11);
  const CalibrationData data = RandomData(rng);
  const std::string good = FormatCalibrationData(data);
  // Corrupt one numeric field of the first [lvt] row; the error must point at it.
  const std::size_t lvt_header = good.find("unit_id,placement");
  const std::size_t row = good.find('\n', lvt_header) + 1;
  std::size_t field = row;
  for (int k = 0; k < 7; ++k) field = good.find(',', field) + 1;  // u_su field
  std::string bad = good;
  bad.insert(field, "x");
  const CalibrationDataResult read = ParseCalibrationData(bad, "bad.csv");
  ASSERT_FALSE(read.usable());
  const auto [line, column] = LineColumnOf(bad, field);
  EXPECT_EQ(read.status.file, "bad.csv");
  EXPECT_EQ(read.status.line, line);
  EXPECT_EQ(read.status.column, column);
  EXPECT_NE(read.status.ToString().find("bad.csv:" + std::to_string(line) + ":"),
            std::string::npos);
  EXPECT_TRUE(read.data.lvt.empty());  // nothing half-read is handed out
}

// The first data row of `section` in `text`: its 1-based line and the offset of each field.
struct RowAt {
  int line = 0;
  std::vector<std::size_t> field_offsets;
  std::size_t end = 0;
};
RowAt FirstRow(const std::string& text, const std::string& section) {
  const std::size_t header = text.find('\n', text.find("[" + section + "]\n")) + 1;
  const std::size_t row = text.find('\n', header) + 1;
  RowAt at;
  at.line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + row, '\n'));
  at.end = text.find('\n', row);
  at.field_offsets.push_back(row);
  for (std::size_t i = row; i < at.end; ++i)
    if (text[i] == ',') at.field_offsets.push_back(i + 1);
  return at;
}
std::string WithField(const std::string& text, const RowAt& row, int field, const std::string& v) {
  const std::size_t from = row.field_offsets[field];
  const std::size_t to = field + 1 < static_cast<int>(row.field_offsets.size())
                             ? row.field_offsets[field + 1] - 1
                             : row.end;
  return text.substr(0, from) + v + text.substr(to);
}

// Values outside a field's documented range (docs/calibration-data.md) are refused at their
// line and column with the field named. Each of these was accepted at 40abead and became a
// calibration (one plotter u_su of 1e308 gave d = -1.07e305 SU).
TEST(CalibrationData, RefusesValuesOutsideTheirDocumentedRanges) {
  std::mt19937_64 rng(17);
  CalibrationData base = RandomData(rng);
  const std::string good = FormatCalibrationData(base);
  ASSERT_TRUE(ParseCalibrationData(good, "g.csv").usable());
  struct Case {
    const char* section;
    int field;
    const char* value;
    const char* named;  // the field the message must name
  };
  const Case cases[] = {
      {"plotter", 7, "1e308", "u_su"},
      {"plotter", 7, "-1e308", "u_su"},
      {"plotter", 7, "99999", "u_su"},
      {"plotter", 8, "-50", "v_su"},
      {"plotter", 9, "1e300", "u_std_su"},
      {"plotter", 5, "1e308", "target_x_m"},
      {"plotter", 2, "1e308", "nominal_distance_m"},
      {"plotter", 3, "51", "node_i"},
      {"plotter", 4, "-1", "node_j"},
      {"plotter", 11, "16", "intensity"},
      {"plotter", 12, "0", "samples"},
      {"plotter_filter", 6, "0", "transmission"},
      {"plotter_filter", 6, "1.5", "transmission"},
      {"plotter_filter", 5, "-1", "filter_index"},
      {"plotter_filter", 7, "1e308", "u_su"},
      {"lvt", 7, "1e300", "u_su"},
      {"lvt", 8, "4095.5", "v_su"},
      {"lvt", 6, "128", "marker_id"},
      {"lvt", 0, "99999999", "unit_id"},
      {"units", 3, "0", "frame_rate_hz"},
      {"units", 3, "1e308", "frame_rate_hz"},
      {"units", 2, "0", "encoder_counts_per_rev"},
      {"units", 1, "", "camera"},
      {"structure", 1, "1e308", "x_m"},
      {"structure", 0, "200", "marker_id"},
  };
  int refused = 0;
  for (const Case& c : cases) {
    const RowAt row = FirstRow(good, c.section);
    const std::string bad = WithField(good, row, c.field, c.value);
    const CalibrationDataResult r = ParseCalibrationData(bad, "bad.csv");
    if (r.usable()) {
      ADD_FAILURE() << "[" << c.section << "] " << c.named << " = " << c.value << " accepted";
      continue;
    }
    ++refused;
    EXPECT_EQ(r.status.line, row.line) << r.status.ToString();
    EXPECT_EQ(
        r.status.column,
        static_cast<int>(row.field_offsets[c.field] - bad.rfind('\n', row.field_offsets[c.field])))
        << r.status.ToString();
    EXPECT_EQ(r.status.message.rfind(c.named, 0), 0u) << r.status.ToString();
    if (*c.value != '\0') {
      EXPECT_NE(r.status.message.find(std::string("got '") + c.value), std::string::npos)
          << r.status.ToString();
    }
  }
  EXPECT_EQ(refused, static_cast<int>(std::size(cases)));
}

// A plotter node or an [lvt] observation given twice, a misspelt metadata key and text that
// is not UTF-8 are refused at their line, naming what is wrong.
TEST(CalibrationData, RefusesDuplicatesMisspeltKeysAndBinaryText) {
  std::mt19937_64 rng(19);
  const std::string good = FormatCalibrationData(RandomData(rng));
  const auto refused = [](const std::string& text, int line, const std::string& message) {
    const CalibrationDataResult r = ParseCalibrationData(text, "x.csv");
    ASSERT_FALSE(r.usable()) << message;
    EXPECT_EQ(r.status.line, line) << r.status.ToString();
    EXPECT_NE(r.status.message.find(message), std::string::npos) << r.status.ToString();
  };
  for (const char* section : {"plotter", "lvt"}) {
    const RowAt row = FirstRow(good, section);
    const std::string copy = good.substr(row.field_offsets[0], row.end + 1 - row.field_offsets[0]);
    std::string twice = good;
    twice.insert(row.end + 1, copy);
    refused(twice, row.line + 1, "is already observed on line " + std::to_string(row.line));
  }
  {
    std::string misspelt = good;
    const std::size_t at = misspelt.find("table_steps_per_rev");
    misspelt.replace(at, 19, "table_stepw_per_rev");
    const int line = 1 + static_cast<int>(std::count(good.begin(), good.begin() + at, '\n'));
    refused(misspelt, line, "unknown metadata key 'table_stepw_per_rev' (did you mean");
    std::string extension = good;
    extension.insert(at, "x_rig_serial,A-17\n");
    const CalibrationDataResult kept = ParseCalibrationData(extension, "x.csv");
    ASSERT_TRUE(kept.usable()) << kept.status.ToString();
    EXPECT_EQ(kept.data.metadata.extra.at("x_rig_serial"), "A-17");
  }
  const std::size_t lab = good.find("lab_name,") + 9;
  const int lab_line = 1 + static_cast<int>(std::count(good.begin(), good.begin() + lab, '\n'));
  for (const std::string& garbage : {std::string(1, '\0'),
                                     std::string("\xff\xfe"),
                                     std::string("\xc3"),
                                     std::string("\x01"),
                                     std::string("\r")}) {
    std::string binary = good;
    binary.insert(lab, garbage);
    refused(binary, lab_line, "the file must be UTF-8 text");
  }
  std::string utf8 = good;
  utf8.insert(lab, "Labor f\xc3\xbcr Bewegung ");  // proper UTF-8 is welcome
  EXPECT_TRUE(ParseCalibrationData(utf8, "x.csv").usable());
}

TEST(CalibrationData, RejectsBadInputWithoutCrashing) {
  std::mt19937_64 rng(13);
  CalibrationData base = RandomData(rng);
  base.structure_distances.clear();  // the cases below add their own
  const std::string good = FormatCalibrationData(base);
  // Structural errors.
  EXPECT_FALSE(ParseCalibrationData("", "e").usable());
  EXPECT_FALSE(ParseCalibrationData("[units]\n", "e").usable());
  std::string wrong_header = good;
  wrong_header.replace(wrong_header.find("u_std_su"), 8, "u_sd_su");
  EXPECT_FALSE(ParseCalibrationData(wrong_header, "e").usable());
  std::string bad_version = good;
  bad_version.replace(bad_version.find("format_version,2"), 16, "format_version,3");
  const CalibrationDataResult v = ParseCalibrationData(bad_version, "e");
  ASSERT_FALSE(v.usable());
  EXPECT_NE(v.status.message.find("format_version"), std::string::npos);
  std::string undeclared_unit = good;
  undeclared_unit += "9,0,0,0,0,0,1,1,1,1,1,1,1\n";
  EXPECT_FALSE(ParseCalibrationData(undeclared_unit, "e").usable());
  std::string bad_angle = good;
  bad_angle += "1,0,100,0.5,0,0,1,1,1,1,1,1,1\n";  // table angle disagrees with its step
  EXPECT_FALSE(ParseCalibrationData(bad_angle, "e").usable());
  std::string nan_field = good;
  nan_field += "1,0,0,0,0,0,1,nan,1,1,1,1,1\n";
  EXPECT_FALSE(ParseCalibrationData(nan_field, "e").usable());
  // [structure_distances]: each bad row named by what is wrong.
  const auto with_distance = [&](const std::string& row) {
    std::string text = good;
    text.insert(text.find("\n[plotter]"),
                "\n[structure_distances]\nmarker_a,marker_b,distance_m,std_m\n" + row);
    return ParseCalibrationData(text, "d.csv");
  };
  EXPECT_TRUE(with_distance("1,5,0.6494,0.0001\n").usable());
  // Version 1 files are read, but the section came with version 2.
  std::string version1 = good;
  version1.replace(version1.find("format_version,2"), 16, "format_version,1");
  EXPECT_TRUE(ParseCalibrationData(version1, "v1.csv").usable());
  version1.insert(version1.find("\n[plotter]"),
                  "\n[structure_distances]\nmarker_a,marker_b,distance_m,std_m\n1,5,0.6,0\n");
  const CalibrationDataResult v1 = ParseCalibrationData(version1, "v1.csv");
  ASSERT_FALSE(v1.usable());
  EXPECT_NE(v1.status.message.find("needs format_version 2"), std::string::npos);
  EXPECT_EQ(with_distance("1,5,0.6494,0.0001\n").data.structure_distances.size(), 1u);
  const std::pair<const char*, const char*> bad_distances[] = {
      {"1,17,0.6,0.0001\n", "marker id not declared in [structure]"},
      {"1,1,0.6,0.0001\n", "marker_b must differ from marker_a"},
      {"1,5,-0.6,0.0001\n", "distance_m must be a number in (0, 100]"},
      {"1,5,0.6,-1\n", "std_m must be a number in [0, 0.06]"},
      {"1,5,1e308,0.0001\n", "distance_m must be a number in (0, 100]"},
      {"1,5,0.6,1e308\n", "std_m must be a number in [0, 0.06]"},
      {"1,5,0.6\n", ""}};
  for (const auto& [row, message] : bad_distances) {
    const CalibrationDataResult r = with_distance(row);
    ASSERT_FALSE(r.usable()) << row;
    EXPECT_NE(r.status.message.find(message), std::string::npos) << r.status.ToString();
  }
  // Random byte damage: never a crash, and either a clean error or a valid read.
  for (int trial = 0; trial < 2000; ++trial) {
    std::string damaged = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % damaged.size();
      switch (rng() % 3) {
        case 0:
          damaged[at] = static_cast<char>(rng() % 128);
          break;
        case 1:
          damaged.erase(at, 1 + rng() % 8);
          break;
        default:
          damaged.insert(at, 1, ",\n[#-.e9"[rng() % 7]);
          break;
      }
    }
    const CalibrationDataResult read = ParseCalibrationData(damaged, "fuzz");
    if (!read.usable()) {
      EXPECT_FALSE(read.status.message.empty());
    }
  }
}

// The fuzzer's seeds and the inputs it once crashed or hung on (tests/fuzz/corpus and
// regressions/calibration_data; tests/fuzz/calibration_data_fuzz.cpp): each gives a clean
// error or a valid file.
TEST(CalibrationData, FuzzRegressionInputsGiveAnErrorOrAValidFile) {
  const auto files = test::KeptFuzzInputs("calibration_data");
  ASSERT_FALSE(files.empty()) << "no inputs in tests/fuzz/corpus|regressions/calibration_data";
  for (const auto& path : files) {
    const CalibrationDataResult read = ParseCalibrationData(test::ReadFuzzInput(path), "fuzz.csv");
    if (read.usable()) {
      // As the fuzz target checks: what was accepted writes back and reads back to the same bytes.
      const std::string text = FormatCalibrationData(read.data);
      const CalibrationDataResult again = ParseCalibrationData(text, "again");
      ASSERT_TRUE(again.usable()) << path << ": " << again.status.ToString();
      EXPECT_EQ(FormatCalibrationData(again.data), text) << path;
    } else {
      EXPECT_FALSE(read.status.message.empty()) << path;
    }
  }
}

TEST(CalibrationTruth, RoundTrip) {
  CalibrationTruth truth;
  truth.lab_name = "virtual-lab-2";
  truth.seed = 42;
  truth.effects_switched_off = {"background", "panel"};
  UnitTruth unit;
  unit.unit_id = 1;
  unit.camera_from_global << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9;
  unit.camera_centre_m = {1.0 / 3.0, 2.0, 3.0};
  unit.principal_distance_su = 7643.1;
  unit.gamma_rad = std::numbers::pi / 4.0;
  unit.encoder_periodic_cycles_per_rev = 2;
  unit.camera_from_plotter_rotation.push_back(Eigen::Matrix3d::Identity());
  unit.camera_from_plotter_translation_m.push_back({0.0, 0.0, 1.5});
  unit.distortion.push_back({{100.0, 200.0}, {1.5, -2.5}});
  truth.units.push_back(unit);
  truth.structure_true.push_back({1, {0.1, 0.2, -0.1025}});
  truth.placements.push_back({0, Eigen::Matrix3d::Identity(), {3.0, 1.0, 0.9}, {0, 0, 1}});
  const std::string text = FormatCalibrationTruth(truth);
  const CalibrationTruthResult read = ParseCalibrationTruth(text, "t.json");
  ASSERT_TRUE(read.usable()) << read.status.ToString();
  EXPECT_EQ(read.truth.units.at(0).camera_from_global, unit.camera_from_global);
  EXPECT_EQ(read.truth.units.at(0).camera_centre_m, unit.camera_centre_m);
  EXPECT_EQ(read.truth.units.at(0).distortion.at(0).distortion_su.y(), -2.5);
  EXPECT_EQ(read.truth.placements.at(0).global_from_structure_translation_m.z(), 0.9);
  EXPECT_EQ(read.truth.effects_switched_off, truth.effects_switched_off);
  EXPECT_EQ(FormatCalibrationTruth(read.truth), text);
  // Files written before the switches existed have no such key: none were switched off.
  std::string older = text;
  const std::size_t at = older.find(" \"effects_switched_off\"");
  ASSERT_NE(at, std::string::npos);
  older.erase(at, older.find('\n', older.find(']', at)) - at + 1);
  const CalibrationTruthResult old_file = ParseCalibrationTruth(older, "t.json");
  ASSERT_TRUE(old_file.usable()) << old_file.status.ToString() << "\n" << older;
  EXPECT_TRUE(old_file.truth.effects_switched_off.empty());
  std::string not_names = text;
  not_names.replace(not_names.find("\"panel\""), 7, "7");
  const CalibrationTruthResult n = ParseCalibrationTruth(not_names, "t.json");
  ASSERT_FALSE(n.usable());
  EXPECT_NE(n.status.message.find("effects_switched_off[1]"), std::string::npos)
      << n.status.message;
  const CalibrationTruthResult bad = ParseCalibrationTruth("{\n \"format\": }", "t.json");
  ASSERT_FALSE(bad.usable());
  EXPECT_EQ(bad.status.line, 2);
  std::string missing = text;
  missing.replace(missing.find("\"gamma_rad\""), 11, "\"gamma_deg\"");
  const CalibrationTruthResult m = ParseCalibrationTruth(missing, "t.json");
  ASSERT_FALSE(m.usable());
  EXPECT_NE(m.status.message.find("gamma_rad"), std::string::npos);
}

}  // namespace
}  // namespace lvt::io
