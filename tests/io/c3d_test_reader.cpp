// The tests' own C3D reader (c3d_test_reader.h), from the C3D.org user guide.
#include "c3d_test_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

namespace c3d_test {
namespace {

constexpr std::size_t kBlock = 512;

// Little-endian reads from a byte buffer; `ok` turns false on any read past the end.
class Bytes {
 public:
  explicit Bytes(const std::vector<std::uint8_t>& bytes) : b_(bytes) {}
  bool ok() const { return ok_; }
  std::size_t size() const { return b_.size(); }
  unsigned U8(std::size_t at) {
    if (at >= b_.size()) {
      ok_ = false;
      return 0;
    }
    return b_[at];
  }
  int I8(std::size_t at) { return static_cast<std::int8_t>(static_cast<std::uint8_t>(U8(at))); }
  unsigned U16(std::size_t at) { return U8(at) | (U8(at + 1) << 8); }
  int I16(std::size_t at) { return static_cast<std::int16_t>(static_cast<std::uint16_t>(U16(at))); }
  float F32(std::size_t at) {
    const std::uint32_t bits = U16(at) | (static_cast<std::uint32_t>(U16(at + 2)) << 16);
    float value = 0;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  std::string Str(std::size_t at, std::size_t n) {
    std::string s;
    for (std::size_t i = 0; i < n; ++i) s.push_back(static_cast<char>(U8(at + i)));
    return s;
  }

 private:
  const std::vector<std::uint8_t>& b_;
  bool ok_ = true;
};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string RightTrim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

void ReadHeader(Bytes& b, File& file) {
  file.parameter_block = static_cast<int>(b.U8(0));
  file.data_key = static_cast<int>(b.U8(1));
  file.header_points = static_cast<int>(b.U16(2));
  file.header_analog_per_frame_total = static_cast<int>(b.U16(4));
  file.header_first_frame = static_cast<int>(b.U16(6));
  file.header_last_frame = static_cast<int>(b.U16(8));
  file.header_max_gap = static_cast<int>(b.U16(10));
  file.header_scale = b.F32(12);
  file.header_data_start = static_cast<int>(b.U16(16));
  file.header_analog_samples_per_frame = static_cast<int>(b.U16(18));
  file.header_rate = b.F32(20);
  file.header_event_key = static_cast<int>(b.U16(2 * (150 - 1)));
}

// Group and parameter records ("Group Format", "Parameter Format"): each record's pointer
// counts from the pointer to the next record; 0 (or a zero name length) ends the list.
bool ReadParameters(Bytes& b, File& file) {
  const std::size_t start = (static_cast<std::size_t>(file.parameter_block) - 1) * kBlock;
  file.parameter_blocks = static_cast<int>(b.U8(start + 2));
  file.processor = static_cast<int>(b.U8(start + 3));
  if (file.processor != 84) {
    file.error = "processor type " + std::to_string(file.processor) + " (only Intel, 84)";
    return false;
  }
  const std::size_t end = start + static_cast<std::size_t>(file.parameter_blocks) * kBlock;
  std::vector<std::pair<int, std::string>> group_ids;
  std::size_t at = start + 4;
  while (at < end && b.ok()) {
    const int name_length = b.I8(at);
    if (name_length == 0) break;
    const int id = b.I8(at + 1);
    const std::size_t n = static_cast<std::size_t>(std::abs(name_length));
    const std::string name = Upper(b.Str(at + 2, n));
    const std::size_t pointer_at = at + 2 + n;
    const int to_next = b.I16(pointer_at);
    std::size_t p = pointer_at + 2;
    if (id < 0) {
      group_ids.emplace_back(-id, name);
      file.groups.push_back(name);
    } else {
      Parameter param;
      param.group = std::to_string(id);  // resolved below: groups may follow their parameters
      param.name = name;
      param.locked = name_length < 0;
      param.type = b.I8(p);
      const std::size_t dims = b.U8(p + 1);
      p += 2;
      std::size_t count = 1;
      for (std::size_t d = 0; d < dims; ++d) {
        param.dims.push_back(static_cast<int>(b.U8(p + d)));
        count *= static_cast<std::size_t>(param.dims.back());
      }
      p += dims;
      const std::size_t bytes = count * static_cast<std::size_t>(std::abs(param.type));
      for (std::size_t i = 0; i < bytes; ++i)
        param.data.push_back(static_cast<std::uint8_t>(b.U8(p + i)));
      p += bytes;
      param.description = b.Str(p + 1, b.U8(p));
      file.parameters.push_back(std::move(param));
    }
    if (to_next == 0) break;
    at = pointer_at + static_cast<std::size_t>(to_next);
  }
  if (!b.ok()) {
    file.error = "parameter section runs past the end of the file";
    return false;
  }
  for (Parameter& param : file.parameters) {
    const int id = std::stoi(param.group);
    param.group = "?";
    for (const auto& [gid, gname] : group_ids) {
      if (gid == id) param.group = gname;
    }
  }
  return true;
}

// "Reading the frame count": POINT:FRAMES unless it is 65535, then TRIAL or LONG_FRAMES.
bool FrameCount(File& file) {
  const Parameter* frames = file.Find("POINT", "FRAMES");
  if (frames == nullptr) {
    file.error = "no POINT:FRAMES";
    return false;
  }
  double count = frames->type == 4 ? frames->Float() : frames->Uint16();
  if (count == 65535) {
    const Parameter* start = file.Find("TRIAL", "ACTUAL_START_FIELD");
    const Parameter* end = file.Find("TRIAL", "ACTUAL_END_FIELD");
    const Parameter* long_frames = file.Find("POINT", "LONG_FRAMES");
    if (start != nullptr && end != nullptr) {
      // Two unsigned words, low word first, taken as one 32-bit number.
      const double first = start->Uint16(0) + 65536.0 * start->Uint16(1);
      const double last = end->Uint16(0) + 65536.0 * end->Uint16(1);
      count = last - first + 1;
    } else if (long_frames != nullptr) {
      count = long_frames->Float();
    }
  }
  file.frame_count = static_cast<std::int64_t>(count);
  return true;
}

Point DecodePoint(Bytes& b, std::size_t at, bool floating, float scale) {
  Point pt;
  int word = 0;
  if (floating) {
    pt.x = b.F32(at);
    pt.y = b.F32(at + 4);
    pt.z = b.F32(at + 8);
    pt.fourth_word = b.F32(at + 12);
    word = static_cast<int>(pt.fourth_word);
  } else {
    pt.x = static_cast<float>(b.I16(at)) * scale;
    pt.y = static_cast<float>(b.I16(at + 2)) * scale;
    pt.z = static_cast<float>(b.I16(at + 4)) * scale;
    word = b.I16(at + 6);
    pt.fourth_word = static_cast<float>(word);
  }
  pt.valid = pt.fourth_word >= 0;
  if (pt.valid) {
    pt.camera_mask = (word >> 8) & 0xFF;
    pt.residual = static_cast<float>(word & 0xFF) * std::fabs(scale);
  }
  return pt;
}

}  // namespace

std::size_t Parameter::elements() const {
  std::size_t n = 1;
  for (const int d : dims) n *= static_cast<std::size_t>(d);
  return n;
}
int Parameter::Int16(std::size_t i) const {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(Uint16(i)));
}
unsigned Parameter::Uint16(std::size_t i) const {
  if (type != 2 || 2 * i + 1 >= data.size()) return 0xFFFFFFFFu;
  return data[2 * i] | (static_cast<unsigned>(data[2 * i + 1]) << 8);
}
float Parameter::Float(std::size_t i) const {
  if (type != 4 || 4 * i + 3 >= data.size()) return std::nanf("");
  std::uint32_t bits = 0;
  for (int k = 3; k >= 0; --k) bits = (bits << 8) | data[4 * i + static_cast<std::size_t>(k)];
  float value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}
std::string Parameter::Text() const { return RightTrim(std::string(data.begin(), data.end())); }
std::vector<std::string> Parameter::Texts() const {
  std::vector<std::string> out;
  if (type != -1 || dims.size() != 2) return out;
  const auto width = static_cast<std::size_t>(dims[0]);
  for (int r = 0; r < dims[1]; ++r) {
    const auto from =
        data.begin() + static_cast<std::ptrdiff_t>(width * static_cast<std::size_t>(r));
    out.push_back(RightTrim(std::string(from, from + static_cast<std::ptrdiff_t>(width))));
  }
  return out;
}

const Parameter* File::Find(const std::string& group, const std::string& name) const {
  for (const Parameter& p : parameters) {
    if (p.group == group && p.name == name) return &p;
  }
  return nullptr;
}

File Read(const std::filesystem::path& path) {
  File file;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    file.error = "cannot open " + path.string();
    return file;
  }
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  file.file_bytes = bytes.size();
  Bytes b(bytes);
  ReadHeader(b, file);
  if (!b.ok() || !ReadParameters(b, file) || !FrameCount(file)) {
    if (file.error.empty()) file.error = "header runs past the end of the file";
    return file;
  }
  const Parameter* used = file.Find("POINT", "USED");
  const Parameter* scale = file.Find("POINT", "SCALE");
  const Parameter* start = file.Find("POINT", "DATA_START");
  if (used == nullptr || scale == nullptr || start == nullptr) {
    file.error = "POINT:USED, SCALE or DATA_START missing";
    return file;
  }
  const Parameter* analog_used = file.Find("ANALOG", "USED");
  const std::size_t points = used->Uint16();
  const bool floating = scale->Float() < 0;
  const std::size_t word_bytes = floating ? 4 : 2;
  // Analog samples per 3D frame: channels times samples per channel (header word 10).
  const std::size_t analog = (analog_used ? analog_used->Uint16() : 0) *
                             static_cast<std::size_t>(file.header_analog_samples_per_frame);
  const std::size_t frame_bytes = (4 * points + analog) * word_bytes;
  std::size_t at = (static_cast<std::size_t>(start->Uint16()) - 1) * kBlock;
  for (std::int64_t f = 0; f < file.frame_count; ++f, at += frame_bytes) {
    std::vector<Point> frame;
    for (std::size_t k = 0; k < points; ++k) {
      frame.push_back(DecodePoint(b, at + 4 * word_bytes * k, floating, scale->Float()));
    }
    file.frames.push_back(std::move(frame));
  }
  if (!b.ok()) file.error = "data section runs past the end of the file";
  return file;
}

}  // namespace c3d_test
