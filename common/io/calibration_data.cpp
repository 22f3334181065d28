// Reading the calibration-data file (docs/calibration-data.md): its sections and the checks
// across them; each section's rows are read in calibration_data_rows.cpp.
#include "io/calibration_data.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "io/calibration_data_internal.h"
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

namespace internal {
namespace {

// Angles are written beside the integer positions they come from; a mismatch larger than
// rounding means a file was assembled from inconsistent sources.
bool AngleMatches(double angle_rad, std::int64_t count, std::int64_t counts_per_rev) {
  const double expected =
      2.0 * std::numbers::pi * static_cast<double>(count) / static_cast<double>(counts_per_rev);
  return std::abs(angle_rad - expected) <= 1e-9 * std::max(1.0, std::abs(expected));
}

}  // namespace

CalibrationDataResult CalibrationDataParser::Run() {
  CalibrationDataResult result;
  result.status = ParseAll(result.data);
  if (result.status.ok) result.status = Validate(result.data);
  if (!result.status.ok) result.data = CalibrationData{};
  return result;
}

IoStatus CalibrationDataParser::ParseAll(CalibrationData& data) {
  if (const TextProblem bad = FindTextProblem(text_); !bad.clean()) {
    return Fail(bad.line, bad.column, bad.problem + ": the file must be UTF-8 text");
  }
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
    // A CR is a line end only before LF (docs/calibration-data.md): one inside a line is a
    // control character. Kept, it would not survive a write (FormatCalibrationData blanks line
    // breaks in text fields), so two metadata keys could even become one.
    if (const std::size_t cr = line.find('\r'); cr != std::string_view::npos) {
      return Fail(line_no,
                  static_cast<int>(cr) + 1,
                  "control character (carriage return inside a line): the file must be UTF-8 text");
    }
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
      } else if (name == "plotter_filter") {
        section = Section::kPlotterFilter;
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
      case Section::kPlotterFilter:
        status = ParsePlotterFilterRow(line, line_no, data.plotter_filter);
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

std::string_view CalibrationDataParser::HeaderOf(Section section) {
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
    case Section::kPlotterFilter:
      return kPlotterFilterHeader;
    case Section::kLvt:
      return kLvtHeader;
    case Section::kNone:
      break;
  }
  return {};
}

int CalibrationDataParser::FirstDifference(std::string_view a, std::string_view b) {
  std::size_t i = 0;
  while (i < a.size() && i < b.size() && a[i] == b[i]) ++i;
  return static_cast<int>(i) + 1;
}

IoStatus CalibrationDataParser::Validate(const CalibrationData& data) const {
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
  for (std::size_t i = 0; i < data.plotter_filter.size(); ++i) {
    if (!find_unit(data.plotter_filter[i].unit_id)) {
      return Fail(line_of_plotter_filter_[i], 1, "unit_id not declared in [units]");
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

}  // namespace internal

CalibrationDataResult ParseCalibrationData(std::string_view text, std::string_view source_name) {
  return internal::CalibrationDataParser(text, source_name).Run();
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

}  // namespace lvt::io
