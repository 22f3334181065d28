// How a number is read from text and written back, the same in every file reader (lvt::io),
// the lab config's command-line overrides and every program's options (runtime/number_option.h):
// whole-string, finite, decimal, so that a truncated or merged field, nan or inf is an error
// rather than a wrong number, and output reads back bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace lvt::config {

// Whole-string integer and finite-double parsing: trailing characters, empty text, inf and
// nan are refused. A leading '+' is accepted (the writer never emits one, but people do).
bool ParseInt(std::string_view text, std::int64_t& value);
bool ParseDouble(std::string_view text, double& value);

// Shortest text that reads back as exactly the same double (std::to_chars), so output is
// byte-for-byte repeatable and lossless.
void AppendDouble(std::string& out, double value);

}  // namespace lvt::config
