#include "runtime/number_option.h"

#include <utility>

#include "config/number_text.h"

namespace lvt::runtime {
namespace {

std::string Shortened(const std::string& text) {
  return text.size() > 40 ? text.substr(0, 40) + "..." : text;
}

}  // namespace

CLI::Validator NumberIn(double lo, double hi, std::string advice, bool lo_open) {
  std::string range = lo_open ? "(" : "[";
  config::AppendDouble(range, lo);
  range += ", ";
  config::AppendDouble(range, hi);
  range += "]";
  return CLI::Validator(
      [lo, hi, lo_open, range, advice = std::move(advice)](std::string& text) -> std::string {
        double value = 0.0;
        if (!config::ParseDouble(text, value) || (lo_open ? !(value > lo) : !(value >= lo)) ||
            !(value <= hi)) {
          return "'" + Shortened(text) + "' is not a number in " + range + "; " + advice;
        }
        text.clear();
        config::AppendDouble(text, value);
        return {};
      },
      "in " + range);
}

CLI::Validator IntegerIn(std::int64_t lo, std::int64_t hi, std::string advice) {
  const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range, advice = std::move(advice)](std::string& text) -> std::string {
        std::int64_t value = 0;
        if (!config::ParseInt(text, value) || value < lo || value > hi) {
          return "'" + Shortened(text) + "' is not an integer in " + range + "; " + advice;
        }
        text = std::to_string(value);
        return {};
      },
      "integer in " + range);
}

}  // namespace lvt::runtime
