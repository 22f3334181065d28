// Plain numeric CSV tables with a header line, as researchers write them by hand or from a
// spreadsheet (docs/calibration.md "Commands"): the reader picks the named columns out of a
// header in any order, ignores other columns, skips blank lines and '#' comment lines.
// Unlike the calibration-data format (io/calibration_data.h) nothing here is fixed but the
// wanted column names.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "io/calibration_data.h"  // IoStatus

namespace lvt::io {

struct CsvColumnsResult {
  // rows[r][k] is the value of wanted[k] in data row r (file order).
  std::vector<std::vector<double>> rows;
  // On failure: file, 1-based line and 1-based column *number* (field index, which is what a
  // spreadsheet user can find) of the first bad field, and the column's name in the message.
  IoStatus status;
  bool usable() const { return status.ok; }
};

// Every wanted column must be in the header (exactly once); every data row must have a
// finite number in each of them.
CsvColumnsResult ReadCsvColumns(const std::filesystem::path& path,
                                const std::vector<std::string>& wanted);
CsvColumnsResult ParseCsvColumns(std::string_view text,
                                 std::string_view source_name,
                                 const std::vector<std::string>& wanted);

}  // namespace lvt::io
