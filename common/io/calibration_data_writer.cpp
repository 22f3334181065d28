// Writing the calibration-data file (docs/calibration-data.md) in the layout the reader
// checks.
#include <string>

#include "io/calibration_data.h"
#include "io/calibration_data_internal.h"
#include "io/text_fields.h"

namespace lvt::io {
namespace {

using internal::kFormatName;
using internal::kLvtHeader;
using internal::kMetadataHeader;
using internal::kPlotterFilterHeader;
using internal::kPlotterHeader;
using internal::kStructureDistancesHeader;
using internal::kStructureHeader;
using internal::kUnitsHeader;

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
  // Optional: a file without the intensity run stays as it was.
  if (!data.plotter_filter.empty()) {
    out += "\n[plotter_filter]\n";
    out += kPlotterFilterHeader;
    out += '\n';
    for (const PlotterFilterObservation& row : data.plotter_filter) {
      out += std::to_string(row.unit_id) + "," + std::to_string(row.node_i) + "," +
             std::to_string(row.node_j) + ",";
      AppendDouble(out, row.target_m.x());
      out += ',';
      AppendDouble(out, row.target_m.y());
      out += "," + std::to_string(row.filter_index) + ",";
      AppendDouble(out, row.transmission);
      AppendMeasurement(out, row.image_su, row.image_std_su, row.intensity, row.sample_count);
    }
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
