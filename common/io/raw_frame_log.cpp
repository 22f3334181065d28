#include "io/raw_frame_log.h"

#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace lvt::io {
namespace {

using nlohmann::json;

std::string Describe(const json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

// Reads an integer member into [min, max]; false with `message` set otherwise. The checks
// are on the JSON number type first so 1.5 or "7" are refused rather than converted.
bool GetInteger(const json& object,
                const char* key,
                const std::string& path,
                std::int64_t min_value,
                std::int64_t max_value,
                std::int64_t& out,
                std::string& message) {
  const auto it = object.find(key);
  const std::string range =
      "an integer " + std::to_string(min_value) + ".." + std::to_string(max_value);
  if (it == object.end()) {
    message = path + key + ": missing (expected " + range + ")";
    return false;
  }
  bool in_range = false;
  if (it->is_number_unsigned()) {
    const std::uint64_t v = it->get<std::uint64_t>();
    if (v <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      const auto sv = static_cast<std::int64_t>(v);
      in_range = sv >= min_value && sv <= max_value;
      if (in_range) out = sv;
    }
  } else if (it->is_number_integer()) {
    const std::int64_t v = it->get<std::int64_t>();
    in_range = v >= min_value && v <= max_value;
    if (in_range) out = v;
  }
  if (!in_range) {
    message = path + key + ": expected " + range + ", got " + Describe(*it);
    return false;
  }
  return true;
}

// frame_seq is an unsigned 64-bit counter on the wire; it gets its own reader so the whole
// range round-trips.
bool GetUnsigned64(const json& object, const char* key, std::uint64_t& out, std::string& message) {
  const auto it = object.find(key);
  if (it == object.end()) {
    message = std::string(key) + ": missing (expected an unsigned integer)";
    return false;
  }
  if (it->is_number_unsigned() || (it->is_number_integer() && it->get<std::int64_t>() >= 0)) {
    out = it->get<std::uint64_t>();
    return true;
  }
  message = std::string(key) + ": expected an unsigned integer, got " + Describe(*it);
  return false;
}

bool CheckKeys(const json& object,
               std::initializer_list<const char*> known,
               const std::string& path,
               std::string& message) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) {
      std::string list;
      for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      message = path + key + ": unknown key (known keys: " + list + ")";
      return false;
    }
  }
  return true;
}

constexpr std::int64_t kInt64Min = std::numeric_limits<std::int64_t>::min();
constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();

bool ParseMarker(const json& m, const std::string& path, RawMarkerSample& out, std::string& msg) {
  if (!m.is_object()) {
    msg = path + ": expected an object, got " + Describe(m);
    return false;
  }
  if (!CheckKeys(m,
                 {"marker_id", "u_su", "v_su", "intensity", "detected", "t_sample_ns"},
                 path + ".",
                 msg)) {
    return false;
  }
  std::int64_t id = 0, u = 0, v = 0, intensity = 0, t = 0;
  const std::string p = path + ".";
  if (!GetInteger(m, "marker_id", p, 0, 65535, id, msg) ||
      !GetInteger(m, "u_su", p, 0, 65535, u, msg) || !GetInteger(m, "v_su", p, 0, 65535, v, msg) ||
      !GetInteger(m, "intensity", p, 0, 255, intensity, msg) ||
      !GetInteger(m, "t_sample_ns", p, kInt64Min, kInt64Max, t, msg)) {
    return false;
  }
  const auto detected = m.find("detected");
  if (detected == m.end() || !detected->is_boolean()) {
    msg = p + "detected: expected true or false" +
          (detected == m.end() ? std::string(", missing") : ", got " + Describe(*detected));
    return false;
  }
  out.marker_id = static_cast<std::uint16_t>(id);
  out.u_su = static_cast<std::uint16_t>(u);
  out.v_su = static_cast<std::uint16_t>(v);
  out.intensity = static_cast<std::uint8_t>(intensity);
  out.detected = detected->get<bool>();
  out.t_sample_ns = t;
  return true;
}

}  // namespace

IoStatus ParseRawFrameLine(std::string_view text,
                           std::string_view source_name,
                           int line,
                           RawFrame& frame) {
  const auto fail = [&](const std::string& message) {
    return IoStatus::Error(std::string(source_name), line, 0, message);
  };
  const json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return fail("not a JSON object (malformed or truncated line)");
  if (!j.is_object()) return fail("expected a JSON object, got " + Describe(j));
  std::string msg;
  if (!CheckKeys(j,
                 {"unit_id", "frame_seq", "t_exposure_start_ns", "t_exposure_end_ns", "markers"},
                 "",
                 msg)) {
    return fail(msg);
  }
  RawFrame f;
  std::int64_t unit_id = 0;
  if (!GetInteger(j, "unit_id", "", 1, std::numeric_limits<std::int32_t>::max(), unit_id, msg) ||
      !GetUnsigned64(j, "frame_seq", f.frame_seq, msg) ||
      !GetInteger(j, "t_exposure_start_ns", "", kInt64Min, kInt64Max, f.t_exposure_start_ns, msg) ||
      !GetInteger(j, "t_exposure_end_ns", "", kInt64Min, kInt64Max, f.t_exposure_end_ns, msg)) {
    return fail(msg);
  }
  f.unit_id = static_cast<int>(unit_id);
  const auto markers = j.find("markers");
  if (markers == j.end() || !markers->is_array()) {
    return fail(markers == j.end() ? "markers: missing (expected an array)"
                                   : "markers: expected an array, got " + Describe(*markers));
  }
  f.markers.resize(markers->size());
  for (std::size_t i = 0; i < markers->size(); ++i) {
    if (!ParseMarker((*markers)[i], "markers[" + std::to_string(i) + "]", f.markers[i], msg)) {
      return fail(msg);
    }
  }
  frame = std::move(f);
  return IoStatus::Ok();
}

RawFrameLogReader::RawFrameLogReader(const std::filesystem::path& path)
    : source_name_(path.string()) {
  auto file = std::make_unique<std::ifstream>(path);
  if (!file->is_open()) {
    open_status_ = IoStatus::Error(source_name_, 0, 0, "cannot open for reading");
    return;
  }
  in_ = std::move(file);
  ReadHeader();
}

RawFrameLogReader::RawFrameLogReader(std::string text, std::string source_name)
    : source_name_(std::move(source_name)),
      in_(std::make_unique<std::istringstream>(std::move(text))) {
  ReadHeader();
}

bool RawFrameLogReader::NextLine(std::string& text) {
  while (in_ && std::getline(*in_, text)) {
    ++line_;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.find_first_not_of(" \t") != std::string::npos) return true;
  }
  return false;
}

void RawFrameLogReader::ReadHeader() {
  std::string text;
  if (!NextLine(text)) {
    open_status_ = IoStatus::Error(source_name_, 0, 0, "empty file (expected a header line)");
    return;
  }
  const auto fail = [&](const std::string& message) {
    open_status_ = IoStatus::Error(source_name_, line_, 0, "header: " + message);
  };
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  std::string msg;
  if (!CheckKeys(j, {"format", "version", "source"}, "", msg)) return fail(msg);
  const auto format = j.find("format");
  if (format == j.end() || !format->is_string() ||
      format->get<std::string>() != kRawFrameLogFormat) {
    return fail(std::string("format: expected \"") + kRawFrameLogFormat + "\", got " +
                (format == j.end() ? std::string("nothing") : Describe(*format)));
  }
  std::int64_t version = 0;
  if (!GetInteger(j, "version", "", 1, 1000000, version, msg)) return fail(msg);
  if (version != kRawFrameLogVersion) {
    return fail("version: " + std::to_string(version) + " is not supported (this reader knows " +
                std::to_string(kRawFrameLogVersion) + ")");
  }
  header_.version = static_cast<int>(version);
  if (const auto source = j.find("source"); source != j.end()) {
    if (!source->is_string()) return fail("source: expected a string, got " + Describe(*source));
    header_.source = source->get<std::string>();
  }
}

RawFrameLogReader::Result RawFrameLogReader::Next(RawFrame& frame, IoStatus& error) {
  if (!open_status_.ok) return Result::kEnd;
  std::string text;
  if (!NextLine(text)) return Result::kEnd;
  error = ParseRawFrameLine(text, source_name_, line_, frame);
  frame.source_line = line_;
  return error.ok ? Result::kFrame : Result::kBadLine;
}

namespace {
RawFrameLogContents ReadAll(RawFrameLogReader& reader) {
  RawFrameLogContents out;
  out.status = reader.open_status();
  out.header = reader.header();
  RawFrame frame;
  IoStatus error;
  for (;;) {
    const RawFrameLogReader::Result r = reader.Next(frame, error);
    if (r == RawFrameLogReader::Result::kEnd) break;
    if (r == RawFrameLogReader::Result::kFrame) {
      out.frames.push_back(std::move(frame));
    } else {
      out.bad_lines.push_back(error);
    }
  }
  return out;
}
}  // namespace

RawFrameLogContents ReadRawFrameLog(const std::filesystem::path& path) {
  RawFrameLogReader reader(path);
  return ReadAll(reader);
}

RawFrameLogContents ParseRawFrameLog(std::string text, std::string source_name) {
  RawFrameLogReader reader(std::move(text), std::move(source_name));
  return ReadAll(reader);
}

std::string FormatRawFrameLogHeader(const RawFrameLogHeader& header) {
  json j = json::object();
  j["format"] = kRawFrameLogFormat;
  j["version"] = header.version;
  if (!header.source.empty()) j["source"] = header.source;
  return j.dump();
}

std::string FormatRawFrameLine(const RawFrame& frame) {
  // Written by hand rather than through json::dump so the key order is the documented one
  // (nlohmann sorts keys), which keeps logs diffable by eye.
  std::string out;
  out.reserve(96 + 96 * frame.markers.size());
  out += "{\"unit_id\":" + std::to_string(frame.unit_id);
  out += ",\"frame_seq\":" + std::to_string(frame.frame_seq);
  out += ",\"t_exposure_start_ns\":" + std::to_string(frame.t_exposure_start_ns);
  out += ",\"t_exposure_end_ns\":" + std::to_string(frame.t_exposure_end_ns);
  out += ",\"markers\":[";
  for (std::size_t i = 0; i < frame.markers.size(); ++i) {
    const RawMarkerSample& m = frame.markers[i];
    if (i > 0) out += ',';
    out += "{\"marker_id\":" + std::to_string(m.marker_id);
    out += ",\"u_su\":" + std::to_string(m.u_su);
    out += ",\"v_su\":" + std::to_string(m.v_su);
    out += ",\"intensity\":" + std::to_string(static_cast<int>(m.intensity));
    out += std::string(",\"detected\":") + (m.detected ? "true" : "false");
    out += ",\"t_sample_ns\":" + std::to_string(m.t_sample_ns) + "}";
  }
  out += "]}";
  return out;
}

IoStatus RawFrameLogWriter::Open(const std::filesystem::path& path,
                                 const RawFrameLogHeader& header) {
  path_ = path;
  out_.open(path, std::ios::out | std::ios::trunc);
  if (!out_.is_open()) return IoStatus::Error(path.string(), 0, 0, "cannot open for writing");
  out_ << FormatRawFrameLogHeader(header) << '\n';
  out_.flush();
  if (!out_) return IoStatus::Error(path.string(), 1, 0, "write failed");
  return IoStatus::Ok();
}

IoStatus RawFrameLogWriter::Append(const RawFrame& frame) {
  if (!out_.is_open()) return IoStatus::Error(path_.string(), 0, 0, "not open");
  out_ << FormatRawFrameLine(frame) << '\n';
  out_.flush();
  if (!out_) {
    return IoStatus::Error(
        path_.string(), static_cast<int>(frames_written_ + 2), 0, "write failed");
  }
  ++frames_written_;
  return IoStatus::Ok();
}

}  // namespace lvt::io
