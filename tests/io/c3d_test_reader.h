// A C3D reader for the tests, written from the C3D.org user guide ("The C3D File Format")
// alone and on purpose sharing nothing with io/c3d_writer: it checks the writer against the
// specification, not against itself. Intel files (processor type 84) only; integer and
// floating-point 3D data; analog samples are skipped.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace c3d_test {

struct Parameter {
  std::string group;  // upper case
  std::string name;   // upper case
  bool locked = false;
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  std::vector<std::uint8_t> data;
  std::string description;

  std::size_t elements() const;
  int Int16(std::size_t i = 0) const;
  unsigned Uint16(std::size_t i = 0) const;
  float Float(std::size_t i = 0) const;
  // A 1-D char parameter as one string; a 2-D one as its rows, trailing blanks removed.
  std::string Text() const;
  std::vector<std::string> Texts() const;
};

struct Point {
  bool valid = false;  // fourth word >= 0
  float x = 0, y = 0, z = 0;
  float fourth_word = 0;  // as stored (float data) or the int16 as a float (integer data)
  int camera_mask = 0;
  float residual = 0;  // low byte times |POINT:SCALE|
};

struct File {
  std::string error;  // empty when read
  // Header record (words 1-12) and the event key (word 150).
  int parameter_block = 0;
  int data_key = 0;
  int header_points = 0;
  int header_analog_per_frame_total = 0;
  int header_first_frame = 0;
  int header_last_frame = 0;
  int header_max_gap = 0;
  float header_scale = 0;
  int header_data_start = 0;
  int header_analog_samples_per_frame = 0;
  float header_rate = 0;
  int header_event_key = 0;
  // Parameter header.
  int parameter_blocks = 0;
  int processor = 0;
  std::vector<std::string> groups;  // group names in file order
  std::vector<Parameter> parameters;
  // Derived from the parameters (POINT:FRAMES and the rules of "Reading the frame count").
  std::int64_t frame_count = 0;
  std::vector<std::vector<Point>> frames;  // frames[f][point]
  std::size_t file_bytes = 0;

  const Parameter* Find(const std::string& group, const std::string& name) const;
};

File Read(const std::filesystem::path& path);

}  // namespace c3d_test
