#include "io/unit_calibration.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <utility>

#include "io/eigen_json.h"
#include "io/text_fields.h"

namespace lvt::io {
namespace {

using nlohmann::json;
using Table = photogrammetry::InternalCorrectionTable;

// The documented ranges (docs/calibration.md, "Unit calibration files").
constexpr int kMaxUnitId = 65535;                // as [[unit]] id of the lab config
constexpr int kMaxCount = 1'000'000'000;         // rays, observations, residuals used
constexpr double kDetectorSu = 4096.0;           // residual statistics: at most the detector
constexpr double kMaxPrincipalDistanceSu = 1e7;  // as --principal-distance-su
// A node's correction: the thesis' tables stay within tens of SU (4.2.3); a quarter of the
// detector is far beyond any lens and still refuses a table of another sensor or garbage.
constexpr double kMaxCorrectionSu = 1024.0;
constexpr double kMaxLabM = 1000.0;  // positions and offsets, as lvt triangulate's
constexpr double kPi = std::numbers::pi;
// The encoder harmonic's amplitude: the Dynaserv's +-30 arcsec is 1.5e-4 rad; 0.1 rad
// (5.7 degrees) is no encoder.
constexpr double kMaxHarmonicRad = 0.1;
constexpr int kMaxHarmonicCycles = 64;  // as --harmonic-cycles

// Thrown only inside this file and turned into an IoStatus at the API boundary, so the
// reader stays a flat walk over the keys; `key` is the JSON path of the offending value.
struct KeyError : std::runtime_error {
  KeyError(const std::string& key, const std::string& what)
      : std::runtime_error("key '" + key + "': " + what) {}
};

const json& Key(const json& j, const std::string& parent, const char* key) {
  const std::string path = parent.empty() ? key : parent + "." + key;
  if (!j.is_object()) throw KeyError(parent.empty() ? "(top level)" : parent, "not an object");
  const auto it = j.find(key);
  if (it == j.end()) throw KeyError(path, "missing");
  return *it;
}

double Number(const json& j, const std::string& path) {
  if (!j.is_number()) throw KeyError(path, "not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw KeyError(path, "not finite");
  return v;
}

int Integer(const json& j, const std::string& path) {
  if (!j.is_number_integer()) throw KeyError(path, "not an integer");
  // Checked before narrowing: get<int>() of 4294967297 would be 1, a valid-looking version.
  const bool fits = j.is_number_unsigned()
                        ? j.get<std::uint64_t>() <= std::numeric_limits<int>::max()
                        : j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                              j.get<std::int64_t>() <= std::numeric_limits<int>::max();
  if (!fits) throw KeyError(path, "integer out of range");
  return j.get<int>();
}

// Every number of the two formats has a documented range (docs/calibration.md, "Unit
// calibration files"): a value far outside what a SELSPOT unit and a lab can produce (a
// correction of 1e308 SU, a negative ray count) is refused here, not carried into a model.
double InRange(double v, const std::string& path, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    std::string what;
    AppendDouble(what, v);
    what += " is outside [";
    AppendDouble(what, lo);
    what += ", ";
    AppendDouble(what, hi);
    throw KeyError(path, what + "]");
  }
  return v;
}

double NumberIn(const json& j, const std::string& path, double lo, double hi) {
  return InRange(Number(j, path), path, lo, hi);
}

int IntegerIn(const json& j, const std::string& path, int lo, int hi) {
  if (!j.is_number_integer()) throw KeyError(path, "not an integer");
  // Compared as the JSON's own 64-bit value: 2^40 must not wrap into range as an int.
  const std::int64_t v = j.get<std::int64_t>();
  if (v < lo || v > hi) {
    throw KeyError(
        path, std::to_string(v) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
  }
  return static_cast<int>(v);
}

// The formats are versioned (format_version): a key this version does not define is a typo or
// a file of another program, refused rather than ignored.
void OnlyKeys(const json& j, const std::string& path, std::initializer_list<const char*> keys) {
  if (!j.is_object()) return;  // Key() reports the wrong type where it is first read
  for (const auto& item : j.items()) {
    bool known = false;
    for (const char* k : keys) known = known || item.key() == k;
    if (!known) {
      throw KeyError(path.empty() ? item.key() : path + "." + item.key(),
                     "unknown key (this is format_version " +
                         std::to_string(kUnitCalibrationFormatVersion) + ")");
    }
  }
}

std::string Text(const json& j, const std::string& path) {
  if (!j.is_string()) throw KeyError(path, "not a string");
  return j.get<std::string>();
}

bool Bool(const json& j, const std::string& path) {
  if (!j.is_boolean()) throw KeyError(path, "not true/false");
  return j.get<bool>();
}

Eigen::MatrixXd Matrix(const json& j, const std::string& path, int rows, int cols) {
  if (!j.is_array() || static_cast<int>(j.size()) != rows)
    throw KeyError(path, "expected an array of " + std::to_string(rows) + " rows");
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const json& row = j[static_cast<std::size_t>(r)];
    const std::string rp = path + "[" + std::to_string(r) + "]";
    if (!row.is_array() || static_cast<int>(row.size()) != cols)
      throw KeyError(rp, "expected an array of " + std::to_string(cols) + " numbers");
    for (int c = 0; c < cols; ++c)
      m(r, c) = Number(row[static_cast<std::size_t>(c)], rp + "[" + std::to_string(c) + "]");
  }
  return m;
}

Eigen::VectorXd Vector(const json& j, const std::string& path, int n, double lo, double hi) {
  if (!j.is_array() || static_cast<int>(j.size()) != n)
    throw KeyError(path, "expected an array of " + std::to_string(n) + " numbers");
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i)
    v(i) = NumberIn(j[static_cast<std::size_t>(i)], path + "[" + std::to_string(i) + "]", lo, hi);
  return v;
}

json ToJson(const ResidualStatistics& s) {
  return {{"used", s.used}, {"rms_su", s.rms_su}, {"max_su", s.max_su}, {"std_su", s.std_su}};
}
ResidualStatistics Statistics(const json& j, const std::string& path) {
  ResidualStatistics s;
  OnlyKeys(j, path, {"used", "rms_su", "max_su", "std_su"});
  s.used = IntegerIn(Key(j, path, "used"), path + ".used", 0, kMaxCount);
  s.rms_su = NumberIn(Key(j, path, "rms_su"), path + ".rms_su", 0.0, kDetectorSu);
  s.max_su = NumberIn(Key(j, path, "max_su"), path + ".max_su", 0.0, kDetectorSu);
  s.std_su = NumberIn(Key(j, path, "std_su"), path + ".std_su", 0.0, kDetectorSu);
  return s;
}

void CheckHeader(const json& root, const char* format) {
  if (Text(Key(root, "", "format"), "format") != format)
    throw KeyError("format", std::string("expected \"") + format + "\"");
  if (Integer(Key(root, "", "format_version"), "format_version") != kUnitCalibrationFormatVersion)
    throw KeyError(
        "format_version",
        "unsupported (this build reads " + std::to_string(kUnitCalibrationFormatVersion) + ")");
}

// A rotation read from a file is used as an orthogonal matrix everywhere downstream (its
// inverse is taken as the transpose), so a matrix that is not one is refused here.
Eigen::Matrix3d Orthonormal(const json& j, const std::string& path) {
  const Eigen::Matrix3d m = Matrix(j, path, 3, 3);
  if (!(m * m.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
    throw KeyError(path, "not an orthonormal matrix (M M^T != I to 1e-6)");
  return m;
}

bool OuterRing(int iu, int iv) {
  constexpr int k = Table::kInvalidOuterRings;
  constexpr int n = Table::kNodesPerAxis;
  return iu < k || iv < k || iu >= n - k || iv >= n - k;
}

template <typename Result, typename Parse>
Result ParseWith(std::string_view text, std::string_view source_name, Parse parse) {
  Result out;
  const std::string file(source_name);
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number too large for a double.
    out.status = IoStatus::Error(file, 0, 0, std::string("not valid JSON: ") + e.what());
    return out;
  }
  try {
    parse(root, out.data);
  } catch (const KeyError& e) {
    out.status = IoStatus::Error(file, 0, 0, e.what());
  } catch (const json::exception& e) {
    // Type errors the walk above did not anticipate (e.g. an integer out of int range).
    out.status = IoStatus::Error(file, 0, 0, e.what());
  }
  return out;
}

double PrincipalDistance(const json& root) {
  const double d = NumberIn(Key(root, "", "principal_distance_su"),
                            "principal_distance_su",
                            0.0,
                            kMaxPrincipalDistanceSu);
  if (!(d > 0.0)) throw KeyError("principal_distance_su", "must be > 0");
  return d;
}

using IntensityTable = photogrammetry::IntensityCorrectionTable;

// The optional "intensity_correction" of an internal file: the 17 x 17 x 15 shifts of 3.3.1.
void ParseIntensityCorrection(const json& root, InternalCalibrationFile& f) {
  const std::string t = "intensity_correction";
  const json& j = Key(root, "", "intensity_correction");
  OnlyKeys(j,
           t,
           {"nodes_per_axis",
            "first_node_su",
            "node_spacing_su",
            "levels",
            "layout",
            "shift_su",
            "positions",
            "readings",
            "shift_rms_su",
            "residual_rms_su"});
  if (Integer(Key(j, t, "nodes_per_axis"), t + ".nodes_per_axis") !=
          IntensityTable::kNodesPerAxis ||
      Integer(Key(j, t, "levels"), t + ".levels") != IntensityTable::kLevels ||
      std::abs(Number(Key(j, t, "first_node_su"), t + ".first_node_su") -
               IntensityTable::kFirstNodeSu) > 1e-9 ||
      std::abs(Number(Key(j, t, "node_spacing_su"), t + ".node_spacing_su") -
               IntensityTable::kSpacingSu) > 1e-9) {
    throw KeyError(t, "grid must be 17 nodes per axis from 82 SU, 245.75 SU apart, 15 levels");
  }
  const json& shifts = Key(j, t, "shift_su");
  if (!shifts.is_array() || shifts.size() != static_cast<std::size_t>(IntensityTable::kValues))
    throw KeyError(t + ".shift_su",
                   "expected " + std::to_string(IntensityTable::kValues) + " numbers");
  std::vector<double> values;
  values.reserve(shifts.size());
  for (std::size_t i = 0; i < shifts.size(); ++i)
    values.push_back(NumberIn(shifts[i],
                              t + ".shift_su[" + std::to_string(i) + "]",
                              -kMaxCorrectionSu,
                              kMaxCorrectionSu));
  IntensityTable table;
  (void)table.Assign(values);  // count and finiteness checked above
  f.intensity_table = table;
  f.intensity_fit.positions = IntegerIn(Key(j, t, "positions"), t + ".positions", 0, kMaxCount);
  f.intensity_fit.readings = IntegerIn(Key(j, t, "readings"), t + ".readings", 0, kMaxCount);
  f.intensity_fit.shift_rms_su =
      NumberIn(Key(j, t, "shift_rms_su"), t + ".shift_rms_su", 0.0, kDetectorSu);
  f.intensity_fit.residual_rms_su =
      NumberIn(Key(j, t, "residual_rms_su"), t + ".residual_rms_su", 0.0, kDetectorSu);
}

void ParseInternal(const json& root, InternalCalibrationFile& f) {
  CheckHeader(root, kInternalCalibrationFormat);
  OnlyKeys(root,
           "",
           {"format",
            "format_version",
            "unit_id",
            "camera",
            "source",
            "principal_distance_su",
            "principal_point_su",
            "centre_of_projection_plotter_m",
            "ray_convergence_rms_m",
            "rays",
            "correction_table",
            "intensity_correction",
            "residuals"});
  f.unit_id = IntegerIn(Key(root, "", "unit_id"), "unit_id", 1, kMaxUnitId);
  f.camera = Text(Key(root, "", "camera"), "camera");
  f.source = Text(Key(root, "", "source"), "source");
  f.principal_distance_su = PrincipalDistance(root);
  f.principal_point_su = Vector(Key(root, "", "principal_point_su"),
                                "principal_point_su",
                                2,
                                0.0,
                                photogrammetry::kSelspotMaxSu);
  f.centre_in_plotter_m = Vector(Key(root, "", "centre_of_projection_plotter_m"),
                                 "centre_of_projection_plotter_m",
                                 3,
                                 -kMaxLabM,
                                 kMaxLabM);
  f.ray_convergence_rms_m =
      NumberIn(Key(root, "", "ray_convergence_rms_m"), "ray_convergence_rms_m", 0.0, kMaxLabM);
  f.rays = IntegerIn(Key(root, "", "rays"), "rays", 0, kMaxCount);

  const std::string t = "correction_table";
  const json& table = Key(root, "", "correction_table");
  OnlyKeys(
      table,
      t,
      {"nodes_per_axis", "first_node_su", "node_spacing_su", "layout", "du_su", "dv_su", "valid"});
  if (Integer(Key(table, t, "nodes_per_axis"), t + ".nodes_per_axis") != Table::kNodesPerAxis ||
      Number(Key(table, t, "first_node_su"), t + ".first_node_su") != Table::kBorderSu ||
      Number(Key(table, t, "node_spacing_su"), t + ".node_spacing_su") != Table::kSquareSu) {
    throw KeyError(t, "grid must be 51 nodes per axis, first node at 23 SU, spacing 81 SU (4.2.1)");
  }
  constexpr int n = Table::kNodesPerAxis;
  const Eigen::MatrixXd du = Matrix(Key(table, t, "du_su"), t + ".du_su", n, n);
  const Eigen::MatrixXd dv = Matrix(Key(table, t, "dv_su"), t + ".dv_su", n, n);
  const Eigen::MatrixXd valid = Matrix(Key(table, t, "valid"), t + ".valid", n, n);
  for (int iv = 0; iv < n; ++iv) {
    for (int iu = 0; iu < n; ++iu) {
      const double flag = valid(iv, iu);
      const std::string at = t + ".valid[" + std::to_string(iv) + "][" + std::to_string(iu) + "]";
      if (flag != 0.0 && flag != 1.0) throw KeyError(at, "must be 0 or 1");
      if (flag == 1.0 && OuterRing(iu, iv))
        throw KeyError(at, "the outer two rings of the table are never valid (4.2.1)");
      // Checked here rather than in Matrix() so that the common path builds no key strings.
      for (const auto& [name, value] : {std::pair{"du_su", du(iv, iu)}, {"dv_su", dv(iv, iu)}}) {
        if (!(std::abs(value) <= kMaxCorrectionSu)) {
          const std::string node = "[" + std::to_string(iv) + "][" + std::to_string(iu) + "]";
          InRange(value, t + "." + name + node, -kMaxCorrectionSu, kMaxCorrectionSu);
        }
      }
      f.table.SetNode(iu, iv, Eigen::Vector2d(du(iv, iu), dv(iv, iu)), flag == 1.0);
    }
  }
  const json& res = Key(root, "", "residuals");
  OnlyKeys(res, "residuals", {"fit", "validation"});
  f.fit = Statistics(Key(res, "residuals", "fit"), "residuals.fit");
  f.validation = Statistics(Key(res, "residuals", "validation"), "residuals.validation");
  if (root.contains("intensity_correction")) ParseIntensityCorrection(root, f);
}

void ParseLvt(const json& root, LvtUnitCalibrationFile& f) {
  CheckHeader(root, kLvtUnitCalibrationFormat);
  OnlyKeys(root,
           "",
           {"format",
            "format_version",
            "unit_id",
            "M_cm",
            "x_cm",
            "M_om",
            "x_om",
            "gamma_rad",
            "encoder_zero_rad",
            "encoder_harmonic",
            "covariance_parameters",
            "covariance",
            "rms_su",
            "num_observations",
            "num_outliers",
            "verdict",
            "principal_distance_su",
            "principal_point_su",
            "internal_calibration",
            "num_rejected_by_table"});
  f.unit_id = IntegerIn(Key(root, "", "unit_id"), "unit_id", 1, kMaxUnitId);
  calibration::UnitModel& m = f.model;
  m.M_cm = Orthonormal(Key(root, "", "M_cm"), "M_cm");
  m.x_cm = Vector(Key(root, "", "x_cm"), "x_cm", 3, -kMaxLabM, kMaxLabM);
  m.M_om = Orthonormal(Key(root, "", "M_om"), "M_om");
  m.x_om = Vector(Key(root, "", "x_om"), "x_om", 3, -kMaxLabM, kMaxLabM);
  // gamma: the mirror's tilt from its turning axis (5.17), 45 degrees by design.
  m.gamma_rad = NumberIn(Key(root, "", "gamma_rad"), "gamma_rad", 0.0, kPi / 2.0);
  m.encoder_zero_rad =
      NumberIn(Key(root, "", "encoder_zero_rad"), "encoder_zero_rad", -2.0 * kPi, 2.0 * kPi);
  const std::string h = "encoder_harmonic";
  const json& harmonic = Key(root, "", "encoder_harmonic");
  OnlyKeys(harmonic, h, {"cycles_per_rev", "cos_rad", "sin_rad", "estimated"});
  m.encoder_harmonic_cycles =
      IntegerIn(Key(harmonic, h, "cycles_per_rev"), h + ".cycles_per_rev", 1, kMaxHarmonicCycles);
  m.encoder_harmonic_cos_rad =
      NumberIn(Key(harmonic, h, "cos_rad"), h + ".cos_rad", -kMaxHarmonicRad, kMaxHarmonicRad);
  m.encoder_harmonic_sin_rad =
      NumberIn(Key(harmonic, h, "sin_rad"), h + ".sin_rad", -kMaxHarmonicRad, kMaxHarmonicRad);
  f.harmonic_estimated = Bool(Key(harmonic, h, "estimated"), h + ".estimated");
  const json& names = Key(root, "", "covariance_parameters");
  if (!names.is_array()) throw KeyError("covariance_parameters", "not an array");
  f.covariance_parameters.clear();
  for (std::size_t i = 0; i < names.size(); ++i)
    f.covariance_parameters.push_back(
        Text(names[i], "covariance_parameters[" + std::to_string(i) + "]"));
  const int p = static_cast<int>(f.covariance_parameters.size());
  f.covariance = Matrix(Key(root, "", "covariance"), "covariance", p, p);
  if (!f.covariance.isApprox(f.covariance.transpose(), 1e-9) && p > 0)
    throw KeyError("covariance", "not symmetric");
  for (int i = 0; i < p; ++i) {
    if (f.covariance(i, i) < 0.0)
      throw KeyError("covariance[" + std::to_string(i) + "][" + std::to_string(i) + "]",
                     "a variance must be >= 0");
  }
  f.rms_su = NumberIn(Key(root, "", "rms_su"), "rms_su", 0.0, kDetectorSu);
  f.num_observations =
      IntegerIn(Key(root, "", "num_observations"), "num_observations", 0, kMaxCount);
  f.num_outliers = IntegerIn(Key(root, "", "num_outliers"), "num_outliers", 0, f.num_observations);
  f.verdict = Text(Key(root, "", "verdict"), "verdict");
  if (f.verdict != "good" && f.verdict != "marginal")
    throw KeyError("verdict", "must be \"good\" or \"marginal\" (got \"" + f.verdict + "\")");
  // Files of the first CLI (before the internal correction was applied) lack the intrinsics;
  // they cannot be used without knowing d, so they are refused rather than guessed.
  f.principal_distance_su = PrincipalDistance(root);
  f.principal_point_su = Vector(Key(root, "", "principal_point_su"),
                                "principal_point_su",
                                2,
                                0.0,
                                photogrammetry::kSelspotMaxSu);
  f.internal_calibration = Text(Key(root, "", "internal_calibration"), "internal_calibration");
  f.num_rejected_by_table =
      IntegerIn(Key(root, "", "num_rejected_by_table"), "num_rejected_by_table", 0, kMaxCount);
}

}  // namespace

InternalCalibrationFileResult ParseInternalCalibration(std::string_view text,
                                                       std::string_view source_name) {
  return ParseWith<InternalCalibrationFileResult>(text, source_name, ParseInternal);
}

InternalCalibrationFileResult ReadInternalCalibration(const std::filesystem::path& path) {
  InternalCalibrationFileResult out;
  std::string text;
  out.status = ReadWholeFile(path, text);
  if (!out.status.ok) return out;
  return ParseInternalCalibration(text, path.string());
}

std::string FormatInternalCalibration(const InternalCalibrationFile& f) {
  constexpr int n = Table::kNodesPerAxis;
  Eigen::MatrixXd du(n, n), dv(n, n), valid(n, n);
  for (int iv = 0; iv < n; ++iv) {
    for (int iu = 0; iu < n; ++iu) {
      const Eigen::Vector2d c = f.table.NodeCorrection(iu, iv);
      du(iv, iu) = c.x();
      dv(iv, iu) = c.y();
      valid(iv, iu) = f.table.NodeValid(iu, iv) ? 1.0 : 0.0;
    }
  }
  json valid_rows = json::array();
  for (int iv = 0; iv < n; ++iv) {
    json row = json::array();
    for (int iu = 0; iu < n; ++iu) row.push_back(valid(iv, iu) == 1.0 ? 1 : 0);
    valid_rows.push_back(row);
  }
  json j;
  j["format"] = kInternalCalibrationFormat;
  j["format_version"] = kUnitCalibrationFormatVersion;
  j["unit_id"] = f.unit_id;
  j["camera"] = f.camera;
  j["source"] = f.source;
  j["principal_distance_su"] = f.principal_distance_su;
  j["principal_point_su"] = VectorJson(Eigen::VectorXd(f.principal_point_su));
  j["centre_of_projection_plotter_m"] = VectorJson(Eigen::VectorXd(f.centre_in_plotter_m));
  j["ray_convergence_rms_m"] = f.ray_convergence_rms_m;
  j["rays"] = f.rays;
  j["correction_table"] = {{"nodes_per_axis", n},
                           {"first_node_su", Table::kBorderSu},
                           {"node_spacing_su", Table::kSquareSu},
                           {"layout", "rows v (iv = 0..50), columns u (iu = 0..50)"},
                           {"du_su", MatrixJson(du)},
                           {"dv_su", MatrixJson(dv)},
                           {"valid", valid_rows}};
  j["residuals"] = {{"fit", ToJson(f.fit)}, {"validation", ToJson(f.validation)}};
  if (f.intensity_table) {
    j["intensity_correction"] = {
        {"nodes_per_axis", IntensityTable::kNodesPerAxis},
        {"first_node_su", IntensityTable::kFirstNodeSu},
        {"node_spacing_su", IntensityTable::kSpacingSu},
        {"levels", IntensityTable::kLevels},
        {"layout", "node by node (rows v, columns u), level 1..15, (du, dv): SU to subtract"},
        {"shift_su", f.intensity_table->values()},
        {"positions", f.intensity_fit.positions},
        {"readings", f.intensity_fit.readings},
        {"shift_rms_su", f.intensity_fit.shift_rms_su},
        {"residual_rms_su", f.intensity_fit.residual_rms_su}};
  }
  return j.dump(1) + "\n";
}

IoStatus WriteInternalCalibration(const InternalCalibrationFile& file,
                                  const std::filesystem::path& path) {
  return WriteWholeFile(path, FormatInternalCalibration(file));
}

LvtUnitCalibrationFileResult ParseLvtUnitCalibration(std::string_view text,
                                                     std::string_view source_name) {
  return ParseWith<LvtUnitCalibrationFileResult>(text, source_name, ParseLvt);
}

LvtUnitCalibrationFileResult ReadLvtUnitCalibration(const std::filesystem::path& path) {
  LvtUnitCalibrationFileResult out;
  std::string text;
  out.status = ReadWholeFile(path, text);
  if (!out.status.ok) return out;
  return ParseLvtUnitCalibration(text, path.string());
}

std::string FormatLvtUnitCalibration(const LvtUnitCalibrationFile& f) {
  json j;
  j["format"] = kLvtUnitCalibrationFormat;
  j["format_version"] = kUnitCalibrationFormatVersion;
  j["unit_id"] = f.unit_id;
  const calibration::UnitModel& m = f.model;
  j["M_cm"] = MatrixJson(Eigen::MatrixXd(m.M_cm));
  j["x_cm"] = VectorJson(Eigen::VectorXd(m.x_cm));
  j["M_om"] = MatrixJson(Eigen::MatrixXd(m.M_om));
  j["x_om"] = VectorJson(Eigen::VectorXd(m.x_om));
  j["gamma_rad"] = m.gamma_rad;
  j["encoder_zero_rad"] = m.encoder_zero_rad;
  j["encoder_harmonic"] = {{"cycles_per_rev", m.encoder_harmonic_cycles},
                           {"cos_rad", m.encoder_harmonic_cos_rad},
                           {"sin_rad", m.encoder_harmonic_sin_rad},
                           {"estimated", f.harmonic_estimated}};
  j["covariance_parameters"] = f.covariance_parameters;
  j["covariance"] = MatrixJson(f.covariance);
  j["rms_su"] = f.rms_su;
  j["num_observations"] = f.num_observations;
  j["num_outliers"] = f.num_outliers;
  j["verdict"] = f.verdict;
  j["principal_distance_su"] = f.principal_distance_su;
  j["principal_point_su"] = VectorJson(Eigen::VectorXd(f.principal_point_su));
  j["internal_calibration"] = f.internal_calibration;
  j["num_rejected_by_table"] = f.num_rejected_by_table;
  return j.dump(2) + "\n";
}

IoStatus WriteLvtUnitCalibration(const LvtUnitCalibrationFile& file,
                                 const std::filesystem::path& path) {
  return WriteWholeFile(path, FormatLvtUnitCalibration(file));
}

}  // namespace lvt::io
