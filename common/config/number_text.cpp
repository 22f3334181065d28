#include "config/number_text.h"

#include <array>
#include <charconv>
#include <cmath>
#include <system_error>

namespace lvt::config {

bool ParseInt(std::string_view text, std::int64_t& value) {
  if (text.empty()) return false;
  const char* first = text.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, text.data() + text.size(), value);
  return ec == std::errc() && ptr == text.data() + text.size();
}

bool ParseDouble(std::string_view text, double& value) {
  if (text.empty()) return false;
  const char* first = text.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] =
      std::from_chars(first, text.data() + text.size(), value, std::chars_format::general);
  return ec == std::errc() && ptr == text.data() + text.size() && std::isfinite(value);
}

void AppendDouble(std::string& out, double value) {
  std::array<char, 32> buffer{};
  const auto [ptr, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  // 32 characters hold any double in shortest form; failure would be a library bug.
  if (ec != std::errc()) {
    out += "nan";
    return;
  }
  out.append(buffer.data(), ptr);
}

}  // namespace lvt::config
