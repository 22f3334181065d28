// Plain numeric CSV tables with a header line, as researchers write them by hand or from a
// spreadsheet (docs/calibration.md "Commands"): the reader picks the named columns out of a
// header in any order, ignores other columns, skips blank lines and '#' comment lines.
// Unlike the calibration-data format (io/calibration_data.h) nothing here is fixed but the
// wanted column names.
#pragma once

#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io/calibration_data.h"  // IoStatus

namespace lvt::io {

// A wanted column and the closed range of its values (the command's documented range; by
// default any finite number).
struct CsvColumn {
  std::string name;
  double lo = std::numeric_limits<double>::lowest();
  double hi = std::numeric_limits<double>::max();
  // Implicit, so that a list of names reads as columns of any finite number.
  CsvColumn(const char* column_name) : name(column_name) {}
  CsvColumn(std::string column_name, double min, double max)
      : name(std::move(column_name)), lo(min), hi(max) {}
};

struct CsvColumnsResult {
  // rows[r][k] is the value of wanted[k] in data row r (file order).
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;  // 1-based file line of each row
  // On failure: file, 1-based line and 1-based column *number* (field index, which is what a
  // spreadsheet user can find) of the first bad field, and the column's name in the message.
  IoStatus status;
  bool usable() const { return status.ok; }
};

// Every wanted column must be in the header (exactly once); every data row must have a
// finite number in its range in each of them.
CsvColumnsResult ReadCsvColumns(const std::filesystem::path& path,
                                const std::vector<CsvColumn>& wanted);
CsvColumnsResult ParseCsvColumns(std::string_view text,
                                 std::string_view source_name,
                                 const std::vector<CsvColumn>& wanted);

}  // namespace lvt::io
