// Small text helpers shared by the io readers and writers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "config/number_text.h"
#include "io/calibration_data.h"

namespace lvt::io {

// The project's one way of reading and writing numbers (config/number_text.h), under the
// names the readers have always used.
using config::AppendDouble;
using config::ParseDouble;
using config::ParseInt;

// `s` without leading and trailing blanks, tabs and carriage returns (a CRLF file's '\r').
std::string_view Trim(std::string_view s);

// One CSV row split on ','; fields are not quoted (the format has no text with commas).
class FieldReader {
 public:
  FieldReader(std::string_view line, int expected_count);
  bool count_ok() const { return static_cast<int>(fields_.size()) == expected_; }
  int count() const { return static_cast<int>(fields_.size()); }
  std::string CountMessage() const;
  std::string_view Text(int index) const { return fields_[static_cast<std::size_t>(index)]; }
  // 1-based column of the first character of field `index`.
  int Column(int index) const { return columns_[static_cast<std::size_t>(index)]; }
  bool Int(int index, std::int64_t& value) const { return ParseInt(Text(index), value); }
  bool Double(int index, double& value) const { return ParseDouble(Text(index), value); }

 private:
  std::vector<std::string_view> fields_;
  std::vector<int> columns_;
  int expected_;
};

// Where a text file is not clean UTF-8 text: a NUL byte, a control character other than tab,
// CR and LF, or a byte sequence that is not UTF-8. Line and column are 1-based (the column
// counts bytes); `problem` is empty when the text is clean.
struct TextProblem {
  int line = 0;
  int column = 0;
  std::string problem;
  bool clean() const { return problem.empty(); }
};
TextProblem FindTextProblem(std::string_view text);

IoStatus ReadWholeFile(const std::filesystem::path& path, std::string& text);
// Writes to a temporary beside the target and renames, so a reader never sees half a file.
IoStatus WriteWholeFile(const std::filesystem::path& path, const std::string& text);

}  // namespace lvt::io
