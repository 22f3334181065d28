// ReplayDriver: raw frames from a recording (MCAP, docs/recording.md: its CameraRaw channel) or
// a raw-frame log (io/raw_frame_log.h), at the original timing or as fast as possible. The
// file's first bytes decide which. Frames keep their recorded timestamps (a replay is the
// recording, not a new measurement); frames of the lab's other units in the log are skipped; a
// malformed line, or a frame of a unit the lab does not have, is counted, reported with its
// file and line (TakeBadInputMessages) and skipped, so one bad line loses one frame.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "camera_driver.h"
#include "io/raw_frame_log.h"

namespace lvt::camera_gateway {

struct ReplayOptions {
  int unit_id = 0;
  // true: frame k is handed over (t_end_k - t_end_0) after the first, by the steady clock,
  // as it was recorded (a frame exists once its exposure ended). false: as fast as the
  // gateway takes them, up to max_batch per Poll.
  bool realtime = true;
  std::size_t max_batch = 64;
  // The lab config's unit ids: a frame of a unit outside them is bad input, not another
  // unit's frame. Empty: every unit is taken to exist.
  std::vector<int> lab_unit_ids = {};
};

class ReplayDriver : public CameraDriver {
 public:
  ReplayDriver(const std::filesystem::path& path, ReplayOptions options);

  // Open/header status of the file; a driver whose open failed is finished() at once.
  const io::IoStatus& open_status() const { return open_status_; }

  std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<io::RawFrame>& frames) override;
  bool finished() const override { return end_ && !pending_; }
  std::uint64_t bad_input() const override { return bad_lines_; }
  std::vector<std::string> TakeBadInputMessages() override;
  std::string Describe() const override;
  // "file:line" of a raw-frame log, "file: CameraRaw message N" of a recording.
  std::string Origin(const io::RawFrame& frame) const override;

  std::uint64_t frames_other_units() const { return other_units_; }
  std::uint64_t frames_delivered() const { return delivered_; }

 private:
  // Reads ahead to the next frame of this unit (into pending_); false at the end.
  bool Fill();
  // The next frame of the file, whatever its unit; false at the end (bad lines are counted).
  bool Next(io::RawFrame& frame);
  // A recording's CameraRaw frames, read at open (frames of other units are not kept).
  void LoadRecording();
  bool UsableUnit(const io::RawFrame& frame);

  std::filesystem::path path_;
  ReplayOptions options_;
  io::IoStatus open_status_;
  std::optional<io::RawFrameLogReader> reader_;  // a raw-frame log
  bool recording_ = false;                       // an MCAP recording: frames in recorded_
  std::deque<io::RawFrame> recorded_;
  std::optional<io::RawFrame> pending_;
  bool end_ = false;
  bool anchored_ = false;
  std::chrono::steady_clock::time_point anchor_wall_;
  std::int64_t anchor_t_ns_ = 0;
  std::uint64_t bad_lines_ = 0;
  std::uint64_t other_units_ = 0;
  std::uint64_t delivered_ = 0;
  // Messages not yet taken, at most kMaxQueuedMessages; the rest are only counted.
  static constexpr std::size_t kMaxQueuedMessages = 1000;
  std::vector<std::string> messages_;
  std::uint64_t messages_dropped_ = 0;
  void Report(std::string message);
};

}  // namespace lvt::camera_gateway
