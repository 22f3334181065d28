// One problem of a config file, as every reader reports it (config/toml_reader.h).
#pragma once

#include <string>

namespace lvt::config {

struct ConfigError {
  std::string file;      // as given (e.g. "lab.toml" or "/etc/lvt/lab.toml")
  std::string key_path;  // e.g. "unit[0].frame_rate_hz"; empty for file-level problems
  std::string message;   // e.g. "expected a number in (0, 10000], got \"fast\""
  int line = 0;          // 1-based line in the file, 0 when unknown

  // "lab.toml: unit[0].frame_rate_hz: expected a number in (0, 10000], got "fast" (line 12)"
  std::string ToString() const;
};

}  // namespace lvt::config
