// "Did you mean": the known word nearest to a misspelt one, for every reader of keys and names
// (the lab config's TOML, the calibration-data metadata, lvt triangulate's cameras file), so
// that a misspelling is judged the same way everywhere. Light: no toml++ here.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace lvt::config {

// The closest of `candidates` to `word` within a small edit distance, or empty.
std::string NearestWord(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace lvt::config
