// Where the elements of a JSON list of objects, and their keys, are in the text: for messages
// that name a line. Used by the cameras reader of `lvt triangulate` (io/triangulation_input.h).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lvt::io {

// Where the cameras and their keys are in the text. nlohmann::json keeps no positions, so
// this walks the text once, following only strings and nesting (it runs before the parser,
// to refuse absurd nesting, and its places are used once the parser has accepted the text): the
// line each element of the top-level array starts on, and the line of each key of an element that
// is an object (raw, as written between the quotes). Keys are kept in order with repeats, which is
// how a key given twice is found (the parser keeps one of them).
struct ElementPlaces {
  int line = 0;
  std::vector<std::pair<std::string, int>> keys;
};

// A cameras file nests 4 levels (list, camera, M or K, row); far deeper is not a cameras
// file, and printing or walking such a value recursively could exhaust the stack.
inline constexpr int kMaxJsonDepth = 8;

struct Places {
  std::vector<ElementPlaces> elements;
  int too_deep_line = 0;  // where the nesting first went past kMaxJsonDepth, or 0
};

Places FindPlaces(std::string_view text);

// A raw key as the parser decodes it (escapes such as \u0064).
std::string DecodedKey(const std::string& raw);

}  // namespace lvt::io
