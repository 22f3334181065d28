// The inputs kept for a fuzz target (tests/fuzz/README.md), for the normal test suite:
// tests/fuzz/corpus/<target>/ (seeds) and tests/fuzz/regressions/<target>/ (inputs that once
// crashed, hung or exhausted memory, kept after the fix). Each reader's own test folder reads
// them through the reader's entry point (tests/mcap, tests/io, tests/config).
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

namespace lvt::test {

// tests/fuzz in the source tree, from the LVT_SOURCE_DIR ctest gives every test. (This header's
// own __FILE__ was used before: the build names sources relative to the build folder, so in a
// fresh clone the path did not resolve, no input was found and the tests skipped in CI.)
inline std::filesystem::path FuzzFolder() {
  const char* source = std::getenv("LVT_SOURCE_DIR");
  return std::filesystem::path(source != nullptr ? source : ".") / "tests" / "fuzz";
}

// The files of tests/fuzz/<kind>/<target>/ ("corpus" or "regressions"), sorted; notes
// (README*, dot files) are not inputs.
inline std::vector<std::filesystem::path> FuzzInputs(std::string_view kind,
                                                     std::string_view target) {
  std::vector<std::filesystem::path> files;
  const std::filesystem::path folder = FuzzFolder() / kind / target;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || name.starts_with('.') || name.starts_with("README")) continue;
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Every input kept for `target`: its seeds, then its regressions. Never empty for a target of
// tests/fuzz (each has seeds), so a test over them always asserts something; one whose folder
// went missing fails instead of passing on nothing.
inline std::vector<std::filesystem::path> KeptFuzzInputs(std::string_view target) {
  std::vector<std::filesystem::path> files = FuzzInputs("corpus", target);
  const std::vector<std::filesystem::path> regressions = FuzzInputs("regressions", target);
  files.insert(files.end(), regressions.begin(), regressions.end());
  return files;
}

inline std::string ReadFuzzInput(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace lvt::test
