// The calibration-data file inside lvt::io (not part of its interface: use
// io/calibration_data.h). The layout the reader and the writer share, and the reader's
// parser: calibration_data.cpp walks the sections and checks them against each other,
// calibration_data_rows.cpp reads one row of each section; calibration_data_writer.cpp writes
// the file.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "io/calibration_data.h"
#include "io/text_fields.h"

namespace lvt::io::internal {

inline constexpr std::string_view kFormatName = "lvt-calibration-data";
inline constexpr std::string_view kUnitsHeader =
    "unit_id,camera,encoder_counts_per_rev,frame_rate_hz";
inline constexpr std::string_view kStructureHeader = "marker_id,x_m,y_m,z_m";
inline constexpr std::string_view kStructureDistancesHeader = "marker_a,marker_b,distance_m,std_m";
inline constexpr std::string_view kPlotterHeader =
    "unit_id,distance_index,nominal_distance_m,node_i,node_j,target_x_m,target_y_m,"
    "u_su,v_su,u_std_su,v_std_su,intensity,samples";
inline constexpr std::string_view kPlotterFilterHeader =
    "unit_id,node_i,node_j,target_x_m,target_y_m,filter_index,transmission,"
    "u_su,v_su,u_std_su,v_std_su,intensity,samples";
inline constexpr std::string_view kLvtHeader =
    "unit_id,placement,table_step,table_angle_rad,encoder_count,mirror_angle_rad,marker_id,"
    "u_su,v_su,u_std_su,v_std_su,intensity,samples";
inline constexpr std::string_view kMetadataHeader = "key,value";

// One file's text to CalibrationData, or the first error with its line and column.
class CalibrationDataParser {
 public:
  CalibrationDataParser(std::string_view text, std::string_view source)
      : text_(text), source_(source) {}

  CalibrationDataResult Run();

 private:
  enum class Section {
    kNone,
    kMetadata,
    kUnits,
    kStructure,
    kStructureDistances,
    kPlotter,
    kPlotterFilter,
    kLvt
  };

  IoStatus Fail(int line, int column, std::string message) const {
    return IoStatus::Error(std::string(source_), line, column, std::move(message));
  }

  // The sections (calibration_data.cpp).
  IoStatus ParseAll(CalibrationData& data);
  static std::string_view HeaderOf(Section section);
  static int FirstDifference(std::string_view a, std::string_view b);
  // Cross-section checks, reported at the offending row.
  IoStatus Validate(const CalibrationData& data) const;

  // One row of a section, field by field (calibration_data_rows.cpp).

  // Field `index` of a row as an integer in lo..hi, or an error naming the field.
  IoStatus IntIn(const FieldReader& fields,
                 int index,
                 int line_no,
                 std::string_view name,
                 std::int64_t lo,
                 std::int64_t hi,
                 std::int64_t& value) const;
  template <typename Int>
  IoStatus IntIn(const FieldReader& fields,
                 int index,
                 int line_no,
                 std::string_view name,
                 std::int64_t lo,
                 std::int64_t hi,
                 Int& value) const;
  // Field `index` as a finite number in [lo, hi] (or (lo, hi] with lo_open).
  IoStatus DoubleIn(const FieldReader& fields,
                    int index,
                    int line_no,
                    std::string_view name,
                    double lo,
                    double hi,
                    bool lo_open,
                    double& value) const;
  IoStatus ParseMetadataRow(std::string_view line,
                            int line_no,
                            CalibrationMetadata& meta,
                            std::set<std::string>& seen_keys,
                            bool& have_format,
                            bool& have_version);
  IoStatus ParseUnitRow(std::string_view line, int line_no, std::vector<UnitInfo>& units);
  IoStatus ParseStructureRow(std::string_view line,
                             int line_no,
                             std::vector<StructureMarker>& markers);
  IoStatus ParseStructureDistanceRow(std::string_view line,
                                     int line_no,
                                     std::vector<StructureDistance>& rows);
  // The measurement tail shared by [plotter] and [lvt]: u, v, u_std, v_std, intensity, samples.
  IoStatus ParseMeasurement(const FieldReader& fields,
                            int first,
                            int line_no,
                            Eigen::Vector2d& image_su,
                            Eigen::Vector2d& std_su,
                            double& intensity,
                            int& samples) const;
  // The plotter target x, y of [plotter] and [plotter_filter], from field `first`.
  IoStatus ParseTarget(const FieldReader& fields,
                       int first,
                       int line_no,
                       Eigen::Vector2d& target_m) const;
  IoStatus ParsePlotterRow(std::string_view line,
                           int line_no,
                           std::vector<PlotterObservation>& rows);
  IoStatus ParsePlotterFilterRow(std::string_view line,
                                 int line_no,
                                 std::vector<PlotterFilterObservation>& rows);
  IoStatus ParseLvtRow(std::string_view line, int line_no, std::vector<LvtObservation>& rows);

  std::string_view text_;
  std::string_view source_;
  std::vector<int> line_of_plotter_;
  std::vector<int> line_of_plotter_filter_;
  std::map<std::tuple<int, int, int, int>, int> plotter_filter_rows_;  // key -> line
  std::vector<int> line_of_lvt_;
  std::vector<int> line_of_distance_;
  std::map<std::tuple<int, int, int, int>, int> plotter_rows_;  // key -> line
  std::map<std::tuple<int, int, std::int64_t, std::int64_t, int>, int> lvt_rows_;
};

}  // namespace lvt::io::internal
