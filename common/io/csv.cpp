#include "io/csv.h"

#include <cstddef>

#include "io/text_fields.h"

namespace lvt::io {
namespace {}  // namespace

CsvColumnsResult ParseCsvColumns(std::string_view text,
                                 std::string_view source_name,
                                 const std::vector<CsvColumn>& wanted) {
  CsvColumnsResult out;
  const std::string file(source_name);
  std::vector<int> index;  // field index of each wanted column
  std::size_t header_fields = 0;
  bool have_header = false;
  if (const TextProblem bad = FindTextProblem(text); !bad.clean()) {
    out.status = IoStatus::Error(file, bad.line, bad.column, bad.problem + ": not a text file");
    return out;
  }
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = Trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') {
      if (nl == std::string_view::npos) break;
      continue;
    }
    // Header names and numbers may carry spaces around the commas.
    std::vector<std::string_view> f;
    {
      std::size_t start = 0;
      while (true) {
        const std::size_t comma = line.find(',', start);
        const std::size_t stop = comma == std::string_view::npos ? line.size() : comma;
        f.push_back(Trim(line.substr(start, stop - start)));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
    }
    if (!have_header) {
      have_header = true;
      header_fields = f.size();
      for (const CsvColumn& column : wanted) {
        const std::string& w = column.name;
        int found = -1;
        for (std::size_t i = 0; i < f.size(); ++i) {
          if (f[i] != w) continue;
          if (found >= 0) {
            out.status = IoStatus::Error(
                file, line_no, static_cast<int>(i) + 1, "header names column '" + w + "' twice");
            return out;
          }
          found = static_cast<int>(i);
        }
        if (found < 0) {
          out.status = IoStatus::Error(file, line_no, 0, "header lacks column '" + w + "'");
          return out;
        }
        index.push_back(found);
      }
    } else {
      // A row with more fields than the header has a value without a column: a shifted or
      // merged row, whose other values may be in the wrong columns too.
      if (f.size() > header_fields) {
        out.status = IoStatus::Error(file,
                                     line_no,
                                     0,
                                     "row has " + std::to_string(f.size()) +
                                         " fields, the header " + std::to_string(header_fields));
        return out;
      }
      std::vector<double> row;
      row.reserve(wanted.size());
      for (std::size_t k = 0; k < index.size(); ++k) {
        const auto col = static_cast<std::size_t>(index[k]);
        if (col >= f.size()) {
          out.status = IoStatus::Error(file,
                                       line_no,
                                       0,
                                       "row has " + std::to_string(f.size()) +
                                           " fields: missing column '" + wanted[k].name + "'");
          return out;
        }
        double value = 0.0;
        if (!ParseDouble(f[col], value)) {
          out.status = IoStatus::Error(
              file,
              line_no,
              static_cast<int>(col) + 1,
              "'" + std::string(f[col]) + "' is not a finite number (" + wanted[k].name + ")");
          return out;
        }
        if (value < wanted[k].lo || value > wanted[k].hi) {
          std::string range = "[";
          AppendDouble(range, wanted[k].lo);
          range += ", ";
          AppendDouble(range, wanted[k].hi);
          range += "]";
          out.status = IoStatus::Error(
              file,
              line_no,
              static_cast<int>(col) + 1,
              wanted[k].name + " must be in " + range + ", got '" + std::string(f[col]) + "'");
          return out;
        }
        row.push_back(value);
      }
      out.rows.push_back(std::move(row));
      out.lines.push_back(line_no);
    }
    if (nl == std::string_view::npos) break;
  }
  if (!have_header) {
    std::string names;
    for (const CsvColumn& column : wanted)
      names += (names.empty() ? "'" : ", '") + column.name + "'";
    out.status =
        IoStatus::Error(file, 0, 0, "no header line (it must name the columns " + names + ")");
  }
  return out;
}

CsvColumnsResult ReadCsvColumns(const std::filesystem::path& path,
                                const std::vector<CsvColumn>& wanted) {
  CsvColumnsResult out;
  std::string text;
  out.status = ReadWholeFile(path, text);
  if (!out.status.ok) return out;
  return ParseCsvColumns(text, path.string(), wanted);
}

}  // namespace lvt::io
