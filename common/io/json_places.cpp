#include "io/json_places.h"

#include <nlohmann/json.hpp>

namespace lvt::io {

Places FindPlaces(std::string_view text) {
  Places places;
  std::vector<ElementPlaces>& out = places.elements;
  int line = 1;
  int depth = 0;
  bool element_start = false;   // depth 1: the next value begins an element
  bool element_object = false;  // the current element is an object
  bool expecting_key = false;   // depth 2 in an object: the next string is a key
  bool in_string = false;
  bool escape = false;
  bool string_is_key = false;
  std::string key;
  const auto begin_element = [&] {
    if (depth == 1 && element_start) {
      out.push_back({line, {}});
      element_start = false;
    }
  };
  for (const char c : text) {
    if (in_string) {
      if (escape) {
        escape = false;
      } else if (c == '\\') {
        escape = true;
      } else if (c == '"') {
        in_string = false;
        if (string_is_key && !out.empty()) out.back().keys.emplace_back(key, line);
        continue;
      }
      if (string_is_key) key += c;
      continue;
    }
    switch (c) {
      case '\n':
        ++line;
        break;
      case '"':
        begin_element();
        in_string = true;
        string_is_key = depth == 2 && element_object && expecting_key;
        key.clear();
        break;
      case '[':
      case '{':
        begin_element();
        ++depth;
        if (depth > kMaxJsonDepth && places.too_deep_line == 0) places.too_deep_line = line;
        if (depth == 1) element_start = true;
        if (depth == 2) {
          element_object = c == '{';
          expecting_key = element_object;
        }
        break;
      case ']':
      case '}':
        --depth;
        break;
      case ',':
        if (depth == 1) element_start = true;
        if (depth == 2 && element_object) expecting_key = true;
        break;
      case ':':
        if (depth == 2) expecting_key = false;
        break;
      case ' ':
      case '\t':
      case '\r':
        break;
      default:
        begin_element();  // a number or a literal
        break;
    }
  }
  return places;
}

std::string DecodedKey(const std::string& raw) {
  if (raw.find('\\') == std::string::npos) return raw;
  try {
    return nlohmann::json::parse("\"" + raw + "\"").get<std::string>();
  } catch (const nlohmann::json::exception&) {
    return raw;
  }
}

}  // namespace lvt::io
