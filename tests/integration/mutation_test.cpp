// Mutation test of the file readers behind the lvt CLI (issue 11, "nothing nonsensical
// accepted"). From valid inputs found in the tree (a calibration-data file written by
// `lvt sim calibration-data` here, the `lvt triangulate` fixture, the DLT cube, a resection
// set made from the triangulate fixture, the lab configs of deploy/labs and tests/config,
// checked by `lvt check-config`) the test makes a few hundred mutants with fixed
// seeds and runs each through the real `lvt` (build/bin/lvt) as a user would, with a time
// limit. Each mutant is made with an expectation:
//
//  - refuse: malformed or clearly out of every documented range (1e308, nan, a deleted or
//    repeated field, a repeated row, a misspelt key, a NUL or non-UTF-8 byte, ...). It must
//    exit non-zero, by itself (not by a signal), with a message naming the file and a line
//    (or, for a file-level problem, the file and the quoted field or section).
//  - harmless: CRLF line ends, a comment where the format has them, blank lines, a final
//    newline removed: the output must be identical to the unmutated input's (exit code and
//    every output file).
//  - unjudged: a change that may legitimately give another valid result (a number replaced
//    by -1 or 0 where that is in range, a data line deleted, a truncation at a random place):
//    only a crash or a hang counts against it.
//
// Failures: a crash (signal), a hang (killed at the time limit), nonsense accepted (a refuse
// mutant that exits 0), a refusal that does not name the file and line, a harmless mutant
// that changed the output. The test prints the counts per input kind and asserts that there
// are no failures.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using lvt::test::BinaryDir;
using lvt::test::Clock;
using lvt::test::ScratchDir;
using lvt::test::SourceDir;

// A run longer than this is a hang (a valid run of these inputs takes well under a second).
constexpr std::chrono::seconds kRunLimit{20};
// Runs in flight at once: the machine has two cores.
constexpr std::size_t kParallelRuns = 2;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {
      lines.push_back(text.substr(pos));
      break;
    }
    lines.push_back(text.substr(pos, nl - pos));
    pos = nl + 1;
  }
  return lines;
}

std::string JoinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  return text;
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string::npos ? comma : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

std::string JoinFields(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? "," : "") + fields[i];
  return line;
}

bool IsNumber(const std::string& text) {
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(v);
}

enum class Expect { kRefuse, kHarmless, kUnjudged };

struct Mutant {
  std::string what;  // operator and place, for the report
  std::string text;
  Expect expect = Expect::kRefuse;
};

// Values outside every documented range of every field and key of these formats (the
// largest bound anywhere is 1e12, for a frame number), or not numbers at all.
const std::vector<std::string> kOutOfRange = {"1e308",
                                              "-1e308",
                                              "nan",
                                              "inf",
                                              "-inf",
                                              "9223372036854775807",
                                              "-9223372036854775808",
                                              "18446744073709551616",
                                              "1e30"};
const std::vector<std::string> kMalformed = {"abc", "", "1.2.3", "0x1A", "1e", "12abc", "--1"};
// Bytes no text file of these formats may hold, inserted anywhere.
const std::vector<std::string> kBadBytes = {
    std::string(1, '\0'), "\x01", "\x1b", "\x7f", "\xff", "\xc3\x28", "\xc0\xaf", "\xed\xa0\x80"};

// ------------------------------------------------------------------------------------------
// CSV-like formats: calibration data (sections), OBS.csv, the control points of dlt/resect.

struct CsvFormat {
  bool sections = false;  // calibration data: [section], then a column header, then rows
  // Columns where -1 (or 0) is outside the documented range, so the value must be refused.
  std::set<std::string> minus_one_refused;
  std::set<std::string> zero_refused;
  // Columns of text rather than numbers.
  std::set<std::string> text_columns;
  // [metadata] keys whose value is a number (the others are free text).
  std::set<std::string> numeric_metadata;
};

struct CsvLine {
  enum Type { kBlank, kComment, kSection, kHeader, kData } type = kBlank;
  std::string section;
  std::vector<std::string> columns;  // of a data line (metadata: {"key", <the key>})
};

std::vector<CsvLine> Classify(const std::vector<std::string>& lines, const CsvFormat& format) {
  std::vector<CsvLine> out;
  bool expect_header = !format.sections;
  std::string section;
  std::vector<std::string> columns;
  for (const std::string& line : lines) {
    CsvLine c;
    c.section = section;
    if (line.empty()) {
      c.type = CsvLine::kBlank;
    } else if (line.front() == '#') {
      c.type = CsvLine::kComment;
    } else if (format.sections && line.front() == '[') {
      c.type = CsvLine::kSection;
      section = line.substr(1, line.size() - 2);
      c.section = section;
      expect_header = true;
    } else if (expect_header) {
      c.type = CsvLine::kHeader;
      columns = SplitFields(line);
      expect_header = false;
    } else {
      c.type = CsvLine::kData;
      c.columns = columns;
      if (section == "metadata") c.columns = {"key", SplitFields(line)[0]};
    }
    out.push_back(c);
  }
  return out;
}

class CsvMutator {
 public:
  CsvMutator(std::string text, CsvFormat format, std::uint32_t seed)
      : lines_(SplitLines(text)),
        format_(std::move(format)),
        info_(Classify(lines_, format_)),
        rng_(seed) {}

  std::vector<Mutant> Make(int per_operator) {
    std::vector<Mutant> out;
    for (int k = 0; k < per_operator; ++k) {
      Add(out, ReplaceNumber(kOutOfRange, "out of range"));
      Add(out, ReplaceNumber(kMalformed, "malformed number"));
      Add(out, ReplaceSmall());
      Add(out, DeleteField());
      Add(out, DuplicateField());
      Add(out, DuplicateLine());
      Add(out, DeleteLine());
      Add(out, Misspell());
      Add(out, ByteToX());
      Add(out, HighBit());
      Add(out, InsertBadBytes());
      Add(out, TruncateAfterComma());
      Add(out, TruncateAnywhere());
      Add(out, InsertComment());
      Add(out, InsertBlank());
    }
    Add(out, Mutant{"empty file", "", Expect::kRefuse});
    Add(out, Crlf());
    Add(out, Mutant{"no final newline", Text().substr(0, Text().size() - 1), Expect::kHarmless});
    Add(out, Mutant{"three more final newlines", Text() + "\n\n\n", Expect::kHarmless});
    return out;
  }

 private:
  std::string Text() const { return JoinLines(lines_); }

  void Add(std::vector<Mutant>& out, std::optional<Mutant> m) const {
    if (m && m->text != Text()) out.push_back(std::move(*m));
  }

  std::size_t Pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  template <typename T>
  const T& PickOf(const std::vector<T>& v) {
    return v[Pick(v.size())];
  }

  // A random line of one of the types, or none.
  std::optional<std::size_t> LineOf(std::initializer_list<CsvLine::Type> types) {
    std::vector<std::size_t> candidates;
    for (std::size_t i = 0; i < info_.size(); ++i) {
      if (std::find(types.begin(), types.end(), info_[i].type) != types.end())
        candidates.push_back(i);
    }
    if (candidates.empty()) return std::nullopt;
    return PickOf(candidates);
  }

  std::string Where(std::size_t line) const {
    return "line " + std::to_string(line + 1) +
           (info_[line].section.empty() ? "" : " [" + info_[line].section + "]");
  }

  // The column name of field `f` of data line `i` (metadata: the key of the value).
  std::string Column(std::size_t i, std::size_t f) const {
    const CsvLine& c = info_[i];
    if (c.section == "metadata") return f == 0 ? "key" : c.columns[1];
    return f < c.columns.size() ? c.columns[f] : "";
  }

  bool NumericField(std::size_t i, std::size_t f) const {
    const std::string column = Column(i, f);
    if (info_[i].section == "metadata") return format_.numeric_metadata.count(column) > 0 && f == 1;
    if (format_.text_columns.count(column) > 0) return false;
    return IsNumber(SplitFields(lines_[i])[f]);
  }

  // A data line and one of its numeric fields.
  std::optional<std::pair<std::size_t, std::size_t>> NumericPlace() {
    for (int attempt = 0; attempt < 50; ++attempt) {
      const auto i = LineOf({CsvLine::kData});
      if (!i) return std::nullopt;
      const std::size_t f = Pick(SplitFields(lines_[*i]).size());
      if (NumericField(*i, f)) return std::make_pair(*i, f);
    }
    return std::nullopt;
  }

  Mutant WithLine(std::size_t i, const std::string& line, std::string what, Expect e) const {
    std::vector<std::string> lines = lines_;
    lines[i] = line;
    return {std::move(what), JoinLines(lines), e};
  }

  std::optional<Mutant> ReplaceNumber(const std::vector<std::string>& values, const char* kind) {
    const auto place = NumericPlace();
    if (!place) return std::nullopt;
    const auto [i, f] = *place;
    std::string value = PickOf(values);
    // A seed is an unsigned 64-bit integer: 2^63 - 1 is a valid one.
    if (Column(i, f) == "seed" && value == "9223372036854775807") value = "1e30";
    std::vector<std::string> fields = SplitFields(lines_[i]);
    fields[f] = value;
    return WithLine(i,
                    JoinFields(fields),
                    std::string(kind) + ": " + Column(i, f) + " = '" + value + "' at " + Where(i),
                    Expect::kRefuse);
  }

  // -1 or 0: refused only where the documented range excludes it.
  std::optional<Mutant> ReplaceSmall() {
    const auto place = NumericPlace();
    if (!place) return std::nullopt;
    const auto [i, f] = *place;
    const bool minus = Pick(2) == 0;
    const std::string column = Column(i, f);
    const bool refused = minus ? format_.minus_one_refused.count(column) > 0
                               : format_.zero_refused.count(column) > 0;
    std::vector<std::string> fields = SplitFields(lines_[i]);
    fields[f] = minus ? "-1" : "0";
    return WithLine(i,
                    JoinFields(fields),
                    "small number: " + column + " = " + fields[f] + " at " + Where(i),
                    refused ? Expect::kRefuse : Expect::kUnjudged);
  }

  std::optional<Mutant> DeleteField() {
    const auto i = LineOf({CsvLine::kData, CsvLine::kHeader});
    if (!i) return std::nullopt;
    std::vector<std::string> fields = SplitFields(lines_[*i]);
    if (fields.size() < 2) return std::nullopt;
    const std::size_t f = Pick(fields.size());
    fields.erase(fields.begin() + static_cast<std::ptrdiff_t>(f));
    return WithLine(*i, JoinFields(fields), "field deleted at " + Where(*i), Expect::kRefuse);
  }

  std::optional<Mutant> DuplicateField() {
    const auto i = LineOf({CsvLine::kData, CsvLine::kHeader});
    if (!i) return std::nullopt;
    std::vector<std::string> fields = SplitFields(lines_[*i]);
    std::size_t f = Pick(fields.size());
    // A free-text metadata value may hold commas; only numbers there.
    if (info_[*i].section == "metadata" && info_[*i].type == CsvLine::kData) {
      if (!NumericField(*i, 1)) return std::nullopt;
      f = 1;
    }
    fields.insert(fields.begin() + static_cast<std::ptrdiff_t>(f), fields[f]);
    return WithLine(*i, JoinFields(fields), "field duplicated at " + Where(*i), Expect::kRefuse);
  }

  std::optional<Mutant> DuplicateLine() {
    const auto i = LineOf(
        {CsvLine::kData, CsvLine::kHeader, CsvLine::kSection, CsvLine::kComment, CsvLine::kBlank});
    if (!i) return std::nullopt;
    std::vector<std::string> lines = lines_;
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(*i), lines_[*i]);
    const bool empty = info_[*i].type == CsvLine::kBlank || info_[*i].type == CsvLine::kComment;
    return Mutant{"line duplicated: " + Where(*i),
                  JoinLines(lines),
                  empty ? Expect::kHarmless : Expect::kRefuse};
  }

  // A header or section line deleted leaves rows that do not fit; a data line deleted is a
  // smaller valid file.
  std::optional<Mutant> DeleteLine() {
    const auto i = LineOf({CsvLine::kData, CsvLine::kHeader, CsvLine::kSection});
    if (!i) return std::nullopt;
    std::vector<std::string> lines = lines_;
    lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(*i));
    return Mutant{"line deleted: " + Where(*i),
                  JoinLines(lines),
                  info_[*i].type == CsvLine::kData ? Expect::kUnjudged : Expect::kRefuse};
  }

  // A column name, a section name, a metadata key or a camera name misspelt.
  std::optional<Mutant> Misspell() {
    const auto i = LineOf({CsvLine::kHeader, CsvLine::kSection, CsvLine::kData});
    if (!i) return std::nullopt;
    std::vector<std::string> fields = SplitFields(lines_[*i]);
    std::size_t f = 0;
    if (info_[*i].type == CsvLine::kSection) {
      std::string name = info_[*i].section;
      name.insert(Pick(name.size() + 1), "x");
      return WithLine(*i, "[" + name + "]", "section misspelt at " + Where(*i), Expect::kRefuse);
    }
    if (info_[*i].type == CsvLine::kData) {
      if (info_[*i].section == "metadata") {
        f = 0;
      } else {
        // A camera name of OBS.csv (must name a camera of the cameras file).
        std::vector<std::size_t> text;
        for (std::size_t k = 0; k < fields.size(); ++k) {
          if (format_.text_columns.count(Column(*i, k)) > 0 && !format_.sections) text.push_back(k);
        }
        if (text.empty()) return std::nullopt;
        f = PickOf(text);
      }
    } else {
      f = Pick(fields.size());
    }
    std::string& word = fields[f];
    word.insert(Pick(word.size() + 1), "x");
    return WithLine(
        *i, JoinFields(fields), "misspelt '" + word + "' at " + Where(*i), Expect::kRefuse);
  }

  // A digit of a number, or a comma of a row, replaced by 'x': never a valid number or row.
  std::optional<Mutant> ByteToX() {
    const auto place = NumericPlace();
    if (!place) return std::nullopt;
    const auto [i, f] = *place;
    std::string line = lines_[i];
    std::vector<std::size_t> positions;
    std::size_t start = 0;
    for (std::size_t k = 0; k < f; ++k) start = line.find(',', start) + 1;
    const std::size_t end = std::min(line.find(',', start), line.size());
    for (std::size_t p = start; p < end; ++p) {
      if (std::isdigit(static_cast<unsigned char>(line[p]))) positions.push_back(p);
    }
    if (end < line.size()) positions.push_back(end);  // the comma after the field
    if (positions.empty()) return std::nullopt;
    const std::size_t p = PickOf(positions);
    line[p] = 'x';
    return WithLine(i, line, "byte to 'x' in " + Column(i, f) + " at " + Where(i), Expect::kRefuse);
  }

  // The high bit of one byte set: the inputs are ASCII, so this is never UTF-8.
  std::optional<Mutant> HighBit() {
    std::string text = Text();
    const std::size_t p = Pick(text.size());
    text[p] = static_cast<char>(static_cast<unsigned char>(text[p]) | 0x80u);
    return Mutant{"high bit set at byte " + std::to_string(p), text, Expect::kRefuse};
  }

  std::optional<Mutant> InsertBadBytes() {
    std::string text = Text();
    const std::size_t p = Pick(text.size() + 1);
    const std::string& bytes = PickOf(kBadBytes);
    text.insert(p, bytes);
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02x", static_cast<unsigned char>(bytes[0]));
    return Mutant{
        "bytes " + std::string(hex) + "... at byte " + std::to_string(p), text, Expect::kRefuse};
  }

  // Cut right after a comma of a row: its last field is empty.
  std::optional<Mutant> TruncateAfterComma() {
    const auto i = LineOf({CsvLine::kData});
    if (!i) return std::nullopt;
    const std::string& line = lines_[*i];
    std::vector<std::size_t> commas;
    for (std::size_t p = 0; p < line.size(); ++p)
      if (line[p] == ',') commas.push_back(p);
    if (commas.empty()) return std::nullopt;
    std::vector<std::string> lines(lines_.begin(),
                                   lines_.begin() + static_cast<std::ptrdiff_t>(*i));
    const std::string cut = line.substr(0, PickOf(commas) + 1);
    return Mutant{
        "truncated after a comma at " + Where(*i), JoinLines(lines) + cut, Expect::kRefuse};
  }

  std::optional<Mutant> TruncateAnywhere() {
    const std::string text = Text();
    const std::size_t p = Pick(text.size());
    return Mutant{"truncated at byte " + std::to_string(p), text.substr(0, p), Expect::kUnjudged};
  }

  std::optional<Mutant> InsertComment() {
    std::vector<std::string> lines = lines_;
    const std::size_t i = Pick(lines.size() + 1);
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), "# a comment, 1e308, nan");
    return Mutant{
        "comment before line " + std::to_string(i + 1), JoinLines(lines), Expect::kHarmless};
  }

  std::optional<Mutant> InsertBlank() {
    std::vector<std::string> lines = lines_;
    const std::size_t i = Pick(lines.size() + 1);
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), "");
    return Mutant{
        "blank line before line " + std::to_string(i + 1), JoinLines(lines), Expect::kHarmless};
  }

  std::optional<Mutant> Crlf() const {
    std::string text;
    for (const std::string& l : lines_) text += l + "\r\n";
    return Mutant{"CRLF line ends", text, Expect::kHarmless};
  }

  std::vector<std::string> lines_;
  CsvFormat format_;
  std::vector<CsvLine> info_;
  std::mt19937 rng_;
};

// ------------------------------------------------------------------------------------------
// CAMS.json: a list of camera objects.

struct JsonToken {
  enum Type { kNumber, kKey, kString, kPunct } type = kPunct;
  std::size_t begin = 0;
  std::size_t end = 0;  // one past
  std::string key;      // the camera key the token belongs to (depth 2), or empty
  int depth = 0;
};

std::vector<JsonToken> Tokenize(const std::string& text) {
  std::vector<JsonToken> out;
  int depth = 0;
  bool expecting_key = false;
  std::string key;
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (c == '"') {
      std::size_t j = i + 1;
      while (j < text.size() && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
      JsonToken t{
          expecting_key && depth == 2 ? JsonToken::kKey : JsonToken::kString, i, j + 1, key, depth};
      if (t.type == JsonToken::kKey) {
        key = text.substr(i + 1, j - i - 1);
        t.key = key;
      }
      out.push_back(t);
      i = j + 1;
      continue;
    }
    if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) {
      std::size_t j = i;
      while (j < text.size() && std::strchr("+-.eE0123456789", text[j]) != nullptr) ++j;
      out.push_back({JsonToken::kNumber, i, j, key, depth});
      i = j;
      continue;
    }
    if (std::strchr("[{]},:", c) != nullptr) {
      if (c == '[' || c == '{') ++depth;
      if (c == ']' || c == '}') --depth;
      if (c == '{' && depth == 2) expecting_key = true;
      if (c == ',' && depth == 2) expecting_key = true;
      if (c == ':' && depth == 2) expecting_key = false;
      if (depth < 2) key.clear();
      out.push_back({JsonToken::kPunct, i, i + 1, key, depth});
    }
    ++i;
  }
  return out;
}

class JsonMutator {
 public:
  JsonMutator(std::string text, std::uint32_t seed)
      : text_(std::move(text)), tokens_(Tokenize(text_)), rng_(seed) {}

  std::vector<Mutant> Make(int per_operator) {
    std::vector<Mutant> out;
    for (int k = 0; k < per_operator; ++k) {
      Add(out, ReplaceNumber(kOutOfRange, "out of range"));
      Add(out, ReplaceNumber(kMalformed, "malformed number"));
      Add(out, ReplaceSmall());
      Add(out, MisspellKey());
      Add(out, DeleteKey());
      Add(out, DuplicateKey());
      Add(out, DuplicateLine());
      Add(out, DeleteLine());
      Add(out, ByteToX());
      Add(out, HighBit());
      Add(out, InsertBadBytes());
      Add(out, Truncate());
      Add(out, InsertSpace());
    }
    Add(out, Mutant{"empty list", "[]\n", Expect::kRefuse});
    // A value nested far deeper than the format: a reader that walks it recursively would
    // exhaust its stack.
    for (const std::size_t depth : {10, 100000}) {
      if (const auto t = TokenOf(JsonToken::kNumber)) {
        Add(out,
            Replace(*t,
                    std::string(depth, '[') + "1" + std::string(depth, ']'),
                    "number nested " + std::to_string(depth) + " deep for " + Where(*t),
                    Expect::kRefuse));
      }
    }
    Add(out, Mutant{"empty file", "", Expect::kRefuse});
    Add(out, EmptyId());
    std::string crlf;
    for (const std::string& l : SplitLines(text_)) crlf += l + "\r\n";
    Add(out, Mutant{"CRLF line ends", crlf, Expect::kHarmless});
    Add(out, Mutant{"no final newline", text_.substr(0, text_.size() - 1), Expect::kHarmless});
    Add(out, Mutant{"three more final newlines", text_ + "\n\n\n", Expect::kHarmless});
    return out;
  }

 private:
  void Add(std::vector<Mutant>& out, std::optional<Mutant> m) const {
    if (m && m->text != text_) out.push_back(std::move(*m));
  }
  std::size_t Pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  template <typename T>
  const T& PickOf(const std::vector<T>& v) {
    return v[Pick(v.size())];
  }
  std::optional<JsonToken> TokenOf(JsonToken::Type type) {
    std::vector<JsonToken> c;
    for (const JsonToken& t : tokens_)
      if (t.type == type && t.depth >= 2) c.push_back(t);
    if (c.empty()) return std::nullopt;
    return PickOf(c);
  }
  Mutant Replace(const JsonToken& t, const std::string& value, std::string what, Expect e) const {
    std::string text = text_;
    text.replace(t.begin, t.end - t.begin, value);
    return {std::move(what), text, e};
  }
  int LineAt(std::size_t pos) const {
    return 1 + static_cast<int>(std::count(
                   text_.begin(), text_.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
  }
  std::string Where(const JsonToken& t) const {
    return "\"" + t.key + "\" on line " + std::to_string(LineAt(t.begin));
  }
  // Where a key's value ends (one past).
  std::size_t ValueEnd(std::size_t key_token) const {
    std::size_t k = key_token + 2;  // the key, ':', then the value's first token
    if (k >= tokens_.size()) return tokens_[key_token].end;
    if (tokens_[k].type == JsonToken::kPunct && text_[tokens_[k].begin] == '[') {
      int depth = 0;
      for (; k < tokens_.size(); ++k) {
        const char c = text_[tokens_[k].begin];
        if (tokens_[k].type != JsonToken::kPunct) continue;
        if (c == '[') ++depth;
        if (c == ']' && --depth == 0) return tokens_[k].end;
      }
    }
    return tokens_[k].end;
  }

  std::optional<Mutant> ReplaceNumber(const std::vector<std::string>& values, const char* kind) {
    const auto t = TokenOf(JsonToken::kNumber);
    if (!t) return std::nullopt;
    const std::string value = PickOf(values);
    return Replace(
        *t, value, std::string(kind) + ": '" + value + "' for " + Where(*t), Expect::kRefuse);
  }
  std::optional<Mutant> ReplaceSmall() {
    const auto t = TokenOf(JsonToken::kNumber);
    if (!t) return std::nullopt;
    const bool minus = Pick(2) == 0;
    // d in (0, 1e7]; an integer id in 0..2^31-1. M, x_oc and up take -1 and 0 (M may then
    // still be orthogonal).
    const bool refused = t->key == "d" || (minus && t->key == "id");
    return Replace(*t,
                   minus ? "-1" : "0",
                   std::string("small number: ") + (minus ? "-1" : "0") + " for " + Where(*t),
                   refused ? Expect::kRefuse : Expect::kUnjudged);
  }
  std::optional<Mutant> MisspellKey() {
    const auto t = TokenOf(JsonToken::kKey);
    if (!t) return std::nullopt;
    std::string key = t->key;
    key.insert(Pick(key.size() + 1), "x");
    return Replace(*t,
                   "\"" + key + "\"",
                   "key misspelt '" + key + "' on line " + std::to_string(LineAt(t->begin)),
                   Expect::kRefuse);
  }
  std::vector<std::size_t> KeyIndices() const {
    std::vector<std::size_t> keys;
    for (std::size_t i = 0; i < tokens_.size(); ++i)
      if (tokens_[i].type == JsonToken::kKey) keys.push_back(i);
    return keys;
  }
  std::optional<Mutant> DeleteKey() {
    const std::vector<std::size_t> keys = KeyIndices();
    if (keys.empty()) return std::nullopt;
    const std::size_t k = PickOf(keys);
    std::size_t begin = tokens_[k].begin;
    std::size_t end = ValueEnd(k);
    // With the comma after it, or before it when it is the last key.
    const std::size_t comma = text_.find_first_not_of(" ", end);
    if (comma < text_.size() && text_[comma] == ',') {
      end = text_.find_first_not_of(" ", comma + 1);
    } else {
      begin = text_.rfind(',', begin);
    }
    std::string text = text_;
    text.erase(begin, end - begin);
    return Mutant{"key deleted: " + Where(tokens_[k]), text, Expect::kRefuse};
  }
  std::optional<Mutant> DuplicateKey() {
    const std::vector<std::size_t> keys = KeyIndices();
    if (keys.empty()) return std::nullopt;
    const std::size_t k = PickOf(keys);
    const std::size_t begin = tokens_[k].begin;
    const std::size_t end = ValueEnd(k);
    std::string text = text_;
    text.insert(end, ", " + text_.substr(begin, end - begin));
    return Mutant{"key given twice: " + Where(tokens_[k]), text, Expect::kRefuse};
  }
  // Each camera is on its own line, between "[" and "]": a repeated line is a repeated
  // camera, a repeated bracket or a missing comma.
  std::optional<Mutant> DuplicateLine() {
    std::vector<std::string> lines = SplitLines(text_);
    const std::size_t i = Pick(lines.size());
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), lines[i]);
    return Mutant{
        "line " + std::to_string(i + 1) + " duplicated", JoinLines(lines), Expect::kRefuse};
  }
  std::optional<Mutant> DeleteLine() {
    std::vector<std::string> lines = SplitLines(text_);
    const std::size_t i = Pick(lines.size());
    const bool bracket = i == 0 || i + 1 == lines.size() || i + 2 == lines.size();
    lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(i));
    // A bracket line, or the last camera (the one before it keeps its comma): invalid JSON.
    // Another camera deleted: a valid smaller file.
    return Mutant{"line " + std::to_string(i + 1) + " deleted",
                  JoinLines(lines),
                  bracket ? Expect::kRefuse : Expect::kUnjudged};
  }
  std::optional<Mutant> ByteToX() {
    std::vector<std::size_t> positions;
    for (const JsonToken& t : tokens_) {
      if (t.type == JsonToken::kNumber) {
        for (std::size_t p = t.begin; p < t.end; ++p)
          if (std::isdigit(static_cast<unsigned char>(text_[p]))) positions.push_back(p);
      } else if (t.type == JsonToken::kPunct) {
        positions.push_back(t.begin);
      }
    }
    const std::size_t p = PickOf(positions);
    std::string text = text_;
    text[p] = 'x';
    return Mutant{"byte to 'x' on line " + std::to_string(LineAt(p)), text, Expect::kRefuse};
  }
  std::optional<Mutant> HighBit() {
    std::string text = text_;
    const std::size_t p = Pick(text.size());
    text[p] = static_cast<char>(static_cast<unsigned char>(text[p]) | 0x80u);
    return Mutant{"high bit set at byte " + std::to_string(p), text, Expect::kRefuse};
  }
  std::optional<Mutant> InsertBadBytes() {
    std::string text = text_;
    const std::size_t p = Pick(text.size() + 1);
    text.insert(p, PickOf(kBadBytes));
    return Mutant{"bad bytes at byte " + std::to_string(p), text, Expect::kRefuse};
  }
  // Anywhere before the closing bracket: never valid JSON.
  std::optional<Mutant> Truncate() {
    const std::size_t last = text_.find_last_of(']');
    const std::size_t p = Pick(last);
    return Mutant{"truncated at byte " + std::to_string(p), text_.substr(0, p), Expect::kRefuse};
  }
  std::optional<Mutant> InsertSpace() {
    std::vector<JsonToken> punct;
    for (const JsonToken& t : tokens_)
      if (t.type == JsonToken::kPunct) punct.push_back(t);
    const JsonToken& t = PickOf(punct);
    std::string text = text_;
    text.insert(t.end, Pick(2) == 0 ? "  " : "\n\t ");
    return Mutant{"white space after byte " + std::to_string(t.begin), text, Expect::kHarmless};
  }
  std::optional<Mutant> EmptyId() {
    for (const JsonToken& t : tokens_) {
      if (t.type == JsonToken::kString && t.key == "id")
        return Replace(
            t, "\"\"", "empty id on line " + std::to_string(LineAt(t.begin)), Expect::kRefuse);
    }
    return std::nullopt;
  }

  std::string text_;
  std::vector<JsonToken> tokens_;
  std::mt19937 rng_;
};

// ------------------------------------------------------------------------------------------
// Lab configs (TOML), through `lvt check-config`.

struct TomlLine {
  enum Type { kBlank, kComment, kTable, kKeyValue } type = kBlank;
  std::string table;    // the table the line is in (or opens), e.g. "sim.camera"
  bool checked = true;  // lvt check-config reads every key of this table
  std::size_t key_begin = 0;
  std::size_t key_end = 0;
  // Numeric tokens of the value (outside strings): [begin, end) in the line.
  std::vector<std::pair<std::size_t, std::size_t>> numbers;
};

// The end of the part of `line` before a comment (a '#' outside a string).
std::size_t CodeEnd(const std::string& line) {
  bool in_string = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '"') in_string = !in_string;
    if (line[i] == '#' && !in_string) return i;
  }
  return line.size();
}

std::vector<TomlLine> ClassifyToml(const std::vector<std::string>& lines) {
  std::vector<TomlLine> out;
  std::string table;
  for (const std::string& raw : lines) {
    TomlLine t;
    const std::size_t end = CodeEnd(raw);
    const std::size_t first = raw.find_first_not_of(" \t");
    if (first == std::string::npos) {
      t.type = TomlLine::kBlank;
    } else if (raw[first] == '#') {
      t.type = TomlLine::kComment;
    } else if (raw[first] == '[') {
      t.type = TomlLine::kTable;
      const std::size_t close = raw.find(']', first);
      table = raw.substr(first, close - first);
      table.erase(std::remove(table.begin(), table.end(), '['), table.end());
    } else if (const std::size_t eq = raw.find('='); eq < end) {
      t.type = TomlLine::kKeyValue;
      t.key_begin = first;
      t.key_end = raw.find_last_not_of(" \t", eq - 1) + 1;
      bool in_string = false;
      std::size_t i = eq + 1;
      while (i < end) {
        if (raw[i] == '"') in_string = !in_string;
        if (!in_string && (std::isdigit(static_cast<unsigned char>(raw[i])) || raw[i] == '-')) {
          std::size_t j = i;
          while (j < end && std::strchr("+-.eE_0123456789", raw[j]) != nullptr) ++j;
          if (IsNumber(raw.substr(i, j - i))) t.numbers.emplace_back(i, j);
          i = j;
          continue;
        }
        ++i;
      }
    }
    t.table = table;
    // lvt check-config checks the keys of these services' [services.*] tables as each would
    // at start; the others' keys (calibrator, recorder, ...) are read only by their program.
    t.checked = true;
    if (table.rfind("services.", 0) == 0) {
      const std::string service = table.substr(9, table.find('.', 9) - 9);
      t.checked = service == "labsim" || service == "tracker" || service == "camera_gateway" ||
                  service == "mirror_controller";
    }
    out.push_back(t);
  }
  return out;
}

class TomlMutator {
 public:
  TomlMutator(std::string text, std::uint32_t seed)
      : lines_(SplitLines(text)), info_(ClassifyToml(lines_)), rng_(seed) {}

  std::vector<Mutant> Make(int per_operator) {
    std::vector<Mutant> out;
    for (int k = 0; k < per_operator; ++k) {
      Add(out, ReplaceNumber(kOutOfRange, "out of range"));
      // TOML reads 0x1A as a number (26): not malformed here.
      Add(out, ReplaceNumber({"abc", "", "1.2.3", "1e", "12abc", "--1"}, "malformed number"));
      Add(out, ReplaceNumber({"-1", "0"}, "small number", Expect::kUnjudged));
      Add(out, MisspellKey());
      Add(out, DuplicateLine());
      Add(out, DeleteLine());
      Add(out, ByteToX());
      Add(out, HighBit());
      Add(out, InsertBadBytes());
      Add(out, TruncateAnywhere());
      Add(out, InsertComment());
    }
    Add(out, Mutant{"empty file", "", Expect::kRefuse});
    std::string crlf;
    for (const std::string& l : lines_) crlf += l + "\r\n";
    Add(out, Mutant{"CRLF line ends", crlf, Expect::kHarmless});
    Add(out, Mutant{"no final newline", Text().substr(0, Text().size() - 1), Expect::kHarmless});
    Add(out, Mutant{"three more final newlines", Text() + "\n\n\n", Expect::kHarmless});
    return out;
  }

 private:
  std::string Text() const { return JoinLines(lines_); }
  void Add(std::vector<Mutant>& out, std::optional<Mutant> m) const {
    if (m && m->text != Text()) out.push_back(std::move(*m));
  }
  std::size_t Pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  template <typename T>
  const T& PickOf(const std::vector<T>& v) {
    return v[Pick(v.size())];
  }
  std::optional<std::size_t> LineOf(const std::function<bool(const TomlLine&)>& want) {
    std::vector<std::size_t> c;
    for (std::size_t i = 0; i < info_.size(); ++i)
      if (want(info_[i])) c.push_back(i);
    if (c.empty()) return std::nullopt;
    return PickOf(c);
  }
  std::string Where(std::size_t i) const {
    return "line " + std::to_string(i + 1) + " [" + info_[i].table + "]";
  }
  Mutant WithLine(std::size_t i, const std::string& line, std::string what, Expect e) const {
    std::vector<std::string> lines = lines_;
    lines[i] = line;
    return {std::move(what), JoinLines(lines), e};
  }

  std::optional<Mutant> ReplaceNumber(const std::vector<std::string>& values,
                                      const char* kind,
                                      Expect expect = Expect::kRefuse) {
    const auto i = LineOf([](const TomlLine& t) { return !t.numbers.empty() && t.checked; });
    if (!i) return std::nullopt;
    const auto [b, e] = PickOf(info_[*i].numbers);
    const std::string key =
        lines_[*i].substr(info_[*i].key_begin, info_[*i].key_end - info_[*i].key_begin);
    std::string value = PickOf(values);
    // A seed is any non-negative 64-bit integer: 2^63 - 1 is a valid one.
    if (key == "seed" && value == "9223372036854775807") value = "1e30";
    std::string line = lines_[*i];
    line.replace(b, e - b, value);
    return WithLine(
        *i, line, std::string(kind) + ": " + key + " = '" + value + "' at " + Where(*i), expect);
  }
  std::optional<Mutant> MisspellKey() {
    const auto i = LineOf([](const TomlLine& t) { return t.type == TomlLine::kKeyValue; });
    if (!i) return std::nullopt;
    std::string line = lines_[*i];
    const std::size_t at = info_[*i].key_begin + Pick(info_[*i].key_end - info_[*i].key_begin + 1);
    line.insert(at, "x");
    return WithLine(*i,
                    line,
                    "key misspelt at " + Where(*i),
                    info_[*i].checked ? Expect::kRefuse : Expect::kUnjudged);
  }
  // A key twice in a table, a table header twice: TOML refuses both. A [[array]] header
  // twice adds an empty element, which lacks its required keys.
  std::optional<Mutant> DuplicateLine() {
    const auto i = LineOf([](const TomlLine&) { return true; });
    std::vector<std::string> lines = lines_;
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(*i), lines_[*i]);
    const TomlLine& t = info_[*i];
    Expect e = Expect::kRefuse;
    if (t.type == TomlLine::kBlank || t.type == TomlLine::kComment) e = Expect::kHarmless;
    return Mutant{"line duplicated: " + Where(*i), JoinLines(lines), e};
  }
  // A key deleted leaves its default, a header deleted moves keys to another table: either
  // may be valid.
  std::optional<Mutant> DeleteLine() {
    const auto i = LineOf([](const TomlLine& t) {
      return t.type == TomlLine::kKeyValue || t.type == TomlLine::kTable;
    });
    if (!i) return std::nullopt;
    std::vector<std::string> lines = lines_;
    lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(*i));
    return Mutant{"line deleted: " + Where(*i), JoinLines(lines), Expect::kUnjudged};
  }
  std::optional<Mutant> ByteToX() {
    const auto i = LineOf([](const TomlLine& t) { return !t.numbers.empty(); });
    if (!i) return std::nullopt;
    const auto [b, e] = PickOf(info_[*i].numbers);
    std::vector<std::size_t> digits;
    for (std::size_t p = b; p < e; ++p)
      if (std::isdigit(static_cast<unsigned char>(lines_[*i][p]))) digits.push_back(p);
    std::string line = lines_[*i];
    line[PickOf(digits)] = 'x';
    return WithLine(*i, line, "digit to 'x' at " + Where(*i), Expect::kRefuse);
  }
  std::optional<Mutant> HighBit() {
    std::string text = Text();
    const std::size_t p = Pick(text.size());
    text[p] = static_cast<char>(static_cast<unsigned char>(text[p]) | 0x80u);
    return Mutant{"high bit set at byte " + std::to_string(p), text, Expect::kRefuse};
  }
  std::optional<Mutant> InsertBadBytes() {
    std::string text = Text();
    const std::size_t p = Pick(text.size() + 1);
    text.insert(p, PickOf(kBadBytes));
    return Mutant{"bad bytes at byte " + std::to_string(p), text, Expect::kRefuse};
  }
  std::optional<Mutant> TruncateAnywhere() {
    const std::string text = Text();
    const std::size_t p = Pick(text.size());
    return Mutant{"truncated at byte " + std::to_string(p), text.substr(0, p), Expect::kUnjudged};
  }
  std::optional<Mutant> InsertComment() {
    std::vector<std::string> lines = lines_;
    const std::size_t i = Pick(lines.size() + 1);
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), "# a comment: x = 1e308");
    return Mutant{
        "comment before line " + std::to_string(i + 1), JoinLines(lines), Expect::kHarmless};
  }

  std::vector<std::string> lines_;
  std::vector<TomlLine> info_;
  std::mt19937 rng_;
};

// ------------------------------------------------------------------------------------------
// Running mutants.

struct Kind {
  std::string name;
  std::string file_name;  // of the input in a worker's folder
  std::string text;       // the valid input
  // The command for an input file and a fresh output folder.
  std::function<std::vector<std::string>(const fs::path& input, const fs::path& out)> argv;
  std::vector<Mutant> mutants;
};

struct RunResult {
  int exit_code = 0;
  bool hung = false;
  std::string messages;  // stdout and stderr
  std::string output;    // exit code and every output file, the worker folder as <dir>
};

enum class Outcome {
  kRefused,
  kHarmless,
  kUnjudged,
  kCrash,
  kHang,
  kNonsenseAccepted,
  kRefusedUnnamed,
  kHarmlessChanged,
};
constexpr int kOutcomes = 8;
const char* const kOutcomeNames[kOutcomes] = {
    "refused", "harmless", "unjudged", "crash", "hang", "accepted", "unnamed", "changed"};
bool IsFailure(Outcome o) { return o >= Outcome::kCrash; }

std::string Replaced(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t p = 0; (p = text.find(from, p)) != std::string::npos; p += to.size())
    text.replace(p, from.size(), to);
  return text;
}

// Every file in `out`, by name, with the worker folder's path replaced.
std::string OutputOf(const fs::path& worker, const fs::path& out, int exit_code) {
  std::string text = "exit " + std::to_string(exit_code) + "\n";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(out)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) text += "== " + f.filename().string() + "\n" + ReadFile(f);
  return Replaced(text, worker.string(), "<dir>");
}

struct Job {
  const Kind* kind = nullptr;
  const Mutant* mutant = nullptr;  // null: the unmutated input
  std::size_t index = 0;
};

// Runs the jobs, kParallelRuns at a time, each in its own worker folder.
std::vector<RunResult> RunAll(const std::vector<Job>& jobs, const fs::path& root) {
  std::vector<RunResult> results(jobs.size());
  struct Slot {
    fs::path folder;
    std::optional<lvt::runtime::Subprocess> child;
    std::size_t job = 0;
    Clock::time_point started;
  };
  std::vector<Slot> slots(kParallelRuns);
  for (std::size_t s = 0; s < slots.size(); ++s) {
    slots[s].folder = root / ("worker" + std::to_string(s));
    fs::create_directories(slots[s].folder);
  }
  const fs::path lvt = BinaryDir() / "bin" / "lvt";
  std::size_t next = 0;
  std::size_t done = 0;
  const auto finish = [&](Slot& slot, int code, bool hung) {
    RunResult& r = results[slot.job];
    r.exit_code = code;
    r.hung = hung;
    r.messages = slot.child->output();
    r.output = OutputOf(slot.folder, slot.folder / "out", code);
    slot.child.reset();
    ++done;
  };
  while (done < jobs.size()) {
    for (Slot& slot : slots) {
      if (!slot.child && next < jobs.size()) {
        const Job& job = jobs[next];
        const fs::path input = slot.folder / job.kind->file_name;
        fs::remove_all(slot.folder / "out");
        fs::create_directories(slot.folder / "out");
        WriteFile(input, job.mutant ? job.mutant->text : job.kind->text);
        std::vector<std::string> argv = job.kind->argv(input, slot.folder / "out");
        argv.insert(argv.begin(), lvt.string());
        slot.job = next++;
        slot.started = Clock::now();
        slot.child.emplace(argv);
        if (!slot.child->started()) {
          ADD_FAILURE() << "cannot start " << lvt << ": " << slot.child->error();
          finish(slot, -1, false);
        }
        continue;
      }
      if (!slot.child) continue;
      if (const auto code = slot.child->Wait(std::chrono::milliseconds(2))) {
        finish(slot, *code, false);
      } else if (Clock::now() - slot.started > kRunLimit) {
        slot.child->Signal(SIGKILL);
        finish(slot, slot.child->WaitToEnd(), true);
      }
    }
  }
  return results;
}

// The message names the mutated file and a line ("file:12"), or, for a problem of the whole
// file, the file and a quoted field, key or section.
bool NamesFileAndPlace(const std::string& messages, const std::string& file_name) {
  const std::string file =
      std::regex_replace(file_name, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)");
  // "file:12: ...", the lab config's "file: key: ... (line 12)", or a file-level problem
  // naming its field, key or section in quotes or brackets.
  return std::regex_search(messages, std::regex(file + ":[0-9]+")) ||
         std::regex_search(messages, std::regex(file + R"(: [^\n]*\(line [0-9]+\))")) ||
         std::regex_search(messages, std::regex(file + R"(: [^\n]*['"\[])"));
}

Outcome Judge(const Mutant& m,
              const RunResult& r,
              const RunResult& baseline,
              const std::string& file) {
  if (r.hung) return Outcome::kHang;
  if (r.exit_code > 128 || r.exit_code < 0) return Outcome::kCrash;
  const bool refused = r.exit_code != 0;
  const bool named = NamesFileAndPlace(r.messages, file);
  switch (m.expect) {
    case Expect::kHarmless:
      return r.output == baseline.output ? Outcome::kHarmless : Outcome::kHarmlessChanged;
    case Expect::kRefuse:
      if (!refused) return Outcome::kNonsenseAccepted;
      return named ? Outcome::kRefused : Outcome::kRefusedUnnamed;
    case Expect::kUnjudged:
      break;
  }
  return Outcome::kUnjudged;
}

std::string Printable(const std::string& text, std::size_t max) {
  std::string out;
  for (const char c : text.substr(0, max)) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n' || (u >= 0x20 && u < 0x7f)) {
      out += c;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out += hex;
    }
  }
  return out;
}

// ------------------------------------------------------------------------------------------
// The valid inputs.

// Calibration data of the virtual lab (`lvt sim calibration-data`, 2 frames per observation),
// thinned so that `lvt calib internal` takes a fraction of a second: plotter nodes with i and
// j multiples of 10 (6 x 6 per distance, still a valid calibration) and every 10th [lvt] row
// (parsed and checked by the same reader, not used by the internal calibration).
std::string CalibrationData(const fs::path& folder) {
  const fs::path lab = SourceDir() / "deploy" / "labs" / "virtual-lab-2.toml";
  const fs::path data = folder / "virtual-lab-2.txt";
  lvt::runtime::Subprocess sim({(BinaryDir() / "bin" / "lvt").string(),
                                "sim",
                                "calibration-data",
                                "--lab",
                                lab.string(),
                                "--out",
                                data.string(),
                                "--frames",
                                "2"});
  const auto code = sim.Wait(std::chrono::seconds(120));
  EXPECT_EQ(code, std::optional<int>(0)) << sim.output();
  std::string out;
  std::string section;
  int lvt_row = 0;
  bool header = false;
  for (const std::string& line : SplitLines(ReadFile(data))) {
    if (!line.empty() && line.front() == '[') {
      section = line;
      header = true;
    } else if (header && !line.empty() && line.front() != '#') {
      header = false;
    } else if (section == "[plotter]" && !line.empty() && line.front() != '#') {
      const std::vector<std::string> f = SplitFields(line);
      if (std::stoi(f[3]) % 10 != 0 || std::stoi(f[4]) % 10 != 0) continue;
    } else if (section == "[lvt]" && !line.empty() && line.front() != '#') {
      if (lvt_row++ % 10 != 0) continue;
    }
    out += line + "\n";
  }
  return out;
}

// DLT control points: the cube of tests/data/dlt-cube (xyz in cm, camera 1 in pixels).
std::string DltPoints() {
  const nlohmann::json cube =
      nlohmann::json::parse(ReadFile(SourceDir() / "tests/data/dlt-cube/cube_dlt_data.json"));
  std::ostringstream out;
  out << "# tests/data/dlt-cube, camera 1\nx,y,z,u,v\n";
  for (std::size_t i = 0; i < cube["xyz_cm"].size(); ++i) {
    out << cube["xyz_cm"][i][0].get<double>() << "," << cube["xyz_cm"][i][1].get<double>() << ","
        << cube["xyz_cm"][i][2].get<double>() << "," << cube["uv1"][i][0].get<double>() << ","
        << cube["uv1"][i][1].get<double>() << "\n";
  }
  return out.str();
}

// Resection control points: the truth of the triangulate fixture with the normalised image
// coordinates of its camera "left" (d 7643 SU, principal point 2048, 2048).
std::string ResectionPoints(const fs::path& fixture) {
  std::map<std::string, std::string> xyz;
  for (const std::string& line : SplitLines(ReadFile(fixture / "truth.csv"))) {
    const std::vector<std::string> f = SplitFields(line);
    if (f.size() == 5 && f[0] != "frame") xyz[f[0] + "," + f[1]] = f[2] + "," + f[3] + "," + f[4];
  }
  std::ostringstream out;
  out << std::setprecision(12) << "x,y,z,u,v\n";
  for (const std::string& line : SplitLines(ReadFile(fixture / "obs.csv"))) {
    const std::vector<std::string> f = SplitFields(line);
    if (f.size() != 5 || f[2] != "left" || xyz.count(f[0] + "," + f[1]) == 0) continue;
    out << xyz[f[0] + "," + f[1]] << "," << (std::stod(f[3]) - 2048.0) / 7643.0 << ","
        << (std::stod(f[4]) - 2048.0) / 7643.0 << "\n";
  }
  return out.str();
}

// OBS.csv of the fixture without its frame 9, which holds deliberately bad rows.
std::string GoodObservations(const fs::path& fixture) {
  std::string out;
  for (const std::string& line : SplitLines(ReadFile(fixture / "obs.csv")))
    if (line.rfind("9,", 0) != 0) out += line + "\n";
  return out;
}

TEST(Mutation, EveryMutantIsRefusedWithItsPlaceOrHarmless) {
  const auto started = Clock::now();
  ScratchDir scratch("mutation");
  const fs::path fixture = SourceDir() / "tests/photogrammetry/data/cli-triangulate";
  const fs::path good_obs = scratch.Write("good_obs.csv", GoodObservations(fixture));
  const fs::path cams = fixture / "cams.json";

  CsvFormat calibration;
  calibration.sections = true;
  calibration.minus_one_refused = {"unit_id",
                                   "encoder_counts_per_rev",
                                   "frame_rate_hz",
                                   "marker_id",
                                   "marker_a",
                                   "marker_b",
                                   "distance_m",
                                   "std_m",
                                   "distance_index",
                                   "nominal_distance_m",
                                   "node_i",
                                   "node_j",
                                   "placement",
                                   "u_su",
                                   "v_su",
                                   "u_std_su",
                                   "v_std_su",
                                   "intensity",
                                   "samples",
                                   "table_angle_rad",
                                   "mirror_angle_rad",
                                   "format_version",
                                   "table_steps_per_rev",
                                   "frames_per_observation",
                                   "plotter_grid_nodes"};
  calibration.zero_refused = {"unit_id",
                              "encoder_counts_per_rev",
                              "frame_rate_hz",
                              "distance_m",
                              "nominal_distance_m",
                              "samples",
                              "format_version",
                              "table_steps_per_rev",
                              "plotter_grid_nodes"};
  calibration.text_columns = {"camera"};
  calibration.numeric_metadata = {"format_version",
                                  "seed",
                                  "table_steps_per_rev",
                                  "frames_per_observation",
                                  "plotter_grid_nodes"};
  CsvFormat observations;
  observations.minus_one_refused = {"frame", "marker", "camera"};
  observations.zero_refused = {"camera"};  // no camera has the id 0
  CsvFormat control_points;

  std::vector<Kind> kinds;
  kinds.push_back({"calibration-data",
                   "calibration.txt",
                   CalibrationData(scratch.path()),
                   [](const fs::path& in, const fs::path& out) {
                     return std::vector<std::string>{
                         "calib", "internal", "--input", in.string(), "--output-dir", out.string()};
                   },
                   {}});
  kinds.back().mutants = CsvMutator(kinds.back().text, calibration, 11).Make(8);
  kinds.push_back({"cameras",
                   "cams.json",
                   ReadFile(cams),
                   [good_obs](const fs::path& in, const fs::path& out) {
                     return std::vector<std::string>{"triangulate",
                                                     "--cameras",
                                                     in.string(),
                                                     "--observations",
                                                     good_obs.string(),
                                                     "--output",
                                                     (out / "points.csv").string()};
                   },
                   {}});
  kinds.back().mutants = JsonMutator(kinds.back().text, 12).Make(7);
  kinds.push_back({"observations",
                   "obs.csv",
                   GoodObservations(fixture),
                   [cams](const fs::path& in, const fs::path& out) {
                     return std::vector<std::string>{"triangulate",
                                                     "--cameras",
                                                     cams.string(),
                                                     "--observations",
                                                     in.string(),
                                                     "--output",
                                                     (out / "points.csv").string()};
                   },
                   {}});
  kinds.back().mutants = CsvMutator(kinds.back().text, observations, 13).Make(7);
  kinds.push_back(
      {"dlt",
       "dlt.csv",
       DltPoints(),
       [](const fs::path& in, const fs::path& out) {
         return std::vector<std::string>{
             "calib", "dlt", "--input", in.string(), "--output", (out / "dlt.json").string()};
       },
       {}});
  kinds.back().mutants = CsvMutator(kinds.back().text, control_points, 14).Make(4);
  kinds.push_back(
      {"resect",
       "resect.csv",
       ResectionPoints(fixture),
       [](const fs::path& in, const fs::path& out) {
         return std::vector<std::string>{
             "calib", "resect", "--input", in.string(), "--output", (out / "cam.json").string()};
       },
       {}});
  kinds.back().mutants = CsvMutator(kinds.back().text, control_points, 15).Make(4);

  // Lab configs, through `lvt check-config`: the profile each names is made absolute, as the
  // mutant is checked in another folder. lab_full.toml is the runtime's complete lab; its
  // [sim] is not a virtual lab (check-config refuses it), so it is used without.
  const struct {
    const char* name;
    fs::path file;
    std::uint32_t seed;
  } labs[] = {{"lab virtual-lab-2", SourceDir() / "deploy/labs/virtual-lab-2.toml", 21},
              {"lab virtual-lab-4", SourceDir() / "deploy/labs/virtual-lab-4.toml", 22},
              {"lab lab_full", SourceDir() / "tests/config/data/lab_full.toml", 23}};
  for (const auto& lab : labs) {
    std::string text;
    for (const std::string& line : SplitLines(ReadFile(lab.file))) {
      if (lab.file.filename() == "lab_full.toml" && line.rfind("[sim", 0) == 0) break;
      const std::size_t q = line.find("cyclonedds_profile = \"");
      if (q == std::string::npos) {
        text += line + "\n";
        continue;
      }
      const std::size_t start = q + std::strlen("cyclonedds_profile = \"");
      const fs::path profile =
          lab.file.parent_path() / line.substr(start, line.find('"', start) - start);
      text += "cyclonedds_profile = \"" + fs::weakly_canonical(profile).string() + "\"\n";
    }
    kinds.push_back({lab.name,
                     "lab.toml",
                     text,
                     [](const fs::path& in, const fs::path&) {
                       return std::vector<std::string>{"check-config", in.string()};
                     },
                     {}});
    kinds.back().mutants = TomlMutator(kinds.back().text, lab.seed).Make(4);
  }

  for (const Kind& k : kinds) {
    for (const char c : k.text)
      ASSERT_TRUE(static_cast<unsigned char>(c) < 0x80)
          << k.name << ": the valid input must be ASCII";
  }

  // The unmutated inputs first: each must be accepted, or the test proves nothing.
  std::vector<Job> jobs;
  for (const Kind& k : kinds) jobs.push_back({&k, nullptr, 0});
  const std::vector<RunResult> baselines = RunAll(jobs, scratch.path());
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    ASSERT_EQ(baselines[i].exit_code, 0) << kinds[i].name << ": the valid input is refused:\n"
                                         << baselines[i].messages;
  }

  jobs.clear();
  for (std::size_t k = 0; k < kinds.size(); ++k)
    for (std::size_t m = 0; m < kinds[k].mutants.size(); ++m)
      jobs.push_back({&kinds[k], &kinds[k].mutants[m], k});
  const std::vector<RunResult> results = RunAll(jobs, scratch.path());

  std::map<std::string, std::array<int, kOutcomes>> counts;
  std::array<int, kOutcomes> total{};
  std::vector<std::string> failures;
  // LVT_MUTATION_VERBOSE=1: every mutant with its outcome and first message line.
  const bool verbose = std::getenv("LVT_MUTATION_VERBOSE") != nullptr;
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    const Kind& kind = *jobs[j].kind;
    const Outcome o = Judge(*jobs[j].mutant, results[j], baselines[jobs[j].index], kind.file_name);
    ++counts[kind.name][static_cast<int>(o)];
    ++total[static_cast<int>(o)];
    if (verbose) {
      std::cout << kind.name << ": " << kOutcomeNames[static_cast<int>(o)] << ": "
                << jobs[j].mutant->what << " (exit " << results[j].exit_code << ")\n    "
                << Printable(results[j].messages.substr(0, results[j].messages.find('\n')), 300)
                << "\n";
    }
    if (IsFailure(o)) {
      failures.push_back(kind.name + ": " + kOutcomeNames[static_cast<int>(o)] + ": " +
                         jobs[j].mutant->what + " (exit " + std::to_string(results[j].exit_code) +
                         ")\n    " + Printable(results[j].messages, 400));
    }
  }

  std::cout << "\nmutants per input kind and outcome (" << jobs.size() << " mutants):\n"
            << std::setw(18) << "kind";
  for (const char* name : kOutcomeNames) std::cout << std::setw(10) << name;
  std::cout << "\n";
  for (const auto& [name, row] : counts) {
    std::cout << std::setw(18) << name;
    for (const int n : row) std::cout << std::setw(10) << n;
    std::cout << "\n";
  }
  std::cout << std::setw(18) << "all";
  for (const int n : total) std::cout << std::setw(10) << n;
  std::cout << "\n(refused: exit != 0 naming the file and line; harmless: output identical; "
               "unjudged: a change that may be valid, only crash or hang count;\n crash, hang, "
               "accepted (nonsense with exit 0), unnamed (refused without file and line), "
               "changed (a harmless mutant changed the output) are failures)\n";
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
  std::cout << "run time " << std::fixed << std::setprecision(1) << seconds << " s\n";
  for (const std::string& f : failures) std::cout << "FAILURE " << f << "\n";

  EXPECT_EQ(total[static_cast<int>(Outcome::kCrash)], 0);
  EXPECT_EQ(total[static_cast<int>(Outcome::kHang)], 0);
  EXPECT_EQ(total[static_cast<int>(Outcome::kNonsenseAccepted)], 0);
  EXPECT_EQ(total[static_cast<int>(Outcome::kRefusedUnnamed)], 0);
  EXPECT_EQ(total[static_cast<int>(Outcome::kHarmlessChanged)], 0);
  // The mutants must exercise both sides: refusals and harmless changes of every kind.
  for (const auto& [name, row] : counts) {
    EXPECT_GE(row[static_cast<int>(Outcome::kRefused)], 10) << name;
    EXPECT_GT(row[static_cast<int>(Outcome::kHarmless)], 2) << name;
  }
}

}  // namespace
