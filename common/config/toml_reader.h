// The one reader of the lab config's TOML (docs/configuration.md): every section of the file,
// whoever owns it (the runtime's [lab], [[unit]], [[body]], each service's [services.<name>],
// the virtual lab's [sim]), is read through a TableReader, so every value is checked against
// its documented range, every error names the file, the key path and the line, every error
// is reported (not only the first), and a key nobody reads is refused, so a typo never
// silently leaves a default in force.
//
// toml++ is heavy to compile: only the translation units that read a section include this.
#pragma once

#include <toml++/toml.h>

#include <Eigen/Core>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "config/config_error.h"
#include "config/nearest_word.h"

namespace lvt::config {

// Where the errors of one file go.
struct ErrorSink {
  std::string file;
  std::vector<ConfigError>* errors = nullptr;
  void Add(std::string key_path, std::string message, int line) const;
};

// A closed or half-open interval of allowed numbers, written as the errors show it.
struct Range {
  double lo = -1e300;
  double hi = 1e300;
  bool lo_open = false;  // (lo, hi]
  static Range Closed(double lo, double hi) { return {lo, hi, false}; }
  static Range AboveZero(double hi) { return {0.0, hi, true}; }
  bool Holds(double v) const;
  std::string Text() const;  // "[0, 1]", "(0, 10000]"
};

// The text of a value as the operator would write it in TOML ("fast" quoted, 1e+308, ...).
std::string Describe(const toml::node& node);

// "a, b, c": the known keys, choices or ids an error message lists.
std::string CommaList(const std::vector<std::string>& items);
int LineOf(const toml::node& node);

class TableReader {
 public:
  // `table` may be null (the section is absent): every read then keeps its default, and
  // required keys are reported missing at `line`.
  TableReader(const toml::table* table, std::string path, ErrorSink sink, int line = 0);

  bool present() const { return table_ != nullptr; }
  const std::string& path() const { return path_; }
  int line() const { return line_; }
  const ErrorSink& sink() const { return sink_; }
  const toml::table* table() const { return table_; }
  std::string KeyPath(std::string_view key) const;

  // Typed reads. An absent key keeps `value` (its default) and returns false, or is an error
  // when `required`. A present key of the wrong type or out of range is an error naming the
  // key, the expected range and the value, and `value` is kept. True when `value` was set.
  bool Number(std::string_view key, double& value, Range range, bool required = false);
  bool Int(std::string_view key,
           std::int64_t& value,
           std::int64_t lo,
           std::int64_t hi,
           bool required = false);
  bool Int(std::string_view key, int& value, int lo, int hi, bool required = false);
  bool Bool(std::string_view key, bool& value, bool required = false);
  bool String(std::string_view key,
              std::string& value,
              bool required = false,
              bool allow_empty = false);
  // A string that must be one of `choices`.
  bool OneOf(std::string_view key,
             std::string& value,
             const std::vector<std::string_view>& choices,
             bool required = false);
  // Fixed-size numeric arrays, each element in `range` (after `scale`).
  bool Vector2(std::string_view key,
               Eigen::Vector2d& value,
               Range range,
               double scale = 1.0,
               bool required = false);
  bool Vector3(std::string_view key,
               Eigen::Vector3d& value,
               Range range,
               double scale = 1.0,
               bool required = false);
  // Arrays of at most `max_size` elements: a longer one is refused before any element is
  // looked at, so a check costs the same however long the list.
  bool NumberList(std::string_view key,
                  std::vector<double>& value,
                  Range range,
                  std::size_t max_size,
                  double scale = 1.0);
  bool IntList(std::string_view key,
               std::vector<std::int64_t>& value,
               std::int64_t lo,
               std::int64_t hi,
               std::size_t max_size,
               bool required = false);
  bool StringList(std::string_view key,
                  std::vector<std::string>& value,
                  std::size_t max_size,
                  bool required = false);
  bool Vector3List(std::string_view key,
                   std::vector<Eigen::Vector3d>& value,
                   Range range,
                   std::size_t max_size,
                   bool required = false);

  // A sub-table ([a.b]); absent gives a reader of nothing (or an error when required).
  TableReader Table(std::string_view key, bool required = false);
  // An array of tables ([[a.b]]), at most `max_size`.
  std::vector<TableReader> TableArray(std::string_view key,
                                      std::size_t max_size,
                                      bool required = false);
  // The raw node, for a key read by hand (it counts as known).
  const toml::node* Raw(std::string_view key);
  // Declares keys as known without reading them (e.g. keys another reader of the same table
  // handles).
  void Known(std::initializer_list<std::string_view> keys);

  // An error at `key` (its line when present, else the table's).
  void Error(std::string_view key, std::string message) const;

  // Every key of the table that no read asked for: an error each, naming the known keys
  // and the nearest one (a misspelling).
  void RejectUnknownKeys() const;

 private:
  const toml::node* Find(std::string_view key, bool required, std::string_view expected);
  void Fail(std::string_view key, const toml::node& node, std::string_view expected) const;

  const toml::table* table_ = nullptr;
  std::string path_;
  ErrorSink sink_;
  int line_ = 0;
  std::set<std::string, std::less<>> known_;
};

// Parses TOML text; a syntax error is reported with its line and nothing is returned.
std::optional<toml::table> ParseToml(std::string_view text, const ErrorSink& sink);

}  // namespace lvt::config
