// Paths of the dds tests' own programs. The tests start them with the project's one
// subprocess helper (runtime/subprocess.h).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "runtime/subprocess.h"

namespace lvt::test {

// The build tree, from the environment ctest gives every test; without it the test stops
// rather than guess (and write somewhere unexpected).
inline std::string BinaryDir() {
  const char* dir = std::getenv("LVT_BINARY_DIR");
  if (dir == nullptr || *dir == '\0') {
    std::fprintf(stderr, "LVT_BINARY_DIR is not set: run this test through ctest\n");
    std::exit(2);
  }
  return dir;
}

inline std::string FixturePath() { return BinaryDir() + "/tests/lvt_dds_fixture"; }

// The fixture's stdout alone (its protocol lines), stderr left to the test's log.
inline runtime::SubprocessOptions StdoutOnly() {
  runtime::SubprocessOptions options;
  options.capture_stderr = false;
  return options;
}

}  // namespace lvt::test
