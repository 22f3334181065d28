// Numeric command-line options of every program (lvt's subcommands and the services): each has
// a documented range (the command's docs page), checked when the command line is read, so that
// nan, inf, a negative count or a huge number never reaches a command (`--max-skew nan` once
// switched the skew gate off; `lvt-labsim --duration-s nan` ran until stopped). One helper for
// all instead of CLI::Range, which lets nan through (every comparison with nan is false) and
// reads "010" as octal.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

namespace lvt::runtime {

// The option's text must be a finite decimal number in [lo, hi] (`lo_open`: (lo, hi]); the
// error names the option (CLI11 puts its name first), the range and the text, then
// `advice`: what to give instead. The accepted text is rewritten in shortest decimal form,
// so CLI11's own conversion reads exactly the number that was checked.
CLI::Validator NumberIn(double lo, double hi, std::string advice, bool lo_open = false);
// The same for an integer option (decimal digits only: no 1e3, 0x10 or 010).
CLI::Validator IntegerIn(std::int64_t lo, std::int64_t hi, std::string advice);

}  // namespace lvt::runtime
