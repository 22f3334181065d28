// Unit calibration files (io/unit_calibration.h) and the shared CSV reader (io/csv.h):
// lossless round trips of random files, and every kind of damage refused with the file and
// the key named, never a crash and never a half-read value.
#include "io/unit_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "../fuzz/fuzz_inputs.h"
#include "io/csv.h"

namespace {

using lvt::io::InternalCalibrationFile;
using lvt::io::LvtUnitCalibrationFile;
using Table = lvt::photogrammetry::InternalCorrectionTable;

InternalCalibrationFile RandomInternal(std::mt19937& rng) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::uniform_int_distribution<int> unit(1, 8);
  InternalCalibrationFile f;
  f.unit_id = unit(rng);
  f.camera = "selspot-" + std::to_string(f.unit_id);
  f.source = "data/run " + std::to_string(f.unit_id) + ".txt";
  f.principal_distance_su = 7600.0 + 100.0 * sym(rng);
  f.principal_point_su = Eigen::Vector2d(2048.0 + 10 * sym(rng), 2048.0 + 10 * sym(rng));
  f.centre_in_plotter_m = Eigen::Vector3d(0.01 * sym(rng), 0.01 * sym(rng), 0.05 * sym(rng));
  f.ray_convergence_rms_m = 1e-4 * (1.0 + sym(rng));
  f.rays = 2000 + f.unit_id;
  for (int iv = Table::kInvalidOuterRings; iv < Table::kNodesPerAxis - Table::kInvalidOuterRings;
       ++iv) {
    for (int iu = Table::kInvalidOuterRings; iu < Table::kNodesPerAxis - Table::kInvalidOuterRings;
         ++iu) {
      // Some inner nodes invalid too, as a calibration with gaps in the field would leave.
      f.table.SetNode(iu, iv, Eigen::Vector2d(5 * sym(rng), 5 * sym(rng)), sym(rng) > -0.8);
    }
  }
  f.fit = {2500, 0.15 + 0.01 * sym(rng), 0.5, 0.08};
  f.validation = {1250, 0.2, 0.7 + 0.1 * sym(rng), 0.1};
  return f;
}

LvtUnitCalibrationFile RandomLvt(std::mt19937& rng) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  LvtUnitCalibrationFile f;
  f.unit_id = 3;
  lvt::calibration::UnitModel& m = f.model;
  m.M_cm = Eigen::AngleAxisd(3.0 * sym(rng), Eigen::Vector3d(sym(rng), sym(rng), 1).normalized())
               .toRotationMatrix();
  m.M_om = Eigen::AngleAxisd(sym(rng), Eigen::Vector3d(1, sym(rng), sym(rng)).normalized())
               .toRotationMatrix();
  m.x_cm = Eigen::Vector3d(0.01 * sym(rng), 0.01 * sym(rng), 0.1);
  m.x_om = Eigen::Vector3d(sym(rng), 2.0, sym(rng));
  m.gamma_rad = 0.785 + 0.01 * sym(rng);
  m.encoder_zero_rad = 0.01 * sym(rng);
  m.encoder_harmonic_cycles = 1 + (sym(rng) > 0 ? 1 : 0);
  m.encoder_harmonic_cos_rad = 1e-4 * sym(rng);
  m.encoder_harmonic_sin_rad = 1e-4 * sym(rng);
  f.harmonic_estimated = sym(rng) > 0;
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(4, 4);
  f.covariance = a * a.transpose();
  f.covariance_parameters = {"a", "b", "c", "d"};
  f.rms_su = 0.3;
  f.num_observations = 1000;
  f.num_outliers = 2;
  f.verdict = sym(rng) > 0 ? "good" : "marginal";
  f.principal_distance_su = 7643.2 + sym(rng);
  f.principal_point_su = Eigen::Vector2d(2048 + sym(rng), 2047 + sym(rng));
  f.internal_calibration = "calib/unit3-internal.json";
  f.num_rejected_by_table = 17;
  return f;
}

TEST(UnitCalibration, InternalRoundTripIsExact) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const InternalCalibrationFile f = RandomInternal(rng);
    const std::string text = lvt::io::FormatInternalCalibration(f);
    const auto r = lvt::io::ParseInternalCalibration(text, "x.json");
    ASSERT_TRUE(r.usable()) << r.status.ToString();
    const InternalCalibrationFile& g = r.data;
    EXPECT_EQ(g.unit_id, f.unit_id);
    EXPECT_EQ(g.camera, f.camera);
    EXPECT_EQ(g.source, f.source);
    EXPECT_EQ(g.principal_distance_su, f.principal_distance_su);
    EXPECT_EQ(g.principal_point_su, f.principal_point_su);
    EXPECT_EQ(g.centre_in_plotter_m, f.centre_in_plotter_m);
    EXPECT_EQ(g.ray_convergence_rms_m, f.ray_convergence_rms_m);
    EXPECT_EQ(g.rays, f.rays);
    EXPECT_EQ(g.fit.rms_su, f.fit.rms_su);
    EXPECT_EQ(g.validation.max_su, f.validation.max_su);
    EXPECT_EQ(g.validation.used, f.validation.used);
    for (int iv = 0; iv < Table::kNodesPerAxis; ++iv) {
      for (int iu = 0; iu < Table::kNodesPerAxis; ++iu) {
        ASSERT_EQ(g.table.NodeValid(iu, iv), f.table.NodeValid(iu, iv)) << iu << "," << iv;
        ASSERT_EQ(g.table.NodeCorrection(iu, iv), f.table.NodeCorrection(iu, iv));
      }
    }
    // The read table corrects exactly as the written one, including rejections.
    std::uniform_real_distribution<double> su(-10.0, 4105.0);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector2d raw(su(rng), su(rng));
      const auto a = f.table.Correct(raw);
      const auto b = g.table.Correct(raw);
      ASSERT_EQ(a.status, b.status);
      ASSERT_EQ(a.correction_su, b.correction_su);
    }
    // Same data, same bytes.
    EXPECT_EQ(lvt::io::FormatInternalCalibration(g), text);
  }
}

TEST(UnitCalibration, IntensityCorrectionRoundTripsAndIsOptional) {
  std::mt19937 rng(14);
  InternalCalibrationFile f = RandomInternal(rng);
  EXPECT_EQ(lvt::io::FormatInternalCalibration(f).find("intensity_correction"), std::string::npos);
  std::uniform_real_distribution<double> shift(-12.0, 12.0);
  std::vector<double> values(lvt::photogrammetry::IntensityCorrectionTable::kValues);
  for (double& v : values) v = shift(rng);
  lvt::photogrammetry::IntensityCorrectionTable table;
  ASSERT_TRUE(table.Assign(values));
  f.intensity_table = table;
  f.intensity_fit = {289, 2023, 2.93, 0.39};
  const std::string text = lvt::io::FormatInternalCalibration(f);
  const auto r = lvt::io::ParseInternalCalibration(text, "x.json");
  ASSERT_TRUE(r.usable()) << r.status.ToString();
  ASSERT_TRUE(r.data.intensity_table.has_value());
  EXPECT_EQ(r.data.intensity_table->values(), values);
  EXPECT_EQ(r.data.intensity_fit.readings, 2023);
  EXPECT_EQ(lvt::io::FormatInternalCalibration(r.data), text);
  // A value beyond the documented range is refused, naming it.
  std::string bad = text;
  const std::size_t at = bad.find("\"shift_su\":");
  ASSERT_NE(at, std::string::npos);
  const std::size_t first = bad.find('[', at) + 1;
  bad.replace(first, bad.find(',', first) - first, "1e9");  // the first shift
  const auto refused = lvt::io::ParseInternalCalibration(bad, "x.json");
  EXPECT_FALSE(refused.usable());
  EXPECT_NE(refused.status.ToString().find("intensity_correction.shift_su[0]"), std::string::npos)
      << refused.status.ToString();
}

TEST(UnitCalibration, LvtRoundTripIsExact) {
  std::mt19937 rng(6);
  for (int trial = 0; trial < 50; ++trial) {
    const LvtUnitCalibrationFile f = RandomLvt(rng);
    const std::string text = lvt::io::FormatLvtUnitCalibration(f);
    const auto r = lvt::io::ParseLvtUnitCalibration(text, "y.json");
    ASSERT_TRUE(r.usable()) << r.status.ToString();
    const LvtUnitCalibrationFile& g = r.data;
    EXPECT_EQ(g.unit_id, f.unit_id);
    EXPECT_EQ(g.model.M_cm, f.model.M_cm);
    EXPECT_EQ(g.model.M_om, f.model.M_om);
    EXPECT_EQ(g.model.x_cm, f.model.x_cm);
    EXPECT_EQ(g.model.x_om, f.model.x_om);
    EXPECT_EQ(g.model.gamma_rad, f.model.gamma_rad);
    EXPECT_EQ(g.model.encoder_zero_rad, f.model.encoder_zero_rad);
    EXPECT_EQ(g.model.encoder_harmonic_cycles, f.model.encoder_harmonic_cycles);
    EXPECT_EQ(g.model.encoder_harmonic_cos_rad, f.model.encoder_harmonic_cos_rad);
    EXPECT_EQ(g.model.encoder_harmonic_sin_rad, f.model.encoder_harmonic_sin_rad);
    EXPECT_EQ(g.harmonic_estimated, f.harmonic_estimated);
    EXPECT_EQ(g.covariance, f.covariance);
    EXPECT_EQ(g.covariance_parameters, f.covariance_parameters);
    EXPECT_EQ(g.verdict, f.verdict);
    EXPECT_EQ(g.principal_distance_su, f.principal_distance_su);
    EXPECT_EQ(g.principal_point_su, f.principal_point_su);
    EXPECT_EQ(g.internal_calibration, f.internal_calibration);
    EXPECT_EQ(g.num_rejected_by_table, f.num_rejected_by_table);
    EXPECT_EQ(lvt::io::FormatLvtUnitCalibration(g), text);
  }
}

// A file written before the file held a calibration::UnitModel (tests/data/unit-calibration-v1,
// PROVENANCE.txt) reads into the model field for field and is written back byte for byte: the
// format on disk did not change.
TEST(UnitCalibration, ReadsAFileOfTheFirstFormat) {
  const char* source = std::getenv("LVT_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string path = std::string(source) + "/tests/data/unit-calibration-v1/unit2-lvt.json";
  const auto r = lvt::io::ReadLvtUnitCalibration(path);
  ASSERT_TRUE(r.usable()) << r.status.ToString();
  const lvt::calibration::UnitModel& m = r.data.model;
  EXPECT_EQ(r.data.unit_id, 2);
  Eigen::Matrix3d m_cm;
  m_cm << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  Eigen::Matrix3d m_om;
  m_om << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  EXPECT_EQ(m.M_cm, m_cm);
  EXPECT_EQ(m.M_om, m_om);
  EXPECT_EQ(m.x_cm, Eigen::Vector3d(0.012, -0.003, 0.25));
  EXPECT_EQ(m.x_om, Eigen::Vector3d(1.5, -2.25, 1.125));
  EXPECT_EQ(m.gamma_rad, 0.78125);
  EXPECT_EQ(m.encoder_zero_rad, 0.0);
  EXPECT_EQ(m.encoder_harmonic_cycles, 2);
  EXPECT_EQ(m.encoder_harmonic_cos_rad, 0.0001220703125);
  EXPECT_EQ(m.encoder_harmonic_sin_rad, -6.103515625e-05);
  EXPECT_TRUE(r.data.harmonic_estimated);
  EXPECT_EQ(r.data.verdict, "good");
  EXPECT_EQ(r.data.num_rejected_by_table, 12);

  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(lvt::io::FormatLvtUnitCalibration(r.data), text);
}

// Every top-level key is required: removing any one is refused with that key named.
TEST(UnitCalibration, MissingKeysAreNamed) {
  std::mt19937 rng(7);
  const auto internal =
      nlohmann::json::parse(lvt::io::FormatInternalCalibration(RandomInternal(rng)));
  for (const auto& [key, value] : internal.items()) {
    nlohmann::json damaged = internal;
    damaged.erase(key);
    const auto r = lvt::io::ParseInternalCalibration(damaged.dump(), "unit9-internal.json");
    ASSERT_FALSE(r.usable()) << key;
    EXPECT_NE(r.status.ToString().find("unit9-internal.json"), std::string::npos);
    EXPECT_NE(r.status.message.find("'" + key + "'"), std::string::npos) << r.status.ToString();
  }
  const auto lvt = nlohmann::json::parse(lvt::io::FormatLvtUnitCalibration(RandomLvt(rng)));
  for (const auto& [key, value] : lvt.items()) {
    nlohmann::json damaged = lvt;
    damaged.erase(key);
    const auto r = lvt::io::ParseLvtUnitCalibration(damaged.dump(), "unit9-lvt.json");
    ASSERT_FALSE(r.usable()) << key;
    EXPECT_NE(r.status.message.find("'" + key + "'"), std::string::npos) << r.status.ToString();
  }
}

TEST(UnitCalibration, DamagedValuesAreRefused) {
  std::mt19937 rng(8);
  const auto good = nlohmann::json::parse(lvt::io::FormatInternalCalibration(RandomInternal(rng)));
  const auto refused = [](const nlohmann::json& j, const std::string& expect_key) {
    const auto r = lvt::io::ParseInternalCalibration(j.dump(), "f.json");
    EXPECT_FALSE(r.usable()) << expect_key;
    EXPECT_NE(r.status.message.find(expect_key), std::string::npos) << r.status.ToString();
  };
  nlohmann::json j = good;
  j["correction_table"]["du_su"][7].erase(3);
  refused(j, "correction_table.du_su[7]");
  j = good;
  j["correction_table"]["dv_su"][4][9] = "x";
  refused(j, "correction_table.dv_su[4][9]");
  j = good;
  j["correction_table"]["valid"][0][0] = 1;
  refused(j, "correction_table.valid[0][0]");
  j = good;
  j["correction_table"]["valid"][20][20] = 2;
  refused(j, "correction_table.valid[20][20]");
  j = good;
  j["correction_table"]["node_spacing_su"] = 80.0;
  refused(j, "correction_table");
  j = good;
  j["principal_distance_su"] = -1.0;
  refused(j, "principal_distance_su");
  j = good;
  j["format_version"] = 2;
  refused(j, "format_version");
  j = good;
  // 2^32 + 1 would narrow to version 1 (found by the unit_calibration fuzzer's review).
  j["format_version"] = 4294967297ULL;
  refused(j, "format_version");
  j = good;
  j["format"] = "lvt-unit-calibration";
  refused(j, "format");
  j = good;
  j["residuals"]["fit"].erase("rms_su");
  refused(j, "residuals.fit.rms_su");

  auto lvt_json = nlohmann::json::parse(lvt::io::FormatLvtUnitCalibration(RandomLvt(rng)));
  lvt_json["M_cm"][1][1] = 3.0;
  auto r = lvt::io::ParseLvtUnitCalibration(lvt_json.dump(), "u.json");
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.status.message.find("'M_cm'"), std::string::npos) << r.status.ToString();
  lvt_json = nlohmann::json::parse(lvt::io::FormatLvtUnitCalibration(RandomLvt(rng)));
  lvt_json["verdict"] = "rejected";
  r = lvt::io::ParseLvtUnitCalibration(lvt_json.dump(), "u.json");
  EXPECT_FALSE(r.usable());
  lvt_json = nlohmann::json::parse(lvt::io::FormatLvtUnitCalibration(RandomLvt(rng)));
  lvt_json["covariance"].erase(0);
  r = lvt::io::ParseLvtUnitCalibration(lvt_json.dump(), "u.json");
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.status.message.find("'covariance'"), std::string::npos) << r.status.ToString();
}

// Every number of both formats has a documented range (docs/calibration.md, "Unit calibration
// files"); each value below is outside it and refused naming the key and the value. Found by a
// hostile probe of `lvt calib lvt --internal`: a correction of 1e308 SU at one node, a
// negative ray count and ray_convergence_rms_m 1e308 were used as a calibration.
TEST(UnitCalibration, ValuesOutsideTheirRangeAreRefused) {
  std::mt19937 rng(10);
  const auto internal =
      nlohmann::json::parse(lvt::io::FormatInternalCalibration(RandomInternal(rng)));
  const auto lvt = nlohmann::json::parse(lvt::io::FormatLvtUnitCalibration(RandomLvt(rng)));
  struct Case {
    bool lvt_file;
    const char* pointer;  // JSON pointer of the value
    nlohmann::json value;
    const char* key;  // the key path the message must name
  };
  const Case cases[] = {
      {false, "/unit_id", 65536, "'unit_id'"},
      {false, "/principal_distance_su", 1e308, "'principal_distance_su'"},
      {false, "/principal_distance_su", 0.0, "'principal_distance_su'"},
      {false, "/principal_point_su/1", 4096.0, "'principal_point_su[1]'"},
      {false, "/centre_of_projection_plotter_m/2", -1e4, "'centre_of_projection_plotter_m[2]'"},
      {false, "/ray_convergence_rms_m", 1e308, "'ray_convergence_rms_m'"},
      {false, "/ray_convergence_rms_m", -1.0, "'ray_convergence_rms_m'"},
      {false, "/rays", -1, "'rays'"},
      {false, "/correction_table/du_su/20/30", 1e308, "'correction_table.du_su[20][30]'"},
      {false, "/correction_table/dv_su/2/2", -2000.0, "'correction_table.dv_su[2][2]'"},
      {false, "/residuals/validation/max_su", 5000.0, "'residuals.validation.max_su'"},
      {false, "/residuals/fit/used", -3, "'residuals.fit.used'"},
      {false, "/extra", 1, "'extra': unknown key"},
      {false, "/correction_table/du", 1, "'correction_table.du': unknown key"},
      {true, "/unit_id", 0, "'unit_id'"},
      {true, "/x_cm/0", 1e308, "'x_cm[0]'"},
      {true, "/x_om/1", -2000.0, "'x_om[1]'"},
      {true, "/gamma_rad", 2.0, "'gamma_rad'"},
      {true, "/gamma_rad", -0.1, "'gamma_rad'"},
      {true, "/encoder_zero_rad", 7.0, "'encoder_zero_rad'"},
      {true, "/encoder_harmonic/cycles_per_rev", 65, "'encoder_harmonic.cycles_per_rev'"},
      {true, "/encoder_harmonic/cos_rad", 0.5, "'encoder_harmonic.cos_rad'"},
      {true, "/covariance/1/1", -1.0, "'covariance[1][1]'"},
      {true, "/rms_su", 1e308, "'rms_su'"},
      {true, "/num_observations", -1, "'num_observations'"},
      {true, "/num_outliers", 1001, "'num_outliers'"},
      {true, "/num_rejected_by_table", -1, "'num_rejected_by_table'"},
      {true, "/principal_distance_su", 2e7, "'principal_distance_su'"},
      {true, "/principal_point_su/0", -1.0, "'principal_point_su[0]'"},
      {true, "/encoder_harmonic/typo", true, "'encoder_harmonic.typo': unknown key"},
  };
  for (const Case& c : cases) {
    nlohmann::json damaged = c.lvt_file ? lvt : internal;
    damaged[nlohmann::json::json_pointer(c.pointer)] = c.value;
    // The covariance must stay symmetric for its diagonal check to be the one that speaks.
    if (std::string(c.pointer) == "/covariance/1/1") damaged["covariance"][1][1] = c.value;
    const lvt::io::IoStatus status =
        c.lvt_file ? lvt::io::ParseLvtUnitCalibration(damaged.dump(), "u.json").status
                   : lvt::io::ParseInternalCalibration(damaged.dump(), "u.json").status;
    EXPECT_FALSE(status.ok) << c.pointer << " = " << c.value.dump();
    EXPECT_NE(status.ToString().find("u.json"), std::string::npos);
    EXPECT_NE(status.message.find(c.key), std::string::npos)
        << c.pointer << ": " << status.ToString();
  }
}

// Truncations and byte damage at random places: never a crash; any read that succeeds must
// be a complete file (every truncation of a JSON object is invalid JSON).
TEST(UnitCalibration, TruncatedAndGarbledTextNeverCrashes) {
  std::mt19937 rng(9);
  const std::string text = lvt::io::FormatLvtUnitCalibration(RandomLvt(rng));
  std::uniform_int_distribution<std::size_t> at(0, text.size() - 1);
  for (int k = 0; k < 300; ++k) {
    const auto r = lvt::io::ParseLvtUnitCalibration(text.substr(0, at(rng)), "t.json");
    EXPECT_FALSE(r.usable());
    EXPECT_NE(r.status.ToString().find("t.json"), std::string::npos);
  }
  std::uniform_int_distribution<int> byte(0, 255);
  for (int k = 0; k < 300; ++k) {
    std::string damaged = text;
    damaged[at(rng)] = static_cast<char>(byte(rng));
    (void)lvt::io::ParseLvtUnitCalibration(damaged, "g.json");
  }
  EXPECT_FALSE(lvt::io::ReadInternalCalibration("/nonexistent/unit1-internal.json").usable());
}

TEST(UnitCalibration, WriteThenRead) {
  const char* dir = std::getenv("LVT_BINARY_DIR");
  ASSERT_NE(dir, nullptr);
  std::mt19937 rng(10);
  const InternalCalibrationFile f = RandomInternal(rng);
  const std::string path = std::string(dir) + "/tests/io_unit_calibration_internal.json";
  ASSERT_TRUE(lvt::io::WriteInternalCalibration(f, path).ok);
  const auto r = lvt::io::ReadInternalCalibration(path);
  ASSERT_TRUE(r.usable()) << r.status.ToString();
  EXPECT_EQ(r.data.principal_distance_su, f.principal_distance_su);
}

// The fuzzer's seeds and the inputs it once crashed or hung on (tests/fuzz/corpus and
// regressions/unit_calibration; tests/fuzz/unit_calibration_fuzz.cpp): both readers give a
// clean error or a valid file.
TEST(UnitCalibration, FuzzRegressionInputsGiveAnErrorOrAValidFile) {
  const auto files = lvt::test::KeptFuzzInputs("unit_calibration");
  ASSERT_FALSE(files.empty()) << "no inputs in tests/fuzz/corpus|regressions/unit_calibration";
  for (const auto& path : files) {
    const std::string text = lvt::test::ReadFuzzInput(path);
    const auto internal = lvt::io::ParseInternalCalibration(text, "unit1-internal.json");
    if (internal.usable()) {
      EXPECT_TRUE(lvt::io::ParseInternalCalibration(
                      lvt::io::FormatInternalCalibration(internal.data), "again")
                      .usable())
          << path;
    } else {
      EXPECT_FALSE(internal.status.message.empty()) << path;
    }
    const auto lvt = lvt::io::ParseLvtUnitCalibration(text, "unit1-lvt.json");
    if (lvt.usable()) {
      EXPECT_TRUE(
          lvt::io::ParseLvtUnitCalibration(lvt::io::FormatLvtUnitCalibration(lvt.data), "again")
              .usable())
          << path;
    } else {
      EXPECT_FALSE(lvt.status.message.empty()) << path;
    }
  }
}

TEST(Csv, PicksNamedColumnsInAnyOrder) {
  const auto r = lvt::io::ParseCsvColumns(
      "# comment\n\n v , extra, u\n1.5, a, -2\n\n+3,b,4e-3\r\n", "c.csv", {"u", "v"});
  ASSERT_TRUE(r.usable()) << r.status.ToString();
  ASSERT_EQ(r.rows.size(), 2u);
  EXPECT_EQ(r.rows[0], (std::vector<double>{-2.0, 1.5}));
  EXPECT_EQ(r.rows[1], (std::vector<double>{4e-3, 3.0}));
}

TEST(Csv, ErrorsNameFileLineColumnAndName) {
  auto r = lvt::io::ParseCsvColumns("x,y\n1,2\n1,nan\n", "c.csv", {"x", "y"});
  ASSERT_FALSE(r.usable());
  EXPECT_EQ(r.status.ToString().rfind("c.csv:3:2:", 0), 0u) << r.status.ToString();
  EXPECT_NE(r.status.message.find("(y)"), std::string::npos);
  r = lvt::io::ParseCsvColumns("x,y\n1\n", "c.csv", {"x", "y"});
  ASSERT_FALSE(r.usable());
  EXPECT_NE(r.status.message.find("'y'"), std::string::npos);
  r = lvt::io::ParseCsvColumns("x\n1\n", "c.csv", {"x", "y"});
  ASSERT_FALSE(r.usable());
  EXPECT_NE(r.status.message.find("header lacks column 'y'"), std::string::npos);
  r = lvt::io::ParseCsvColumns("x,x\n1,2\n", "c.csv", {"x"});
  EXPECT_FALSE(r.usable());
  r = lvt::io::ParseCsvColumns("# only a comment\n", "c.csv", {"x"});
  EXPECT_FALSE(r.usable());
  EXPECT_FALSE(lvt::io::ReadCsvColumns("/nonexistent/c.csv", {"x"}).usable());
  // More fields than the header (accepted at 40abead): a value without a column.
  r = lvt::io::ParseCsvColumns("x,y\n1,2\n1,2,3\n", "c.csv", {"x", "y"});
  ASSERT_FALSE(r.usable());
  EXPECT_EQ(r.status.ToString(), "c.csv:3: row has 3 fields, the header 2");
  r = lvt::io::ParseCsvColumns(std::string("x,y\n1,2\0\n", 9), "c.csv", {"x", "y"});
  ASSERT_FALSE(r.usable());
  EXPECT_EQ(r.status.ToString(), "c.csv:2:4: NUL byte: not a text file");
}

}  // namespace
