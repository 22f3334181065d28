#include "io/text_fields.h"

#include <fstream>
#include <sstream>

namespace lvt::io {

std::string_view Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

FieldReader::FieldReader(std::string_view line, int expected_count) : expected_(expected_count) {
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
    fields_.push_back(line.substr(start, end - start));
    columns_.push_back(static_cast<int>(start) + 1);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

std::string FieldReader::CountMessage() const {
  return "expected " + std::to_string(expected_) + " comma-separated fields, found " +
         std::to_string(fields_.size());
}

TextProblem FindTextProblem(std::string_view text) {
  TextProblem out;
  int line = 1;
  std::size_t line_start = 0;
  std::size_t i = 0;
  const auto fail = [&](const char* what) {
    out.line = line;
    out.column = static_cast<int>(i - line_start) + 1;
    out.problem = what;
    return out;
  };
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      ++line;
      line_start = ++i;
      continue;
    }
    if (c == 0) return fail("NUL byte");
    if (c < 0x20 && c != '\t' && c != '\r') return fail("control character");
    if (c == 0x7f) return fail("control character (DEL)");
    if (c < 0x80) {
      ++i;
      continue;
    }
    // UTF-8 (RFC 3629): lead byte, then 1-3 continuation bytes 10xxxxxx; no overlong forms,
    // no surrogates, nothing above U+10FFFF.
    int extra = 0;
    std::uint32_t code = 0;
    if (c >= 0xc2 && c <= 0xdf) {
      extra = 1;
      code = c & 0x1f;
    } else if (c >= 0xe0 && c <= 0xef) {
      extra = 2;
      code = c & 0x0f;
    } else if (c >= 0xf0 && c <= 0xf4) {
      extra = 3;
      code = c & 0x07;
    } else {
      return fail("not UTF-8 text");
    }
    if (i + static_cast<std::size_t>(extra) >= text.size()) {
      return fail("not UTF-8 text (truncated sequence)");
    }
    for (int k = 1; k <= extra; ++k) {
      const auto cc = static_cast<unsigned char>(text[i + static_cast<std::size_t>(k)]);
      if ((cc & 0xc0) != 0x80) return fail("not UTF-8 text");
      code = (code << 6) | (cc & 0x3f);
    }
    const bool overlong = (extra == 2 && code < 0x800) || (extra == 3 && code < 0x10000);
    if (overlong || (code >= 0xd800 && code <= 0xdfff) || code > 0x10ffff) {
      return fail("not UTF-8 text");
    }
    i += static_cast<std::size_t>(extra) + 1;
  }
  return out;
}

IoStatus ReadWholeFile(const std::filesystem::path& path, std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoStatus::Error(path.string(), 0, 0, "cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return IoStatus::Error(path.string(), 0, 0, "read error");
  text = buffer.str();
  return IoStatus::Ok();
}

IoStatus WriteWholeFile(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return IoStatus::Error(temporary.string(), 0, 0, "cannot open for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) return IoStatus::Error(temporary.string(), 0, 0, "write error");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) return IoStatus::Error(path.string(), 0, 0, "cannot rename into place: " + ec.message());
  return IoStatus::Ok();
}

}  // namespace lvt::io
