#include "config/toml_reader.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "config/number_text.h"

namespace lvt::config {

std::string ConfigError::ToString() const {
  std::string text = file;
  text += ": ";
  if (!key_path.empty()) {
    text += key_path;
    text += ": ";
  }
  text += message;
  if (line > 0) text += " (line " + std::to_string(line) + ")";
  return text;
}

void ErrorSink::Add(std::string key_path, std::string message, int line) const {
  if (errors != nullptr) errors->push_back({file, std::move(key_path), std::move(message), line});
}

bool Range::Holds(double v) const {
  return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
}

namespace {
std::string Short(double v) {
  std::string out;
  AppendDouble(out, v);
  return out;
}

// A TOML integer is accepted where a number is expected: `frame_rate_hz = 200` is fine.
std::optional<double> AsNumber(const toml::node& node) {
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

}  // namespace

std::string Range::Text() const {
  return std::string(lo_open ? "(" : "[") + Short(lo) + ", " + Short(hi) + "]";
}

int LineOf(const toml::node& node) { return static_cast<int>(node.source().begin.line); }

// The value as the error message shows it: on one line, numbers in shortest form (0.003, not
// TOML++'s 0.0030000000000000001), long strings and arrays shortened.
std::string Describe(const toml::node& node) {
  if (node.is_table()) return "a table";
  if (const auto* text = node.as_string()) {
    std::string quoted = "\"";
    for (const char c : text->get()) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    quoted += "\"";
    return quoted.size() > 62 ? quoted.substr(0, 58) + "...\"" : quoted;
  }
  if (const auto* number = node.as_floating_point()) {
    std::string shown;
    AppendDouble(shown, number->get());
    return shown;
  }
  if (const auto* array = node.as_array()) {
    if (array->size() > 8) return "an array of " + std::to_string(array->size()) + " elements";
    std::string shown = "[";
    for (std::size_t i = 0; i < array->size(); ++i) {
      shown += (i == 0 ? "" : ", ") + Describe(*array->get(i));
    }
    shown += "]";
    return shown.size() > 60 ? "an array" : shown;
  }
  std::ostringstream os;
  node.visit([&os](auto&& value) { os << value; });
  std::string text = os.str();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

std::string CommaList(const std::vector<std::string>& items) {
  std::string text;
  for (const std::string& item : items) {
    if (!text.empty()) text += ", ";
    text += item;
  }
  return text;
}

std::optional<toml::table> ParseToml(std::string_view text, const ErrorSink& sink) {
  try {
    return toml::parse(text, sink.file);
  } catch (const toml::parse_error& e) {
    sink.Add("",
             "not valid TOML: " + std::string(e.description()),
             static_cast<int>(e.source().begin.line));
    return std::nullopt;
  }
}

TableReader::TableReader(const toml::table* table, std::string path, ErrorSink sink, int line)
    : table_(table), path_(std::move(path)), sink_(std::move(sink)), line_(line) {
  if (table_ != nullptr && line_ == 0) line_ = LineOf(*table_);
}

std::string TableReader::KeyPath(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

void TableReader::Error(std::string_view key, std::string message) const {
  const toml::node* node = table_ != nullptr ? table_->get(key) : nullptr;
  sink_.Add(KeyPath(key), std::move(message), node != nullptr ? LineOf(*node) : line_);
}

const toml::node* TableReader::Find(std::string_view key,
                                    bool required,
                                    std::string_view expected) {
  known_.insert(std::string(key));
  const toml::node* node = table_ != nullptr ? table_->get(key) : nullptr;
  if (node == nullptr && required) {
    sink_.Add(KeyPath(key), "missing required key (expected " + std::string(expected) + ")", line_);
  }
  return node;
}

void TableReader::Fail(std::string_view key,
                       const toml::node& node,
                       std::string_view expected) const {
  sink_.Add(
      KeyPath(key), "expected " + std::string(expected) + ", got " + Describe(node), LineOf(node));
}

bool TableReader::Number(std::string_view key, double& value, Range range, bool required) {
  const std::string expected = "a number in " + range.Text();
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const std::optional<double> v = AsNumber(*node);
  if (!v || !range.Holds(*v)) {
    Fail(key, *node, expected);
    return false;
  }
  value = *v;
  return true;
}

bool TableReader::Int(
    std::string_view key, std::int64_t& value, std::int64_t lo, std::int64_t hi, bool required) {
  const std::string expected =
      "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const auto* v = node->as_integer();
  if (v == nullptr || v->get() < lo || v->get() > hi) {
    Fail(key, *node, expected);
    return false;
  }
  value = v->get();
  return true;
}

bool TableReader::Int(std::string_view key, int& value, int lo, int hi, bool required) {
  std::int64_t wide = value;
  if (!Int(key, wide, lo, hi, required)) return false;
  value = static_cast<int>(wide);
  return true;
}

bool TableReader::Bool(std::string_view key, bool& value, bool required) {
  const toml::node* node = Find(key, required, "true or false");
  if (node == nullptr) return false;
  const auto* v = node->as_boolean();
  if (v == nullptr) {
    Fail(key, *node, "true or false");
    return false;
  }
  value = v->get();
  return true;
}

bool TableReader::String(std::string_view key,
                         std::string& value,
                         bool required,
                         bool allow_empty) {
  const std::string_view expected = allow_empty ? "a string" : "a non-empty string";
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const auto* v = node->as_string();
  if (v == nullptr || (!allow_empty && v->get().empty())) {
    Fail(key, *node, expected);
    return false;
  }
  value = v->get();
  return true;
}

bool TableReader::OneOf(std::string_view key,
                        std::string& value,
                        const std::vector<std::string_view>& choices,
                        bool required) {
  std::string expected = "one of ";
  for (std::string_view c : choices) {
    if (expected.size() > 7) expected += ", ";
    expected += "\"" + std::string(c) + "\"";
  }
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const auto* v = node->as_string();
  if (v == nullptr ||
      std::find(choices.begin(), choices.end(), std::string_view(v->get())) == choices.end()) {
    Fail(key, *node, expected);
    return false;
  }
  value = v->get();
  return true;
}

namespace {
template <int N>
bool ReadVector(const toml::node& node,
                Range range,
                double scale,
                Eigen::Matrix<double, N, 1>& out) {
  const toml::array* array = node.as_array();
  if (array == nullptr || array->size() != N) return false;
  for (int i = 0; i < N; ++i) {
    const std::optional<double> x = AsNumber((*array)[static_cast<std::size_t>(i)]);
    if (!x || !range.Holds(*x * scale)) return false;
    out[i] = *x * scale;
  }
  return true;
}
}  // namespace

bool TableReader::Vector2(
    std::string_view key, Eigen::Vector2d& value, Range range, double scale, bool required) {
  const std::string expected = "an array of 2 numbers in " + range.Text();
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  Eigen::Vector2d v;
  if (!ReadVector<2>(*node, range, scale, v)) {
    Fail(key, *node, expected);
    return false;
  }
  value = v;
  return true;
}

bool TableReader::Vector3(
    std::string_view key, Eigen::Vector3d& value, Range range, double scale, bool required) {
  const std::string expected = "an array of 3 numbers in " + range.Text();
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  Eigen::Vector3d v;
  if (!ReadVector<3>(*node, range, scale, v)) {
    Fail(key, *node, expected);
    return false;
  }
  value = v;
  return true;
}

namespace {
// The array at `node`, or null after an error (not an array, or longer than max_size).
const toml::array* BoundedArray(const TableReader& reader,
                                std::string_view key,
                                const toml::node& node,
                                std::size_t max_size,
                                std::string_view expected) {
  const toml::array* array = node.as_array();
  if (array == nullptr) {
    reader.Error(key, "expected " + std::string(expected) + ", got " + Describe(node));
    return nullptr;
  }
  if (array->size() > max_size) {
    reader.Error(key,
                 "has " + std::to_string(array->size()) + " elements; at most " +
                     std::to_string(max_size) + " are allowed");
    return nullptr;
  }
  return array;
}
}  // namespace

bool TableReader::NumberList(std::string_view key,
                             std::vector<double>& value,
                             Range range,
                             std::size_t max_size,
                             double scale) {
  const std::string expected = "an array of numbers in " + range.Text();
  const toml::node* node = Find(key, false, expected);
  if (node == nullptr) return false;
  const toml::array* array = BoundedArray(*this, key, *node, max_size, expected);
  if (array == nullptr) return false;
  std::vector<double> out;
  bool ok = true;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const std::optional<double> x = AsNumber((*array)[i]);
    if (!x || !range.Holds(*x * scale)) {
      sink_.Add(KeyPath(key) + "[" + std::to_string(i) + "]",
                "expected a number in " + range.Text() + ", got " + Describe((*array)[i]),
                LineOf((*array)[i]));
      ok = false;
      continue;
    }
    out.push_back(*x * scale);
  }
  if (ok) value = std::move(out);
  return ok;
}

bool TableReader::IntList(std::string_view key,
                          std::vector<std::int64_t>& value,
                          std::int64_t lo,
                          std::int64_t hi,
                          std::size_t max_size,
                          bool required) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  const std::string expected = "an array of integers in " + range;
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const toml::array* array = BoundedArray(*this, key, *node, max_size, expected);
  if (array == nullptr) return false;
  std::vector<std::int64_t> out;
  bool ok = true;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const auto* x = (*array)[i].as_integer();
    if (x == nullptr || x->get() < lo || x->get() > hi) {
      sink_.Add(KeyPath(key) + "[" + std::to_string(i) + "]",
                "expected an integer in " + range + ", got " + Describe((*array)[i]),
                LineOf((*array)[i]));
      ok = false;
      continue;
    }
    out.push_back(x->get());
  }
  if (ok) value = std::move(out);
  return ok;
}

bool TableReader::StringList(std::string_view key,
                             std::vector<std::string>& value,
                             std::size_t max_size,
                             bool required) {
  const toml::node* node = Find(key, required, "an array of strings");
  if (node == nullptr) return false;
  const toml::array* array = BoundedArray(*this, key, *node, max_size, "an array of strings");
  if (array == nullptr) return false;
  std::vector<std::string> out;
  bool ok = true;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const auto* s = (*array)[i].as_string();
    if (s == nullptr) {
      sink_.Add(KeyPath(key) + "[" + std::to_string(i) + "]",
                "expected a string, got " + Describe((*array)[i]),
                LineOf((*array)[i]));
      ok = false;
      continue;
    }
    out.push_back(s->get());
  }
  if (ok) value = std::move(out);
  return ok;
}

bool TableReader::Vector3List(std::string_view key,
                              std::vector<Eigen::Vector3d>& value,
                              Range range,
                              std::size_t max_size,
                              bool required) {
  const std::string expected = "an array of [x, y, z] in " + range.Text();
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return false;
  const toml::array* array = BoundedArray(*this, key, *node, max_size, expected);
  if (array == nullptr) return false;
  std::vector<Eigen::Vector3d> out;
  bool ok = true;
  for (std::size_t i = 0; i < array->size(); ++i) {
    Eigen::Vector3d p;
    if (!ReadVector<3>((*array)[i], range, 1.0, p)) {
      sink_.Add(KeyPath(key) + "[" + std::to_string(i) + "]",
                "expected [x, y, z] (three numbers in " + range.Text() + "), got " +
                    Describe((*array)[i]),
                LineOf((*array)[i]));
      ok = false;
      continue;
    }
    out.push_back(p);
  }
  if (ok) value = std::move(out);
  return ok;
}

TableReader TableReader::Table(std::string_view key, bool required) {
  const toml::node* node = Find(key, required, "a table");
  if (node == nullptr) return TableReader(nullptr, KeyPath(key), sink_, line_);
  const toml::table* table = node->as_table();
  if (table == nullptr) Fail(key, *node, "a table");
  return TableReader(table, KeyPath(key), sink_, LineOf(*node));
}

std::vector<TableReader> TableReader::TableArray(std::string_view key,
                                                 std::size_t max_size,
                                                 bool required) {
  std::vector<TableReader> out;
  const std::string expected = "an array of tables ([[" + KeyPath(key) + "]])";
  const toml::node* node = Find(key, required, expected);
  if (node == nullptr) return out;
  const toml::array* array = BoundedArray(*this, key, *node, max_size, expected);
  if (array == nullptr) return out;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const std::string path = KeyPath(key) + "[" + std::to_string(i) + "]";
    const toml::table* table = (*array)[i].as_table();
    if (table == nullptr) {
      sink_.Add(path,
                "expected a table (" + expected + "), got " + Describe((*array)[i]),
                LineOf((*array)[i]));
      continue;
    }
    out.emplace_back(table, path, sink_);
  }
  return out;
}

const toml::node* TableReader::Raw(std::string_view key) { return Find(key, false, ""); }

void TableReader::Known(std::initializer_list<std::string_view> keys) {
  for (std::string_view k : keys) known_.insert(std::string(k));
}

void TableReader::RejectUnknownKeys() const {
  if (table_ == nullptr) return;
  std::vector<std::string> known(known_.begin(), known_.end());
  for (const auto& [key, node] : *table_) {
    if (known_.count(key.str()) != 0) continue;
    const std::string nearest = NearestWord(key.str(), known);
    std::string message = "unknown key";
    if (!nearest.empty()) message += " (did you mean " + nearest + "?)";
    message += known.empty() ? "; this table takes no keys" : "; known keys: " + CommaList(known);
    sink_.Add(KeyPath(key.str()), message, LineOf(node));
  }
}

}  // namespace lvt::config
