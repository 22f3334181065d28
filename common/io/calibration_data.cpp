#include "io/calibration_data.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>

#include "io/text_fields.h"

namespace lvt::io {

std::string IoStatus::ToString() const {
  if (ok) return "ok";
  std::string out = file;
  if (line > 0) {
    out += ":" + std::to_string(line);
    if (column > 0) out += ":" + std::to_string(column);
  }
  out += ": " + message;
  return out;
}

IoStatus IoStatus::Error(std::string file, int line, int column, std::string message) {
  IoStatus status;
  status.ok = false;
  status.file = std::move(file);
  status.line = line;
  status.column = column;
  status.message = std::move(message);
  return status;
}

namespace {

constexpr std::string_view kFormatName = "lvt-calibration-data";
constexpr std::string_view kUnitsHeader = "unit_id,camera,encoder_counts_per_rev,frame_rate_hz";
constexpr std::string_view kStructureHeader = "marker_id,x_m,y_m,z_m";
constexpr std::string_view kStructureDistancesHeader = "marker_a,marker_b,distance_m,std_m";
constexpr std::string_view kPlotterHeader =
    "unit_id,distance_index,nominal_distance_m,node_i,node_j,target_x_m,target_y_m,"
    "u_su,v_su,u_std_su,v_std_su,intensity,samples";
constexpr std::string_view kLvtHeader =
    "unit_id,placement,table_step,table_angle_rad,encoder_count,mirror_angle_rad,marker_id,"
    "u_su,v_su,u_std_su,v_std_su,intensity,samples";
constexpr std::string_view kMetadataHeader = "key,value";

// Angles are written beside the integer positions they come from; a mismatch larger than
// rounding means a file was assembled from inconsistent sources.
bool AngleMatches(double angle_rad, std::int64_t count, std::int64_t counts_per_rev) {
  const double expected =
      2.0 * std::numbers::pi * static_cast<double>(count) / static_cast<double>(counts_per_rev);
  return std::abs(angle_rad - expected) <= 1e-9 * std::max(1.0, std::abs(expected));
}

class Parser {
 public:
  Parser(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  CalibrationDataResult Run() {
    CalibrationDataResult result;
    result.status = ParseAll(result.data);
    if (result.status.ok) result.status = Validate(result.data);
    if (!result.status.ok) result.data = CalibrationData{};
    return result;
  }

 private:
  enum class Section { kNone, kMetadata, kUnits, kStructure, kStructureDistances, kPlotter, kLvt };

  IoStatus Fail(int line, int column, std::string message) const {
    return IoStatus::Error(std::string(source_), line, column, std::move(message));
  }

  IoStatus ParseAll(CalibrationData& data) {
    Section section = Section::kNone;
    bool expect_header = false;
    std::set<std::string> seen_sections;
    std::set<std::string> seen_keys;
    bool have_format = false;
    bool have_version = false;
    int line_no = 0;
    std::size_t pos = 0;
    while (pos <= text_.size()) {
      std::size_t end = text_.find('\n', pos);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view line = text_.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty() || line.front() == '#') {
        if (end == text_.size()) break;
        continue;
      }
      if (line.front() == '[') {
        if (line.back() != ']') return Fail(line_no, 1, "section line must be [name]");
        const std::string name(line.substr(1, line.size() - 2));
        if (!seen_sections.insert(name).second) {
          return Fail(line_no, 1, "section [" + name + "] appears twice");
        }
        if (name == "metadata") {
          section = Section::kMetadata;
        } else if (name == "units") {
          section = Section::kUnits;
        } else if (name == "structure") {
          section = Section::kStructure;
        } else if (name == "structure_distances") {
          section = Section::kStructureDistances;
        } else if (name == "plotter") {
          section = Section::kPlotter;
        } else if (name == "lvt") {
          section = Section::kLvt;
        } else {
          return Fail(line_no, 2, "unknown section [" + name + "]");
        }
        expect_header = true;
        if (end == text_.size()) break;
        continue;
      }
      if (section == Section::kNone) {
        return Fail(line_no, 1, "data before the first [section]");
      }
      if (expect_header) {
        const std::string_view want = HeaderOf(section);
        if (line != want) {
          return Fail(line_no,
                      FirstDifference(line, want),
                      "column header must be '" + std::string(want) + "'");
        }
        expect_header = false;
        if (end == text_.size()) break;
        continue;
      }
      IoStatus status = IoStatus::Ok();
      switch (section) {
        case Section::kMetadata:
          status =
              ParseMetadataRow(line, line_no, data.metadata, seen_keys, have_format, have_version);
          break;
        case Section::kUnits:
          status = ParseUnitRow(line, line_no, data.units);
          break;
        case Section::kStructure:
          status = ParseStructureRow(line, line_no, data.structure);
          break;
        case Section::kStructureDistances:
          status = ParseStructureDistanceRow(line, line_no, data.structure_distances);
          break;
        case Section::kPlotter:
          status = ParsePlotterRow(line, line_no, data.plotter);
          break;
        case Section::kLvt:
          status = ParseLvtRow(line, line_no, data.lvt);
          break;
        case Section::kNone:
          break;
      }
      if (!status.ok) return status;
      if (end == text_.size()) break;
    }
    if (expect_header) return Fail(line_no, 0, "section ends before its column header");
    if (!seen_sections.count("metadata")) return Fail(0, 0, "missing section [metadata]");
    if (!have_format) return Fail(0, 0, "missing metadata key 'format'");
    if (!have_version) return Fail(0, 0, "missing metadata key 'format_version'");
    if (!seen_sections.count("units")) return Fail(0, 0, "missing section [units]");
    if (data.units.empty()) return Fail(0, 0, "section [units] has no rows");
    if (!data.lvt.empty() && data.structure.empty()) {
      return Fail(0, 0, "[lvt] observations need the [structure] section");
    }
    return IoStatus::Ok();
  }

  static std::string_view HeaderOf(Section section) {
    switch (section) {
      case Section::kMetadata:
        return kMetadataHeader;
      case Section::kUnits:
        return kUnitsHeader;
      case Section::kStructure:
        return kStructureHeader;
      case Section::kStructureDistances:
        return kStructureDistancesHeader;
      case Section::kPlotter:
        return kPlotterHeader;
      case Section::kLvt:
        return kLvtHeader;
      case Section::kNone:
        break;
    }
    return {};
  }

  static int FirstDifference(std::string_view a, std::string_view b) {
    std::size_t i = 0;
    while (i < a.size() && i < b.size() && a[i] == b[i]) ++i;
    return static_cast<int>(i) + 1;
  }

  IoStatus ParseMetadataRow(std::string_view line,
                            int line_no,
                            CalibrationMetadata& meta,
                            std::set<std::string>& seen_keys,
                            bool& have_format,
                            bool& have_version) {
    const std::size_t comma = line.find(',');
    if (comma == std::string_view::npos) return Fail(line_no, 1, "metadata row must be key,value");
    const std::string key(line.substr(0, comma));
    const std::string_view value = line.substr(comma + 1);
    const int value_column = static_cast<int>(comma) + 2;
    if (key.empty()) return Fail(line_no, 1, "empty metadata key");
    if (!seen_keys.insert(key).second) {
      return Fail(line_no, 1, "metadata key '" + key + "' appears twice");
    }
    auto bad = [&](const std::string& what) {
      return Fail(line_no, value_column, "metadata '" + key + "': " + what);
    };
    if (key == "format") {
      if (value != kFormatName) return bad("must be " + std::string(kFormatName));
      have_format = true;
    } else if (key == "format_version") {
      std::int64_t version = 0;
      if (!ParseInt(value, version)) return bad("not an integer");
      if (version < 1 || version > kCalibrationDataFormatVersion) {
        return bad("unsupported version " + std::string(value) + " (this reader knows 1 to " +
                   std::to_string(kCalibrationDataFormatVersion) + ")");
      }
      meta.format_version = static_cast<int>(version);
      have_version = true;
    } else if (key == "lab_name") {
      meta.lab_name = std::string(value);
    } else if (key == "generator") {
      meta.generator = std::string(value);
    } else if (key == "seed") {
      std::uint64_t seed = 0;
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), seed);
      if (ec != std::errc() || ptr != value.data() + value.size() || value.empty()) {
        return bad("not an unsigned integer");
      }
      meta.seed = seed;
    } else if (key == "table_steps_per_rev") {
      if (!ParseInt(value, meta.table_steps_per_rev) || meta.table_steps_per_rev <= 0) {
        return bad("must be a positive integer");
      }
    } else if (key == "frames_per_observation") {
      std::int64_t frames = 0;
      if (!ParseInt(value, frames) || frames < 0 || frames > 1000000000) {
        return bad("must be a non-negative integer");
      }
      meta.frames_per_observation = static_cast<int>(frames);
    } else if (key == "structure_reference") {
      meta.structure_reference = std::string(value);
    } else {
      meta.extra[key] = std::string(value);
    }
    return IoStatus::Ok();
  }

  IoStatus ParseUnitRow(std::string_view line, int line_no, std::vector<UnitInfo>& units) {
    FieldReader fields(line, 4);
    if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
    UnitInfo unit;
    std::int64_t id = 0;
    if (!fields.Int(0, id) || id < 1 || id > 1000000) {
      return Fail(line_no, fields.Column(0), "unit_id must be an integer >= 1");
    }
    unit.unit_id = static_cast<int>(id);
    unit.camera = std::string(fields.Text(1));
    if (!fields.Int(2, unit.encoder_counts_per_rev) || unit.encoder_counts_per_rev <= 0) {
      return Fail(line_no, fields.Column(2), "encoder_counts_per_rev must be a positive integer");
    }
    if (!fields.Double(3, unit.frame_rate_hz) || unit.frame_rate_hz < 0.0) {
      return Fail(line_no, fields.Column(3), "frame_rate_hz must be a finite number >= 0");
    }
    for (const UnitInfo& other : units) {
      if (other.unit_id == unit.unit_id) {
        return Fail(line_no, fields.Column(0), "unit_id " + std::to_string(id) + " appears twice");
      }
    }
    units.push_back(unit);
    return IoStatus::Ok();
  }

  IoStatus ParseStructureRow(std::string_view line,
                             int line_no,
                             std::vector<StructureMarker>& markers) {
    FieldReader fields(line, 4);
    if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
    StructureMarker marker;
    std::int64_t id = 0;
    if (!fields.Int(0, id) || id < 1 || id > 1000000) {
      return Fail(line_no, fields.Column(0), "marker_id must be an integer >= 1");
    }
    marker.marker_id = static_cast<int>(id);
    for (int k = 0; k < 3; ++k) {
      if (!fields.Double(1 + k, marker.position_m[k])) {
        return Fail(line_no, fields.Column(1 + k), "marker coordinate must be a finite number");
      }
    }
    for (const StructureMarker& other : markers) {
      if (other.marker_id == marker.marker_id) {
        return Fail(
            line_no, fields.Column(0), "marker_id " + std::to_string(id) + " appears twice");
      }
    }
    markers.push_back(marker);
    return IoStatus::Ok();
  }

  IoStatus ParseStructureDistanceRow(std::string_view line,
                                     int line_no,
                                     std::vector<StructureDistance>& rows) {
    FieldReader fields(line, 4);
    if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
    StructureDistance row;
    for (int k = 0; k < 2; ++k) {
      std::int64_t id = 0;
      if (!fields.Int(k, id) || id < 1 || id > 1000000) {
        return Fail(line_no, fields.Column(k), "marker id must be an integer >= 1");
      }
      (k == 0 ? row.marker_a : row.marker_b) = static_cast<int>(id);
    }
    if (row.marker_a == row.marker_b) {
      return Fail(line_no, fields.Column(1), "marker_b must differ from marker_a");
    }
    if (!fields.Double(2, row.distance_m) || !(row.distance_m > 0.0)) {
      return Fail(line_no, fields.Column(2), "distance_m must be a finite number > 0");
    }
    if (!fields.Double(3, row.std_m) || row.std_m < 0.0) {
      return Fail(line_no, fields.Column(3), "std_m must be a finite number >= 0");
    }
    rows.push_back(row);
    line_of_distance_.push_back(line_no);
    return IoStatus::Ok();
  }

  // The measurement tail shared by [plotter] and [lvt]: u, v, u_std, v_std, intensity, samples.
  IoStatus ParseMeasurement(const FieldReader& fields,
                            int first,
                            int line_no,
                            Eigen::Vector2d& image_su,
                            Eigen::Vector2d& std_su,
                            double& intensity,
                            int& samples) const {
    for (int k = 0; k < 2; ++k) {
      if (!fields.Double(first + k, image_su[k])) {
        return Fail(line_no, fields.Column(first + k), "image coordinate must be a finite number");
      }
    }
    for (int k = 0; k < 2; ++k) {
      if (!fields.Double(first + 2 + k, std_su[k]) || std_su[k] < 0.0) {
        return Fail(line_no, fields.Column(first + 2 + k), "std must be a finite number >= 0");
      }
    }
    if (!fields.Double(first + 4, intensity) || intensity < 0.0 || intensity > 15.0) {
      return Fail(line_no, fields.Column(first + 4), "intensity must be in 0..15");
    }
    std::int64_t count = 0;
    if (!fields.Int(first + 5, count) || count < 1 || count > 1000000000) {
      return Fail(line_no, fields.Column(first + 5), "samples must be an integer >= 1");
    }
    samples = static_cast<int>(count);
    return IoStatus::Ok();
  }

  IoStatus ParsePlotterRow(std::string_view line,
                           int line_no,
                           std::vector<PlotterObservation>& rows) {
    FieldReader fields(line, 13);
    if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
    PlotterObservation row;
    std::int64_t value = 0;
    if (!fields.Int(0, value) || value < 1 || value > 1000000) {
      return Fail(line_no, fields.Column(0), "unit_id must be an integer >= 1");
    }
    row.unit_id = static_cast<int>(value);
    if (!fields.Int(1, value) || value < 0 || value > 1000) {
      return Fail(line_no, fields.Column(1), "distance_index must be an integer in 0..1000");
    }
    row.distance_index = static_cast<int>(value);
    if (!fields.Double(2, row.nominal_distance_m) || row.nominal_distance_m <= 0.0) {
      return Fail(line_no, fields.Column(2), "nominal_distance_m must be a number > 0");
    }
    if (!fields.Int(3, value) || value < 0 || value > 100000) {
      return Fail(line_no, fields.Column(3), "node_i must be an integer >= 0");
    }
    row.node_i = static_cast<int>(value);
    if (!fields.Int(4, value) || value < 0 || value > 100000) {
      return Fail(line_no, fields.Column(4), "node_j must be an integer >= 0");
    }
    row.node_j = static_cast<int>(value);
    for (int k = 0; k < 2; ++k) {
      if (!fields.Double(5 + k, row.target_m[k])) {
        return Fail(line_no, fields.Column(5 + k), "target coordinate must be a finite number");
      }
    }
    IoStatus status = ParseMeasurement(
        fields, 7, line_no, row.image_su, row.image_std_su, row.intensity, row.sample_count);
    if (!status.ok) return status;
    rows.push_back(row);
    line_of_plotter_.push_back(line_no);
    return IoStatus::Ok();
  }

  IoStatus ParseLvtRow(std::string_view line, int line_no, std::vector<LvtObservation>& rows) {
    FieldReader fields(line, 13);
    if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
    LvtObservation row;
    std::int64_t value = 0;
    if (!fields.Int(0, value) || value < 1 || value > 1000000) {
      return Fail(line_no, fields.Column(0), "unit_id must be an integer >= 1");
    }
    row.unit_id = static_cast<int>(value);
    if (!fields.Int(1, value) || value < 0 || value > 1000000) {
      return Fail(line_no, fields.Column(1), "placement must be an integer >= 0");
    }
    row.placement = static_cast<int>(value);
    if (!fields.Int(2, row.table_step)) {
      return Fail(line_no, fields.Column(2), "table_step must be an integer");
    }
    if (!fields.Double(3, row.table_angle_rad)) {
      return Fail(line_no, fields.Column(3), "table_angle_rad must be a finite number");
    }
    if (!fields.Int(4, row.encoder_count)) {
      return Fail(line_no, fields.Column(4), "encoder_count must be an integer");
    }
    if (!fields.Double(5, row.mirror_angle_rad)) {
      return Fail(line_no, fields.Column(5), "mirror_angle_rad must be a finite number");
    }
    if (!fields.Int(6, value) || value < 1 || value > 1000000) {
      return Fail(line_no, fields.Column(6), "marker_id must be an integer >= 1");
    }
    row.marker_id = static_cast<int>(value);
    IoStatus status = ParseMeasurement(
        fields, 7, line_no, row.image_su, row.image_std_su, row.intensity, row.sample_count);
    if (!status.ok) return status;
    rows.push_back(row);
    line_of_lvt_.push_back(line_no);
    return IoStatus::Ok();
  }

  // Cross-section checks, reported at the offending row.
  IoStatus Validate(const CalibrationData& data) const {
    auto find_unit = [&](int id) -> const UnitInfo* {
      for (const UnitInfo& unit : data.units) {
        if (unit.unit_id == id) return &unit;
      }
      return nullptr;
    };
    for (std::size_t i = 0; i < data.plotter.size(); ++i) {
      if (!find_unit(data.plotter[i].unit_id)) {
        return Fail(line_of_plotter_[i], 1, "unit_id not declared in [units]");
      }
    }
    std::set<int> marker_ids;
    for (const StructureMarker& marker : data.structure) marker_ids.insert(marker.marker_id);
    if (!data.structure_distances.empty() && data.metadata.format_version < 2) {
      return Fail(line_of_distance_.front(), 0, "[structure_distances] needs format_version 2");
    }
    for (std::size_t i = 0; i < data.structure_distances.size(); ++i) {
      const StructureDistance& d = data.structure_distances[i];
      if (!marker_ids.count(d.marker_a) || !marker_ids.count(d.marker_b)) {
        return Fail(line_of_distance_[i], 0, "marker id not declared in [structure]");
      }
    }
    for (std::size_t i = 0; i < data.lvt.size(); ++i) {
      const LvtObservation& row = data.lvt[i];
      const UnitInfo* unit = find_unit(row.unit_id);
      if (!unit) return Fail(line_of_lvt_[i], 1, "unit_id not declared in [units]");
      if (!marker_ids.count(row.marker_id)) {
        return Fail(line_of_lvt_[i], 0, "marker_id not declared in [structure]");
      }
      if (!AngleMatches(row.table_angle_rad, row.table_step, data.metadata.table_steps_per_rev)) {
        return Fail(line_of_lvt_[i], 0, "table_angle_rad disagrees with table_step");
      }
      if (!AngleMatches(row.mirror_angle_rad, row.encoder_count, unit->encoder_counts_per_rev)) {
        return Fail(line_of_lvt_[i], 0, "mirror_angle_rad disagrees with encoder_count");
      }
    }
    return IoStatus::Ok();
  }

  std::string_view text_;
  std::string_view source_;
  std::vector<int> line_of_plotter_;
  std::vector<int> line_of_lvt_;
  std::vector<int> line_of_distance_;
};

void AppendMeasurement(std::string& out,
                       const Eigen::Vector2d& image_su,
                       const Eigen::Vector2d& std_su,
                       double intensity,
                       int samples) {
  out += ',';
  AppendDouble(out, image_su.x());
  out += ',';
  AppendDouble(out, image_su.y());
  out += ',';
  AppendDouble(out, std_su.x());
  out += ',';
  AppendDouble(out, std_su.y());
  out += ',';
  AppendDouble(out, intensity);
  out += ',';
  out += std::to_string(samples);
  out += '\n';
}

// Text fields are written raw; a separator or line break inside one would corrupt the file.
std::string Clean(const std::string& text, bool allow_comma) {
  std::string out = text;
  for (char& c : out) {
    if (c == '\n' || c == '\r' || (!allow_comma && c == ',')) c = ' ';
  }
  return out;
}

}  // namespace

CalibrationDataResult ParseCalibrationData(std::string_view text, std::string_view source_name) {
  return Parser(text, source_name).Run();
}

CalibrationDataResult ReadCalibrationData(const std::filesystem::path& path) {
  std::string text;
  IoStatus status = ReadWholeFile(path, text);
  if (!status.ok) {
    CalibrationDataResult result;
    result.status = status;
    return result;
  }
  return ParseCalibrationData(text, path.string());
}

std::string FormatCalibrationData(const CalibrationData& data) {
  std::string out;
  out.reserve(128 * (data.plotter.size() + data.lvt.size()) + 1024);
  out += "# Large Volume TRACK calibration data (docs/calibration-data.md)\n";
  out += "[metadata]\n";
  out += kMetadataHeader;
  out += '\n';
  out += "format,";
  out += kFormatName;
  out += "\nformat_version," + std::to_string(kCalibrationDataFormatVersion) + "\n";
  out += "lab_name," + Clean(data.metadata.lab_name, true) + "\n";
  out += "generator," + Clean(data.metadata.generator, true) + "\n";
  out += "seed," + std::to_string(data.metadata.seed) + "\n";
  out += "table_steps_per_rev," + std::to_string(data.metadata.table_steps_per_rev) + "\n";
  out += "frames_per_observation," + std::to_string(data.metadata.frames_per_observation) + "\n";
  out += "structure_reference," + Clean(data.metadata.structure_reference, true) + "\n";
  for (const auto& [key, value] : data.metadata.extra) {
    out += Clean(key, false) + "," + Clean(value, true) + "\n";
  }
  out += "\n[units]\n";
  out += kUnitsHeader;
  out += '\n';
  for (const UnitInfo& unit : data.units) {
    out += std::to_string(unit.unit_id) + "," + Clean(unit.camera, false) + "," +
           std::to_string(unit.encoder_counts_per_rev) + ",";
    AppendDouble(out, unit.frame_rate_hz);
    out += '\n';
  }
  out += "\n[structure]\n";
  out += kStructureHeader;
  out += '\n';
  for (const StructureMarker& marker : data.structure) {
    out += std::to_string(marker.marker_id);
    for (int k = 0; k < 3; ++k) {
      out += ',';
      AppendDouble(out, marker.position_m[k]);
    }
    out += '\n';
  }
  if (!data.structure_distances.empty()) {
    out += "\n[structure_distances]\n";
    out += kStructureDistancesHeader;
    out += '\n';
    for (const StructureDistance& d : data.structure_distances) {
      out += std::to_string(d.marker_a) + "," + std::to_string(d.marker_b) + ",";
      AppendDouble(out, d.distance_m);
      out += ',';
      AppendDouble(out, d.std_m);
      out += '\n';
    }
  }
  out += "\n[plotter]\n";
  out += kPlotterHeader;
  out += '\n';
  for (const PlotterObservation& row : data.plotter) {
    out += std::to_string(row.unit_id) + "," + std::to_string(row.distance_index) + ",";
    AppendDouble(out, row.nominal_distance_m);
    out += "," + std::to_string(row.node_i) + "," + std::to_string(row.node_j) + ",";
    AppendDouble(out, row.target_m.x());
    out += ',';
    AppendDouble(out, row.target_m.y());
    AppendMeasurement(out, row.image_su, row.image_std_su, row.intensity, row.sample_count);
  }
  out += "\n[lvt]\n";
  out += kLvtHeader;
  out += '\n';
  for (const LvtObservation& row : data.lvt) {
    out += std::to_string(row.unit_id) + "," + std::to_string(row.placement) + "," +
           std::to_string(row.table_step) + ",";
    AppendDouble(out, row.table_angle_rad);
    out += "," + std::to_string(row.encoder_count) + ",";
    AppendDouble(out, row.mirror_angle_rad);
    out += "," + std::to_string(row.marker_id);
    AppendMeasurement(out, row.image_su, row.image_std_su, row.intensity, row.sample_count);
  }
  return out;
}

IoStatus WriteCalibrationData(const CalibrationData& data, const std::filesystem::path& path) {
  return WriteWholeFile(path, FormatCalibrationData(data));
}

}  // namespace lvt::io
