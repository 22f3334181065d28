// The raw-frame log (docs/camera-gateway.md "Raw-frame log"): a camera's raw frames as
// JSON lines, the input of the camera gateway's replay driver and what its `raw_log_file`
// option records. One JSON object per line (UTF-8, '\n' separated, blank lines ignored):
//
//   line 1  header  {"format":"lvt-raw-frame-log","version":1,"source":"labsim unit 1"}
//   then    frames  {"unit_id":1,"frame_seq":17,"t_exposure_start_ns":85000000,
//                    "t_exposure_end_ns":87800000,"markers":[{"marker_id":1,"u_su":2011,
//                    "v_su":1873,"intensity":9,"detected":true,"t_sample_ns":85050000}, ...]}
//
// The frame fields are those of lvt::CameraRaw (idl/lvt/camera.idl) with the same names,
// units and clock, so a log is a lossless recording of the topic. The reader checks the
// *format* (JSON, known keys only, types, integers within the range of the wire field); it
// does not judge the *content* (u beyond 4095, times out of order, more than MAX_MARKERS
// markers): the gateway refuses such frames with a reason, exactly as it refuses them from
// the wire, so a replay exercises the same checks as live input.
//
// The reader never throws. A bad line is reported with the file and line number and the
// reader goes on with the next line, so one corrupt line loses one frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <istream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "io/calibration_data.h"  // IoStatus

namespace lvt::io {

inline constexpr const char* kRawFrameLogFormat = "lvt-raw-frame-log";
inline constexpr int kRawFrameLogVersion = 1;

// One marker as in lvt::RawMarker. u/v are meaningless when !detected.
struct RawMarkerSample {
  std::uint16_t marker_id = 0;
  std::uint16_t u_su = 0;
  std::uint16_t v_su = 0;
  std::uint8_t intensity = 0;
  bool detected = false;
  std::int64_t t_sample_ns = 0;  // lab clock: middle of this marker's LED pulse
};

// One frame as in lvt::CameraRaw, plus where it came from.
struct RawFrame {
  int unit_id = 0;
  std::uint64_t frame_seq = 0;
  std::int64_t t_exposure_start_ns = 0;
  std::int64_t t_exposure_end_ns = 0;
  std::vector<RawMarkerSample> markers;  // in pulse order
  // Not in the file or on the wire: identifies the producer (a DDS publication handle, 0 for
  // a file), so a consumer can tell a restarted camera (frame_seq from 0 again) from a frame
  // counter going backwards.
  std::uint64_t source_id = 0;
  // Not on the wire: the 1-based line of a log file the frame was read from (0 from the
  // wire), so a refusal of a replayed frame can name the line.
  int source_line = 0;
};

struct RawFrameLogHeader {
  int version = kRawFrameLogVersion;
  std::string source;  // free text: what recorded it (may be empty)
};

// Streaming reader: frames are read one line at a time, so a long recording needs no memory
// beyond one frame.
class RawFrameLogReader {
 public:
  enum class Result { kFrame, kBadLine, kEnd };

  // Opens the file and reads the header; open_status() says whether it worked.
  explicit RawFrameLogReader(const std::filesystem::path& path);
  // Reads from text already in memory; `source_name` is used in messages.
  RawFrameLogReader(std::string text, std::string source_name);

  const IoStatus& open_status() const { return open_status_; }
  const RawFrameLogHeader& header() const { return header_; }

  // kFrame: `frame` holds the next frame. kBadLine: `error` names the file, line and key;
  // the line is skipped and the next call goes on after it. kEnd: no more lines (also when
  // the open failed).
  Result Next(RawFrame& frame, IoStatus& error);

  int line() const { return line_; }  // 1-based number of the last line read

 private:
  void ReadHeader();
  bool NextLine(std::string& text);

  std::string source_name_;
  std::unique_ptr<std::istream> in_;
  IoStatus open_status_;
  RawFrameLogHeader header_;
  int line_ = 0;
};

// Parses one frame line; `line` and `source_name` are used in the error.
IoStatus ParseRawFrameLine(std::string_view text,
                           std::string_view source_name,
                           int line,
                           RawFrame& frame);

// Whole-file convenience: every frame, and every bad line's error (the reader went on).
struct RawFrameLogContents {
  RawFrameLogHeader header;
  std::vector<RawFrame> frames;
  std::vector<IoStatus> bad_lines;
  IoStatus status;  // the open/header status
  bool usable() const { return status.ok; }
};
RawFrameLogContents ReadRawFrameLog(const std::filesystem::path& path);
RawFrameLogContents ParseRawFrameLog(std::string text, std::string source_name);

// The header and frame lines exactly as the writer emits them (no trailing newline).
std::string FormatRawFrameLogHeader(const RawFrameLogHeader& header);
std::string FormatRawFrameLine(const RawFrame& frame);

// Appends frames to a log, one flushed line per frame, so a killed process leaves every
// frame it wrote readable (at most the last line can be partial, and the reader reports it).
class RawFrameLogWriter {
 public:
  // Creates (truncates) the file and writes the header.
  IoStatus Open(const std::filesystem::path& path, const RawFrameLogHeader& header);
  IoStatus Append(const RawFrame& frame);
  bool is_open() const { return out_.is_open(); }
  std::uint64_t frames_written() const { return frames_written_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  std::uint64_t frames_written_ = 0;
};

}  // namespace lvt::io
