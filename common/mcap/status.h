// Result of an MCAP operation. The library never throws for bad input or I/O failure; it
// returns a Status whose message names the file (or "<memory>") and what went wrong.
#pragma once

#include <string>
#include <utility>

namespace lvt::mcap {

struct [[nodiscard]] Status {
  bool ok = true;
  std::string message = {};  // empty when ok

  static Status Ok() { return {}; }
  static Status Error(std::string message) { return {false, std::move(message)}; }
};

}  // namespace lvt::mcap
