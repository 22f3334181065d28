// The rows of the calibration-data file, one function per section's row, each field checked
// against its documented range (docs/calibration-data.md "Ranges").
#include <charconv>
#include <cstdint>
#include <numbers>
#include <set>
#include <string>
#include <system_error>
#include <tuple>
#include <vector>

#include "config/nearest_word.h"
#include "io/calibration_data_internal.h"
#include "io/text_fields.h"
#include "photogrammetry/lut_correction.h"

namespace lvt::io::internal {
namespace {

// The documented ranges of the fields (docs/calibration-data.md "Ranges"). They are wide
// enough for any real rig and narrow enough that a value outside is a mistake: a coordinate
// of 1e308 or an image point off the detector must never become a calibration.
constexpr std::int64_t kMaxUnitId = 65535;  // as [[unit]] id in the lab config
constexpr std::int64_t kMaxMarkerId = 127;  // SELSPOT II LED channels 0..127
constexpr double kMaxRawSu = 4095.0;        // 12-bit detector coordinates
constexpr double kMaxStdSu = 4096.0;        // a spread can not exceed the detector
constexpr double kMaxIntensity = 15.0;      // 4-bit intensity
constexpr std::int64_t kMaxSamples = 1'000'000'000;
constexpr std::int64_t kMaxCountsPerRev = 1'000'000'000;
constexpr double kMaxFrameRateHz = 10000.0;  // SELSPOT II: 10 kHz with one LED
constexpr double kMaxStructureCoordinateM = 10.0;
constexpr double kMaxDistanceM = 100.0;  // plotter distances, structure distances
constexpr double kMaxPlotterTargetM = 10.0;
constexpr std::int64_t kMaxDistanceIndex = 99;
constexpr std::int64_t kPlotterGridNodes = photogrammetry::InternalCorrectionTable::kNodesPerAxis;
constexpr std::int64_t kMaxPlotterNode = kPlotterGridNodes - 1;  // 51 x 51 grid (4.2.1)
constexpr std::int64_t kMaxPlacement = 9999;
constexpr std::int64_t kMaxRevolutions = 100;  // table steps and encoder counts, either way
constexpr std::size_t kMaxTextLength = 255;

std::string Quoted(std::string_view text) {
  std::string out = "'";
  out.append(text.substr(0, 40));
  if (text.size() > 40) out += "...";
  return out + "'";
}

// A text field: printable (the whole file is already clean UTF-8), bounded.
std::string TextProblemOf(std::string_view text, bool required) {
  if (required && text.empty()) return "must not be empty";
  if (text.size() > kMaxTextLength) return "is longer than 255 bytes";
  return {};
}

// Known metadata keys, for "did you mean" on a misspelt one.
const std::vector<std::string>& MetadataKeys() {
  static const std::vector<std::string> keys = {"format",
                                                "format_version",
                                                "lab_name",
                                                "generator",
                                                "seed",
                                                "table_steps_per_rev",
                                                "frames_per_observation",
                                                "structure_reference",
                                                "plotter_grid_nodes"};
  return keys;
}

std::string Suggestion(std::string_view key) {
  const std::string best = config::NearestWord(key, MetadataKeys());
  return best.empty() ? std::string() : " (did you mean '" + std::string(best) + "'?)";
}

}  // namespace

IoStatus CalibrationDataParser::IntIn(const FieldReader& fields,
                                      int index,
                                      int line_no,
                                      std::string_view name,
                                      std::int64_t lo,
                                      std::int64_t hi,
                                      std::int64_t& value) const {
  if (!fields.Int(index, value) || value < lo || value > hi) {
    return Fail(line_no,
                fields.Column(index),
                std::string(name) + " must be an integer in " + std::to_string(lo) + ".." +
                    std::to_string(hi) + ", got " + Quoted(fields.Text(index)));
  }
  return IoStatus::Ok();
}

template <typename Int>
IoStatus CalibrationDataParser::IntIn(const FieldReader& fields,
                                      int index,
                                      int line_no,
                                      std::string_view name,
                                      std::int64_t lo,
                                      std::int64_t hi,
                                      Int& value) const {
  std::int64_t wide = 0;
  IoStatus status = IntIn(fields, index, line_no, name, lo, hi, wide);
  value = static_cast<Int>(wide);
  return status;
}

IoStatus CalibrationDataParser::DoubleIn(const FieldReader& fields,
                                         int index,
                                         int line_no,
                                         std::string_view name,
                                         double lo,
                                         double hi,
                                         bool lo_open,
                                         double& value) const {
  const bool ok =
      fields.Double(index, value) && (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok) {
    std::string range = lo_open ? "(" : "[";
    AppendDouble(range, lo);
    range += ", ";
    AppendDouble(range, hi);
    range += "]";
    return Fail(line_no,
                fields.Column(index),
                std::string(name) + " must be a number in " + range + ", got " +
                    Quoted(fields.Text(index)));
  }
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseMetadataRow(std::string_view line,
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
  if (const std::string why = TextProblemOf(value, false); !why.empty()) return bad(why);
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
    if (!ParseInt(value, meta.table_steps_per_rev) || meta.table_steps_per_rev < 1 ||
        meta.table_steps_per_rev > kMaxCountsPerRev) {
      return bad("must be an integer in 1.." + std::to_string(kMaxCountsPerRev));
    }
  } else if (key == "frames_per_observation") {
    std::int64_t frames = 0;
    if (!ParseInt(value, frames) || frames < 0 || frames > kMaxSamples) {
      return bad("must be an integer in 0.." + std::to_string(kMaxSamples));
    }
    meta.frames_per_observation = static_cast<int>(frames);
  } else if (key == "structure_reference") {
    meta.structure_reference = std::string(value);
  } else if (key == "plotter_grid_nodes") {
    // Kept verbatim, but it must describe the one grid the internal correction table has.
    std::int64_t nodes = 0;
    if (!ParseInt(value, nodes) || nodes != kPlotterGridNodes) {
      return bad("must be 51 (the 51 x 51 grid of 4.2.1)");
    }
    meta.extra[key] = std::string(value);
  } else if (key.rfind("x_", 0) == 0) {
    // A key of another program's, kept verbatim and written back.
    meta.extra[key] = std::string(value);
  } else {
    return Fail(line_no,
                1,
                "unknown metadata key '" + key + "'" + Suggestion(key) +
                    "; keys of other programs must begin with x_");
  }
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseUnitRow(std::string_view line,
                                             int line_no,
                                             std::vector<UnitInfo>& units) {
  FieldReader fields(line, 4);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  UnitInfo unit;
  IoStatus status = IntIn(fields, 0, line_no, "unit_id", 1, kMaxUnitId, unit.unit_id);
  if (!status.ok) return status;
  unit.camera = std::string(fields.Text(1));
  if (const std::string why = TextProblemOf(unit.camera, true); !why.empty()) {
    return Fail(line_no, fields.Column(1), "camera " + why);
  }
  status = IntIn(fields,
                 2,
                 line_no,
                 "encoder_counts_per_rev",
                 1,
                 kMaxCountsPerRev,
                 unit.encoder_counts_per_rev);
  if (!status.ok) return status;
  status =
      DoubleIn(fields, 3, line_no, "frame_rate_hz", 0.0, kMaxFrameRateHz, true, unit.frame_rate_hz);
  if (!status.ok) return status;
  for (const UnitInfo& other : units) {
    if (other.unit_id == unit.unit_id) {
      return Fail(
          line_no, fields.Column(0), "unit_id " + std::to_string(unit.unit_id) + " appears twice");
    }
  }
  units.push_back(unit);
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseStructureRow(std::string_view line,
                                                  int line_no,
                                                  std::vector<StructureMarker>& markers) {
  FieldReader fields(line, 4);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  StructureMarker marker;
  IoStatus status = IntIn(fields, 0, line_no, "marker_id", 0, kMaxMarkerId, marker.marker_id);
  if (!status.ok) return status;
  constexpr std::string_view kAxis[3] = {"x_m", "y_m", "z_m"};
  for (int k = 0; k < 3; ++k) {
    status = DoubleIn(fields,
                      1 + k,
                      line_no,
                      kAxis[k],
                      -kMaxStructureCoordinateM,
                      kMaxStructureCoordinateM,
                      false,
                      marker.position_m[k]);
    if (!status.ok) return status;
  }
  for (const StructureMarker& other : markers) {
    if (other.marker_id == marker.marker_id) {
      return Fail(line_no,
                  fields.Column(0),
                  "marker_id " + std::to_string(marker.marker_id) + " appears twice");
    }
  }
  markers.push_back(marker);
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseStructureDistanceRow(std::string_view line,
                                                          int line_no,
                                                          std::vector<StructureDistance>& rows) {
  FieldReader fields(line, 4);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  StructureDistance row;
  IoStatus status = IntIn(fields, 0, line_no, "marker_a", 0, kMaxMarkerId, row.marker_a);
  if (!status.ok) return status;
  status = IntIn(fields, 1, line_no, "marker_b", 0, kMaxMarkerId, row.marker_b);
  if (!status.ok) return status;
  if (row.marker_a == row.marker_b) {
    return Fail(line_no, fields.Column(1), "marker_b must differ from marker_a");
  }
  status = DoubleIn(fields, 2, line_no, "distance_m", 0.0, kMaxDistanceM, true, row.distance_m);
  if (!status.ok) return status;
  // A measurement whose error is a tenth of what it measures measures nothing.
  status = DoubleIn(fields, 3, line_no, "std_m", 0.0, 0.1 * row.distance_m, false, row.std_m);
  if (!status.ok) return status;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const bool same = (rows[i].marker_a == row.marker_a && rows[i].marker_b == row.marker_b) ||
                      (rows[i].marker_a == row.marker_b && rows[i].marker_b == row.marker_a);
    if (same) {
      return Fail(line_no,
                  fields.Column(0),
                  "the distance between markers " + std::to_string(row.marker_a) + " and " +
                      std::to_string(row.marker_b) + " is already given on line " +
                      std::to_string(line_of_distance_[i]));
    }
  }
  rows.push_back(row);
  line_of_distance_.push_back(line_no);
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseMeasurement(const FieldReader& fields,
                                                 int first,
                                                 int line_no,
                                                 Eigen::Vector2d& image_su,
                                                 Eigen::Vector2d& std_su,
                                                 double& intensity,
                                                 int& samples) const {
  constexpr std::string_view kImage[2] = {"u_su", "v_su"};
  constexpr std::string_view kStd[2] = {"u_std_su", "v_std_su"};
  for (int k = 0; k < 2; ++k) {
    IoStatus status =
        DoubleIn(fields, first + k, line_no, kImage[k], 0.0, kMaxRawSu, false, image_su[k]);
    if (!status.ok) return status;
  }
  for (int k = 0; k < 2; ++k) {
    IoStatus status =
        DoubleIn(fields, first + 2 + k, line_no, kStd[k], 0.0, kMaxStdSu, false, std_su[k]);
    if (!status.ok) return status;
  }
  IoStatus status =
      DoubleIn(fields, first + 4, line_no, "intensity", 0.0, kMaxIntensity, false, intensity);
  if (!status.ok) return status;
  return IntIn(fields, first + 5, line_no, "samples", 1, kMaxSamples, samples);
}

IoStatus CalibrationDataParser::ParseTarget(const FieldReader& fields,
                                            int first,
                                            int line_no,
                                            Eigen::Vector2d& target_m) const {
  constexpr std::string_view kTarget[2] = {"target_x_m", "target_y_m"};
  for (int k = 0; k < 2; ++k) {
    const IoStatus status = DoubleIn(fields,
                                     first + k,
                                     line_no,
                                     kTarget[k],
                                     -kMaxPlotterTargetM,
                                     kMaxPlotterTargetM,
                                     false,
                                     target_m[k]);
    if (!status.ok) return status;
  }
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParsePlotterRow(std::string_view line,
                                                int line_no,
                                                std::vector<PlotterObservation>& rows) {
  FieldReader fields(line, 13);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  PlotterObservation row;
  IoStatus status = IntIn(fields, 0, line_no, "unit_id", 1, kMaxUnitId, row.unit_id);
  if (!status.ok) return status;
  status = IntIn(fields, 1, line_no, "distance_index", 0, kMaxDistanceIndex, row.distance_index);
  if (!status.ok) return status;
  status = DoubleIn(
      fields, 2, line_no, "nominal_distance_m", 0.0, kMaxDistanceM, true, row.nominal_distance_m);
  if (!status.ok) return status;
  status = IntIn(fields, 3, line_no, "node_i", 0, kMaxPlotterNode, row.node_i);
  if (!status.ok) return status;
  status = IntIn(fields, 4, line_no, "node_j", 0, kMaxPlotterNode, row.node_j);
  if (!status.ok) return status;
  status = ParseTarget(fields, 5, line_no, row.target_m);
  if (!status.ok) return status;
  status = ParseMeasurement(
      fields, 7, line_no, row.image_su, row.image_std_su, row.intensity, row.sample_count);
  if (!status.ok) return status;
  // One averaged observation per unit, plotter distance and node.
  const auto key = std::make_tuple(row.unit_id, row.distance_index, row.node_i, row.node_j);
  if (const auto [it, inserted] = plotter_rows_.emplace(key, line_no); !inserted) {
    return Fail(line_no,
                1,
                "unit " + std::to_string(row.unit_id) + ", distance " +
                    std::to_string(row.distance_index) + ", node (" + std::to_string(row.node_i) +
                    ", " + std::to_string(row.node_j) + ") is already observed on line " +
                    std::to_string(it->second));
  }
  rows.push_back(row);
  line_of_plotter_.push_back(line_no);
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParsePlotterFilterRow(std::string_view line,
                                                      int line_no,
                                                      std::vector<PlotterFilterObservation>& rows) {
  FieldReader fields(line, 13);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  PlotterFilterObservation row;
  IoStatus status = IntIn(fields, 0, line_no, "unit_id", 1, kMaxUnitId, row.unit_id);
  if (!status.ok) return status;
  status = IntIn(fields, 1, line_no, "node_i", 0, kMaxPlotterNode, row.node_i);
  if (!status.ok) return status;
  status = IntIn(fields, 2, line_no, "node_j", 0, kMaxPlotterNode, row.node_j);
  if (!status.ok) return status;
  status = ParseTarget(fields, 3, line_no, row.target_m);
  if (!status.ok) return status;
  status = IntIn(fields, 5, line_no, "filter_index", 0, kMaxDistanceIndex, row.filter_index);
  if (!status.ok) return status;
  status = DoubleIn(fields, 6, line_no, "transmission", 0.0, 1.0, true, row.transmission);
  if (!status.ok) return status;
  status = ParseMeasurement(
      fields, 7, line_no, row.image_su, row.image_std_su, row.intensity, row.sample_count);
  if (!status.ok) return status;
  // One averaged observation per unit, node and filter.
  const auto key = std::make_tuple(row.unit_id, row.node_i, row.node_j, row.filter_index);
  if (const auto [it, inserted] = plotter_filter_rows_.emplace(key, line_no); !inserted) {
    return Fail(line_no,
                1,
                "unit " + std::to_string(row.unit_id) + ", node (" + std::to_string(row.node_i) +
                    ", " + std::to_string(row.node_j) + "), filter " +
                    std::to_string(row.filter_index) + " is already observed on line " +
                    std::to_string(it->second));
  }
  rows.push_back(row);
  line_of_plotter_filter_.push_back(line_no);
  return IoStatus::Ok();
}

IoStatus CalibrationDataParser::ParseLvtRow(std::string_view line,
                                            int line_no,
                                            std::vector<LvtObservation>& rows) {
  FieldReader fields(line, 13);
  if (!fields.count_ok()) return Fail(line_no, 1, fields.CountMessage());
  LvtObservation row;
  IoStatus status = IntIn(fields, 0, line_no, "unit_id", 1, kMaxUnitId, row.unit_id);
  if (!status.ok) return status;
  status = IntIn(fields, 1, line_no, "placement", 0, kMaxPlacement, row.placement);
  if (!status.ok) return status;
  // Positions within a hundred turns either way; the angles are checked against them
  // (Validate), which bounds the angles too.
  const std::int64_t max_steps = kMaxRevolutions * kMaxCountsPerRev;
  status = IntIn(fields, 2, line_no, "table_step", -max_steps, max_steps, row.table_step);
  if (!status.ok) return status;
  const double max_angle = 2.0 * std::numbers::pi * static_cast<double>(kMaxRevolutions);
  status = DoubleIn(
      fields, 3, line_no, "table_angle_rad", -max_angle, max_angle, false, row.table_angle_rad);
  if (!status.ok) return status;
  status = IntIn(fields, 4, line_no, "encoder_count", -max_steps, max_steps, row.encoder_count);
  if (!status.ok) return status;
  status = DoubleIn(
      fields, 5, line_no, "mirror_angle_rad", -max_angle, max_angle, false, row.mirror_angle_rad);
  if (!status.ok) return status;
  status = IntIn(fields, 6, line_no, "marker_id", 0, kMaxMarkerId, row.marker_id);
  if (!status.ok) return status;
  status = ParseMeasurement(
      fields, 7, line_no, row.image_su, row.image_std_su, row.intensity, row.sample_count);
  if (!status.ok) return status;
  // One averaged observation per unit, placement, table step, mirror count and marker.
  const auto key =
      std::make_tuple(row.unit_id, row.placement, row.table_step, row.encoder_count, row.marker_id);
  if (const auto [it, inserted] = lvt_rows_.emplace(key, line_no); !inserted) {
    return Fail(
        line_no,
        1,
        "unit " + std::to_string(row.unit_id) + ", placement " + std::to_string(row.placement) +
            ", table step " + std::to_string(row.table_step) + ", encoder count " +
            std::to_string(row.encoder_count) + ", marker " + std::to_string(row.marker_id) +
            " is already observed on line " + std::to_string(it->second));
  }
  rows.push_back(row);
  line_of_lvt_.push_back(line_no);
  return IoStatus::Ok();
}

}  // namespace lvt::io::internal
